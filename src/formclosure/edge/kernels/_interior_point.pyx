# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True
# cython: initializedcheck=False
"""The interior-point iteration of ``edge.interior_point`` and the Newton steps of
``edge.structure_newton`` compiled ahead of time (Cython, no GIL), one problem at a time.

The same algorithm, constants and order of operations as the NumPy reference, which
``tests/test_compiled.py`` compares with it.  The eigen-decomposition of the damped Newton system and the pseudo-inverse of Newton's
Jacobian are LAPACK's (``dsyevd``, ``dgesdd``), found the first time a problem needs one: the
LAPACK NumPy itself links (the OpenBLAS of NumPy's wheels, 64-bit integers: the routines
NumPy's ``eigh`` and ``svd`` call), which is loaded with NumPy already, so finding them costs
a fraction of a millisecond; SciPy's ``cython_lapack`` where NumPy's is not found, or with
``FORMCLOSURE_LAPACK=scipy`` (importing ``scipy.linalg`` costs a fresh process 0.15-0.4 s).
"""

from libc.math cimport INFINITY, fabs, isfinite, log, pow, sqrt
from libc.stdint cimport int64_t

import numpy as np

from cpython.pycapsule cimport PyCapsule_GetName, PyCapsule_GetPointer

# structure_newton.BACKWARD_TOL and PINV_RCOND (the reference's constants)
cdef double BACKWARD_TOL = 1e-10
cdef double PINV_RCOND = 1e-12


cdef void faces_at(
    const double *rows, const double *nz, const double *tau,
    double *d, double *grad, double *v, double *inv,
) noexcept nogil:
    """D, grad D, grad rho and 1 / rho of the four faces at ``tau`` (in place)."""
    cdef int f, m
    cdef double a, n0, n1, rho, df
    for f in range(4):
        a = 0.0
        n0 = 0.0
        n1 = 0.0
        for m in range(4):
            a += rows[4 * f + m] * tau[m]
            n0 += rows[4 * (4 + 2 * f) + m] * tau[m]
            n1 += rows[4 * (5 + 2 * f) + m] * tau[m]
        rho = sqrt(n0 * n0 + n1 * n1 + nz[f] * nz[f])
        if rho > 0.0:
            inv[f] = 1.0 / rho
            d[f] = a / rho
            df = d[f]
        else:
            inv[f] = 0.0
            d[f] = -INFINITY
            df = 0.0
        for m in range(4):
            v[4 * f + m] = (rows[4 * (4 + 2 * f) + m] * n0 + rows[4 * (5 + 2 * f) + m] * n1) * inv[f]
            grad[4 * f + m] = (rows[4 * f + m] - df * v[4 * f + m]) * inv[f]


cdef void min_distance_minus(
    const double *rows, const double *nz, const double *tau, double t, double *out
) noexcept nogil:
    """``D_l(tau) - t`` for the four faces (in place)."""
    cdef int f, m
    cdef double a, n0, n1, rho2
    for f in range(4):
        a = 0.0
        n0 = 0.0
        n1 = 0.0
        for m in range(4):
            a += rows[4 * f + m] * tau[m]
            n0 += rows[4 * (4 + 2 * f) + m] * tau[m]
            n1 += rows[4 * (5 + 2 * f) + m] * tau[m]
        rho2 = n0 * n0 + n1 * n1 + nz[f] * nz[f]
        out[f] = (a / sqrt(rho2) if rho2 > 0.0 else -INFINITY) - t


cdef bint _below_level(
    const double *rows, const double *nz, const double *z, const double *v, const double *inv,
    const double *lo, const double *hi, double q,
) noexcept nogil:
    """``certificate.below_level`` for one problem at the current iterate."""
    cdef double lam[4]
    cdef double c0 = 0.0, total, size = 0.0, biggest = 0.0, a, b, c
    cdef int f, m
    for f in range(4):
        lam[f] = max(z[f], 0.0) * inv[f]
        c0 += lam[f] * nz[f] * nz[f] * inv[f]
    total = -q * c0
    for m in range(4):
        a = 0.0
        b = 0.0
        for f in range(4):
            a += lam[f] * rows[4 * f + m]
            b += lam[f] * v[4 * f + m]
        c = a - q * b
        total += max(c * lo[m], c * hi[m])
        size += fabs(c)
        biggest = max(biggest, fabs(lo[m]), fabs(hi[m]))
    return total < -1e-13 * (1.0 + size * biggest + fabs(q * c0))


cdef double _barrier(
    double t, const double *c, const double *s_lo, const double *s_hi, double mu
) noexcept nogil:
    cdef double logs = 0.0
    cdef int f, m
    for f in range(4):
        if not c[f] > 0.0:
            return INFINITY
        logs += log(c[f])
    for m in range(4):
        logs += log(s_lo[m]) + log(s_hi[m])
    return -t - mu * logs


cdef bint _lu_solve_n(double *a, double *b, double *x, int n) noexcept nogil:
    """``a x = b`` (n x n, row-major) by Gaussian elimination with partial pivoting; False if
    singular."""
    cdef int k, p, i, j
    cdef double f, s, t
    for k in range(n):
        p = k
        for i in range(k + 1, n):
            if fabs(a[n * i + k]) > fabs(a[n * p + k]):
                p = i
        if a[n * p + k] == 0.0:
            return False
        if p != k:
            for j in range(n):
                t = a[n * k + j]
                a[n * k + j] = a[n * p + j]
                a[n * p + j] = t
            t = b[k]
            b[k] = b[p]
            b[p] = t
        for i in range(k + 1, n):
            f = a[n * i + k] / a[n * k + k]
            for j in range(k, n):
                a[n * i + j] -= f * a[n * k + j]
            b[i] -= f * b[k]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= a[n * i + j] * x[j]
        x[i] = s / a[n * i + i]
    return True


ctypedef void (*dsyevd_t)(
    char *jobz, char *uplo, int *n, double *a, int *lda, double *w, double *work, int *lwork,
    int *iwork, int *liwork, int *info,
) noexcept nogil
ctypedef void (*dgesdd_t)(
    char *jobz, int *m, int *n, double *a, int *lda, double *s, double *u, int *ldu, double *vt,
    int *ldvt, double *work, int *lwork, int *iwork, int *info,
) noexcept nogil
ctypedef void (*dsyevd64_t)(
    char *jobz, char *uplo, int64_t *n, double *a, int64_t *lda, double *w, double *work,
    int64_t *lwork, int64_t *iwork, int64_t *liwork, int64_t *info,
) noexcept nogil
ctypedef void (*dgesdd64_t)(
    char *jobz, int64_t *m, int64_t *n, double *a, int64_t *lda, double *s, double *u,
    int64_t *ldu, double *vt, int64_t *ldvt, double *work, int64_t *lwork, int64_t *iwork,
    int64_t *info,
) noexcept nogil
cdef dsyevd_t dsyevd = NULL
cdef dgesdd_t dgesdd = NULL
cdef dsyevd64_t dsyevd64 = NULL  # NumPy's (ILP64): used when found
cdef dgesdd64_t dgesdd64 = NULL
cdef bint _tried = False


def _numpy_lapack():
    """The addresses of ``dsyevd`` and ``dgesdd`` in the OpenBLAS NumPy's wheels link
    (``numpy.libs/libscipy_openblas64_*``, symbols ``scipy_d..._64_``), or None."""
    import ctypes
    import glob
    import os

    folder = os.path.dirname(np.__file__) + ".libs"
    for path in sorted(glob.glob(os.path.join(folder, "libscipy_openblas64_*.so*"))):
        try:
            lib = ctypes.CDLL(path)  # (loaded with NumPy already: only looked up)
            return tuple(
                ctypes.cast(getattr(lib, name), ctypes.c_void_p).value
                for name in ("scipy_dsyevd_64_", "scipy_dgesdd_64_")
            )
        except (OSError, AttributeError):
            continue
    return None


def lapack_in_use() -> str:
    """Which LAPACK the compiled interior point calls: "numpy", "scipy" or "none"."""
    _lapack()
    if dsyevd64 != NULL:
        return "numpy"
    return "scipy" if dsyevd != NULL else "none"


cdef bint _lapack() noexcept nogil:
    """The LAPACK routines, found once (with the GIL): NumPy's, else SciPy's; False if
    neither can be."""
    global dsyevd, dgesdd, dsyevd64, dgesdd64, _tried
    if (dsyevd64 != NULL and dgesdd64 != NULL) or (dsyevd != NULL and dgesdd != NULL):
        return True
    if _tried:
        return False
    with gil:
        import os

        _tried = True  # (FORMCLOSURE_LAPACK=scipy: SciPy's, for the tests to compare)
        found = None if os.environ.get("FORMCLOSURE_LAPACK") == "scipy" else _numpy_lapack()
        if found is not None and found[0] and found[1]:
            dsyevd64 = <dsyevd64_t><size_t>found[0]
            dgesdd64 = <dgesdd64_t><size_t>found[1]
            return True
        try:
            from scipy.linalg import cython_lapack

            capi = cython_lapack.__pyx_capi__
            dsyevd = <dsyevd_t>PyCapsule_GetPointer(
                capi["dsyevd"], PyCapsule_GetName(capi["dsyevd"])
            )
            dgesdd = <dgesdd_t>PyCapsule_GetPointer(
                capi["dgesdd"], PyCapsule_GetName(capi["dgesdd"])
            )
        except Exception:
            dsyevd = NULL
            dgesdd = NULL
    return dsyevd != NULL and dgesdd != NULL


cdef bint _eigh5(const double *ms, double *lam, double *vec) noexcept nogil:
    """Eigenvalues (ascending) and eigenvectors of the symmetric 5 x 5 ``ms`` (its lower
    triangle, as NumPy's ``eigh``): ``vec[i + 5 j]`` is component i of vector j."""
    cdef int n = 5, lwork = 200, liwork = 64, info = 0, i, j
    cdef int64_t n64 = 5, lwork64 = 200, liwork64 = 64, info64 = 0
    cdef double work[200]
    cdef int iwork[64]
    cdef int64_t iwork64[64]
    if not _lapack():
        return False
    for i in range(5):
        for j in range(5):
            vec[i + 5 * j] = ms[5 * i + j]  # column-major
    if dsyevd64 != NULL:
        dsyevd64(b"V", b"L", &n64, vec, &n64, lam, work, &lwork64, iwork64, &liwork64, &info64)
        return info64 == 0
    dsyevd(b"V", b"L", &n, vec, &n, lam, work, &lwork, iwork, &liwork, &info)
    return info == 0


cdef bint _pinv_times9(const double *jac, const double *res, double rcond, double *out) noexcept nogil:
    """``pinv(jac, rcond) @ res`` for the 9 x 9 row-major ``jac`` (SVD, as NumPy's)."""
    cdef int n = 9, lwork = 1000, info = 0, i, j, k
    cdef int64_t n64 = 9, lwork64 = 1000, info64 = 0
    cdef int64_t iwork64[72]
    cdef double a[81]
    cdef double s[9]
    cdef double u[81]
    cdef double vt[81]
    cdef double work[1000]
    cdef int iwork[72]
    cdef double coef[9]
    cdef double cut
    if not _lapack():
        return False
    for i in range(9):
        for j in range(9):
            a[i + 9 * j] = jac[9 * i + j]
    if dgesdd64 != NULL:
        dgesdd64(b"A", &n64, &n64, a, &n64, s, u, &n64, vt, &n64, work, &lwork64, iwork64, &info64)
        info = <int>info64
    else:
        dgesdd(b"A", &n, &n, a, &n, s, u, &n, vt, &n, work, &lwork, iwork, &info)
    if info != 0:
        return False
    cut = rcond * s[0]
    for k in range(9):
        coef[k] = 0.0
        if s[k] > cut:
            for j in range(9):
                coef[k] += u[j + 9 * k] * res[j]
            coef[k] /= s[k]
    for i in range(9):
        out[i] = 0.0
        for k in range(9):
            out[i] += vt[k + 9 * i] * coef[k]
    return True


cdef void solve_one(
    const double *rows, const double *nz, const double *btb, const double *lo, const double *hi,
    const unsigned char *free, double *tau, double *t, double *z, double *nu_lo, double *nu_hi,
    double *mu, unsigned char *converged, int64_t *iterations, const double *params,
    double cutoff, unsigned char *below,
) noexcept nogil:
    """The interior-point method on one problem (its arrays updated in place)."""
    cdef double max_iter = params[0], tol = params[1], kappa = params[2], armijo = params[3]
    cdef double barrier_tol = params[4], mu_factor = params[5], mu_min = params[6]
    cdef double max_damping = params[7], damp0 = params[8]
    cdef int n_trials = 8
    cdef double d[4]
    cdef double grad[16]
    cdef double v[16]
    cdef double inv[4]
    cdef double c[4]
    cdef double s_lo[4]
    cdef double s_hi[4]
    cdef double m[25]
    cdef double rhs[5]
    cdef double ms[25]
    cdef double rs[5]
    cdef double scale[5]
    cdef double x[5]
    cdef double dc[4]
    cdef double dz[4]
    cdef double dl[4]
    cdef double dh[4]
    cdef double trial_tau[4]
    cdef double trial_c[4]
    cdef double trial_lo[4]
    cdef double trial_hi[4]
    cdef double a_copy[25]
    cdef double b_copy[5]
    cdef double lam[5]
    cdef double vec[25]
    cdef double damping, tp, floor, zsum, stationarity, g, comp_max, comp_dev, mup, cf
    cdef double w, w1, w2, df, cross, curv, mc, slope_s, coef, s, dt, alpha_dual, alpha_max
    cdef double merit0, slope, alpha, a_try, t_try, merit
    cdef bint ok, finite, feasible
    cdef int it, f, k, i, j, q
    if not (isfinite(t[0]) and t[0] > 0.0):
        return
    damping = 0.0
    for it in range(<int>max_iter):
        faces_at(rows, nz, tau, d, grad, v, inv)
        if cutoff > -INFINITY and _below_level(rows, nz, z, v, inv, lo, hi, cutoff):
            below[0] = True
            break
        tp = t[0]
        floor = 1e-16 * (1.0 + fabs(tp))
        for f in range(4):
            c[f] = max(d[f] - tp, floor)
        for k in range(4):
            if free[k]:
                s_lo[k] = tau[k] - lo[k]
                s_hi[k] = hi[k] - tau[k]
            else:
                s_lo[k] = 1.0
                s_hi[k] = 1.0
        # KKT errors
        zsum = 0.0
        for f in range(4):
            zsum += z[f]
        stationarity = fabs(zsum - 1.0)
        for k in range(4):
            if free[k]:
                g = -nu_lo[k] + nu_hi[k]
                for f in range(4):
                    g -= z[f] * grad[4 * f + k]
                stationarity = max(stationarity, fabs(g))
        comp_max = 0.0
        comp_dev = 0.0
        mup = mu[0]
        for f in range(4):
            cf = z[f] * c[f]
            comp_max = max(comp_max, cf)
            comp_dev = max(comp_dev, fabs(cf - mup))
        for k in range(4):
            if free[k]:
                cf = nu_lo[k] * s_lo[k]
                comp_max = max(comp_max, cf)
                comp_dev = max(comp_dev, fabs(cf - mup))
                cf = nu_hi[k] * s_hi[k]
                comp_max = max(comp_max, cf)
                comp_dev = max(comp_dev, fabs(cf - mup))
            else:
                comp_max = max(comp_max, mup)
        if max(stationarity, comp_max) <= tol * (1.0 + fabs(tp)):
            converged[0] = True
            break
        if max(stationarity, comp_dev) <= barrier_tol * mup:
            mup = max(min(mu_factor * mup, pow(mup, 1.5)), mu_min)
            mu[0] = mup
        # condensed Newton system (eq. of _newton_system)
        for i in range(25):
            m[i] = 0.0
        for f in range(4):
            w = z[f] / c[f]
            w1 = z[f] * inv[f]
            df = d[f] if isfinite(d[f]) else 0.0
            w2 = z[f] * df * inv[f] * inv[f]
            for i in range(4):
                for j in range(4):
                    cross = w1 * (grad[4 * f + i] * v[4 * f + j] + grad[4 * f + j] * v[4 * f + i])
                    curv = w2 * (btb[16 * f + 4 * i + j] - v[4 * f + i] * v[4 * f + j])
                    m[5 * i + j] += w * grad[4 * f + i] * grad[4 * f + j] + cross + curv
                m[5 * i + 4] -= w * grad[4 * f + i]
            m[24] += w
        for i in range(4):
            m[20 + i] = m[5 * i + 4]
            m[6 * i] += nu_lo[i] / s_lo[i] + nu_hi[i] / s_hi[i]
        rhs[4] = 1.0
        for i in range(4):
            rhs[i] = mup * (1.0 / s_lo[i] - 1.0 / s_hi[i])
        for f in range(4):
            mc = mup / c[f]
            rhs[4] -= mc
            for i in range(4):
                rhs[i] += mc * grad[4 * f + i]
        for k in range(4):
            if not free[k]:
                for j in range(5):
                    m[5 * k + j] = 0.0
                    m[5 * j + k] = 0.0
                m[6 * k] = 1.0
                rhs[k] = 0.0
        # Jacobi-scaled, damped solve; eigenvalues' absolute values where not a descent
        for i in range(5):
            scale[i] = 1.0 / sqrt(fabs(m[6 * i]) + 1e-300)
        for i in range(5):
            rs[i] = rhs[i] * scale[i]
            for j in range(5):
                ms[5 * i + j] = m[5 * i + j] * scale[i] * scale[j]
            ms[6 * i] += damping
        for i in range(25):
            a_copy[i] = ms[i]
        for i in range(5):
            b_copy[i] = rs[i]
        ok = _lu_solve_n(a_copy, b_copy, x, 5)
        slope_s = 0.0
        finite = True
        for i in range(5):
            slope_s += x[i] * rs[i]
            finite = finite and isfinite(x[i])
        if not (ok and finite and slope_s > 0.0):
            for i in range(5):
                ms[6 * i] -= damping
            if not _eigh5(ms, lam, vec):
                for i in range(5):
                    x[i] = 0.0  # (LAPACK failed: NaN input; the step is void)
            else:
                for j in range(5):
                    coef = 0.0
                    for i in range(5):
                        coef += rs[i] * vec[i + 5 * j]
                    lam[j] = coef / max(fabs(lam[j]) + damping, 1e-14)
                for i in range(5):
                    s = 0.0
                    for j in range(5):
                        s += vec[i + 5 * j] * lam[j]
                    x[i] = s
        for i in range(5):
            x[i] *= scale[i]
        dt = x[4]
        for f in range(4):
            s = -dt
            for k in range(4):
                s += grad[4 * f + k] * x[k]
            dc[f] = s
        for f in range(4):
            dz[f] = mup / c[f] - z[f] - z[f] / c[f] * dc[f]
        for k in range(4):
            if free[k]:
                dl[k] = mup / s_lo[k] - nu_lo[k] - nu_lo[k] / s_lo[k] * x[k]
                dh[k] = mup / s_hi[k] - nu_hi[k] + nu_hi[k] / s_hi[k] * x[k]
            else:
                dl[k] = 0.0
                dh[k] = 0.0
        alpha_dual = 1.0
        alpha_max = 1.0
        for f in range(4):
            if dz[f] < 0.0:
                alpha_dual = min(alpha_dual, -kappa * z[f] / dz[f])
        for k in range(4):
            if dl[k] < 0.0:
                alpha_dual = min(alpha_dual, -kappa * nu_lo[k] / dl[k])
            if dh[k] < 0.0:
                alpha_dual = min(alpha_dual, -kappa * nu_hi[k] / dh[k])
            if x[k] < 0.0:
                alpha_max = min(alpha_max, kappa * s_lo[k] / x[k] * -1.0)
            if -x[k] < 0.0:
                alpha_max = min(alpha_max, kappa * s_hi[k] / x[k])
        # line search (the longest step first, then halvings)
        merit0 = _barrier(tp, c, s_lo, s_hi, mup)
        slope = 0.0
        for i in range(5):
            slope -= rhs[i] * x[i]
        slope = min(slope, 0.0)
        alpha = 0.0
        for j in range(n_trials):
            a_try = alpha_max * pow(0.5, j)
            for k in range(4):
                trial_tau[k] = tau[k] + (a_try * x[k] if free[k] else 0.0)
            t_try = tp + a_try * dt
            min_distance_minus(rows, nz, trial_tau, t_try, trial_c)
            feasible = True
            for f in range(4):
                if not trial_c[f] >= (1.0 - kappa) * c[f]:
                    feasible = False
            for k in range(4):
                if free[k]:
                    trial_lo[k] = trial_tau[k] - lo[k]
                    trial_hi[k] = hi[k] - trial_tau[k]
                else:
                    trial_lo[k] = 1.0
                    trial_hi[k] = 1.0
            merit = _barrier(t_try, trial_c, trial_lo, trial_hi, mup)
            if feasible and merit <= merit0 + armijo * a_try * slope:
                alpha = a_try
                break
        for k in range(4):
            if free[k]:
                tau[k] += alpha * x[k]
        t[0] = tp + alpha * dt
        for f in range(4):
            z[f] += alpha_dual * dz[f]
        for k in range(4):
            nu_lo[k] += alpha_dual * dl[k]
            nu_hi[k] += alpha_dual * dh[k]
        iterations[0] += 1
        if alpha < 0.5 * alpha_max:
            damping = max(10.0 * damping, damp0)
        elif alpha >= 0.99 * alpha_max:
            damping = 0.1 * damping
        if not damping < max_damping:
            break


cdef void newton_one(
    const double *rows, const double *nz, const double *btb, double *x,
    const unsigned char *active, const unsigned char *fixed, const double *bound, int steps,
) noexcept nogil:
    """``structure_newton``'s Newton steps on one problem's 9 x 9 system (x in place)."""
    cdef double d[4]
    cdef double grad[16]
    cdef double v[16]
    cdef double inv[4]
    cdef double hess[16]
    cdef double res[9]
    cdef double jac[81]
    cdef double step[9]
    cdef double a[81]
    cdef double b[9]
    cdef double mu, w1, w2, cross, total, s, biggest, err, jmax, smax, r
    cdef bint finite, ok
    cdef int it, i, j, f, m, k
    for it in range(steps):
        faces_at(rows, nz, x, d, grad, v, inv)
        for i in range(16):
            hess[i] = 0.0
        for f in range(4):
            mu = x[4 + f]
            w1 = mu * inv[f]
            w2 = mu * (d[f] if isfinite(d[f]) else 0.0) * inv[f] * inv[f]
            for i in range(4):
                for j in range(4):
                    cross = w1 * (grad[4 * f + i] * v[4 * f + j] + grad[4 * f + j] * v[4 * f + i])
                    hess[4 * i + j] -= cross + w2 * (btb[16 * f + 4 * i + j] - v[4 * f + i] * v[4 * f + j])
        for i in range(81):
            jac[i] = 0.0
        for f in range(4):
            if active[f]:
                res[f] = d[f] - x[8]
                for m in range(4):
                    jac[9 * f + m] = grad[4 * f + m]
                jac[9 * f + 8] = -1.0
            else:
                res[f] = x[4 + f]
                jac[9 * f + 4 + f] = 1.0
        total = -1.0
        for f in range(4):
            total += x[4 + f]
            jac[72 + 4 + f] = 1.0
        res[8] = total
        for m in range(4):
            if fixed[m]:
                res[4 + m] = x[m] - bound[m]
                jac[9 * (4 + m) + m] = 1.0
            else:
                s = 0.0
                for f in range(4):
                    s += x[4 + f] * grad[4 * f + m]
                    jac[9 * (4 + m) + 4 + f] = grad[4 * f + m]
                res[4 + m] = s
                for k in range(4):
                    jac[9 * (4 + m) + k] = hess[4 * m + k]
        finite = True
        biggest = 0.0
        for i in range(9):
            finite = finite and isfinite(res[i])
            biggest = max(biggest, fabs(res[i]))
            for j in range(9):
                finite = finite and isfinite(jac[9 * i + j])
        if not finite or biggest <= 1e-15:
            break
        for i in range(81):
            a[i] = jac[i]
        for i in range(9):
            b[i] = res[i]
        ok = _lu_solve_n(a, b, step, 9)
        err = 0.0
        jmax = 0.0
        smax = 0.0
        for i in range(9):
            r = -res[i]
            for j in range(9):
                r += jac[9 * i + j] * step[j]
                jmax = max(jmax, fabs(jac[9 * i + j]))
            err = max(err, fabs(r))
            smax = max(smax, fabs(step[i]))
        if not ok or not err <= BACKWARD_TOL * (jmax * smax + biggest):
            _pinv_times9(jac, res, PINV_RCOND, step)  # (keeps the LU step if LAPACK is absent)
        for i in range(9):
            x[i] -= step[i]


def _u8(a):
    """A boolean array as bytes, the same memory (typed memoryviews take no NumPy bool)."""
    return a.view(np.uint8)


def solve_all(
    rows, nz, btb, lo, hi, free, tau, t, z, nu_lo, nu_hi, mu, converged, iterations, params,
    cutoff, below,
):
    """Run the interior-point method on every problem (arrays updated in place)."""
    cdef const double[:, :, ::1] r = rows
    cdef const double[:, ::1] n = nz
    cdef const double[:, :, ::1] b = btb
    cdef const double[:, ::1] lo_v = lo
    cdef const double[:, ::1] hi_v = hi
    cdef const unsigned char[:, ::1] free_v = np.ascontiguousarray(free, dtype=bool).view(np.uint8)
    cdef double[:, ::1] tau_v = tau
    cdef double[::1] t_v = t
    cdef double[:, ::1] z_v = z
    cdef double[:, ::1] lo_m = nu_lo
    cdef double[:, ::1] hi_m = nu_hi
    cdef double[::1] mu_v = mu
    cdef unsigned char[::1] conv_v = _u8(converged)
    cdef int64_t[::1] it_v = iterations
    cdef const double[::1] cut_v = cutoff
    cdef unsigned char[::1] below_v = _u8(below)
    cdef double p9[9]
    cdef Py_ssize_t p
    for p in range(9):
        p9[p] = float(params[p])
    with nogil:
        for p in range(lo_v.shape[0]):
            solve_one(
                &r[p, 0, 0], &n[p, 0], &b[p, 0, 0], &lo_v[p, 0], &hi_v[p, 0], &free_v[p, 0],
                &tau_v[p, 0], &t_v[p], &z_v[p, 0], &lo_m[p, 0], &hi_m[p, 0], &mu_v[p],
                &conv_v[p], &it_v[p], p9, cut_v[p], &below_v[p],
            )


def newton_all(rows, nz, btb, x, active, fixed, bound, int steps):
    """``structure_newton``'s Newton steps on every problem's 9 x 9 system (x in place)."""
    cdef const double[:, :, ::1] r = rows
    cdef const double[:, ::1] n = nz
    cdef const double[:, :, ::1] b = btb
    cdef double[:, ::1] xv = x
    cdef const unsigned char[:, ::1] act = np.ascontiguousarray(active, dtype=bool).view(np.uint8)
    cdef const unsigned char[:, ::1] fix = np.ascontiguousarray(fixed, dtype=bool).view(np.uint8)
    cdef const double[:, ::1] bd = bound
    cdef Py_ssize_t p
    with nogil:
        for p in range(xv.shape[0]):
            newton_one(&r[p, 0, 0], &n[p, 0], &b[p, 0, 0], &xv[p, 0], &act[p, 0], &fix[p, 0],
                       &bd[p, 0], steps)
