"""Filled regions of a drawing, as a drawing program renders them.

A filled subpath is closed by the fill whether or not it ends in ``z``; vertices closer than a
snap tolerance are merged (a designer's rounding leaves a subpath's last point 0.001 from its
first, and the closing edge would run back along the first one); the fill rule (``nonzero``
or ``evenodd``) decides which faces of the subpaths' arrangement are inside; GEOS (shapely)
nodes the subpaths and builds the faces, so the region is valid whatever the subpaths do
(cross, overlap, touch).  Each edge of a region's outline keeps the source of the subpath edge
it lies on (cut to the part it covers where subpaths cross).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from formclosure.geometry.polygon import EdgeSource
from formclosure.readers.common import Outline, winding_numbers

FILL_RULES = ("nonzero", "evenodd")


@dataclass
class Snapped:
    """A ring after merging: how many points went, the largest gap merged, and whether the
    subpath's end was merged into its start."""

    outline: Outline
    merged: int = 0
    largest: float = 0.0
    at_start: bool = False


def snap_ring(outline: Outline, snap: float) -> Snapped:
    """Merge each vertex within ``snap`` of the vertex kept before it, and the last vertex
    into the first; the edge that leaves a merged vertex keeps its source."""
    out = Outline(name=outline.name)
    merged, largest = 0, 0.0
    vertices, sources = outline.vertices, outline.sources
    if len(vertices) > 1 and vertices[-1] == vertices[0]:  # closed by z: that end is the start
        vertices, sources = vertices[:-1], sources[:-1]
    for vertex, source in zip(vertices, sources, strict=True):
        if out.vertices:
            gap = math.dist(vertex, out.vertices[-1])
            if gap <= snap:
                out.sources[-1] = source  # the edge from the kept vertex runs on as this one's
                merged, largest = merged + (gap > 0.0), max(largest, gap)
                continue
        out.add(vertex, source)
    at_start = False
    if len(out.vertices) > 1:
        gap = math.dist(out.vertices[-1], out.vertices[0])
        if gap <= snap:
            out.vertices.pop()
            out.sources.pop()
            merged, largest, at_start = merged + (gap > 0.0), max(largest, gap), gap > 0.0
    return Snapped(out, merged, largest, at_start)


def filled_region(rings: list[Outline], rule: str):
    """The region the rings fill under ``rule``: a shapely (Multi)Polygon, possibly empty."""
    import shapely

    if rule not in FILL_RULES:
        rule = "nonzero"  # SVG's default, also for values it does not know
    lines = [shapely.LineString(r.vertices + r.vertices[:1]) for r in rings]
    faces = shapely.get_parts(shapely.polygonize(shapely.get_parts(shapely.union_all(lines))))
    if len(faces) == 0:
        return shapely.Polygon()
    inside = shapely.get_coordinates(shapely.point_on_surface(faces))
    winding = sum(winding_numbers(np.asarray(r.vertices), inside) for r in rings)
    keep = winding != 0 if rule == "nonzero" else winding % 2 == 1
    return shapely.union_all(faces[keep]) if keep.any() else shapely.Polygon()


def region_outline(polygon, rings: list[Outline], name: str) -> Outline:
    """The exterior of one polygon of a region as an outline whose edges keep the sources of
    the ring edges they lie on; it starts at the earliest ring vertex on it and runs the
    way its ring does (a ring that is its own region comes back unchanged)."""
    import shapely

    ends = [(np.asarray(r.vertices), r.sources) for r in rings]
    starts = np.concatenate([v for v, _ in ends])
    stops = np.concatenate([np.roll(v, -1, axis=0) for v, _ in ends])
    sources = [s for _, ss in ends for s in ss]
    ring = np.asarray(polygon.exterior.coords)[:-1]
    tree = shapely.STRtree(shapely.linestrings(np.stack([starts, stops], axis=1)))
    mid = 0.5 * (ring + np.roll(ring, -1, axis=0))
    on = tree.query_nearest(shapely.points(mid), all_matches=False)[1]
    # the ring's own direction and first vertex
    d_out = np.roll(ring, -1, axis=0) - ring
    d_in = stops[on] - starts[on]
    if np.sum(np.einsum("ij,ij->i", d_out, d_in) < 0) > len(ring) / 2:
        ring, on = ring[::-1], np.roll(on[::-1], -1)
    order: dict[tuple[float, float], int] = {}
    for k, v in enumerate(map(tuple, starts)):
        order.setdefault(v, k)
    rank = [order.get(tuple(v), len(starts)) for v in ring]
    at = int(np.argmin(rank))
    ring, on = np.roll(ring, -at, axis=0), np.roll(on, -at)
    out = Outline(name=name)
    for vertex, nxt, k in zip(ring, np.roll(ring, -1, axis=0), on, strict=True):
        out.add(vertex, _cut(sources[k], starts[k], stops[k], vertex, nxt))
    return out


def _cut(source: EdgeSource | None, a, b, p, q) -> EdgeSource | None:
    """The source of the part ``p -> q`` of the ring edge ``a -> b`` (its curve fractions
    narrowed to that part)."""
    if source is None or source.curve is None or (np.all(p == a) and np.all(q == b)):
        return source
    ab = b - a
    length2 = float(ab @ ab)
    t0, t1 = (float((x - a) @ ab) / length2 if length2 > 0 else 0.0 for x in (p, q))
    span = source.end - source.start
    return replace(source, start=source.start + t0 * span, end=source.start + t1 * span)
