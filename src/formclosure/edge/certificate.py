"""Optimality certificate of a candidate (KKT conditions of max min_l D_l over the box).

Inside one orientation class each D_l is a positive affine function over the norm of an affine
one, hence pseudo-concave where positive; the minimum of pseudo-concave functions over a box is
globally maximised at any point where multipliers ``mu >= 0`` (``sum mu = 1``) on the active
faces make ``sum mu_l grad D_l`` a normal of the box.  Finding such multipliers (a non-negative
least-squares problem) certifies that no better grasp exists on these edges in this class.

Many candidates are certified at once.  The multipliers the solver already has (from Newton's
method on the structure) are tried first; where they do not give a zero residual the exact
non-negative least-squares problem is solved by enumerating its supports (at most five of the
eight columns: four active faces, four torques at a bound), all candidates together.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from itertools import combinations
from typing import TYPE_CHECKING

import numpy as np

from formclosure.edge.constants import BOUND_TOL, FACE_TOL, RESIDUAL_TOL

if TYPE_CHECKING:  # (a compiled solve reads the certificates, not the faces' NumPy model)
    from formclosure.model.face_affine import ClassFaces


@dataclass(frozen=True)
class Certificate:
    certified: bool
    residual: float
    active_faces: tuple[int, ...]
    at_lower: tuple[int, ...]
    at_upper: tuple[int, ...]
    multipliers: tuple[float, ...]


@dataclass(frozen=True)
class Certificates:
    """Certificates of ``N`` candidates (one per row)."""

    certified: np.ndarray  # (N,) bool
    residual: np.ndarray  # (N,)
    quality: np.ndarray  # (N,) min_l D_l at the candidate
    active: np.ndarray  # (N, 4) bool
    at_lower: np.ndarray  # (N, 4) bool
    at_upper: np.ndarray  # (N, 4) bool
    multipliers: np.ndarray  # (N, 4) on the faces (0 on inactive ones)

    def row(self, k: int) -> Certificate:
        # (lists: NumPy's indexing and iteration cost more than the four numbers)
        active = [m for m, on in enumerate(self.active[k].tolist()) if on]
        multipliers = self.multipliers[k].tolist()
        return Certificate(
            bool(self.certified[k]),
            float(self.residual[k]),
            tuple(active),
            tuple(m for m, on in enumerate(self.at_lower[k].tolist()) if on),
            tuple(m for m, on in enumerate(self.at_upper[k].tolist()) if on),
            tuple(multipliers[m] for m in active),
        )


def _residual(grad, mu, at_lo, at_hi):
    """Distance of ``sum mu grad D`` from the box's normal cone, per candidate."""
    g = np.einsum("nf,nfm->nm", mu, grad)
    r = np.where(at_lo & at_hi, 0.0, np.where(at_lo, np.maximum(g, 0.0), g))
    r = np.where(at_hi & ~at_lo, np.minimum(g, 0.0), r)
    return np.sqrt((r**2).sum(axis=1))


@cache
def _supports() -> list[np.ndarray]:
    """Column subsets of the 8 columns (4 faces, 4 bounds), grouped by size 1..5."""
    return [np.array(list(combinations(range(8), k))) for k in range(1, 6)]


def _nnls_residual(grad, active, at_lo, at_hi) -> tuple[np.ndarray, np.ndarray]:
    """Exact non-negative least squares by support enumeration (small batches).

    Columns: ``(grad D_l, 1)`` for active faces, ``(s_m e_m, 0)`` for torques at a bound
    (``s_m = +1`` at the lower, ``-1`` at the upper one; a fixed torque's row is dropped);
    target ``(0, 0, 0, 0, 1)``.  Returns the least residual and its face multipliers.
    """
    n = grad.shape[0]
    both = at_lo & at_hi
    rows = np.where(both[:, None, :], 0.0, np.swapaxes(grad, 1, 2))  # (n, 4 torques, 4 faces)
    cols = np.zeros((n, 5, 8))
    cols[:, :4, :4] = rows
    cols[:, 4, :4] = 1.0
    cols[:, :4, 4:] = np.eye(4) * np.where(at_lo, 1.0, -1.0)[:, None, :]
    cols[:, :4, 4:] = np.where(both[:, None, :], 0.0, cols[:, :4, 4:])
    usable = np.concatenate([active, at_lo | at_hi], axis=1)
    target = np.zeros(5)
    target[4] = 1.0
    best = np.full(n, np.inf)
    best_mu = np.zeros((n, 4))
    for support in _supports():
        a = cols[:, :, support]  # (n, 5, S, k)
        a = np.moveaxis(a, 2, 1)  # (n, S, 5, k)
        ok = np.all(usable[:, support], axis=2)
        ata = np.einsum("nsik,nsil->nskl", a, a)
        atb = a[:, :, 4, :]
        k = support.shape[1]
        det_ok = np.abs(np.linalg.det(ata)) > 1e-14 * (1.0 + np.abs(ata).max(axis=(2, 3))) ** k
        ata = np.where(det_ok[..., None, None], ata, np.eye(k))
        x = np.linalg.solve(ata, atb[..., None])[..., 0]
        ok &= det_ok & np.all(x >= -1e-12, axis=2)
        r = np.einsum("nsik,nsk->nsi", a, np.maximum(x, 0.0)) - target
        r = np.where(ok, np.sqrt((r**2).sum(axis=2)), np.inf)
        j = np.argmin(r, axis=1)
        rj = r[np.arange(n), j]
        better = rj < best
        best = np.where(better, rj, best)
        mu = np.zeros((n, 8))
        np.put_along_axis(mu, support[j], np.maximum(x[np.arange(n), j], 0.0), axis=1)
        best_mu = np.where(better[:, None], mu[:, :4], best_mu)
    return best, best_mu


def certify_many(
    faces: ClassFaces, lo: np.ndarray, hi: np.ndarray, tau: np.ndarray, mu: np.ndarray | None
) -> Certificates:
    """KKT certificates of candidates ``tau (N, 4)``, trying multipliers ``mu (N, K)`` first.

    Works for any number K of face constraints (``ShiftedFaces`` too); the exact NNLS retry is
    for the four faces of a tetrahedron.
    """
    der = faces.derivatives(tau)
    d = der.d
    q = d.min(axis=1)
    active = d <= (q + FACE_TOL * np.maximum(1.0, np.abs(q)))[:, None]
    width = np.maximum(hi - lo, 1e-300)
    near = BOUND_TOL * np.maximum(1.0, width)
    at_lo = tau - lo <= near
    at_hi = hi - tau <= near
    grad = np.where(active[:, :, None], der.grad, 0.0)
    scale = np.maximum(1.0, np.abs(grad).max(axis=(1, 2)))
    if mu is None:
        mu = active / active.sum(axis=1, keepdims=True)
    guess = np.where(active, np.maximum(mu, 0.0), 0.0)
    total = guess.sum(axis=1, keepdims=True)
    guess = np.where(total > 0, guess / np.where(total > 0, total, 1.0), active / 4.0)
    residual = _residual(grad, guess, at_lo, at_hi)
    retry = np.flatnonzero((residual > RESIDUAL_TOL * scale) & (q > 0))
    if retry.size and d.shape[1] == 4:  # the support enumeration is for four faces
        r, m = _nnls_residual(grad[retry], active[retry], at_lo[retry], at_hi[retry])
        improve = r < residual[retry]
        residual[retry[improve]] = r[improve]
        guess[retry[improve]] = m[improve]
    certified = (q > 0) & (residual <= RESIDUAL_TOL * scale)
    return Certificates(certified, residual, q, active, at_lo, at_hi, guess)


def dual_terms(faces: ClassFaces, der, mu: np.ndarray):
    """``sum lambda_l g_l``, ``sum lambda_l grad rho_l``, ``sum lambda_l (rho_l - grad rho_l .
    tau)`` and ``lambda = mu / rho`` at the point of ``der`` (see :func:`class_upper_bound`)."""
    lam = np.maximum(mu, 0.0) * der.inv_rho
    a_coef = np.matmul(lam[:, None, :], faces.g)[:, 0]
    b_coef = np.matmul(lam[:, None, :], der.grad_rho)[:, 0]
    c_coef = (lam * faces.nz**2 * der.inv_rho).sum(axis=1)
    return a_coef, b_coef, c_coef, lam


def below_level(faces: ClassFaces, der, mu, lo, hi, level: np.ndarray) -> np.ndarray:
    """Rows proven to stay below ``level``: ``max over the box of F(level, .) < 0`` (with a
    margin for rounding), F as in :func:`class_upper_bound`."""
    a_coef, b_coef, c_coef, _ = dual_terms(faces, der, mu)
    c = a_coef - level[:, None] * b_coef
    f = np.maximum(c * lo, c * hi).sum(axis=1) - level * c_coef
    size = np.abs(c).sum(axis=1) * np.maximum(np.abs(lo), np.abs(hi)).max(axis=1)
    return f < -1e-13 * (1.0 + size + np.abs(level * c_coef))


def class_upper_bound(
    faces: ClassFaces, lo: np.ndarray, hi: np.ndarray, tau: np.ndarray, mu: np.ndarray
) -> np.ndarray:
    """A proven upper bound on the class optimum from multipliers ``mu (N, 4)`` at ``tau``.

    With ``lambda_l = mu_l / rho_l(tau)`` and the tangent of the convex ``rho_l`` at ``tau``,
    every torque vector of the box that reaches level q in the class (``a_l >= q rho_l``) makes

        F(q, tau') = sum_l lambda_l (a_l(tau') - q (rho_l(tau) + grad rho_l(tau) . (tau' - tau)))

    non-negative; F is linear in tau', so ``max over the box of F(q, .) < 0`` proves that the
    class stays below q.  ``max_box F(q, .)`` is convex and piecewise linear in q with breaks
    where a coefficient changes sign, so the least such q is found exactly.  At a KKT point it
    equals the quality there; near one it exceeds it by about the KKT residual.  Returns
    ``inf`` where the multipliers prove nothing.
    """
    der = faces.derivatives(tau)
    a_coef, b_coef, c_coef, lam = dual_terms(faces, der, mu)
    q0 = np.where(np.isfinite(der.d), der.d, -np.inf).min(axis=1)
    weight = np.maximum((lam / np.maximum(der.inv_rho, 1e-300)).sum(axis=1), 1e-300)
    return least_level(a_coef, b_coef, np.zeros_like(c_coef), c_coef, lo, hi, q0, lam, weight)


def least_level(a_coef, b_coef, c0, c1, lo, hi, q0, lam, weight) -> np.ndarray:
    """The least level q >= q0 at which ``max over the box of (a - q b) . tau + c0 - q c1`` is
    negative (exactly: the function is convex and piecewise linear in q), plus a rounding
    margin; ``inf`` where it never is.  ``weight`` is ``sum lambda rho``, the scale of F."""

    def f_max(q):  # (N, K) for levels q (N, K)
        c = a_coef[:, None, :] - q[..., None] * b_coef[:, None, :]
        box = np.maximum(c * lo[:, None, :], c * hi[:, None, :]).sum(axis=2)
        return box + c0[:, None] - q * c1[:, None]

    with np.errstate(divide="ignore", invalid="ignore"):
        breaks = np.where(np.abs(b_coef) > 0.0, a_coef / b_coef, np.inf)
    top = np.maximum(q0, 0.0) + 2.0  # Q <= Q_f <= 1: beyond this nothing matters
    breaks = np.where((breaks > q0[:, None]) & (breaks < top[:, None]), breaks, top[:, None])
    levels = np.sort(np.concatenate([q0[:, None], breaks, top[:, None]], axis=1), axis=1)
    values = f_max(levels)
    negative = values < 0.0
    first = np.argmax(negative, axis=1)
    rows = np.arange(levels.shape[0])
    prev = np.maximum(first - 1, 0)
    q_a, q_b = levels[rows, prev], levels[rows, first]
    f_a, f_b = values[rows, prev], values[rows, first]
    with np.errstate(divide="ignore", invalid="ignore"):
        root = np.where(f_a > f_b, q_a + f_a * (q_b - q_a) / (f_a - f_b), q_b)
    root = np.where(first == 0, levels[:, 0], root)
    bound = np.where(negative.any(axis=1) & (lam.sum(axis=1) > 0.0), root, np.inf)
    # a margin for rounding in F (terms of size |a| tau and q rho)
    size = np.abs(a_coef).sum(axis=1) * np.maximum(np.abs(lo), np.abs(hi)).max(axis=1)
    return bound + 1e-14 * (1.0 + (size + np.abs(c0)) / weight)


def certify(angles, lo, hi, orientation: float, torques: np.ndarray) -> Certificate:
    """KKT certificate for ``torques`` in the given orientation class (one candidate)."""
    from formclosure.model.face_affine import ClassFaces, face_planes

    angles = np.asarray(angles, dtype=float)[None]
    faces = ClassFaces.build(face_planes(angles), np.array([float(orientation)]))
    lo, hi = np.asarray(lo, dtype=float)[None], np.asarray(hi, dtype=float)[None]
    return certify_many(faces, lo, hi, np.asarray(torques, dtype=float)[None], None).row(0)
