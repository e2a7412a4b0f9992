"""The option values of the command line, parsed and checked as argparse types (one
message per bad value); ``formclosure serve`` parses its form fields with the same ones."""

from __future__ import annotations

import argparse

import numpy as np


def number(text: str, what: str = "a number") -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None


def scale(text: str) -> float | str:
    if text == "radius":
        return text
    value = number(text, "a number or 'radius'")
    if not (value > 0 and np.isfinite(value)):
        raise argparse.ArgumentTypeError(f"the torque scale must be positive, got {text!r}")
    return value


def length(text: str) -> float:
    value = number(text)
    if not (value >= 0 and np.isfinite(value)):
        raise argparse.ArgumentTypeError(
            f"expected a non-negative length in part units, got {text!r}"
        )
    return value


def positive(text: str) -> float:
    value = number(text)
    if not (value > 0 and np.isfinite(value)):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def fraction(text: str) -> float:
    value = number(text)
    if not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(f"the fraction must be between 0 and 1, got {text!r}")
    return value


def count(what: str, low: int = 1, high: int = 1024):
    """An argument type: a whole number of ``what`` from ``low`` to ``high``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"expected {low} to {high} {what}, got {text!r}")
        return value

    return parse


def numbers(text: str, counts: tuple[int, ...], what: str) -> tuple[float, ...]:
    parts = [p.strip() for p in text.split(",")]
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) not in counts or not all(np.isfinite(values)):
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
    return values


def box(text: str) -> tuple[float, ...]:
    return numbers(text, (4, 6), "XMIN,YMIN,XMAX,YMAX (a solid: XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX)")


def point(text: str) -> tuple[float, ...]:
    return numbers(text, (2, 3), "a point X,Y (a solid: X,Y,Z)")


def edge_list(text: str) -> tuple[str | int, ...]:
    edges = tuple(int(e) if e.strip().isdigit() else e.strip() for e in text.split(","))
    if not all(edges):
        raise argparse.ArgumentTypeError(f"expected edge labels such as E1,E4, got {text!r}")
    return edges


def friction(text: str) -> float:
    value = number(text, "a friction coefficient")
    if not (value >= 0 and np.isfinite(value)):
        raise argparse.ArgumentTypeError(
            f"friction must be a finite number >= 0 (the coefficient mu), got {text!r}"
        )
    return value


def seconds(text: str) -> float:
    value = number(text, "a number of seconds")
    if not (value > 0 and np.isfinite(value)):
        raise argparse.ArgumentTypeError(f"the time limit must be positive, got {text!r}")
    return value


def plate(text: str) -> tuple[float, float]:
    """``--plate W,H``: the plate's width and height."""
    parts = [t.strip() for t in text.split(",")]
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(
            f"expected the plate's width and height as W,H, got {text!r}"
        )
    return positive(parts[0]), positive(parts[1])
