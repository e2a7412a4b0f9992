"""What every reader shares: limits, the one-line error, outlines with their sources."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from formclosure.base.errors import FormClosureError, PartFileError
from formclosure.geometry.polygon import MAX_VERTICES, EdgeSource, Polygon

MAX_BYTES = 64 * 1024 * 1024
MAX_ENTITIES = 200_000  # drawing entities, path segments or JSON items a reader looks at


def fail(path: Path, message: str) -> PartFileError:
    """The reader's one-line error: the file and what is wrong with it."""
    return PartFileError(f"{path}: {message}")


@dataclass
class Outline:
    """A closed outline read from a file: vertices and, per edge, where it came from."""

    vertices: list[tuple[float, float]] = field(default_factory=list)
    sources: list[EdgeSource | None] = field(default_factory=list)
    name: str = ""

    def add(self, point, source: EdgeSource | None) -> None:
        """Append a vertex; ``source`` describes the edge that starts at it."""
        self.vertices.append((float(point[0]), float(point[1])))
        self.sources.append(source)

    def _scaled_area(self) -> tuple[float, float]:
        """The area in units of the outline's size ``s`` (so that coordinates near the float
        limits neither overflow nor underflow), and ``s``."""
        v = np.asarray(self.vertices, dtype=float)
        if len(v) < 3:
            return 0.0, 0.0
        v = v - v[0]
        s = float(np.abs(v).max())
        if not 0.0 < s < np.inf:
            return 0.0, 0.0
        v = v / s
        a = 0.5 * float(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1]))
        return abs(a), s

    def area(self) -> float:
        a, s = self._scaled_area()
        return a * s * s  # (inf beyond the float range: use log_area to compare)

    def log_area(self) -> float:
        """The area's logarithm (-inf for none): comparable at any coordinate scale."""
        a, s = self._scaled_area()
        return math.log(a) + 2.0 * math.log(s) if a > 0.0 else -math.inf


def polygon(path: Path, vertices, center=None, sources=None) -> Polygon:
    """The part of an outline, or the reader's error naming what is wrong with it."""
    v = vertices if isinstance(vertices, np.ndarray) else list(vertices)
    if len(v) > MAX_VERTICES:
        raise fail(path, f"the outline has {len(v)} vertices; the limit is {MAX_VERTICES}")
    if sources is not None and all(s is None for s in sources):
        sources = None
    if sources is not None:
        sources = [s if s is not None else EdgeSource("outline") for s in sources]
    try:
        return Polygon(v, center, sources)
    except FormClosureError as exc:
        raise fail(path, str(exc)) from None


def winding_numbers(ring: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Winding number of the closed ring ``(M, 2)`` about each point ``(P, 2)`` (the signed
    crossing count: upward edges with the point on their left +1, downward ones on their
    right -1), whatever the ring does (self-crossing rings included)."""
    a = ring[None, :, :]
    b = np.roll(ring, -1, axis=0)[None, :, :]
    p = points[:, None, :]
    side = (b[..., 0] - a[..., 0]) * (p[..., 1] - a[..., 1]) - (p[..., 0] - a[..., 0]) * (
        b[..., 1] - a[..., 1]
    )
    up = (a[..., 1] <= p[..., 1]) & (b[..., 1] > p[..., 1]) & (side > 0)
    down = (a[..., 1] > p[..., 1]) & (b[..., 1] <= p[..., 1]) & (side < 0)
    return up.sum(axis=1) - down.sum(axis=1)


def arc_steps(radius: float, sweep: float, chord_tolerance: float) -> int:
    """Chords for an arc so that none is farther than ``chord_tolerance`` from it."""
    if radius <= chord_tolerance:
        return max(1, int(math.ceil(abs(sweep) / (math.pi / 2))))
    step = 2.0 * math.acos(1.0 - chord_tolerance / radius)
    return max(1, int(math.ceil(abs(sweep) / step)))


def arc_points(center, radius: float, start: float, sweep: float, chord_tolerance: float):
    """Points (end included, start excluded) of the arc from angle ``start`` by ``sweep``."""
    n = arc_steps(radius, sweep, chord_tolerance)
    t = start + sweep * np.arange(1, n + 1) / n
    return np.column_stack([center[0] + radius * np.cos(t), center[1] + radius * np.sin(t)])


def bulge_arc(p0, p1, bulge: float):
    """Centre, radius, start angle and signed sweep of a polyline bulge segment (DXF)."""
    p0, p1 = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
    sweep = 4.0 * math.atan(bulge)
    chord = p1 - p0
    length = float(np.hypot(*chord))
    radius = length / (2.0 * abs(math.sin(sweep / 2.0)))
    # the centre is on the chord's perpendicular bisector, on the left for a positive bulge
    mid = 0.5 * (p0 + p1)
    normal = np.array([-chord[1], chord[0]]) / length
    offset = radius * math.cos(sweep / 2.0) * (1.0 if sweep > 0 else -1.0)
    center = mid + normal * offset
    start = math.atan2(p0[1] - center[1], p0[0] - center[0])
    return center, radius, start, sweep


class LogNotes:
    """A library's log records (warnings and worse) while a file is read, kept as notes
    instead of reaching stderr: ``with LogNotes("ezdxf") as heard: ...; heard.notes``."""

    LIMIT = 3  # notes kept; the rest counted

    def __init__(self, name: str) -> None:
        import logging

        self.logger = logging.getLogger(name)
        self.name = name
        self.records: list[str] = []
        outer = self

        class _Handler(logging.Handler):
            def emit(self, record) -> None:
                outer.records.append(" ".join(record.getMessage().split()))

        self.handler = _Handler(level=logging.WARNING)

    def __enter__(self) -> LogNotes:
        self.propagate = self.logger.propagate
        self.logger.addHandler(self.handler)
        self.logger.propagate = False
        return self

    def __exit__(self, *exc) -> None:
        self.logger.removeHandler(self.handler)
        self.logger.propagate = self.propagate

    @property
    def notes(self) -> list[str]:
        seen = list(dict.fromkeys(self.records))
        out = [f"{self.name}: {m}" for m in seen[: self.LIMIT]]
        if len(seen) > self.LIMIT:
            out.append(f"{self.name}: {len(seen) - self.LIMIT} more messages")
        return out
