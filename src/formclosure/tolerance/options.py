"""The tolerance options, checked before any work (a document's options, ``optimal_grasp``):
kept apart from the worst case and the robust search so that checking them imports neither."""

from __future__ import annotations

import math

from formclosure.base.errors import InvalidTolerance

BOXES = ("clipped", "inside")  # a locator's box at the end of its edge (``robust``)


def check_length(tolerance) -> float:
    """A locator tolerance as a float, or ``InvalidTolerance`` naming what is wrong."""
    try:
        r = float(tolerance)
    except (TypeError, ValueError):
        r = float("nan")
    if not (math.isfinite(r) and r >= 0):
        raise InvalidTolerance(
            f"the tolerance must be a non-negative length (part units), got {tolerance!r}"
        )
    return r
