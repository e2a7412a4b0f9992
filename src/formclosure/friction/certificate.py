"""The structure certificate of boxes of placements (MATH.md, "Friction"): for a fixed facet
structure the facet constraints ``det >= q |N|`` are second-order cones, so facets that stay
supporting over a box, and a linear programme's dual multipliers over them, prove that no
placement in the box reaches a level.  Compiled box by box (``kernels._programme``: the
facets, the over-estimators and a small programme per box, a revised simplex) unless
``FORMCLOSURE_BACKEND=numpy``, whose reference takes every box at once: the facets as arrays
and one programme for SciPy's HiGHS whose blocks are the boxes' own.
"""

from __future__ import annotations

import numpy as np

from formclosure.friction.cones import (
    SUPPORT_TOL,
    _rows,
    _triples,
    compiled,
    normal_derivatives,
    supporting_planes,
    wrenches,
)

RELATIVE = 1e-12  # of the wrenches' cubed scale: what a certificate must clear


def _facets(w: np.ndarray, half: np.ndarray):
    """Per box, the triples of its centre's wrenches ``w (B, m, 3)`` that are facets and stay
    supporting planes over the whole box: ``valid (B, T)``, the oriented normals ``N (B, T, 3)``
    (the hull on the side ``N . x <= N . w_i``) and their torque derivatives ``(B, T, k, 3)``."""
    m = w.shape[1]
    k = m // 2
    i, j, l_ = _triples(m).T
    normal, _, _, below, above = supporting_planes(w)
    orient = np.where(below, 1.0, -1.0)
    dz = np.repeat(np.eye(k), 2, axis=0)  # (m, k): d torque_p / d tau_r (each point's contact)
    da, db = dz[j] - dz[i], dz[l_] - dz[i]  # (T, k): the z-derivatives of a and b
    normal = orient[..., None] * normal
    a, bv = w[:, j] - w[:, i], w[:, l_] - w[:, i]  # (B, T, 3)
    dn = orient[..., None, None] * normal_derivatives(a, bv, da, db)  # (B, T, k, 3)
    # every other point stays behind the plane on the whole box: D = N . (w_m - w_i) <= 0
    v = w[:, None, :, :] - w[:, i][:, :, None, :]  # (B, T, m, 3)
    dv = dz[None, :, :] - dz[i][:, None, :]  # (T, m, k): z-derivative of w_m - w_i
    d0 = np.einsum("btc,btmc->btm", normal, v)
    grad = np.einsum("btkc,btmc->btmk", dn, v) + normal[:, :, None, None, 2] * dv[None]
    reach = d0 + np.einsum("btmk,bk->btm", np.abs(grad), half)
    cubed = np.abs(w).max(axis=(1, 2)) ** 3
    valid = (below | above) & np.all(reach <= RELATIVE * cubed[:, None, None], axis=2)
    return valid, normal, dn, cubed


def structure_bounds_below(
    angles, distances, lo, hi, mu: float, level, anchor=None, weights=None
) -> np.ndarray:
    """``(B,)``: True where no placement in the box ``lo <= tau <= hi`` (rows of ``(B, k)``)
    has Q above ``level (B,)``, proven from the facet structure at the box's centre
    (MATH.md, "Friction": for a fixed structure the facet constraints ``det >= q |N|`` are
    second-order cones).

    The facets at the centre that stay supporting planes over the whole box bound Q there
    (``Q <= dist_f``; each ``N . (w_m - w_i)`` is affine in the torques, so its largest value
    on the box is exact).  ``dist_f >= level`` asks ``g_f - level |N_f| >= 0`` with ``g_f``
    and ``N_f`` affine; replacing ``|N_f|`` by ``u_f . N_f`` (``u_f`` the unit normal at
    ``anchor``, moved into the box; the centre unless given) only raises the left side and
    leaves it exact at the anchor, so multipliers ``y >= 0`` (sum 1) whose combination of
    these affine functions is negative all over the box prove that some facet is nearer
    than ``level`` at every placement: a dual certificate (a box around a local maximum,
    anchored there, closes whole while its structure holds on it: the maximum's KKT
    multipliers are such ``y``).  Candidate multipliers ``weights (B, T)`` (a local maximum's)
    are tried first; the linear programme finds those of every other box; each certificate
    is evaluated again in plain arithmetic, so neither the solver's nor the programme's
    tolerances can make a wrong one.
    """
    lo, hi = np.atleast_2d(lo), np.atleast_2d(hi)
    b, k = lo.shape
    level = np.broadcast_to(np.asarray(level, dtype=float), (b,))
    if b == 0:
        return np.zeros(0, dtype=bool)
    kernel = compiled("_programme")
    if kernel is not None:  # (the same steps, box by box: ``kernels._programme``)
        angles, distances, lo, hi = _rows(angles, distances, lo, hi)
        none = np.zeros((0, 0))
        return kernel.structure_bounds(
            angles,
            distances,
            lo,
            hi,
            float(mu),
            np.ascontiguousarray(level),
            none if anchor is None else _rows(anchor)[0],
            none if weights is None else _rows(weights)[0],
            _triples(2 * k),
            SUPPORT_TOL,
            RELATIVE,
        )
    return _structure_bounds_below_numpy(angles, distances, lo, hi, mu, level, anchor, weights)


def _structure_bounds_below_numpy(angles, distances, lo, hi, mu, level, anchor, weights):
    """The NumPy reference of ``structure_bounds_below`` (every box at once)."""
    b, k = lo.shape
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    w = wrenches(angles, distances, centre, mu)  # (B, m, 3)
    valid, normal, dn, cubed = _facets(w, half)
    tri = _triples(2 * k)
    wi = w[:, tri[:, 0]]  # (B, T, 3)
    dzi = np.repeat(np.eye(k), 2, axis=0)[tri[:, 0]]  # (T, k)
    norm = np.sqrt((normal * normal).sum(axis=2))
    at = normal
    if anchor is not None:  # N is affine in the torques: its value at the anchor
        at = normal + np.einsum("btkc,bk->btc", dn, np.clip(anchor, lo, hi) - centre)
    with np.errstate(divide="ignore", invalid="ignore"):
        u = at / np.sqrt((at * at).sum(axis=2))[..., None]
    u = np.where(np.isfinite(u), u, 0.0)
    g0 = (normal * wi).sum(axis=2)  # N . w_i (oriented: the distance times |N|)
    dg = np.einsum("btkc,btc->btk", dn, wi) + normal[..., 2:3] * dzi[None]
    a_f = g0 - level[:, None] * norm  # L_f(centre)   (B, T)
    c_f = dg - level[:, None, None] * np.einsum("btkc,btc->btk", dn, u)  # its gradient
    a_f, c_f = np.where(valid, a_f, np.inf), np.where(valid[..., None], c_f, 0.0)
    tol = RELATIVE * cubed
    # one facet nearer everywhere
    out = np.any(a_f + np.einsum("btk,bk->bt", np.abs(c_f), half) < -tol[:, None], axis=1)

    def holds(rows, y):  # the certificate of multipliers y (B', T) on the boxes ``rows``
        usable = np.all(valid[rows] | (y <= 0.0), axis=1)  # (only facets that stay facets)
        combo = np.einsum("btk,bt->bk", c_f[rows], y)
        value = (np.where(valid[rows], a_f[rows], 0.0) * y).sum(axis=1)
        value += (np.abs(combo) * half[rows]).sum(axis=1)
        return usable & (y.sum(axis=1) > 0.0) & (value < -tol[rows])

    if weights is not None:
        rest = np.flatnonzero(~out)
        out[rest] = holds(rest, np.asarray(weights, dtype=float)[rest])
    rest = np.flatnonzero(~out & valid.any(axis=1))
    if len(rest):
        out[rest] = holds(rest, _multipliers(a_f[rest], c_f[rest], half[rest], valid[rest]))
    return out


def _multipliers(a_f, c_f, half, valid) -> np.ndarray:
    """``(B, T)``: per box the multipliers ``y`` (valid facets, ``y >= 0``, sum 1) that
    minimise ``sum_f y_f a_f + sum_r half_r |(c^T y)_r|``, all boxes in one linear programme
    for SciPy's HiGHS (``s_r >= +-half_r (c^T y)_r`` per box; the blocks share nothing): the
    reference of the compiled ``kernels._programme.multipliers``."""
    from scipy.optimize import linprog
    from scipy.sparse import coo_array

    b, t, k = c_f.shape
    box, facet = np.nonzero(valid)  # the y variables, box by box
    n_y = len(box)
    col_s = n_y + np.arange(b * k).reshape(b, k)  # the s variables
    # rows: box, r, end (2k per box); y's coefficient c_fr * end, s_r's -1
    end = np.array([-1.0, 1.0])
    rows_y = (box[:, None, None] * 2 * k + np.arange(k)[None, :, None] * 2 + np.arange(2)).ravel()
    vals_y = (c_f[box, facet][:, :, None] * half[box][:, :, None] * end).ravel()
    cols_y = np.repeat(np.arange(n_y), 2 * k)
    rows_s = np.arange(b)[:, None, None] * 2 * k + np.arange(k)[None, :, None] * 2 + np.arange(2)
    cols_s = np.repeat(col_s[:, :, None], 2, axis=2)
    a_ub = coo_array(
        (
            np.concatenate([vals_y, -np.ones(2 * k * b)]),
            (np.concatenate([rows_y, rows_s.ravel()]), np.concatenate([cols_y, cols_s.ravel()])),
        ),
        shape=(2 * k * b, n_y + b * k),
    ).tocsr()
    a_eq = coo_array((np.ones(n_y), (box, np.arange(n_y))), shape=(b, n_y + b * k)).tocsr()
    cost = np.concatenate([a_f[box, facet], np.ones(b * k)])
    bounds = np.array([(0.0, np.inf)] * n_y + [(-np.inf, np.inf)] * (b * k))
    res = linprog(
        cost,
        A_ub=a_ub,
        b_ub=np.zeros(2 * k * b),
        A_eq=a_eq,
        b_eq=np.ones(b),
        bounds=bounds,
        method="highs",
    )
    y = np.zeros((b, t))
    if res.status != 0:  # (no multipliers: nothing is certified)
        return y
    y[box, facet] = np.maximum(res.x[:n_y], 0.0)
    total = y.sum(axis=1, keepdims=True)
    return np.divide(y, total, out=np.zeros_like(y), where=total > 0.0)
