"""JSON (an outline, an edge table or GeoJSON) and CSV (x, y per line) part files."""

from __future__ import annotations

import csv
import io
import json
import math
import warnings
from pathlib import Path

from formclosure.base.errors import FormClosureError
from formclosure.geometry.edge_table import EdgeTable
from formclosure.geometry.polygon import MAX_VERTICES
from formclosure.readers.common import MAX_ENTITIES, fail, polygon


def numbers(path: Path, values, what: str) -> list[float]:
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise fail(path, f"{what} must hold numbers, found {_short(v)}")
        if not math.isfinite(v):
            raise fail(path, f"{what} holds {v}; numbers must be finite")
        out.append(float(v))
    return out


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def load_json(path: Path, text: str):
    try:
        return json.loads(text, parse_constant=lambda c: float(c))
    except json.JSONDecodeError as exc:
        raise fail(
            path, f"invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}"
        ) from None
    except RecursionError:
        raise fail(path, "the JSON nests too deeply to be a part file") from None


def read_json(path: Path, text: str, chord_tolerance: float):
    data = load_json(path, text)
    if not isinstance(data, dict):
        raise fail(path, "the JSON document must be an object")
    if "type" in data and "vertices" not in data and "edges" not in data:
        from formclosure.readers.shapes import geojson_part

        return geojson_part(path, data)
    if "edges" in data:
        return _edge_table(path, data["edges"]), []
    if "vertices" not in data:
        raise fail(path, 'no outline: expected "vertices", "edges" or a GeoJSON geometry')
    verts = data["vertices"]
    if not isinstance(verts, list):
        raise fail(path, '"vertices" must be a list of [x, y] pairs')
    if len(verts) > MAX_ENTITIES:
        raise fail(path, f'"vertices" has {len(verts)} entries; the limit is {MAX_ENTITIES}')
    pts = []
    for k, v in enumerate(verts):
        if not isinstance(v, list) or len(v) != 2:
            raise fail(path, f"vertex {k + 1} must be [x, y], found {_short(v)}")
        pts.append(numbers(path, v, f"vertex {k + 1}"))
    center = data.get("center")
    if center is not None:
        if not isinstance(center, list) or len(center) != 2:
            raise fail(path, '"center" must be [x, y]')
        center = numbers(path, center, "center")
    return polygon(path, pts, center), []


def _edge_table(path: Path, edges) -> EdgeTable:
    if not isinstance(edges, list) or not edges:
        raise fail(path, '"edges" must be a non-empty list')
    if len(edges) > MAX_ENTITIES:
        raise fail(path, f'"edges" has {len(edges)} entries; the limit is {MAX_ENTITIES}')
    angles, lo, hi, labels, distances = [], [], [], [], []
    for k, e in enumerate(edges):
        if not isinstance(e, dict) or "angle" not in e or "torque" not in e:
            raise fail(path, f'edge {k + 1} needs "angle" and "torque": [min, max]')
        (a,) = numbers(path, [e["angle"]], f"edge {k + 1} angle")
        t = e["torque"]
        if not isinstance(t, list) or len(t) != 2:
            raise fail(path, f'edge {k + 1} "torque" must be [tau_min, tau_max]')
        t0, t1 = numbers(path, t, f"edge {k + 1} torque")
        label = e.get("label", f"E{k + 1}")
        if not isinstance(label, str | int) or len(str(label)) > 100:
            raise fail(path, f"edge {k + 1} label must be a short text")
        angles.append(a)
        lo.append(t0)
        hi.append(t1)
        labels.append(str(label))
        if "distance" in e:  # friction's column: the centre's signed distance to the line
            distances += numbers(path, [e["distance"]], f"edge {k + 1} distance")
    if distances and len(distances) != len(edges):
        raise fail(path, 'give "distance" for every edge or for none')
    try:
        return EdgeTable(angles, lo, hi, labels, distances=distances or None)
    except FormClosureError as exc:
        raise fail(path, str(exc)) from None


def read_csv(path: Path, text: str, chord_tolerance: float):
    fast = _csv_numbers(text)
    if fast is not None:
        if len(fast) > MAX_VERTICES:
            raise fail(path, f"the outline has {len(fast)} vertices; the limit is {MAX_VERTICES}")
        return polygon(path, fast), []
    pts = []  # line by line, to say where the file is wrong
    try:
        rows = enumerate(csv.reader(io.StringIO(text)))
        for k, row in rows:
            if len(pts) > MAX_VERTICES:
                raise fail(
                    path,
                    f"the outline has over {MAX_VERTICES} vertices; the limit is {MAX_VERTICES}",
                )
            _row(path, k, row, pts)
    except csv.Error as exc:
        raise fail(path, f"not a readable CSV file ({exc})") from None
    return polygon(path, pts), []


def _csv_numbers(text: str):
    """``(n, 2)`` x, y of a plain numeric CSV (a header line allowed), parsed by NumPy in C;
    None when the file is anything else (the line-by-line reader then says what)."""
    import numpy as np

    head, _, rest = text.partition("\n")
    try:
        float(head.split(",")[0])
    except ValueError:
        text = rest  # a header line
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # (an empty file)
            v = np.loadtxt(io.StringIO(text), delimiter=",", usecols=(0, 1), ndmin=2)
    except (ValueError, IndexError):
        return None
    if v.size == 0 or not np.all(np.isfinite(v)):
        return None
    return v


def _row(path: Path, k: int, row: list[str], pts: list) -> None:
    """One CSV line: x, y appended to ``pts``; a first line of text is a header."""
    cells = [c.strip() for c in row if c.strip()]
    if not cells:
        return
    try:
        x, y = (float(c) for c in cells[:2]) if len(cells) >= 2 else (None, None)
    except ValueError:
        x = y = None
    if x is None:
        if not pts and k == 0:
            return  # a header line
        raise fail(path, f"line {k + 1}: expected x,y numbers, found {_short(','.join(row))}")
    if not (math.isfinite(x) and math.isfinite(y)):
        raise fail(path, f"line {k + 1}: coordinates must be finite")
    pts.append((x, y))
