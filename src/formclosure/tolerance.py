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

from formclosure.polygon import Polygon
from formclosure.wrench import ORIENTATIONS, class_quality

CORNERS = np.array(np.meshgrid(*[[-1.0, 1.0]] * 4, indexing="ij")).reshape(4, -1).T  # (16, 4)
BISECTION_STEPS = 80


@dataclass(frozen=True)
class WorstCase:
    """The least Q over the box, the corner that attains it, and its contact points."""

    quality: float
    torques: np.ndarray  # (4,) the attaining corner
    points: np.ndarray | None  # (4, 2) its contact positions on the outline, when there is one
    box: np.ndarray  # (4, 2) the clipped torque box


def _grasp_data(grasp):
    """Angles, usable torque ranges and nominal torques of a grasp's four contacts."""
    if not grasp.form_closure:
        raise ValueError("the grasp has no form closure: there is no tolerance to give")
    table, idx = grasp.table, list(grasp.table_edges)
    return table.angles[idx], table.tau_min[idx], table.tau_max[idx], np.asarray(grasp.torques)


def torque_box(grasp, tolerance: float) -> np.ndarray:
    """``(4, 2)`` torques of every contact within ``+-tolerance`` (length) of its place."""
    if not (np.isfinite(tolerance) and tolerance >= 0):
        raise ValueError(f"the tolerance must be a non-negative length, got {tolerance!r}")
    _, lo, hi, tau = _grasp_data(grasp)
    shift = grasp.torque_scale * float(tolerance)
    return np.column_stack([np.maximum(tau - shift, lo), np.minimum(tau + shift, hi)])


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


def _points(part, grasp, torques) -> np.ndarray | None:
    if not isinstance(part, Polygon):
        return None
    labels = [c.label for c in grasp.contacts]
    return np.array(
        [
            part.contact_point(lab, float(t), grasp.margin, grasp.torque_scale)
            for lab, t in zip(labels, torques, strict=True)
        ]
    )


def worst_case_quality(part, grasp, tolerance: float) -> WorstCase:
    """The exact least Q when every contact may be anywhere within ``+-tolerance`` (length
    units, clipped to the usable edge) of its place in ``grasp`` (solved on ``part``)."""
    angles = _grasp_data(grasp)[0]
    box = torque_box(grasp, tolerance)
    q, corner = box_worst_case(angles, box)
    return WorstCase(q, corner, _points(part, grasp, corner), box)


@dataclass(frozen=True)
class ContactRegions:
    """Regions around a grasp where Q stays at least ``fraction`` of the grasp's."""

    fraction: float
    level: float  # fraction * Q(grasp)
    tolerance: float  # the largest uniform +-r (length) that keeps Q >= level everywhere
    torques: np.ndarray  # (4, 2) the box's torque range per contact at that r
    segments: np.ndarray | None  # (4, 2, 2) each contact's region on its edge (end points)
    alone: np.ndarray  # (4, 2) each contact's own largest torque interval, the others fixed


def contact_regions(part, grasp, fraction: float = 0.5) -> ContactRegions:
    """The largest uniform tolerance keeping ``Q >= fraction Q(grasp)`` and each contact's
    own interval (bisection on exact worst cases; both sets are intervals by convexity)."""
    if not 0.0 < fraction < 1.0:
        raise ValueError(f"fraction must be between 0 and 1, got {fraction!r}")
    angles, lo, hi, tau = _grasp_data(grasp)
    level = fraction * grasp.quality
    lam = grasp.torque_scale
    # the uniform tolerance: the worst case falls as r grows (the boxes are nested)
    reach = float(np.max(np.maximum(tau - lo, hi - tau))) / lam
    a, b = 0.0, reach
    if box_worst_case(angles, torque_box(grasp, b))[0] < level:
        for _ in range(BISECTION_STEPS):
            m = 0.5 * (a + b)
            if box_worst_case(angles, torque_box(grasp, m))[0] >= level:
                a = m
            else:
                b = m
    else:
        a = b
    box = torque_box(grasp, a)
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
        ends = [_points(part, grasp, box[:, k]) for k in (0, 1)]
        segments = np.stack(ends, axis=1)
    return ContactRegions(fraction, level, a, box, segments, alone)
