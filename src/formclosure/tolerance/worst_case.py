"""Locator tolerance: the exact worst case over a box of contact positions, contact regions.

Moving a contact by s along its edge changes its torque by exactly lambda s (MATH.md), so
every contact within +-r of its place is a torque within ``[tau - lambda r, tau + lambda r]``,
clipped to the usable part of its edge.  Inside one orientation class ``{tau : Q(tau) >= q}``
is convex (every face constraint ``sigma det_l >= q |n_l|`` is a second-order cone), so a box
keeps ``Q >= q`` exactly when its 16 corners do and lie in one class: the worst case over a box
is the least Q of its corners when they share a class with closure, and 0 otherwise (between
corners of different classes the tetrahedron flattens).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from formclosure.base.errors import InvalidTolerance
from formclosure.geometry.edge_table import EdgeTable
from formclosure.geometry.polygon import Polygon
from formclosure.model.wrench import ORIENTATIONS, class_quality
from formclosure.tolerance.options import check_length

CORNERS = np.array(np.meshgrid(*[[-1.0, 1.0]] * 4, indexing="ij")).reshape(4, -1).T  # (16, 4)
BISECTION_STEPS = 80


@dataclass(frozen=True)
class WorstCase:
    """The least Q over the box, the corner that attains it, and its contact points.

    Attributes:
        quality: the least Q over the box of placements.
        torques: ``(4,)`` the corner that attains it.
        points: ``(4, 2)`` its contact positions on the outline, when there is one.
        box: ``(4, 2)`` the clipped torque box.

    Examples:
        >>> import formclosure as fc
        >>> part = fc.Polygon([(0, 0), (0, 1), (1.2, 1.3), (1.7, 2.6), (2.2, 1.8),
        ...                    (1.7, 0.5), (3.6, -0.8), (0.8, -0.8)])
        >>> w = fc.worst_case_quality(part, fc.optimal_grasp(part, margin=0.05), 0.01)
        >>> type(w).__name__, round(w.quality, 7)
        ('WorstCase', 0.31034)
    """

    quality: float
    torques: np.ndarray  # (4,) the attaining corner
    points: np.ndarray | None  # (4, 2) its contact positions on the outline, when there is one
    box: np.ndarray  # (4, 2) the clipped torque box

    def _repr_html_(self) -> str:
        """In Jupyter: the worst case and, per contact, its box and the attaining corner."""
        from formclosure.display.picture import rows_html

        rows = []
        for m in range(4):
            p = None if self.points is None else self.points[m]
            rows.append(
                {
                    "contact": m + 1,
                    "torque box": f"[{self.box[m, 0]:.6g}, {self.box[m, 1]:.6g}]",
                    "worst corner": float(self.torques[m]),
                    "point": "-" if p is None else f"({p[0]:.6g}, {p[1]:.6g})",
                }
            )
        columns = ["contact", "torque box", "worst corner", "point"]
        return f"<p>worst-case Q {self.quality:.7g}</p>" + rows_html(rows, columns)


@dataclass(frozen=True)
class _Grasp:
    """What the tolerance needs of a grasp: its four contacts' data and how it was solved."""

    angles: np.ndarray
    lo: np.ndarray  # usable torque range of each contact's edge
    hi: np.ndarray
    torques: np.ndarray
    quality: float
    torque_scale: float  # lambda: a move of s along an edge changes the torque by lambda s
    labels: tuple[str, ...]  # the part's edge labels
    margin: float
    spans: tuple | None = None  # each contact's piece of its edge (keep-out zones), or None


def _grasp_data(part, grasp) -> _Grasp:
    """The four contacts of ``grasp``: an ``optimal_grasp`` result (it knows its table, margin
    and torque scale) or an ``edge_optimal`` result on the edge table ``part`` (lambda = 1)."""
    if not getattr(grasp, "form_closure", False):
        raise InvalidTolerance(
            "the grasp has no form closure (Q = 0): there is no tolerance to give; "
            "solve for a form-closure grasp first"
        )
    table = getattr(grasp, "table", None)
    if table is not None:
        idx, lam, margin = list(grasp.table_edges), float(grasp.torque_scale), grasp.margin
    elif isinstance(part, EdgeTable):
        idx, lam, margin = [int(e) for e in grasp.edges], 1.0, 0.0
        table = part
    else:
        raise InvalidTolerance(
            "an edge_optimal result carries no edge table: pass the EdgeTable it was solved on"
        )
    tau = np.asarray(grasp.torques, dtype=float)
    return _Grasp(
        table.angles[idx],
        table.tau_min[idx],
        table.tau_max[idx],
        tau,
        float(grasp.quality),
        lam,
        tuple(table.edges[e] for e in idx),
        margin,
        None if table.spans is None else tuple(table.spans[e] for e in idx),
    )


def _box(g: _Grasp, tolerance: float) -> np.ndarray:
    shift = g.torque_scale * tolerance
    return np.column_stack(
        [np.maximum(g.torques - shift, g.lo), np.minimum(g.torques + shift, g.hi)]
    )


def box_worst_case(angles, box: np.ndarray) -> tuple[float, np.ndarray]:
    """Least Q over the torque box ``(4, 2)`` (or a batch ``(B, 4, 2)``) and its corner."""
    box = np.asarray(box, dtype=float)
    single = box.ndim == 2
    box = box[None] if single else box
    mid, half = box.mean(axis=2), 0.5 * (box[..., 1] - box[..., 0])
    corners = mid[:, None, :] + CORNERS[None] * half[:, None, :]  # (B, 16, 4)
    best = np.zeros(box.shape[0])
    arg = np.zeros(box.shape[0], dtype=int)
    for c in ORIENTATIONS:
        q = class_quality(np.asarray(angles, dtype=float), corners, c)  # (B, 16)
        worst = np.where(np.all(q > 0.0, axis=1), q.min(axis=1), 0.0)
        better = worst > best
        best = np.where(better, worst, best)
        arg = np.where(better, np.argmin(q, axis=1), arg)
    pick = corners[np.arange(box.shape[0]), arg]
    return (float(best[0]), pick[0]) if single else (best, pick)


def _points(part, g: _Grasp, torques) -> np.ndarray | None:
    if not isinstance(part, Polygon):
        return None
    return part.contact_points(g.labels, torques, g.margin, g.torque_scale, g.spans)


def worst_case_quality(part, grasp, tolerance: float) -> WorstCase:
    """The exact least Q when every contact may be anywhere within ``+-tolerance`` (length
    units, clipped to the usable edge) of its place in ``grasp`` (solved on ``part``: the
    Polygon or EdgeTable).

    Args:
        part: the part the grasp was solved on.
        grasp: an ``optimal_grasp`` result with form closure.
        tolerance: the locator tolerance r, a length.

    Returns:
        A :class:`WorstCase`: ``quality`` (the least Q), the corner of the box of placements
        that attains it and its contact points.

    Raises:
        InvalidTolerance: a negative or non-finite tolerance, or a grasp without closure.

    Examples:
        >>> import formclosure as fc
        >>> part = fc.Polygon([(0, 0), (0, 1), (1.2, 1.3), (1.7, 2.6), (2.2, 1.8),
        ...                    (1.7, 0.5), (3.6, -0.8), (0.8, -0.8)])
        >>> grasp = fc.optimal_grasp(part, margin=0.05)
        >>> w = fc.worst_case_quality(part, grasp, 0.01)
        >>> round(w.quality, 6) < round(grasp.quality, 6)
        True
    """
    g = _grasp_data(part, grasp)
    box = _box(g, check_length(tolerance))
    q, corner = box_worst_case(g.angles, box)
    return WorstCase(q, corner, _points(part, g, corner), box)


@dataclass(frozen=True)
class ContactRegions:
    """Regions around a grasp where Q stays at least ``fraction`` of the grasp's.

    Attributes:
        fraction: the fraction of the grasp's Q asked for.
        level: ``fraction * Q(grasp)``.
        tolerance: the largest uniform +-r (length) that keeps Q >= level everywhere.
        torques: ``(4, 2)`` the box's torque range per contact at that r.
        segments: ``(4, 2, 2)`` each contact's region on its edge (end points), or None.
        alone: ``(4, 2)`` each contact's own largest torque interval, the others fixed.

    Examples:
        >>> import formclosure as fc
        >>> part = fc.Polygon([(0, 0), (0, 1), (1.2, 1.3), (1.7, 2.6), (2.2, 1.8),
        ...                    (1.7, 0.5), (3.6, -0.8), (0.8, -0.8)])
        >>> regions = fc.contact_regions(part, fc.optimal_grasp(part, margin=0.05), 0.9)
        >>> round(regions.tolerance, 6) > 0
        True
    """

    fraction: float
    level: float  # fraction * Q(grasp)
    tolerance: float  # the largest uniform +-r (length) that keeps Q >= level everywhere
    torques: np.ndarray  # (4, 2) the box's torque range per contact at that r
    segments: np.ndarray | None  # (4, 2, 2) each contact's region on its edge (end points)
    alone: np.ndarray  # (4, 2) each contact's own largest torque interval, the others fixed

    def _repr_html_(self) -> str:
        """In Jupyter: the uniform tolerance and each contact's region."""
        from formclosure.display.picture import rows_html

        rows = []
        for m in range(4):
            seg = None if self.segments is None else self.segments[m]
            rows.append(
                {
                    "contact": m + 1,
                    "torques": f"[{self.torques[m, 0]:.6g}, {self.torques[m, 1]:.6g}]",
                    "alone": f"[{self.alone[m, 0]:.6g}, {self.alone[m, 1]:.6g}]",
                    "segment": "-"
                    if seg is None
                    else f"({seg[0][0]:.5g}, {seg[0][1]:.5g}) - ({seg[1][0]:.5g}, {seg[1][1]:.5g})",
                }
            )
        head = (
            f"<p>Q stays at least {self.fraction:g} Q = {self.level:.6g} for every contact "
            f"within &plusmn;{self.tolerance:.6g}</p>"
        )
        return head + rows_html(rows, ["contact", "torques", "alone", "segment"])


def contact_regions(part, grasp, fraction: float = 0.5) -> ContactRegions:
    """The largest uniform tolerance keeping ``Q >= fraction Q(grasp)`` and each contact's
    own interval (bisection on exact worst cases; both sets are intervals by convexity).

    Args:
        part: the part the grasp was solved on.
        grasp: an ``optimal_grasp`` result with form closure.
        fraction: the share of the grasp's Q to keep, strictly between 0 and 1.

    Returns:
        :class:`ContactRegions`: ``tolerance`` (the largest uniform +-r), ``torques`` and
        ``segments`` (each contact's region, together), ``alone`` (each on its own).

    Raises:
        InvalidTolerance: a fraction outside (0, 1), or a grasp without closure.

    Examples:
        >>> import formclosure as fc
        >>> part = fc.Polygon([(0, 0), (0, 1), (1.2, 1.3), (1.7, 2.6), (2.2, 1.8),
        ...                    (1.7, 0.5), (3.6, -0.8), (0.8, -0.8)])
        >>> grasp = fc.optimal_grasp(part, margin=0.05)
        >>> regions = fc.contact_regions(part, grasp, 0.5)
        >>> regions.fraction, len(regions.torques)
        (0.5, 4)
    """
    if not (isinstance(fraction, int | float) and 0.0 < fraction < 1.0):
        raise InvalidTolerance(f"the fraction must be strictly between 0 and 1, got {fraction!r}")
    g = _grasp_data(part, grasp)
    angles, lo, hi, tau, lam = g.angles, g.lo, g.hi, g.torques, g.torque_scale
    level = fraction * g.quality
    # the uniform tolerance: the worst case falls as r grows (the boxes are nested)
    reach = float(np.max(np.maximum(tau - lo, hi - tau))) / lam
    a, b = 0.0, reach
    if box_worst_case(angles, _box(g, b))[0] < level:
        for _ in range(BISECTION_STEPS):
            m = 0.5 * (a + b)
            if box_worst_case(angles, _box(g, m))[0] >= level:
                a = m
            else:
                b = m
    else:
        a = b
    box = _box(g, a)
    # each contact alone: the interval of tau_m (others fixed) with Q >= level, in the grasp's
    # class (there Q is quasi-concave along a line, so the set is an interval)
    sigma = max(ORIENTATIONS, key=lambda c: float(class_quality(angles, tau, c)))
    alone = np.empty((4, 2))
    for m in range(4):
        for side, end in ((0, lo[m]), (1, hi[m])):
            inner, outer = tau[m], end
            probe = tau.copy()
            probe[m] = outer
            if float(class_quality(angles, probe, sigma)) >= level:
                alone[m, side] = outer
                continue
            for _ in range(BISECTION_STEPS):
                mid = 0.5 * (inner + outer)
                probe[m] = mid
                if float(class_quality(angles, probe, sigma)) >= level:
                    inner = mid
                else:
                    outer = mid
            alone[m, side] = inner
    segments = None
    if isinstance(part, Polygon):
        ends = [_points(part, g, box[:, k]) for k in (0, 1)]
        segments = np.stack(ends, axis=1)
    return ContactRegions(fraction, level, a, box, segments, alone)
