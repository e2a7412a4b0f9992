"""The best clamp for three locators: the fourth contact, anywhere on the usable outline, that
maximises Q (eq. 5) with the three fixed.

The clamp on edge ``j`` at ``u`` in [0, 1] along its usable part has wrench
``(cos a_j, sin a_j, tau_j(u))`` with ``tau_j`` affine in ``u``.  The face of P_w without the
clamp (``F_3``, the three locators') is fixed, and so is the orientation class ``c`` in which
the origin can be inside (the sign of its determinant).  Each other face's determinant is
affine in ``u``, so the clamps that give form closure are an interval of ``u`` per edge, and
there ``Q(u) = min_l D_l(u)`` is a minimum of ratios "positive affine / norm of affine": it is
quasi-concave (``../shared/MATH.md``), and a golden-section search on the interval finds its
maximum.  ``D_3`` bounds Q of every clamp: the best-first order of the fixtures.
"""

from __future__ import annotations

import numpy as np

from formclosure.model.wrench import FACE_SIGN, face_planes, quality

NIL = 1e-9  # Q at most this is no closure (rounding: the contacts are degenerate)
PROBES = (0.25, 0.5, 0.75)  # where in a clamp interval closure is looked for first
GOLDEN_STEPS = 70  # the interval shrinks to 0.618**70 ~ 2e-15 of an edge: rounding
INVERSE_PHI = (5.0**0.5 - 1.0) / 2.0


class ClampEdges:
    """The usable parts of the outline the clamp may stand on: per row, its edge, the inward
    normal angle, the scaled torques at its two ends and the two end points."""

    def __init__(self, edge, angle, tau0, tau1, p0, p1) -> None:
        self.edge, self.angle = np.asarray(edge), np.asarray(angle, dtype=float)
        self.tau0, self.tau1 = np.asarray(tau0, dtype=float), np.asarray(tau1, dtype=float)
        self.p0, self.p1 = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)

    def __len__(self) -> int:
        return len(self.edge)


def _wrenches(angles: np.ndarray, torques: np.ndarray, clamp: ClampEdges, u):
    """Angles and torques ``(F, E, 4)`` of the three locators and the clamp at ``u``."""
    f, e = len(angles), len(clamp)
    located = np.broadcast_to(angles[:, None, :], (f, e, 3))
    a = np.concatenate([located, np.broadcast_to(clamp.angle[None, :, None], (f, e, 1))], -1)
    tau = clamp.tau0 + np.asarray(u) * (clamp.tau1 - clamp.tau0)
    t = np.concatenate([np.broadcast_to(torques[:, None, :], (f, e, 3)),
                        np.broadcast_to(tau, (f, e))[..., None]], axis=-1)  # fmt: skip
    return a, t


class Faces:
    """The faces of P_w of three locators and a clamp on every edge, affine in the clamp's
    position ``u``: each face's determinant and normal at ``u = 0`` and their change to
    ``u = 1`` (only the clamp's torque moves, and it enters each face linearly)."""

    def __init__(self, angles: np.ndarray, torques: np.ndarray, clamp: ClampEdges) -> None:
        a, t0 = _wrenches(angles, torques, clamp, 0.0)
        _, t1 = _wrenches(angles, torques, clamp, 1.0)
        at0, at1 = face_planes(a, t0), face_planes(a, t1)  # (F, E, 4 faces, 4)
        self.det0, self.ddet = at0[..., 0], at1[..., 0] - at0[..., 0]  # (F, E, 4)
        self.n0, self.dn = at0[..., 1:], at1[..., 1:] - at0[..., 1:]  # (F, E, 4, 3)

    def distances(self, orientation: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``D_l`` ``(F, E, 4)`` at ``u`` ``(F, E)`` in each fixture's class (eq. 5)."""
        det = self.det0 + u[..., None] * self.ddet
        norm = np.linalg.norm(self.n0 + u[..., None, None] * self.dn, axis=-1)
        with np.errstate(divide="ignore", invalid="ignore"):
            d = orientation[:, None, None] * FACE_SIGN * det / norm
        return np.where(norm > 0, d, -np.inf)


def closure_intervals(angles: np.ndarray, torques: np.ndarray, clamp: ClampEdges, faces=None):
    """Where the clamp closes the three locators.

    Args:
        angles, torques: ``(F, 3)`` the locators' inward normal angles and scaled torques.

    Returns:
        ``(orientation, bound, lo, hi)``: the class ``c`` the origin can be inside ``(F,)``
        (0 where the locators' face passes through the origin: no closure), ``D_3`` in it
        (an upper bound on Q of every clamp), and the clamps' interval ``[lo, hi]`` of ``u``
        on each edge ``(F, E)`` (empty where ``lo >= hi``).
    """
    faces = Faces(angles, torques, clamp) if faces is None else faces
    f = len(angles)
    if len(clamp) == 0:
        return np.zeros(f), np.zeros(f), np.ones((f, 0)), np.zeros((f, 0))
    det3 = faces.det0[:, 0, 3]
    norm3 = np.linalg.norm(faces.n0[:, 0, 3], axis=-1)
    c = np.sign(FACE_SIGN[3] * det3)  # D_3 > 0 in this class
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = np.where(norm3 > 0, np.abs(det3) / norm3, 0.0)
    lo = np.zeros((f, len(clamp)))
    hi = np.ones_like(lo)
    for face in range(3):  # the faces through the clamp: affine in u
        f0 = c[:, None] * FACE_SIGN[face] * faces.det0[..., face]
        f1 = f0 + c[:, None] * FACE_SIGN[face] * faces.ddet[..., face]
        with np.errstate(divide="ignore", invalid="ignore"):
            cross = f0 / (f0 - f1)
        lo = np.where((f0 <= 0) & (f1 > 0), np.maximum(lo, cross), lo)
        hi = np.where((f0 > 0) & (f1 <= 0), np.minimum(hi, cross), hi)
        empty = (f0 <= 0) & (f1 <= 0)
        lo, hi = np.where(empty, 1.0, lo), np.where(empty, 0.0, hi)
    none = c == 0
    lo[none], hi[none] = 1.0, 0.0
    return c, np.where(none, 0.0, bound), lo, hi


def closes(faces: Faces, orientation, lo, hi) -> np.ndarray:
    """``(F,)`` int8: 1 where a clamp certainly closes the locators (Q above ``NIL`` at a
    probe inside an interval), 0 where none can (no interval), -1 where the probes do not
    tell (then the clamp's own search does)."""
    some = np.any(hi > lo, axis=1)
    sure = np.zeros(len(orientation), dtype=bool)
    for x in PROBES:
        u = np.where(hi > lo, lo + x * (hi - lo), 0.0)
        q = np.where(hi > lo, np.min(faces.distances(orientation, u), axis=-1), 0.0)
        sure |= np.any(q > NIL, axis=1)
    return np.where(sure, 1, np.where(some, -1, 0)).astype(np.int8)


def best_clamps(angles: np.ndarray, torques: np.ndarray, clamp: ClampEdges):
    """The best clamp of each set of three locators: a golden-section search on every edge's
    interval at once (the faces' affine form), then Q at the best point by the wrench model.

    Returns:
        ``(quality, edge_row, u)`` ``(F,)`` each: Q (0 where no clamp closes them), the row of
        ``clamp`` and the position along its usable part of the best clamp.
    """
    if len(clamp) == 0:
        return np.zeros(len(angles)), np.zeros(len(angles), dtype=np.int64), np.zeros(len(angles))
    faces = Faces(angles, torques, clamp)
    c, bound, lo, hi = closure_intervals(angles, torques, clamp, faces)
    fx, ex = np.nonzero(hi > lo)  # the (fixture, edge) pairs a clamp can close: searched
    lo, hi = lo[fx, ex], hi[fx, ex]
    sign = c[fx, None] * FACE_SIGN[:3]
    det0, ddet = faces.det0[fx, ex, :3], faces.ddet[fx, ex, :3]
    n0, dn = faces.n0[fx, ex, :3], faces.dn[fx, ex, :3]
    d3 = bound[fx]

    def q_at(u):  # min(D_3, D_0, D_1, D_2) at u (P,)
        n = n0 + u[:, None, None] * dn
        norm = np.sqrt(np.einsum("pfk,pfk->pf", n, n))
        with np.errstate(divide="ignore", invalid="ignore"):
            d = np.where(norm > 0, sign * (det0 + u[:, None] * ddet) / norm, -np.inf)
        return np.minimum(d.min(axis=1), d3)

    x1 = hi - INVERSE_PHI * (hi - lo)
    x2 = lo + INVERSE_PHI * (hi - lo)
    q1, q2 = q_at(x1), q_at(x2)
    for _ in range(GOLDEN_STEPS):  # (quasi-concave on [lo, hi]: one peak or one plateau)
        left = q1 < q2
        lo, hi = np.where(left, x1, lo), np.where(left, hi, x2)
        x1n = np.where(left, x2, hi - INVERSE_PHI * (hi - lo))
        x2n = np.where(left, lo + INVERSE_PHI * (hi - lo), x1)
        qf = q_at(np.where(left, x2n, x1n))
        q1, q2 = np.where(left, q2, qf), np.where(left, qf, q1)
        x1, x2 = x1n, x2n
    best = np.maximum(q1, q2)
    at = np.where(q1 >= q2, x1, x2)
    # per fixture its best pair: the pairs sorted by fixture, then by Q
    order = np.lexsort((-best, fx))
    first = order[np.r_[True, fx[order][1:] != fx[order][:-1]]] if len(order) else order
    row = np.zeros(len(angles), dtype=np.int64)
    u = np.zeros(len(angles))
    closed = np.zeros(len(angles), dtype=bool)
    row[fx[first]], u[fx[first]], closed[fx[first]] = ex[first], at[first], True
    tau = clamp.tau0[row] + u * (clamp.tau1[row] - clamp.tau0[row])
    q = quality(np.column_stack([angles, clamp.angle[row]]), np.column_stack([torques, tau]))
    return np.where(closed, q, 0.0), row, u
