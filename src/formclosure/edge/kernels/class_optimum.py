"""``class_optimum.class_optima`` compiled: the start, the interior point, the structure, Newton's
polish and the certificate from Newton's multipliers in one call for all problems.

The same steps, constants and tolerances as the NumPy functions, which stay the reference
(``tests/test_compiled.py`` compares them): ``interior_point.interior_start`` and the set-up of
``interior_point.interior_point`` (then ``interior_point_compiled.solve_all``),
``structure_newton.identify`` and ``polish`` (``newton_all``) and ``certificate.certify_many``
with the multipliers given.  A small batch paid for about a hundred array operations in these
steps (the search solves a few sets at a time); here a problem is a few thousand
floating-point operations.  Where the multipliers do not certify a problem the kernel says so
(``settled`` False) and the caller finishes that problem with the NumPy steps (the exact NNLS
certificate, the nearby structures and the class bound), as few as they are.
"""

from __future__ import annotations

import numpy as np

from formclosure.base.kernel_cache import njit
from formclosure.edge.kernels.interior_point import (
    _faces,
    _min_distance_minus,
    newton_all,
    solve_all,
)

START_FRACTIONS = np.array([0.02, 0.1, 0.25, 0.5, 0.75])  # interior_start's moves


@njit
def _div(a, b):
    """``a / b`` with IEEE results where ``b`` is zero (numba raises there)."""
    if b != 0.0:
        return a / b
    if a == 0.0 or a != a:
        return np.nan
    return np.inf if (a > 0.0) == (np.copysign(1.0, b) > 0.0) else -np.inf


@njit
def _least(d):
    """``min_l d_l`` of four values (NaN when one is NaN, as ``ndarray.min``)."""
    q = np.inf
    for f in range(4):
        if d[f] != d[f]:
            return np.nan
        q = min(q, d[f])
    return q


@njit
def _least_distance(rows, nz, tau, d):
    """``min_l D_l`` at ``tau`` (the distances into ``d``)."""
    _min_distance_minus(rows, nz, tau, 0.0, d)
    return _least(d)


@njit
def _start(rows, nz, lo, hi, point, out):
    """``interior_point.interior_start`` of one problem into ``out``."""
    mid = 0.5 * (lo + hi)
    limit = np.inf
    for f in range(4):
        a_point = 0.0
        a_mid = 0.0
        for m in range(4):
            a_point += rows[f, m] * point[m]
            a_mid += rows[f, m] * mid[m]
        if a_mid < 0.0:
            value = _div(a_point, a_point - a_mid)
            if value != value or limit != limit:
                limit = np.nan
            else:
                limit = min(limit, value)
    scale = limit if limit != limit else min(limit, 1.0)
    trial = np.empty(4)
    d = np.empty(4)
    best_q = -np.inf
    for k in range(START_FRACTIONS.size):
        fraction = scale * START_FRACTIONS[k]
        for m in range(4):
            trial[m] = point[m] + fraction * (mid[m] - point[m])
        q = _least_distance(rows, nz, trial, d)
        if q != q:
            q = -np.inf
        if k == 0 or q > best_q:
            best_q = q
            out[:] = trial


@njit
def _certificate(rows, nz, lo, hi, tau, mu, tols, active, at_lo, at_hi, guess):
    """``certificate.certify_many`` of one candidate with multipliers ``mu`` (no NNLS retry):
    returns (residual, quality, certified); fills the masks and the normalised multipliers."""
    face_tol, bound_tol, residual_tol = tols
    d = np.empty(4)
    grad = np.empty((4, 4))
    v = np.empty((4, 4))
    inv = np.empty(4)
    _faces(rows, nz, tau, d, grad, v, inv)
    q = _least(d)
    threshold = q + face_tol * max(1.0, abs(q))
    scale = 1.0
    total = 0.0
    for f in range(4):
        active[f] = d[f] <= threshold
        for m in range(4):
            if not active[f]:
                grad[f, m] = 0.0
            scale = max(scale, abs(grad[f, m]))
        guess[f] = max(mu[f], 0.0) if active[f] else 0.0
        total += guess[f]
    for f in range(4):
        guess[f] = guess[f] / total if total > 0.0 else active[f] / 4.0
    for m in range(4):
        near = bound_tol * max(1.0, max(hi[m] - lo[m], 1e-300))
        at_lo[m] = tau[m] - lo[m] <= near
        at_hi[m] = hi[m] - tau[m] <= near
    r2 = 0.0
    for m in range(4):
        g = 0.0
        for f in range(4):
            g += guess[f] * grad[f, m]
        if at_lo[m] and at_hi[m]:
            r = 0.0
        elif at_lo[m]:
            r = max(g, 0.0)
        elif at_hi[m]:
            r = min(g, 0.0)
        else:
            r = g
        r2 += r * r
    residual = np.sqrt(r2)
    return residual, q, q > 0.0 and residual <= residual_tol * scale


@njit
def class_optima_all(
    rows,
    nz,
    btb,
    lo,
    hi,
    point,
    cutoff,
    fixed_width,
    mu_start,
    params,
    steps,
    tols,
    ipm_tau,
    ipm_t,
    ipm_z,
    ipm_lo,
    ipm_hi,
    converged,
    iterations,
    below,
    tau,
    quality,
    residual,
    active,
    at_lo,
    at_hi,
    multipliers,
    settled,
):
    """Every problem through the steps of ``class_optima`` (module docstring); the outputs in
    place: the interior-point iterate (``ipm_*``, ``converged``, ``iterations``, ``below``)
    and, per problem, the final point, its quality, residual, masks and multipliers;
    ``settled``: certified by Newton's multipliers, or proven below its cutoff."""
    n = lo.shape[0]
    free = np.empty((n, 4), dtype=np.bool_)
    mu = np.empty(n)
    start = np.empty(4)
    d = np.empty(4)
    # interior_start, then interior_point's first iterate
    for p in range(n):
        _start(rows[p], nz[p], lo[p], hi[p], point[p], start)
        for m in range(4):
            free[p, m] = not hi[p, m] - lo[p, m] <= fixed_width * (
                1.0 + abs(lo[p, m]) + abs(hi[p, m])
            )
            ipm_tau[p, m] = start[m] if free[p, m] else lo[p, m]
        ipm_t[p] = 0.5 * _least_distance(rows[p], nz[p], ipm_tau[p], d)
        inv_sum = 0.0
        for f in range(4):
            inv_sum += _div(1.0, d[f] - ipm_t[p])
        mu[p] = _div(1.0, inv_sum)
        for f in range(4):
            ipm_z[p, f] = _div(mu[p], d[f] - ipm_t[p])
        for m in range(4):
            if free[p, m]:
                ipm_lo[p, m] = _div(mu[p], ipm_tau[p, m] - lo[p, m])
                ipm_hi[p, m] = _div(mu[p], hi[p, m] - ipm_tau[p, m])
            else:
                ipm_lo[p, m] = 0.0
                ipm_hi[p, m] = 0.0
        mu[p] *= mu_start
        converged[p] = False
        iterations[p] = 0
        below[p] = False
    solve_all(
        rows,
        nz,
        btb,
        lo,
        hi,
        free,
        ipm_tau,
        ipm_t,
        ipm_z,
        ipm_lo,
        ipm_hi,
        mu,
        converged,
        iterations,
        params,
        cutoff,
        below,
    )
    # identify and polish (structure_newton) the problems not below their cutoff
    live = np.flatnonzero(~below)
    k = live.size
    x = np.empty((k, 9))
    act = np.empty((k, 4), dtype=np.bool_)
    fixed = np.empty((k, 4), dtype=np.bool_)
    bound = np.empty((k, 4))
    start_q = np.empty(k)
    mu0 = np.empty((k, 4))
    clipped = np.empty(4)
    for r in range(k):
        p = live[r]
        _min_distance_minus(rows[p], nz[p], ipm_tau[p], ipm_t[p], d)  # the slacks c
        z_sum = 0.0
        for f in range(4):
            z_sum += max(ipm_z[p, f], 0.0)
            act[r, f] = ipm_z[p, f] > d[f]
        for f in range(4):
            mu0[r, f] = max(ipm_z[p, f], 0.0) / max(z_sum, 1e-300)
        for m in range(4):
            fixed_m = not free[p, m]
            lower = ipm_lo[p, m] > ipm_tau[p, m] - lo[p, m] or fixed_m
            upper = ipm_hi[p, m] > hi[p, m] - ipm_tau[p, m] and not fixed_m
            in_active = False
            for f in range(4):
                in_active = in_active or (act[r, f] and f != m)
            lower = lower or (not in_active and not upper)
            fixed[r, m] = lower or upper
            if upper:
                bound[r, m] = hi[p, m]
            elif in_active:
                bound[r, m] = lo[p, m]
            else:
                bound[r, m] = ipm_tau[p, m]
            x[r, m] = bound[r, m] if fixed[r, m] else ipm_tau[p, m]
            clipped[m] = min(max(ipm_tau[p, m], lo[p, m]), hi[p, m])
            x[r, 4 + m] = mu0[r, m]
        x[r, 8] = ipm_t[p]
        start_q[r] = _least_distance(rows[p], nz[p], clipped, d)
    newton_all(rows[live], nz[live], btb[live], x, act, fixed, bound, steps)
    new_tau = np.empty(4)
    guess = np.empty(4)
    for r in range(k):
        p = live[r]
        for m in range(4):
            new_tau[m] = min(max(x[r, m], lo[p, m]), hi[p, m])
        new_q = _least_distance(rows[p], nz[p], new_tau, d)
        if new_q != new_q:
            new_q = -np.inf
        better = new_q >= start_q[r] - 1e-14 * (1.0 + abs(start_q[r]))
        for m in range(4):
            if better:
                tau[p, m] = new_tau[m]
                guess[m] = x[r, 4 + m]
            else:
                tau[p, m] = min(max(ipm_tau[p, m], lo[p, m]), hi[p, m])
                guess[m] = mu0[r, m]
        res, q, certified = _certificate(
            rows[p],
            nz[p],
            lo[p],
            hi[p],
            tau[p],
            guess,
            tols,
            active[p],
            at_lo[p],
            at_hi[p],
            multipliers[p],
        )
        residual[p] = res
        quality[p] = q
        settled[p] = certified
    # the problems below their cutoff keep the iterate, a lower bound
    for p in range(n):
        if not below[p]:
            continue
        z_sum = 0.0
        for f in range(4):
            z_sum += max(ipm_z[p, f], 0.0)
        for f in range(4):
            multipliers[p, f] = max(ipm_z[p, f], 0.0) / max(z_sum, 1e-300)
            active[p, f] = False
            at_lo[p, f] = False
            at_hi[p, f] = False
            tau[p, f] = ipm_tau[p, f]
        q = _least_distance(rows[p], nz[p], ipm_tau[p], d)
        quality[p] = q if q != q else max(q, 0.0)
        residual[p] = np.inf
        settled[p] = True
