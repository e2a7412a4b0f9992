# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True
# cython: initializedcheck=False
"""``class_optimum.class_optima`` compiled ahead of time (Cython, no GIL): the start, the
interior point, the structure, Newton's polish and the certificate from Newton's multipliers
in one call for all problems.

The same steps, constants and tolerances as the NumPy functions, which stay the reference (``tests/test_compiled.py`` compares them).  Where
the multipliers do not certify a problem the kernel says so (``settled`` False) and the caller
finishes that problem with the NumPy steps.
"""

from libc.math cimport INFINITY, NAN, copysign, fabs, sqrt
from libc.stdint cimport int64_t

import numpy as np

from formclosure.edge.kernels._interior_point cimport (
    faces_at,
    min_distance_minus,
    newton_one,
    solve_one,
)

cdef double START_FRACTIONS[5]
START_FRACTIONS[:] = [0.02, 0.1, 0.25, 0.5, 0.75]  # interior_start's moves


cdef inline double _div(double a, double b) noexcept nogil:
    """``a / b`` with IEEE results where ``b`` is zero, NaN for 0 / 0."""
    if b != 0.0:
        return a / b
    if a == 0.0 or a != a:
        return NAN
    return INFINITY if (a > 0.0) == (copysign(1.0, b) > 0.0) else -INFINITY


cdef inline double _least(const double *d) noexcept nogil:
    """``min_l d_l`` of four values (NaN when one is NaN, as ``ndarray.min``)."""
    cdef double q = INFINITY
    cdef int f
    for f in range(4):
        if d[f] != d[f]:
            return NAN
        q = min(q, d[f])
    return q


cdef inline double _least_distance(
    const double *rows, const double *nz, const double *tau, double *d
) noexcept nogil:
    """``min_l D_l`` at ``tau`` (the distances into ``d``)."""
    min_distance_minus(rows, nz, tau, 0.0, d)
    return _least(d)


cdef void _start(
    const double *rows, const double *nz, const double *lo, const double *hi,
    const double *point, double *out,
) noexcept nogil:
    """``interior_point.interior_start`` of one problem into ``out``."""
    cdef double mid[4]
    cdef double trial[4]
    cdef double d[4]
    cdef double limit = INFINITY, a_point, a_mid, value, scale, fraction, q, best_q = -INFINITY
    cdef int f, m, k
    for m in range(4):
        mid[m] = 0.5 * (lo[m] + hi[m])
    for f in range(4):
        a_point = 0.0
        a_mid = 0.0
        for m in range(4):
            a_point += rows[4 * f + m] * point[m]
            a_mid += rows[4 * f + m] * mid[m]
        if a_mid < 0.0:
            value = _div(a_point, a_point - a_mid)
            if value != value or limit != limit:
                limit = NAN
            else:
                limit = min(limit, value)
    scale = limit if limit != limit else min(limit, 1.0)
    for k in range(5):
        fraction = scale * START_FRACTIONS[k]
        for m in range(4):
            trial[m] = point[m] + fraction * (mid[m] - point[m])
        q = _least_distance(rows, nz, trial, d)
        if q != q:
            q = -INFINITY
        if k == 0 or q > best_q:
            best_q = q
            for m in range(4):
                out[m] = trial[m]


cdef bint _certificate(
    const double *rows, const double *nz, const double *lo, const double *hi,
    const double *tau, const double *mu, const double *tols, unsigned char *active,
    unsigned char *at_lo, unsigned char *at_hi, double *guess, double *residual, double *quality,
) noexcept nogil:
    """``certificate.certify_many`` of one candidate with multipliers ``mu`` (no NNLS retry):
    fills residual, quality, the masks and the normalised multipliers; returns certified."""
    cdef double face_tol = tols[0], bound_tol = tols[1], residual_tol = tols[2]
    cdef double d[4]
    cdef double grad[16]
    cdef double v[16]
    cdef double inv[4]
    cdef double q, threshold, scale = 1.0, total = 0.0, near, r2 = 0.0, g, r, res
    cdef int f, m
    faces_at(rows, nz, tau, d, grad, v, inv)
    q = _least(d)
    threshold = q + face_tol * max(1.0, fabs(q))
    for f in range(4):
        active[f] = d[f] <= threshold
        for m in range(4):
            if not active[f]:
                grad[4 * f + m] = 0.0
            scale = max(scale, fabs(grad[4 * f + m]))
        guess[f] = max(mu[f], 0.0) if active[f] else 0.0
        total += guess[f]
    for f in range(4):
        guess[f] = guess[f] / total if total > 0.0 else active[f] / 4.0
    for m in range(4):
        near = bound_tol * max(1.0, max(hi[m] - lo[m], 1e-300))
        at_lo[m] = tau[m] - lo[m] <= near
        at_hi[m] = hi[m] - tau[m] <= near
    for m in range(4):
        g = 0.0
        for f in range(4):
            g += guess[f] * grad[4 * f + m]
        if at_lo[m] and at_hi[m]:
            r = 0.0
        elif at_lo[m]:
            r = max(g, 0.0)
        elif at_hi[m]:
            r = min(g, 0.0)
        else:
            r = g
        r2 += r * r
    res = sqrt(r2)
    residual[0] = res
    quality[0] = q
    return q > 0.0 and res <= residual_tol * scale


cdef void class_optimum_one(
    const double *rows, const double *nz, const double *btb, const double *lo, const double *hi,
    const double *point, double cut, double fixed_width, double mu_start, const double *params,
    int steps, const double *tols, double *itau, double *it_t, double *iz, double *ilo,
    double *ihi, unsigned char *conv, int64_t *iters, unsigned char *bel, double *tau,
    double *qual, double *resid, unsigned char *active, unsigned char *alo, unsigned char *ahi,
    double *mult, unsigned char *settled,
) noexcept nogil:
    """One problem through the steps of ``class_optima`` (module docstring): the
    interior-point iterate (``itau``, ``it_t``, ``iz``, ``ilo``, ``ihi``, ``conv``, ``iters``,
    ``bel``) and the final point ``tau``, its quality, residual, masks and multipliers;
    ``settled``: certified by Newton's multipliers, or proven below ``cut``."""
    cdef unsigned char free[4]
    cdef unsigned char act[4]
    cdef unsigned char fixed[4]
    cdef double bound[4]
    cdef double mu0[4]
    cdef double x[9]
    cdef double start[4]
    cdef double d[4]
    cdef double clipped[4]
    cdef double new_tau[4]
    cdef double guess[4]
    cdef double mu, inv_sum, z_sum, new_q, start_q
    cdef bint fixed_m, lower, upper, in_active, better
    cdef int f, m
    # interior_start, then interior_point's first iterate
    _start(rows, nz, lo, hi, point, start)
    for m in range(4):
        free[m] = not hi[m] - lo[m] <= fixed_width * (1.0 + fabs(lo[m]) + fabs(hi[m]))
        itau[m] = start[m] if free[m] else lo[m]
    it_t[0] = 0.5 * _least_distance(rows, nz, itau, d)
    inv_sum = 0.0
    for f in range(4):
        inv_sum += _div(1.0, d[f] - it_t[0])
    mu = _div(1.0, inv_sum)
    for f in range(4):
        iz[f] = _div(mu, d[f] - it_t[0])
    for m in range(4):
        if free[m]:
            ilo[m] = _div(mu, itau[m] - lo[m])
            ihi[m] = _div(mu, hi[m] - itau[m])
        else:
            ilo[m] = 0.0
            ihi[m] = 0.0
    mu *= mu_start
    conv[0] = False
    iters[0] = 0
    bel[0] = False
    solve_one(
        rows, nz, btb, lo, hi, free, itau, it_t, iz, ilo, ihi, &mu, conv, iters, params, cut, bel,
    )
    if bel[0]:
        # below the cutoff: the iterate stays, a lower bound (as the reference: its quality,
        # no certificate, settled)
        for m in range(4):
            tau[m] = itau[m]
        qual[0] = max(_least_distance(rows, nz, itau, d), 0.0)
        resid[0] = INFINITY
        settled[0] = True
        z_sum = 0.0
        for f in range(4):
            z_sum += max(iz[f], 0.0)
        for f in range(4):
            mult[f] = max(iz[f], 0.0) / max(z_sum, 1e-300)
            active[f] = False
            alo[f] = False
            ahi[f] = False
        return
    # identify and polish (structure_newton)
    min_distance_minus(rows, nz, itau, it_t[0], d)  # the slacks
    z_sum = 0.0
    for f in range(4):
        z_sum += max(iz[f], 0.0)
        act[f] = iz[f] > d[f]
    for f in range(4):
        mu0[f] = max(iz[f], 0.0) / max(z_sum, 1e-300)
    for m in range(4):
        fixed_m = not free[m]
        lower = ilo[m] > itau[m] - lo[m] or fixed_m
        upper = ihi[m] > hi[m] - itau[m] and not fixed_m
        in_active = False
        for f in range(4):
            in_active = in_active or (act[f] and f != m)
        lower = lower or (not in_active and not upper)
        fixed[m] = lower or upper
        if upper:
            bound[m] = hi[m]
        elif in_active:
            bound[m] = lo[m]
        else:
            bound[m] = itau[m]
        x[m] = bound[m] if fixed[m] else itau[m]
        clipped[m] = min(max(itau[m], lo[m]), hi[m])
        x[4 + m] = mu0[m]
    x[8] = it_t[0]
    start_q = _least_distance(rows, nz, clipped, d)
    newton_one(rows, nz, btb, x, act, fixed, bound, steps)
    for m in range(4):
        new_tau[m] = min(max(x[m], lo[m]), hi[m])
    new_q = _least_distance(rows, nz, new_tau, d)
    if new_q != new_q:
        new_q = -INFINITY
    better = new_q >= start_q - 1e-14 * (1.0 + fabs(start_q))
    for m in range(4):
        if better:
            tau[m] = new_tau[m]
            guess[m] = x[4 + m]
        else:
            tau[m] = min(max(itau[m], lo[m]), hi[m])
            guess[m] = mu0[m]
    settled[0] = _certificate(
        rows, nz, lo, hi, tau, guess, tols, active, alo, ahi, mult, resid, qual,
    )


def _u8(a):
    """A boolean array as bytes, the same memory (typed memoryviews take no NumPy bool)."""
    return a.view(np.uint8)


def class_optima_all(
    rows, nz, btb, lo, hi, point, cutoff, double fixed_width, double mu_start, params,
    int steps, tols, ipm_tau, ipm_t, ipm_z, ipm_lo, ipm_hi, converged, iterations, below, tau,
    quality, residual, active, at_lo, at_hi, multipliers, settled,
):
    """Every problem through :func:`class_optimum_one`, the outputs in place (one row each)."""
    cdef const double[:, :, ::1] r = rows
    cdef const double[:, ::1] n_z = nz
    cdef const double[:, :, ::1] b = btb
    cdef const double[:, ::1] lo_v = lo
    cdef const double[:, ::1] hi_v = hi
    cdef const double[:, ::1] pt = point
    cdef const double[::1] cut = cutoff
    cdef double[:, ::1] itau = ipm_tau
    cdef double[::1] it_t = ipm_t
    cdef double[:, ::1] iz = ipm_z
    cdef double[:, ::1] ilo = ipm_lo
    cdef double[:, ::1] ihi = ipm_hi
    cdef unsigned char[::1] conv = _u8(converged)
    cdef int64_t[::1] iters = iterations
    cdef unsigned char[::1] bel = _u8(below)
    cdef double[:, ::1] tau_v = tau
    cdef double[::1] qual = quality
    cdef double[::1] resid = residual
    cdef unsigned char[:, ::1] act_v = _u8(active)
    cdef unsigned char[:, ::1] alo = _u8(at_lo)
    cdef unsigned char[:, ::1] ahi = _u8(at_hi)
    cdef double[:, ::1] mult = multipliers
    cdef unsigned char[::1] sett = _u8(settled)
    cdef Py_ssize_t n = lo_v.shape[0], p
    cdef double p9[9]
    cdef double t3[3]
    cdef int k
    for k in range(9):
        p9[k] = float(params[k])
    for k in range(3):
        t3[k] = float(tols[k])
    with nogil:
        for p in range(n):  # the problems are independent
            class_optimum_one(
                &r[p, 0, 0], &n_z[p, 0], &b[p, 0, 0], &lo_v[p, 0], &hi_v[p, 0], &pt[p, 0],
                cut[p], fixed_width, mu_start, p9, steps, t3, &itau[p, 0], &it_t[p],
                &iz[p, 0], &ilo[p, 0], &ihi[p, 0], &conv[p], &iters[p], &bel[p], &tau_v[p, 0],
                &qual[p], &resid[p], &act_v[p, 0], &alo[p, 0], &ahi[p, 0], &mult[p, 0],
                &sett[p],
            )
