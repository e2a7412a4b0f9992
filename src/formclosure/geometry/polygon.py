"""Polygonal parts: validation, centre of mass, and the Fig. 6 edge table of a part."""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from formclosure.base.backend import backend_in_use
from formclosure.base.errors import InvalidPolygon, LimitExceeded
from formclosure.generated.numpy import faces as faces_kernels
from formclosure.geometry.edge_table import MAX_TORQUE, EdgeTable

EPS = 2.0**-53  # the unit roundoff of a float
COLLINEAR_TOL = 1e-12  # |sin| of the turn below which two consecutive edges are one edge
MAX_VERTICES = 1_000_000  # outlines: validated by GEOS in O(n log n)


class GeometryWarning(UserWarning):
    """The outline was simplified (repeated vertices, collinear edges) or an edge is unusable.

    Examples:
        >>> import formclosure as fc
        >>> import warnings
        >>> with warnings.catch_warnings(record=True) as caught:
        ...     warnings.simplefilter('always')
        ...     square = fc.Polygon([(0, 0), (1, 0), (2, 0), (2, 2), (0, 2)])
        >>> str(caught[0].message)
        'edges E1 and E2 are collinear: merged into one edge'
        >>> square.labels
        ('E1+E2', 'E3', 'E4', 'E5')
    """


@dataclass(frozen=True)
class EdgeSource:
    """Where an edge of an outline comes from in its file.

    ``entity`` names the file's object ("LWPOLYLINE 1", "LINE 12", "path 'house'"); on a
    flattened curve ``curve`` says which one ("arc 2 of 4") and the edge runs from fraction
    ``start`` to ``end`` along it.
    """

    entity: str
    curve: str | None = None
    start: float = 0.0
    end: float = 1.0

    def at(self, t: float) -> str:
        """A designer's description of the point at fraction ``t`` along the edge."""
        if self.curve is None:
            return self.entity
        f = self.start + float(np.clip(t, 0.0, 1.0)) * (self.end - self.start)
        which = f"{self.curve}, " if self.curve else ""  # "": the entity is the curve
        return f"{self.entity}, {which}{100.0 * f:.0f} %"


@dataclass(frozen=True)
class PartEdge:
    """One edge of the (simplified) outline, with its label and number in input numbering."""

    label: str
    start: np.ndarray
    end: np.ndarray
    normal: np.ndarray  # inward unit normal
    number: int = 0  # 0-based index of its first input edge (label "E<number + 1>")

    @property
    def length(self) -> float:
        return math.hypot(*(self.end - self.start))


@dataclass(frozen=True)
class _EdgeFrame:
    """Per edge k (from vertex k to k + 1): its ends, length, unit direction, inward unit
    normal, the normal's angle in [0, 2 pi) and the outline length before its start."""

    start: np.ndarray
    end: np.ndarray
    length: np.ndarray
    direction: np.ndarray
    inward: np.ndarray
    angle: np.ndarray
    before: np.ndarray


def _signed_area(v: np.ndarray) -> float:
    v = v - v[0]  # local coordinates: no cancellation for parts far from the origin
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _centroid(v: np.ndarray, area: float) -> np.ndarray:
    origin = v[0]
    x, y = (v - origin)[:, 0], (v - origin)[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    local = np.array([np.sum((x + xn) * cross), np.sum((y + yn) * cross)]) / (6.0 * area)
    return origin + local


APART_FILTER_EDGES = 256  # outlines up to this many edges: the pairwise filter before GEOS
ORIENT_ERROR = (3.0 + 16.0 * EPS) * EPS  # Shewchuk's bound on orient2d's rounding, relative


def _certainly_apart(v: np.ndarray) -> bool:
    """True only when every two non-adjacent edges are certainly apart: their boxes are
    apart (exact comparisons), or the two ends of one lie strictly on one side of the
    other's line, by float orientation tests whose signs Shewchuk's error bound makes
    certain (a zero, a sign within the bound, an overflow or an underflow is not certain:
    then GEOS decides).  A filter, O(n^2): no import of shapely for the small outlines
    (most files)."""
    n = len(v)
    a, b = v[:, None, :], np.roll(v, -1, axis=0)[:, None, :]  # edge i from a_i to b_i
    c = v[None, :, :]  # vertex k
    with np.errstate(all="ignore"):
        left = (a[..., 0] - c[..., 0]) * (b[..., 1] - c[..., 1])
        right = (a[..., 1] - c[..., 1]) * (b[..., 0] - c[..., 0])
        det = left - right  # (i, k): the side of vertex k from edge i's line
        bound = ORIENT_ERROR * (np.abs(left) + np.abs(right))
        certain = (np.abs(det) > bound) & (bound > 1e-280)
    side = np.where(certain, np.sign(det), 0.0)
    # edge j (vertices j, j + 1) strictly on one side of edge i's line
    one_side = side * np.roll(side, -1, axis=1) > 0
    # or the two edges' boxes apart (exact comparisons: collinear edges of one straight side)
    w = np.roll(v, -1, axis=0)
    lo, hi = np.minimum(v, w), np.maximum(v, w)
    boxes = np.any((hi[:, None, :] < lo[None, :, :]) | (hi[None, :, :] < lo[:, None, :]), axis=2)
    apart = one_side | one_side.T | boxes
    k = np.arange(n)
    gap = (k[None, :] - k[:, None]) % n
    adjacent = (gap <= 1) | (gap == n - 1)
    return bool(np.all(apart | adjacent))


def _first_self_intersection(v: np.ndarray) -> tuple[int, int] | None:
    """The first pair ``(i, j)``, ``i < j``, of non-adjacent edges that touch, or None (edge k
    joins v[k] to v[k+1]); GEOS decides (``is_simple`` first, an STRtree for the pair), in
    O(n log n) for the outlines that do not cross, after a filter that passes the small
    outlines whose edges are certainly apart."""
    n = len(v)
    if n <= APART_FILTER_EDGES and _certainly_apart(v):
        return None
    import shapely

    if shapely.is_simple(shapely.LinearRing(v)):
        return None
    edges = shapely.linestrings(np.stack([v, np.roll(v, -1, axis=0)], axis=1))
    i, j = shapely.STRtree(edges).query(edges)  # boxes that overlap
    keep = (j > i) & (j != (i + 1) % n) & (i != (j + 1) % n)
    i, j = i[keep], j[keep]
    hit = shapely.intersects(edges[i], edges[j])  # the exact test, on those pairs only
    if not hit.any():
        return None  # only neighbours overlap (a spike along one edge)
    first = np.lexsort((j[hit], i[hit]))[0]
    return int(i[hit][first]), int(j[hit][first])


def _per_row(x, shape: tuple) -> np.ndarray:
    """``x`` as a C-contiguous float array of ``shape`` (the compiled kernels read it by row):
    broadcast as NumPy would (a number for every row), a wrong length a ValueError."""
    x = np.asarray(x, dtype=float)
    if x.shape != shape:
        x = np.broadcast_to(x, shape)
    return np.ascontiguousarray(x)


def _lengths(d: np.ndarray) -> np.ndarray:
    """Lengths of the rows of ``d (n, 2)``, without overflow or underflow (``hypot``)."""
    return np.hypot(d[:, 0], d[:, 1])


SMALLEST_SIZE = 1e-305  # below this a part's lambda = 1 / radius is no longer a float


def _merge_collinear(v, local, labels, starts, counts):
    """Merge consecutive collinear edges (``|sin|`` of the turn below ``COLLINEAR_TOL``, the
    same direction), each merge with a :class:`GeometryWarning`; a merged edge keeps the
    labels of its edges joined by ``+`` and the number of its first.  Edge k is the run of
    ``counts[k]`` input edges from position ``starts[k]`` (cyclic).  Whole runs at a time,
    again until none is left (a run's merged edge may be collinear with its neighbour)."""
    while len(v) > 3:
        d = np.roll(local, -1, axis=0) - local
        dn = d / _lengths(d)[:, None]
        after = np.roll(dn, -1, axis=0)
        turn = dn[:, 0] * after[:, 1] - dn[:, 1] * after[:, 0]
        along = np.sum(dn * after, axis=1)
        # vertex k + 1 goes when edge k runs on straight into edge k + 1
        gone = np.roll((np.abs(turn) < COLLINEAR_TOL) & (along > 0), 1)
        if not gone.any() or gone.all():  # (all: a zero-area outline, for the area check)
            break
        kept = len(v) - int(gone.sum())
        if kept < 3:  # a triangle at least (the area check judges it)
            gone[np.flatnonzero(gone)[: 3 - kept]] = False
        heads = np.flatnonzero(~gone)
        # each head absorbs the gone vertices after it (the last one those before the first)
        size = np.diff(np.append(heads, heads[0] + len(v)))
        for h, m in zip(heads.tolist(), size.tolist(), strict=True):
            if m > 1:
                names = " and ".join(labels[(h + j) % len(v)] for j in range(m))
                warnings.warn(
                    f"edges {names} are collinear: merged into one edge",
                    GeometryWarning,
                    stacklevel=3,
                )
        new_labels = [
            labels[h] if m == 1 else "+".join(labels[(h + j) % len(v)] for j in range(m))
            for h, m in zip(heads.tolist(), size.tolist(), strict=True)
        ]
        members = np.add.reduceat(counts, heads) if heads[0] == 0 else None
        if members is None:  # the run before the first head belongs to the last one
            rolled = np.roll(counts, -heads[0])
            members = np.add.reduceat(rolled, heads - heads[0])
        starts, counts = starts[heads], members
        v, local, labels = v[heads], local[heads], new_labels
        if heads[0] != 0:  # the edge that wraps past the first vertex comes first, as before
            v, local = np.roll(v, 1, axis=0), np.roll(local, 1, axis=0)
            starts, counts = np.roll(starts, 1), np.roll(counts, 1)
            labels = labels[-1:] + labels[:-1]
    return v, local, labels, starts, counts


class Polygon:
    """A polygonal part outline.

    Args:
        vertices: ``(n, 2)`` vertices in order, clockwise or counter-clockwise.  Edge ``E_k``
            joins vertex ``k`` to vertex ``k + 1`` (1-based, input order).
        center: centre of mass; the area centroid (uniform density) when omitted.

    Repeated consecutive vertices are dropped and consecutive collinear edges are merged (the
    label says so, e.g. ``E3+E4``; its number is that of ``E3``), each with a
    :class:`GeometryWarning` (a last vertex equal to the first is dropped silently: it only
    closes the outline).  ``sources``: one :class:`EdgeSource` per input edge (the edge from
    vertex k to vertex k + 1), kept through the simplification, when the outline was read from
    a file.

    Raises:
        InvalidPolygon: fewer than three distinct vertices, a coordinate that is not finite,
            zero area, a self-intersection, or a size a float cannot solve in.
        LimitExceeded: more than 1,000,000 vertices.

    Examples:
        >>> import formclosure as fc
        >>> part = fc.Polygon([(0, 0), (0, 1), (1.2, 1.3), (1.7, 2.6), (2.2, 1.8),
        ...                    (1.7, 0.5), (3.6, -0.8), (0.8, -0.8)])
        >>> len(part.edges), part.labels[:3], round(part.area, 4)
        (8, ('E1', 'E2', 'E3'), 5.155)
        >>> [round(float(x), 6) for x in part.center]
        [1.403912, 0.352118]
    """

    def __init__(
        self,
        vertices: Sequence[Sequence[float]],
        center=None,
        sources: Sequence[EdgeSource] | None = None,
    ) -> None:
        try:
            v = np.array(vertices, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidPolygon(f"vertices must be pairs of numbers: {exc}") from None
        if v.ndim != 2 or v.shape[1] != 2:
            raise InvalidPolygon(f"vertices must have shape (n, 2), got {v.shape}")
        if len(v) > MAX_VERTICES:
            raise LimitExceeded(
                f"the outline has {len(v)} vertices; the limit is {MAX_VERTICES} "
                "(simplify it, or flatten curves with a coarser chord tolerance)"
            )
        bad = np.argwhere(~np.isfinite(v))
        if bad.size:
            k = int(bad[0][0])
            raise InvalidPolygon(f"vertex {k + 1} is {v[k].tolist()}: coordinates must be finite")
        if sources is not None and len(sources) != len(v):
            raise InvalidPolygon(f"{len(sources)} edge sources for {len(v)} vertices")
        if len(v) < 3:
            raise InvalidPolygon(f"the outline has {len(v)} vertices; a part needs three")
        # the geometry is checked in local coordinates (about the box's centre, in units of
        # its size), so that no size or position a float can hold overflows a square
        lo, hi = v.min(axis=0), v.max(axis=0)
        with np.errstate(over="ignore"):
            size = float(np.max(hi - lo))
        if not np.isfinite(size):
            raise InvalidPolygon(
                f"the outline spans {lo.tolist()} to {hi.tolist()}: more than a float holds; "
                "scale the drawing down"
            )
        if 0.0 < size < SMALLEST_SIZE:
            raise InvalidPolygon(
                f"the outline is {size:.3g} across: too small to solve in floating point "
                "(its torque scale 1 / radius would not be a float); scale the drawing up"
            )
        origin = 0.5 * lo + 0.5 * hi
        unit = size if size > 0.0 else 1.0
        local = (v - origin) / unit
        # two vertices closer than this are one (relative to the size, and to the distance
        # from the origin, where the coordinates' own rounding is coarser)
        tol = 1e-14 * max(1.0, float(np.abs(v).max()) / unit)
        # a last vertex equal to the first only closes the outline
        if len(v) > 3 and np.hypot(*(local[-1] - local[0])) <= tol:
            v, local = v[:-1], local[:-1]
            sources = None if sources is None else list(sources[:-1])
        n = len(v)
        self._input = v
        self._sources = None if sources is None else list(sources)
        # drop repeated consecutive vertices (and the empty edges from them)
        keep = np.flatnonzero(_lengths(np.roll(local, -1, axis=0) - local) > tol)
        if len(keep) < n:
            dropped = n - len(keep)
            warnings.warn(f"dropped {dropped} repeated vertices", GeometryWarning, stacklevel=2)
        self._kept = keep  # the input edges kept, in order
        v, local = v[keep], local[keep]
        labels = [f"E{k + 1}" for k in keep.tolist()]
        if len(v) < 3:
            raise InvalidPolygon(f"the outline has {len(v)} distinct vertices; a part needs three")
        starts, counts = np.arange(len(v)), np.ones(len(v), dtype=np.int64)
        v, local, labels, starts, counts = _merge_collinear(v, local, labels, starts, counts)
        hit = _first_self_intersection(local)
        if hit is not None:
            i, j = hit
            raise InvalidPolygon(
                f"the outline intersects itself: edges {labels[i]} and {labels[j]} cross"
            )
        area = _signed_area(local)
        if abs(area) <= 1e-14:
            raise InvalidPolygon("the outline has zero area")
        with np.errstate(over="ignore"):
            self.area = abs(area) * unit * unit  # (inf for a part beyond 1e154 across)
        v = np.array(v)
        v.setflags(write=False)  # the edge geometry is computed once (``_frame``)
        self.vertices = v
        self.labels = tuple(labels)
        self._starts, self._counts = starts, counts  # edge k: input edges in positions ...
        self.numbers = tuple(keep[starts].tolist())
        self.has_sources = sources is not None
        self.clockwise = area < 0
        if center is None:
            self.center = origin + unit * _centroid(local, area)
        else:
            c = np.array(center, dtype=float).reshape(-1)
            if c.shape != (2,) or not np.all(np.isfinite(c)):
                raise InvalidPolygon(f"center must be two finite numbers, got {center!r}")
            self.center = c
        _ = self._frame  # (an outline longer than a float holds is refused here)

    def pieces_of(self, k: int) -> tuple:
        """The input edges making up edge ``k``: ``(number, source, start, end)`` each."""
        m = len(self._kept)
        pos = (int(self._starts[k]) + np.arange(int(self._counts[k]))) % m
        out = []
        for number in self._kept[pos].tolist():
            source = None if self._sources is None else self._sources[number]
            end = self._input[(number + 1) % len(self._input)]
            out.append((number, source, self._input[number], end))
        return tuple(out)

    @cached_property
    def pieces(self) -> tuple:
        """``pieces_of`` every edge."""
        return tuple(self.pieces_of(k) for k in range(len(self.vertices)))

    def _end_sources(self, k: int):
        """The sources of edge ``k``'s first and last input edges."""
        if self._sources is None:
            return None, None
        m = len(self._kept)
        first = int(self._kept[int(self._starts[k])])
        last = int(self._kept[(int(self._starts[k]) + int(self._counts[k]) - 1) % m])
        return self._sources[first], self._sources[last]

    @cached_property
    def _frame(self) -> _EdgeFrame:
        """The edges' geometry, computed once (the outline is read-only)."""
        start = self.vertices
        end = np.roll(self.vertices, -1, axis=0)
        with np.errstate(over="ignore"):
            length = _lengths(end - start)
            before = np.concatenate([[0.0], np.cumsum(length)[:-1]])
            perimeter = before[-1] + length[-1]
        if not np.isfinite(perimeter):
            raise InvalidPolygon(
                "the outline's length is more than a float holds (its edges are up to "
                f"{float(length.max()):.3g} long); scale the drawing down"
            )
        d = (end - start) / length[:, None]
        sign = 1.0 if self.clockwise else -1.0
        inward = np.column_stack([sign * d[:, 1], -sign * d[:, 0]])
        angle = np.mod(np.arctan2(inward[:, 1], inward[:, 0]), 2.0 * np.pi)
        frame = _EdgeFrame(start, end, length, d, inward, angle, before)
        for array in (end, length, d, inward, angle, before):
            array.setflags(write=False)
        return frame

    @cached_property
    def _edges(self) -> tuple[PartEdge, ...]:
        f = self._frame
        return tuple(
            PartEdge(self.labels[k], f.start[k], f.end[k], f.inward[k], self.numbers[k])
            for k in range(len(self.vertices))
        )

    @property
    def edges(self) -> list[PartEdge]:
        return list(self._edges)

    def _repr_svg_(self) -> str:
        """The outline in Jupyter: edges, usable parts, centre of mass."""
        from formclosure.display.picture import part_svg

        return part_svg(self)

    def number(self, label: str) -> int:
        """The 0-based number of edge ``label`` in the input numbering (``E3+E4`` -> 2)."""
        return self.numbers[self._edge_index(label)]

    def locate(self, label: str, point) -> tuple[str | None, float]:
        """Where ``point`` (on edge ``label``) is: its source in the file (None for outlines
        given as vertices) and its distance along the outline from the first vertex."""
        k = self._edge_index(label)
        x, y = (float(c) for c in point)
        before = float(self._frame.before[k])
        vx, vy = self.vertices[k].tolist()
        along = math.hypot(x - vx, y - vy)
        if self._sources is None:  # (no source to find along the pieces)
            return None, before + along
        source, walked = None, 0.0
        pieces = self.pieces_of(k)
        for j, (_, src, a, b) in enumerate(pieces):
            length = math.hypot(float(b[0] - a[0]), float(b[1] - a[1]))
            last = j == len(pieces) - 1
            if last or along <= walked + length:
                if src is not None:
                    source = src.at((along - walked) / length if length > 0 else 0.0)
                break
            walked += length
        return source, before + along

    def radius(self) -> float:
        """Largest distance from the centre of mass to a vertex."""
        return self._radius

    @cached_property
    def _radius(self) -> float:
        return float(np.max(_lengths(self.vertices - self.center)))

    def torque_scale(self, torque_scale: float | str = "radius") -> float:
        """The metric constant lambda: a number, or ``"radius"`` for 1 / radius()."""
        if isinstance(torque_scale, str):
            if torque_scale != "radius":
                raise InvalidPolygon(
                    f"torque_scale must be a number or 'radius', got {torque_scale!r}"
                )
            return 1.0 / self.radius()
        lam = float(torque_scale)
        if not np.isfinite(lam) or lam <= 0:
            raise InvalidPolygon(f"torque_scale must be a positive number, got {torque_scale!r}")
        return lam

    def usable_edges(self, margin: float = 0.0) -> list[tuple[PartEdge, np.ndarray, np.ndarray]]:
        """(edge, first usable point, last usable point) of every edge with a usable part."""
        margin = _check_margin(margin)
        at_start, at_end = self._margins(margin)
        out = []
        for k in self._usable(margin):
            e, d = self._edges[k], self._frame.direction[k]
            out.append((e, e.start + at_start[k] * d, e.end - at_end[k] * d))
        return out

    @cached_property
    def corners(self) -> np.ndarray:
        """``(n,)`` bool: vertex k (where edge k starts) is a corner of the outline.  Every
        vertex is, except the chord breaks of a curve flattened by a reader (two consecutive
        pieces of one arc, circle, spline or Bezier): the outline is smooth there."""
        out = np.ones(len(self.vertices), dtype=bool)
        for k in range(len(self.vertices) if self._sources is not None else 0):
            before, after = self._end_sources(k - 1)[1], self._end_sources(k)[0]
            out[k] = not _chord_break(before, after)
        out.setflags(write=False)
        return out

    def _margins(self, margin: float) -> tuple[np.ndarray, np.ndarray]:
        """The margin at the start and at the end of every edge: ``margin`` at a corner, 0 at
        a chord break of a flattened curve (no corner there to keep contacts away from)."""
        margins = self._margin_cache.get(margin)
        if margins is None:  # the outline is read-only: computed once per margin
            at_start = np.where(self.corners, margin, 0.0)
            at_end = np.where(np.roll(self.corners, -1), margin, 0.0)
            for array in (at_start, at_end):
                array.setflags(write=False)
            margins = self._margin_cache[margin] = (at_start, at_end)
        return margins

    @cached_property
    def _margin_cache(self) -> dict:
        return {}

    def _usable(self, margin: float, stacklevel: int = 3) -> np.ndarray:
        """Indices of the edges longer than their margins (a warning names the others)."""
        at_start, at_end = self._margins(margin)
        usable = self._frame.length > at_start + at_end
        unusable = np.flatnonzero(~usable)
        if unusable.size:
            warnings.warn(
                f"{self._summary([self.labels[k] for k in unusable])} not longer than the "
                f"margin {margin} at each end that is a corner: no contact can be placed on them",
                GeometryWarning,
                stacklevel=stacklevel,
            )
        return np.flatnonzero(usable)

    def _summary(self, labels: list[str]) -> str:
        """``edges E2, E5 are`` or, for long lists, ``250 edges (248 on flattened curves:
        E3, E4, E5, ...) are``."""
        if len(labels) <= 6:
            return f"edge {labels[0]} is" if len(labels) == 1 else f"edges {', '.join(labels)} are"
        curved = sum(
            any(src is not None and src.curve is not None for _, src, _, _ in self.pieces_of(k))
            for k in (self.labels.index(lab) for lab in labels)
        )
        where = f"{curved} on flattened curves: " if curved else ""
        return f"{len(labels)} edges ({where}{', '.join(labels[:3])}, ...) are"

    def torque(self, point: np.ndarray, normal: np.ndarray) -> float:
        """tau = (p - c) x f about the centre of mass, f the unit force along ``normal``."""
        angle = np.arctan2(normal[1], normal[0])
        return float(faces_kernels.contact_torque(point, self.center, angle))

    def edge_table(
        self, margin: float = 0.0, torque_scale: float | str = "radius", *, need: int = 3
    ) -> EdgeTable:
        """The Fig. 6 table: inward normal angle and real torque range R_i of every usable edge.

        Args:
            margin: length excluded at both ends of every edge (the paper's security
                distance), at the corners of the outline: the chord breaks of a flattened
                curve are no corners (``corners``).
            torque_scale: the metric constant lambda; ``"radius"`` (the default) is 1 / the
                largest distance from the centre of mass to the outline, which makes Q and the
                optimal contacts independent of the drawing's unit; ``1.0`` is the paper's.
            need: the usable edges a grasp needs: three without friction, two with (two
                frictional fingers on two edges can hold a part).
        """
        lam = self.torque_scale(torque_scale)
        k, _, _, p0, p1 = self._spans(margin)
        angles, lo, hi, distances = self.table_rows(k, p0, p1, lam)
        if len(k) < need:
            grasp = "a form-closure grasp needs three" if need == 3 else f"a grasp needs {need}"
            raise InvalidPolygon(
                f"only {len(k)} edges are usable with margin {margin}: {grasp}; lower the margin"
            )
        labels = [self.labels[j] for j in k.tolist()]
        return EdgeTable(angles, lo, hi, labels, distances=distances)

    def table_rows(self, k, p0, p1, lam: float):
        """The Fig. 6 rows of edges ``k`` (repeats allowed) whose usable parts run from ``p0``
        to ``p1`` ``(U, 2)``: the inward normal angle, tau_min and tau_max (lambda times the
        torques at the two ends) and lambda times the signed distance from the centre to the
        edge's line, each ``(U,)``; torques too large for the solver are an error
        (``_check_reach``).  Compiled (``geometry/kernels/_outline``) unless the backend is
        NumPy's, which runs the reference below."""
        f = self._frame
        k = np.ascontiguousarray(k, dtype=np.int64)
        if backend_in_use() == "compiled":
            from formclosure.geometry.kernels import _outline as outline

            rows = np.empty((4, k.size))
            ends = [_per_row(p, (k.size, 2)) for p in (p0, p1)]
            reach = outline.edge_rows(f.start, f.inward, f.angle, k, *ends, self.center, lam, rows)
            self._check_reach(reach, lam)
            return rows[0], rows[1], rows[2], rows[3]
        a = np.arctan2(f.inward[k, 1], f.inward[k, 0])
        t0 = lam * faces_kernels.contact_torque(p0, self.center, a)
        t1 = lam * faces_kernels.contact_torque(p1, self.center, a)
        self._check_reach(float(np.max(np.abs(np.concatenate([t0, t1])), initial=0.0)), lam)
        return f.angle[k], np.minimum(t0, t1), np.maximum(t0, t1), lam * self.line_distances()[k]

    def line_distances(self) -> np.ndarray:
        """Per edge, the signed distance from the centre to its line (positive when the centre
        is on the inward side): ``(c - p) . n``."""
        f = self._frame
        return np.einsum("ij,ij->i", self.center - f.start, f.inward)

    def usable_spans(self, margin: float = 0.0):
        """``(k, s0, s1, p0, p1)``: the usable edges' indices ``(U,)``, the arc lengths from
        each one's start where its usable part begins and ends ``(U,)`` (the margin at each
        end that is a corner) and those points ``(U, 2)``, as ``edge_table`` takes them."""
        return self._spans(margin, stacklevel=5)

    def _spans(self, margin: float, stacklevel: int = 4):
        margin = _check_margin(margin)
        spans = self._span_cache.get(margin)
        if spans is None:  # the outline is read-only: computed once per margin
            with warnings.catch_warnings():  # (said below, at every call)
                warnings.simplefilter("ignore", GeometryWarning)
                k = self._usable(margin)
            at_start, at_end = self._margins(margin)
            f = self._frame
            p0 = f.start[k] + at_start[k, None] * f.direction[k]
            p1 = f.end[k] - at_end[k, None] * f.direction[k]
            spans = (k, at_start[k], f.length[k] - at_end[k], p0, p1)
            for array in spans:
                array.setflags(write=False)
            self._span_cache[margin] = spans
        if spans[0].size < len(self.vertices):
            self._usable(margin, stacklevel + 1)  # the warning naming the unusable edges
        return spans

    @cached_property
    def _span_cache(self) -> dict:
        return {}

    @property
    def frame(self) -> _EdgeFrame:
        """Per edge: its ends, length, unit direction, inward unit normal and normal angle."""
        return self._frame

    def _check_reach(self, reach: float, lam: float) -> None:
        """Scaled torques reaching this far would overflow the solver's squares: say which
        scale keeps them in range."""
        if not reach <= MAX_TORQUE:
            raise InvalidPolygon(
                f"with torque scale {lam:g} the torques reach {reach:.3g} (at most "
                f"{MAX_TORQUE:g} can be solved in floating point): use torque_scale='radius' "
                f"(1 / {self.radius():.3g} here), or a drawing unit that makes the part smaller"
            )

    def contact_point(
        self, label: str, torque: float, margin: float = 0.0, torque_scale: float | str = "radius"
    ) -> np.ndarray:
        """The point of edge ``label`` whose contact force has the given (scaled) torque."""
        return self.contact_points([label], [torque], margin, torque_scale)[0]

    def contact_points(
        self,
        labels,
        torques,
        margin: float = 0.0,
        torque_scale: float | str = "radius",
        spans=None,
    ) -> np.ndarray:
        """``contact_point`` of several contacts at once: ``(N, 2)``.  ``spans``: per contact
        the arc lengths ``(start, stop)`` along its edge it is kept within (a piece of the
        edge between keep-out zones), instead of the margins."""
        lam = self.torque_scale(torque_scale)
        k = np.array([self._edge_index(label) for label in labels], dtype=np.int64)
        f = self._frame
        if spans is None:
            at_start, at_end = self._margins(_check_margin(margin))
            at_start, at_end = at_start[k], f.length[k] - at_end[k]
        else:
            at_start, at_end = np.asarray(spans, dtype=float).reshape(-1, 2).T
        if backend_in_use() == "compiled":
            from formclosure.geometry.kernels import _outline as outline

            torques, at_start, at_end = (_per_row(x, k.shape) for x in (torques, at_start, at_end))
            points = np.empty((k.size, 2))
            outline.contact_points(
                f.start, f.inward, f.direction, k, torques, self.center, lam, at_start, at_end,
                points,
            )  # fmt: skip
            return points
        torques = np.asarray(torques, dtype=float)
        start, normal, d = f.start[k], f.inward[k], f.direction[k]
        slope = d[:, 0] * normal[:, 1] - d[:, 1] * normal[:, 0]  # d tau / d s = +-1
        angle = np.arctan2(normal[:, 1], normal[:, 0])
        t0 = faces_kernels.contact_torque(start, self.center, angle)
        s = (torques / lam - t0) / slope
        s = np.clip(s, at_start, at_end)
        return start + s[:, None] * d

    @cached_property
    def _label_index(self) -> dict[str, int]:
        return {label: k for k, label in enumerate(self.labels)}

    def _edge_index(self, label: str) -> int:
        try:
            return self._label_index[label]
        except (KeyError, TypeError):
            raise InvalidPolygon(f"the part has no edge {label!r}") from None


def _chord_break(before: EdgeSource | None, after: EdgeSource | None) -> bool:
    """Do two consecutive input edges continue one flattened curve (the vertex between them
    is then no corner)?  Their sources name the same curve and the fractions along it meet
    (or wrap round a closed one)."""
    if before is None or after is None or before.curve is None or after.curve is None:
        return False
    if (before.entity, before.curve) != (after.entity, after.curve):
        return False
    meet = abs(before.end - after.start) <= 1e-9
    wrap = {round(before.end, 9), round(after.start, 9)} == {0.0, 1.0}
    return meet or wrap


def _check_margin(margin) -> float:
    m = float(margin)
    if not np.isfinite(m) or m < 0:
        raise InvalidPolygon(f"margin must be a non-negative number, got {margin!r}")
    return m
