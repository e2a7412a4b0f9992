"""A cheap proof that an edge set cannot reach a level q (the search's per-set test).

Inside orientation class ``c`` a grasp has ``Q >= q`` iff every face keeps the origin at
distance q: ``c (-1)^l det_l(tau) >= q |n_l(tau)|`` (eq. 5; the determinant is linear in the
torques, ``n_l = B_l tau + (0, 0, n_z)`` affine).  For any unit vector ``e_l``,
``|n_l| >= e_l . n_l`` (Cauchy-Schwarz), so ``Q >= q`` at some tau of the box implies

    f_l(tau) = (c g_l - q e_l^xy B_l) . tau - q e_lz n_zl >= 0   for the four faces,

a linear system.  By Farkas, weights ``mu`` on the simplex with ``max over the box of
sum_l mu_l f_l(tau) < 0`` (a linear function: its maximum is at the box vertex given by the
signs of its coefficients) prove that no tau of the box reaches q in the class.  With ``e_l``
the normal's direction at the centre of the box (where the relaxation is tight to second
order in the box size), the weights tried are the four faces alone and, for each pair of faces,
the weights where a coefficient of ``mu_a f_a + mu_b f_b`` changes sign (the breaks of that
piecewise-linear function of ``mu_a``, so the best weights on the pair are among them).

A set is proven below q when both classes are.  The test never removes a set that reaches q
(``tests/test_level_test.py`` checks it against the solver); it may keep sets that do not.
Any level it proves is a bound, so a set kept above the incumbent gets the least of a few
midpoints it proves (``tightened``).  ``bounds_compiled.hull_level_bounds`` is the same
compiled, this module the reference.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np

from formclosure.model.wrench import ORIENTATIONS

PAIRS = np.array(list(combinations(range(4), 2)))
ROUND_TOL = 1e-12  # relative margin for rounding in the sum
TIGHTEN_GAP = 0.25  # a bound this far (relative) above the level is tightened ...
TIGHTEN_STEPS = 4  # ... by at most this many halvings of its gap to the level


def linear_faces(planes, lo, hi, level, orientation):
    """``C (S, 4, 4)`` and ``d (S, 4)`` with ``f_l(tau) = C_l . tau + d_l`` (module docstring),
    linearised at the box centre."""
    centre = 0.5 * (lo + hi)
    b = planes.normal_rows  # (S, 4, 2, 4)
    nxy = np.einsum("slcm,sm->slc", b, centre)
    norm = np.sqrt((nxy**2).sum(axis=2) + planes.normal_z**2)
    inv = np.where(norm > 0.0, 1.0 / np.where(norm > 0.0, norm, 1.0), 0.0)
    e_xy, e_z = nxy * inv[..., None], planes.normal_z * inv
    q = np.asarray(level, dtype=float).reshape(-1, 1)
    c = orientation * planes.det_rows - q[..., None] * np.einsum("slc,slcm->slm", e_xy, b)
    d = -q * e_z * planes.normal_z
    return c, d


def _weights(c: np.ndarray) -> np.ndarray:
    """``(S, 28, 4)`` weights: the four faces, then per pair its four breaks (0 where none)."""
    n = c.shape[0]
    a, b = PAIRS[:, 0], PAIRS[:, 1]
    ca, cb = c[:, a], c[:, b]  # (S, 6, 4): coefficient m of faces a and b
    den = ca - cb
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.where(den != 0.0, -cb / den, -1.0)  # mu_a where coefficient m is zero
    lam = np.where((lam > 0.0) & (lam < 1.0), lam, 0.0)  # outside: the vertex b (tried)
    mu = np.zeros((n, 6, 4, 4))
    rows = np.arange(6)
    mu[:, rows, :, a] = np.moveaxis(lam, 1, 0)  # (6, S, 4) into the face-a weight
    mu[:, rows, :, b] = np.moveaxis(1.0 - lam, 1, 0)
    eye = np.broadcast_to(np.eye(4), (n, 4, 4))
    return np.concatenate([eye, mu.reshape(n, 24, 4)], axis=1)


def below_level(angles, lo, hi, level) -> np.ndarray:
    """``(S,)`` True where the set is proven unable to reach ``level`` (scalar or ``(S,)``)."""
    angles = np.asarray(angles, dtype=float)
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    level = np.broadcast_to(np.asarray(level, dtype=float), (angles.shape[0],))
    from formclosure.model.face_affine import face_planes  # (the NumPy path's; not compiled)

    planes = face_planes(angles)
    proven = np.ones(angles.shape[0], dtype=bool)
    for orientation in ORIENTATIONS:
        c, d = linear_faces(planes, lo, hi, level, orientation)
        mu = _weights(c)  # (S, K, 4)
        coef = np.matmul(mu, c)  # (S, K, 4)
        top = np.maximum(coef * lo[:, None], coef * hi[:, None]).sum(axis=2)
        value = top + np.einsum("skl,sl->sk", mu, d)
        size = np.abs(coef).sum(axis=2) * np.maximum(np.abs(lo), np.abs(hi)).max(axis=1)[:, None]
        proven &= np.any(value < -ROUND_TOL * (1.0 + size + np.abs(value - top)), axis=1)
    return proven


def tightened(angles, lo, hi, level: float, bound: np.ndarray) -> np.ndarray:
    """Tighter valid bounds for sets above ``level`` that the test cannot prove below it.

    While a set's bound is more than ``TIGHTEN_GAP`` (relative) above ``level``, the test is
    tried at the midpoint; where it proves the set below, the midpoint is the new bound (at
    most ``TIGHTEN_STEPS`` halvings).  A hull radius far above the incumbent is often loose
    (H holds both ends of every contact's torque range at once, P_w one torque per contact):
    such sets then queue below the sets that can beat the incumbent instead of being solved
    first.
    """
    angles = np.asarray(angles, dtype=float)
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    bound = np.array(bound, dtype=float)
    live = np.arange(bound.size)
    for _ in range(TIGHTEN_STEPS):
        live = live[bound[live] - level > TIGHTEN_GAP * bound[live]]
        if not live.size:
            break
        mid = 0.5 * (bound[live] + level)
        proven = below_level(angles[live], lo[live], hi[live], mid)
        live = live[proven]
        bound[live] = mid[proven]
    return bound
