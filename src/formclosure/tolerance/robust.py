"""The robust-optimal grasp on given edges: the best worst case over a +-r box of positions.

With every contact allowed anywhere within ``+-r`` of its place, the worst case of a placement
``tau`` is the least Q of the 16 corners ``tau + lambda r s``, ``s in {-1, 1}^4`` (``tolerance``).
Inside one orientation class, ``worst(tau) >= t`` is the set of constraints
``D_l(tau + delta) >= t`` for every face l and every corner shift delta of its three contacts:
32 shifted faces, each still a positive affine function over the norm of an affine one, so the
same pseudo-concavity holds and the class optimum is found as the nominal one is, by the
interior-point method (on ``ShiftedFaces``), from a start every corner of whose box holds
closure (a linear programme: the determinants are linear).  The answer is certified by the KKT
conditions (sufficient, as for the nominal problem) or by the dual bound of ``certificate``
generalised to the shifted faces.  Nominal positions range over the
edge table, each box clipped where it meets the end of its usable range (``boxes="clipped"``,
what ``worst_case_quality`` measures), or over the table shrunk by ``r`` at both ends, every box
whole inside the usable part of its edge (``boxes="inside"``).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import product

import numpy as np

from formclosure.edge.certificate import certify_many, least_level
from formclosure.edge.interior_point import interior_point
from formclosure.model.face_affine import FACES, ShiftedFaces, face_planes
from formclosure.model.force_space import GAP_LIMIT, upper_bounds
from formclosure.model.wrench import ORIENTATIONS
from formclosure.tolerance.options import BOXES

CERTIFY_GAP = 1e-9


def _corner_constraints() -> tuple[np.ndarray, np.ndarray]:
    """Face index ``(32,)`` and unit shifts ``(32, 4)``: each face at its 8 corner shifts."""
    faces, signs = [], []
    for face, verts in enumerate(FACES):
        for s in product((-1.0, 1.0), repeat=3):
            shift = np.zeros(4)
            shift[list(verts)] = s
            faces.append(face)
            signs.append(shift)
    return np.array(faces), np.array(signs)


CONSTRAINT_FACES, CONSTRAINT_SHIFTS = _corner_constraints()


@dataclass(frozen=True)
class RobustOptima:
    """Per edge set: the best worst case, its nominal torques, a proof and a status."""

    quality: np.ndarray  # (S,) the robust (worst-case) quality
    torques: np.ndarray  # (S, 4) the nominal placement (box centres)
    upper_bound: np.ndarray  # (S,) proven: no placement has a better worst case
    certified: np.ndarray  # (S,) bool
    status: tuple[str, ...]

    @property
    def gap(self) -> np.ndarray:
        return np.maximum(self.upper_bound - self.quality, 0.0)


def _phase_one(g_rows: np.ndarray, slack: np.ndarray, lo, hi):
    """A point of the box where every corner holds closure: ``max s`` s.t.
    ``(g_l . tau - slack_l) / |g_l| >= s`` (scipy's HiGHS), or None."""
    from scipy.optimize import linprog

    norm = np.linalg.norm(g_rows, axis=1)
    if np.any(norm == 0.0):
        return None
    a_ub = np.hstack([-g_rows / norm[:, None], np.ones((4, 1))])
    res = linprog(
        np.array([0, 0, 0, 0, -1.0]),
        A_ub=a_ub,
        b_ub=-slack / norm,
        bounds=[(lo[m], hi[m]) for m in range(4)] + [(None, None)],
        method="highs",
    )
    if res.status != 0 or not -res.fun > 1e-12:
        return None
    return res.x[:4]


REGIMES = np.array(list(product((0, 1, 2), repeat=4)))  # per contact: interior, at lo, at hi


def _regime_boxes(lo, hi, h, regimes):
    """Nominal boxes ``(R, 4)`` and corner shifts (below, above) of each contact per regime.

    Interior: the nominal torque in ``[lo + h, hi - h]``, corners at ``-h, +h``.  At an end the
    nominal torque is that end and the box clipped there: ``[lo, lo + h]`` or ``[hi - h, hi]``
    (a box only grows as the contact moves inward, and the worst case only falls).
    """
    width = np.minimum(h, hi - lo)
    n_lo = np.where(regimes == 0, lo + h, np.where(regimes == 1, lo, hi))
    n_hi = np.where(regimes == 0, hi - h, np.where(regimes == 1, lo, hi))
    below = np.where(regimes == 0, -h, np.where(regimes == 1, 0.0, -width))
    above = np.where(regimes == 0, h, np.where(regimes == 1, width, 0.0))
    return n_lo, n_hi, below, above


def robust_edge_optimal_many(angles, lo, hi, shift, boxes: str = "clipped") -> RobustOptima:
    """Robust optima of ``S`` sets: contacts ``(S, 4)`` with usable torque ranges ``lo, hi`` and
    a torque tolerance ``shift`` (lambda r; scalar, ``(S,)`` or per contact ``(S, 4)``, 0 for a
    fixed contact): the placement whose worst case
    over its box is best.  ``boxes="clipped"``: each box clipped to the usable ranges, as
    ``tolerance.worst_case_quality`` measures (81 regimes: each contact inside or at an end);
    ``"inside"``: every box whole inside the usable ranges (the interior regime only)."""
    if boxes not in BOXES:
        raise ValueError(f"boxes must be one of {BOXES}, got {boxes!r}")
    regimes = REGIMES if boxes == "clipped" else REGIMES[:1]
    angles = np.asarray(angles, dtype=float).reshape(-1, 4)
    lo = np.asarray(lo, dtype=float).reshape(-1, 4)
    hi = np.asarray(hi, dtype=float).reshape(-1, 4)
    n = angles.shape[0]
    h = np.asarray(shift, dtype=float)
    h = np.broadcast_to(h[:, None] if h.ndim == 1 else h, (n, 4)).copy()  # per contact
    quality = np.zeros(n)
    torques = 0.5 * (lo + hi)
    upper = np.zeros(n)
    status = ["no form closure: the origin is not strictly inside P_f"] * n
    gap, q_f = upper_bounds(angles)
    planes = face_planes(angles)
    problems = []  # (set, class, nominal lo, nominal hi, below, above, start)
    for s in range(n):
        if not gap[s] < GAP_LIMIT:
            continue
        status[s] = "no form closure: no placement keeps every corner in closure"
        n_lo, n_hi, below, above = _regime_boxes(lo[s], hi[s], h[s], regimes)
        usable = np.all(n_lo <= n_hi + 1e-15, axis=1)
        if not usable.any():
            status[s] = "a usable range is shorter than the box of placements (2 r)"
            continue
        for c in ORIENTATIONS:
            g_rows = c * planes.det_rows[s]  # (4 faces, 4)
            # the least determinant over a face's 8 corners: each contact's worse end
            slack = -np.minimum(
                g_rows[None] * below[:, None, :], g_rows[None] * above[:, None, :]
            ).sum(axis=2)  # (R, 4 faces)
            # closed-form screens: a face below its slack over the whole box rules a regime
            # out; the box centre, when every corner there holds closure, is a start
            most = np.maximum(g_rows[None] * n_lo[:, None, :], g_rows[None] * n_hi[:, None, :])
            possible = usable & np.all(most.sum(axis=2) - slack > 0.0, axis=1)
            centre = 0.5 * (n_lo + n_hi)
            at_centre = np.einsum("fm,rm->rf", g_rows, centre) - slack
            for r in np.flatnonzero(possible):
                if np.all(at_centre[r] > 0.0):
                    start = centre[r]
                else:
                    start = _phase_one(g_rows, slack[r], n_lo[r], n_hi[r])
                if start is not None:
                    problems.append((s, c, n_lo[r], n_hi[r], below[r], above[r], start))
    if problems:
        rows = np.array([p[0] for p in problems])
        signs = np.array([p[1] for p in problems])
        p_lo, p_hi = np.array([p[2] for p in problems]), np.array([p[3] for p in problems])
        below, above = np.array([p[4] for p in problems]), np.array([p[5] for p in problems])
        starts = np.array([p[6] for p in problems])
        shifts = np.where(CONSTRAINT_SHIFTS[None] < 0, below[:, None, :], above[:, None, :])
        shifts = np.where(CONSTRAINT_SHIFTS[None] == 0, 0.0, shifts)
        faces = ShiftedFaces.build(planes.take(rows), signs, CONSTRAINT_FACES, shifts)
        starts = _inside(faces, p_lo, p_hi, starts)
        ipm = interior_point(faces, p_lo, p_hi, starts, backend="numpy")
        value = faces.distances(ipm.tau).min(axis=1)
        bound = _bound(faces, p_lo, p_hi, ipm.tau, ipm.face_multipliers, value)
        # the KKT conditions are sufficient here too (the shifted faces are pseudo-concave)
        z = np.maximum(ipm.face_multipliers, 0.0)
        kkt = certify_many(faces, p_lo, p_hi, ipm.tau, z / z.sum(axis=1, keepdims=True))
        bound = np.where(kkt.certified, np.minimum(bound, value), bound)
        for k in np.lexsort((value, rows)):  # the last write per set is its best problem
            s = rows[k]
            if value[k] > quality[s]:
                quality[s], torques[s] = value[k], ipm.tau[k]
            upper[s] = max(upper[s], bound[k])
        for s in np.unique(rows):
            status[s] = "optimal" if upper[s] - quality[s] <= CERTIFY_GAP else "not certified"
    # worst case <= nominal Q <= Q_f (eq. 6): a proof where a problem's dual bound failed
    upper = np.maximum(np.minimum(upper, q_f), quality)
    certified = np.array([st == "optimal" for st in status])
    return RobustOptima(quality, torques, upper, certified, tuple(status))


def _inside(faces: ShiftedFaces, lo, hi, points) -> np.ndarray:
    """Move phase-one points part of the way to the box centre: strictly inside the box and
    every constraint positive (the determinants are affine, so the limit is known)."""
    mid = 0.5 * (lo + hi)
    a_point = np.einsum("nkm,nm->nk", faces.g, points) + faces.a0
    a_mid = np.einsum("nkm,nm->nk", faces.g, mid) + faces.a0
    with np.errstate(divide="ignore", invalid="ignore"):
        limit = np.where(a_mid < 0.0, a_point / (a_point - a_mid), np.inf).min(axis=1)
    fractions = np.minimum(limit, 1.0)[:, None] * np.array([0.02, 0.1, 0.25, 0.5, 0.75])
    trial = points[:, None, :] + fractions[..., None] * (mid - points)[:, None]
    q = faces.distances(trial).min(axis=2)
    return trial[np.arange(len(points)), np.argmax(np.where(np.isnan(q), -np.inf, q), axis=1)]


def _bound(faces: ShiftedFaces, lo, hi, tau, z, value) -> np.ndarray:
    """The dual bound at ``tau`` with multipliers ``z`` (shifted faces: ``a`` has offsets)."""
    der = faces.derivatives(tau)
    mu = np.maximum(z, 0.0)
    mu = mu / np.maximum(mu.sum(axis=1, keepdims=True), 1e-300)
    lam = mu * der.inv_rho
    a_coef = np.einsum("nk,nkm->nm", lam, faces.g)
    b_coef = np.einsum("nk,nkm->nm", lam, der.grad_rho)
    c0 = (lam * faces.a0).sum(axis=1)
    c1 = (lam * faces.tangent_constants(der, tau)).sum(axis=1)
    weight = np.maximum((mu).sum(axis=1), 1e-300)
    return least_level(a_coef, b_coef, c0, c1, lo, hi, value, lam, weight)
