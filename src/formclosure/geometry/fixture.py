"""What a fixture designer specifies: keep-out zones, allowed (datum) edges, fixed locators.

The constraints become an edge table of *pieces*: the usable part of every allowed edge (the
margin at its corners) minus the strict interior of the keep-out zones, each piece a row with
its own torque range (a zone's boundary is a hard limit, like an edge's end), and one row of
zero width per fixed contact.  The search then runs on that table unchanged, with every set
holding the fixed rows.  Each row remembers the part's edge it lies on (``EdgeTable.edges``)
and where along it (``EdgeTable.spans``), so the contacts, their sources and their outline
positions still point at the drawing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from formclosure.base.errors import InvalidConstraint
from formclosure.geometry.edge_table import EdgeTable
from formclosure.geometry.polygon import Polygon

ON_OUTLINE = 1e-6  # a fixed contact this close (relative to the part's size) is on the outline
SHORTEST_PIECE = 1e-12  # pieces shorter than this (relative to the part's size) are dropped


@dataclass(frozen=True)
class Constraints:
    """Validated constraints on one part: zones as one shapely geometry (or None), the part's
    edge indices contacts may use (None: all), fixed contacts as (edge index, arc length)."""

    zones: object | None = None
    allowed: tuple[int, ...] | None = None
    allowed_labels: tuple[str, ...] | None = None
    fixed: tuple[tuple[int, float], ...] = ()
    fixed_points: tuple[tuple[float, float], ...] = ()

    def describe(self) -> str:
        """'the keep-out zones, allowed edges E1, E4 and 2 fixed contacts' for statuses."""
        what = []
        if self.zones is not None:
            what.append("the keep-out zones")
        if self.allowed_labels is not None:
            what.append("allowed edges " + ", ".join(self.allowed_labels))
        if self.fixed:
            n = len(self.fixed)
            what.append(f"{n} fixed contact{'s' * (n > 1)}")
        return ", ".join(what[:-1]) + (" and " if len(what) > 1 else "") + what[-1]

    def document(self) -> dict:
        """The constraints as the JSON echoes them (zones as WKT)."""
        return {
            "keep_out": None if self.zones is None else self.zones.wkt,
            "allowed_edges": None if self.allowed_labels is None else list(self.allowed_labels),
            "fixed": [list(p) for p in self.fixed_points],
        }


def zone_geometry(zones) -> object | None:
    """Boxes ``(xmin, ymin, xmax, ymax)`` and shapely geometries as one valid geometry."""
    import shapely
    from shapely.geometry.base import BaseGeometry

    if zones is None:
        return None
    if isinstance(zones, BaseGeometry) or (
        len(zones) == 4 and all(isinstance(x, int | float) for x in zones)
    ):
        zones = [zones]
    parts = []
    for k, zone in enumerate(zones):
        if isinstance(zone, BaseGeometry):
            geometry = zone
        else:
            try:
                x0, y0, x1, y1 = (float(x) for x in zone)
            except (TypeError, ValueError):
                raise InvalidConstraint(
                    f"keep-out zone {k + 1}: give (xmin, ymin, xmax, ymax) or a shapely "
                    f"geometry, got {zone!r}"
                ) from None
            if not all(map(math.isfinite, (x0, y0, x1, y1))) or x0 >= x1 or y0 >= y1:
                raise InvalidConstraint(
                    f"keep-out zone {k + 1}: the box ({x0:g}, {y0:g}, {x1:g}, {y1:g}) needs "
                    "finite xmin < xmax and ymin < ymax"
                )
            geometry = shapely.box(x0, y0, x1, y1)
        if geometry.is_empty or geometry.area <= 0.0:
            raise InvalidConstraint(
                f"keep-out zone {k + 1} has no area ({geometry.geom_type}); buffer a line or "
                "a point to give it one"
            )
        parts.append(geometry if geometry.is_valid else shapely.make_valid(geometry))
    if not parts:
        return None
    return parts[0] if len(parts) == 1 else shapely.union_all(parts)


def constraints(
    part: Polygon,
    keep_out=None,
    allowed_edges: Sequence[int | str] | None = None,
    fixed: Sequence[Sequence[float]] | None = None,
) -> Constraints:
    """Check the constraints against the part: every error names what is wrong and where."""
    zones = zone_geometry(keep_out)
    allowed = None if allowed_edges is None else _allowed(part, allowed_edges)
    spots, points = [], []
    for point in fixed or ():
        k, s, p = _on_outline(part, point)
        if zones is not None and _strictly_inside(zones, p):
            raise InvalidConstraint(
                f"fixed contact ({_xy(p)}) lies inside a keep-out zone; move it or the zone"
            )
        if (k, s) in spots:
            raise InvalidConstraint(f"fixed contact ({_xy(p)}) is given twice")
        spots.append((k, s))
        points.append((float(point[0]), float(point[1])))
    if len(spots) > 4:
        raise InvalidConstraint(f"{len(spots)} fixed contacts: a grasp has four")
    labels = None if allowed is None else tuple(part.labels[k] for k in allowed)
    return Constraints(zones, allowed, labels, tuple(spots), tuple(points))


def _xy(p) -> str:
    return f"{p[0]:.9g}, {p[1]:.9g}"


def _allowed(part: Polygon, edges) -> tuple[int, ...]:
    """Part edge indices from labels (``E4``, also a merged ``E3+E4`` by either name) or the
    part's 0-based edge numbers."""
    by_name: dict[str, int] = {}
    by_number: dict[int, int] = {}
    for k, label in enumerate(part.labels):
        by_name[label] = k
        for name in label.split("+"):
            by_name.setdefault(name, k)
        for number, *_ in part.pieces[k]:
            by_number[number] = k
    out = []
    for e in edges:
        if isinstance(e, str) and e.strip() in by_name:
            out.append(by_name[e.strip()])
        elif isinstance(e, int | np.integer) and not isinstance(e, bool) and int(e) in by_number:
            out.append(by_number[int(e)])
        else:
            raise InvalidConstraint(
                f"allowed edge {e!r}: the part has edges E1..E{max(by_number) + 1} "
                "(labels, or 0-based numbers as in the result's edges)"
            )
    if not out:
        raise InvalidConstraint("no allowed edges given: name at least one, or give none")
    return tuple(sorted(set(out)))


def _on_outline(part: Polygon, point) -> tuple[int, float, np.ndarray]:
    """The edge and arc length of a fixed contact, or the error that says why it is not one."""
    try:
        p = np.array(point, dtype=float).reshape(2)
    except (TypeError, ValueError):
        raise InvalidConstraint(f"fixed contact {point!r}: give a point (x, y)") from None
    if not np.all(np.isfinite(p)):
        raise InvalidConstraint(f"fixed contact {point!r}: coordinates must be finite")
    f = part.frame
    s = np.clip(np.einsum("ij,ij->i", p - f.start, f.direction), 0.0, f.length)
    foot = f.start + s[:, None] * f.direction
    dist = np.hypot(*(foot - p).T)
    k = int(np.argmin(dist))
    size = float(np.ptp(part.vertices, axis=0).max())
    tol = ON_OUTLINE * size
    if dist[k] > tol:
        raise InvalidConstraint(
            f"fixed contact ({_xy(p)}) is {dist[k]:.3g} off the outline; the nearest edge is "
            f"{part.labels[k]}, its nearest point ({_xy(foot[k])})"
        )
    n = len(part.vertices)
    for vertex, before, after in ((k, k - 1, k), ((k + 1) % n, k, (k + 1) % n)):
        if math.hypot(*(p - part.vertices[vertex])) <= tol:
            if part.corners[vertex]:
                raise InvalidConstraint(
                    f"fixed contact ({_xy(p)}) is at the corner of edges "
                    f"{part.labels[before % n]} and {part.labels[after]}: a contact needs one "
                    "edge's normal; move it onto one of them"
                )
            k = after  # a chord break of a flattened curve: the edge that starts there
            return k, 0.0, part.vertices[k].copy()
    return k, float(s[k]), foot[k]


def _strictly_inside(zones, p) -> bool:
    import shapely

    return bool(shapely.contains_xy(zones, float(p[0]), float(p[1])))


@dataclass(frozen=True)
class Pieces:
    """The rows of the constrained table, in order along the outline: part edge, arc lengths
    of the ends along it, the end points; a fixed contact has ``start == stop``."""

    edge: np.ndarray  # (R,) part edge index
    start: np.ndarray  # (R,)
    stop: np.ndarray
    a: np.ndarray  # (R, 2)
    b: np.ndarray
    fixed: np.ndarray  # (R,) bool

    def __len__(self) -> int:
        return int(self.edge.size)


def pieces(part: Polygon, margin: float, c: Constraints) -> Pieces:
    """The usable pieces of the allowed edges outside the zones, and the fixed contacts, in
    order along the outline.  An edge no zone touches is one piece with the edge table's own
    end points (so a zone that covers nothing changes nothing); GEOS meets the zones in one
    call for all edges, and only the edges they touch are cut."""
    import shapely

    f = part.frame
    size = float(np.ptp(part.vertices, axis=0).max())
    k, s0, s1, p0, p1 = part.usable_spans(margin)
    if c.allowed is not None:
        keep = np.isin(k, c.allowed)
        k, s0, s1, p0, p1 = k[keep], s0[keep], s1[keep], p0[keep], p1[keep]
    whole = np.ones(k.size, dtype=bool)
    cut: list[tuple] = []  # (edge, start, stop, a, b) of the pieces of touched edges
    near = np.zeros(k.size, dtype=bool)
    if c.zones is not None:  # only edges that meet the zones' box go to GEOS
        x0, y0, x1, y1 = c.zones.bounds
        low, high = np.minimum(p0, p1), np.maximum(p0, p1)
        near = (low <= (x1, y1)).all(axis=1) & (high >= (x0, y0)).all(axis=1)
    if near.any():
        lines = shapely.linestrings(np.stack([p0[near], p1[near]], axis=1))
        whole[near] = ~shapely.intersects(lines, c.zones)
        rows = np.flatnonzero(~whole)
        lines = shapely.linestrings(np.stack([p0[rows], p1[rows]], axis=1))
        coords, which = shapely.get_coordinates(
            shapely.intersection(lines, c.zones.boundary), return_index=True
        )
        for j, row in enumerate(rows):
            cut += _cut(
                c.zones,
                f,
                int(k[row]),
                s0[row],
                s1[row],
                p0[row],
                p1[row],
                coords[which == j],
                SHORTEST_PIECE * size,
            )
    if whole.all() and not c.fixed:  # nothing cut, nothing fixed: the usable edges
        return Pieces(k, s0, s1, p0, p1, np.zeros(k.size, dtype=bool))
    fixed_s = np.array([s for _, s in c.fixed], dtype=float)
    fixed_k = np.array([e for e, _ in c.fixed], dtype=np.int64)
    fixed_p = f.start[fixed_k] + fixed_s[:, None] * f.direction[fixed_k]
    fixed_p[fixed_s == 0.0] = part.vertices[fixed_k[fixed_s == 0.0]]  # (a chord break)
    n_cut = len(cut)
    edge = np.concatenate([k[whole], [r[0] for r in cut], fixed_k]).astype(np.int64)
    start = np.concatenate([s0[whole], [r[1] for r in cut], fixed_s])
    stop = np.concatenate([s1[whole], [r[2] for r in cut], fixed_s])
    a = np.concatenate([p0[whole], np.reshape([r[3] for r in cut], (n_cut, 2)), fixed_p])
    b = np.concatenate([p1[whole], np.reshape([r[4] for r in cut], (n_cut, 2)), fixed_p])
    fixed = np.arange(edge.size) >= edge.size - fixed_k.size
    order = np.lexsort((fixed, start, edge))  # along the outline
    return Pieces(edge[order], start[order], stop[order], a[order], b[order], fixed[order])


def _cut(zones, f, edge: int, s0, s1, p0, p1, hits, shortest: float) -> list[tuple]:
    """The pieces of one edge's usable part ``[s0, s1]`` outside the zones' interiors, cut at
    the points where it meets their boundaries (``hits``)."""
    import shapely

    point = {float(s0): p0, float(s1): p1}
    for s in s0 + (hits - p0) @ f.direction[edge]:
        s = float(np.clip(s, s0, s1))
        point.setdefault(s, f.start[edge] + s * f.direction[edge])
    cuts = sorted(point)
    mids = f.start[edge] + 0.5 * np.add(cuts[:-1], cuts[1:])[:, None] * f.direction[edge]
    inside = shapely.contains_xy(zones, mids[:, 0], mids[:, 1])
    out: list[tuple] = []
    for lo, hi, drop in zip(cuts[:-1], cuts[1:], inside, strict=True):
        if drop or hi - lo <= shortest:
            continue
        if out and out[-1][2] == lo:  # a zone it only touches
            out[-1] = (edge, out[-1][1], hi, out[-1][3], point[hi])
            continue
        # ends on a zone's boundary: never inside it by rounding
        lo, a = _outside(zones, f.start[edge], f.direction[edge], lo, hi, point[lo])
        hi, b = _outside(zones, f.start[edge], f.direction[edge], hi, lo, point[hi])
        out.append((edge, lo, hi, a, b))
    return out


def _outside(zones, start, direction, s: float, toward: float, p) -> tuple[float, np.ndarray]:
    """The arc length ``s`` (and its point), moved by as few ulps toward ``toward`` as make its
    point not strictly inside a zone (an intersection computed in floating point can land a
    hair inside)."""
    for _ in range(64):
        if not _strictly_inside(zones, p):
            return s, p
        s = float(np.nextafter(s, toward))
        p = start + s * direction
    return s, p


def _row_labels(part: Polygon, rows: Pieces) -> list[str]:
    """``E4`` for a whole piece, ``E4/2`` for the second of several, ``E4/fixed`` (or
    ``E4/fixed2``) for a fixed contact."""
    free = np.bincount(rows.edge[~rows.fixed], minlength=len(part.labels))
    fixed = np.bincount(rows.edge[rows.fixed], minlength=len(part.labels))
    seen: dict[tuple[int, bool], int] = {}
    out = []
    for e, is_fixed in zip(rows.edge.tolist(), rows.fixed.tolist(), strict=True):
        label = part.labels[e]
        if not is_fixed and free[e] == 1:
            out.append(label)
            continue
        seen[e, is_fixed] = n = seen.get((e, is_fixed), 0) + 1
        if is_fixed:
            out.append(f"{label}/fixed" + (str(n) if fixed[e] > 1 else ""))
        else:
            out.append(f"{label}/{n}")
    return out


def piece_table(
    part: Polygon, margin: float, torque_scale: float | str, c: Constraints
) -> EdgeTable | None:
    """The edge table of the pieces (None when no piece is left), each row knowing its part
    edge (``edges``), its arc-length span on it (``spans``) and whether it is fixed."""
    rows = pieces(part, margin, c)
    if not len(rows):
        return None
    lam = part.torque_scale(torque_scale)
    angles, lo, hi, distances = part.table_rows(rows.edge, rows.a, rows.b, lam)
    return EdgeTable(
        angles,
        lo,
        hi,
        _row_labels(part, rows),
        edges=[part.labels[e] for e in rows.edge.tolist()],
        spans=list(zip(rows.start.tolist(), rows.stop.tolist(), strict=True)),
        fixed=np.flatnonzero(rows.fixed).tolist(),
        distances=distances,
    )
