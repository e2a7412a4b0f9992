"""The interior-point iteration of ``interior_point`` compiled with numba, one problem at a time.

Same algorithm, same constants, same order of operations as the NumPy path (which stays the
reference: ``tests/test_compiled.py`` compares the two).  The NumPy path pays for about a hundred
array operations per iteration whatever the batch size; here an iteration of one problem is a
few hundred floating-point operations.  Compiled on first use and cached on disk (one cache per
version of the source, ``kernel_cache``); used when numba is installed (the ``fast`` extra,
which ``make install`` installs) unless ``FORMCLOSURE_BACKEND=numpy``.
"""

from __future__ import annotations

import numpy as np

from formclosure.base.kernel_cache import njit


@njit
def _faces(rows, nz, tau, d, grad, v, inv):
    """D, grad D, grad rho and 1 / rho of the four faces at ``tau`` (in place)."""
    for f in range(4):
        a = 0.0
        n0 = 0.0
        n1 = 0.0
        for m in range(4):
            a += rows[f, m] * tau[m]
            n0 += rows[4 + 2 * f, m] * tau[m]
            n1 += rows[5 + 2 * f, m] * tau[m]
        rho = np.sqrt(n0 * n0 + n1 * n1 + nz[f] * nz[f])
        if rho > 0.0:
            inv[f] = 1.0 / rho
            d[f] = a / rho
            df = d[f]
        else:
            inv[f] = 0.0
            d[f] = -np.inf
            df = 0.0
        for m in range(4):
            v[f, m] = (rows[4 + 2 * f, m] * n0 + rows[5 + 2 * f, m] * n1) * inv[f]
            grad[f, m] = (rows[f, m] - df * v[f, m]) * inv[f]


@njit
def _min_distance_minus(rows, nz, tau, t, out):
    """``D_l(tau) - t`` for the four faces (in place)."""
    for f in range(4):
        a = 0.0
        n0 = 0.0
        n1 = 0.0
        for m in range(4):
            a += rows[f, m] * tau[m]
            n0 += rows[4 + 2 * f, m] * tau[m]
            n1 += rows[5 + 2 * f, m] * tau[m]
        rho2 = n0 * n0 + n1 * n1 + nz[f] * nz[f]
        out[f] = (a / np.sqrt(rho2) if rho2 > 0.0 else -np.inf) - t


@njit
def _below_level(rows, nz, z, v, inv, lo, hi, q):
    """``certificate.below_level`` for one problem at the current iterate."""
    c0 = 0.0
    lam = np.empty(4)
    for f in range(4):
        lam[f] = max(z[f], 0.0) * inv[f]
        c0 += lam[f] * nz[f] * nz[f] * inv[f]
    total = -q * c0
    size = 0.0
    biggest = 0.0
    for m in range(4):
        a = 0.0
        b = 0.0
        for f in range(4):
            a += lam[f] * rows[f, m]
            b += lam[f] * v[f, m]
        c = a - q * b
        total += max(c * lo[m], c * hi[m])
        size += abs(c)
        biggest = max(biggest, abs(lo[m]), abs(hi[m]))
    return total < -1e-13 * (1.0 + size * biggest + abs(q * c0))


@njit
def _barrier(t, c, s_lo, s_hi, mu):
    logs = 0.0
    for f in range(4):
        if not c[f] > 0.0:
            return np.inf
        logs += np.log(c[f])
    for m in range(4):
        logs += np.log(s_lo[m]) + np.log(s_hi[m])
    return -t - mu * logs


@njit
def solve_all(
    rows,
    nz,
    btb,
    lo,
    hi,
    free,
    tau,
    t,
    z,
    nu_lo,
    nu_hi,
    mu,
    converged,
    iterations,
    params,
    cutoff,
    below,
):
    """Run the interior-point method on every problem (arrays updated in place)."""
    (max_iter, tol, kappa, armijo, barrier_tol, mu_factor, mu_min, max_damping, damp0) = params
    n_trials = 8
    d = np.empty(4)
    grad = np.empty((4, 4))
    v = np.empty((4, 4))
    inv = np.empty(4)
    c = np.empty(4)
    s_lo = np.empty(4)
    s_hi = np.empty(4)
    m = np.empty((5, 5))
    rhs = np.empty(5)
    ms = np.empty((5, 5))
    rs = np.empty(5)
    scale = np.empty(5)
    x = np.empty(5)
    dc = np.empty(4)
    dz = np.empty(4)
    dl = np.empty(4)
    dh = np.empty(4)
    trial_tau = np.empty(4)
    trial_c = np.empty(4)
    trial_lo = np.empty(4)
    trial_hi = np.empty(4)
    for p in range(lo.shape[0]):
        if not (np.isfinite(t[p]) and t[p] > 0.0):
            continue
        damping = 0.0
        for _ in range(int(max_iter)):
            _faces(rows[p], nz[p], tau[p], d, grad, v, inv)
            if cutoff[p] > -np.inf and _below_level(
                rows[p], nz[p], z[p], v, inv, lo[p], hi[p], cutoff[p]
            ):
                below[p] = True
                break
            tp = t[p]
            floor = 1e-16 * (1.0 + abs(tp))
            for f in range(4):
                c[f] = max(d[f] - tp, floor)
            for k in range(4):
                if free[p, k]:
                    s_lo[k] = tau[p, k] - lo[p, k]
                    s_hi[k] = hi[p, k] - tau[p, k]
                else:
                    s_lo[k] = 1.0
                    s_hi[k] = 1.0
            # KKT errors
            zsum = 0.0
            for f in range(4):
                zsum += z[p, f]
            stationarity = abs(zsum - 1.0)
            for k in range(4):
                if free[p, k]:
                    g = -nu_lo[p, k] + nu_hi[p, k]
                    for f in range(4):
                        g -= z[p, f] * grad[f, k]
                    stationarity = max(stationarity, abs(g))
            comp_max = 0.0
            comp_dev = 0.0
            mup = mu[p]
            for f in range(4):
                cf = z[p, f] * c[f]
                comp_max = max(comp_max, cf)
                comp_dev = max(comp_dev, abs(cf - mup))
            for k in range(4):
                if free[p, k]:
                    for cf in (nu_lo[p, k] * s_lo[k], nu_hi[p, k] * s_hi[k]):
                        comp_max = max(comp_max, cf)
                        comp_dev = max(comp_dev, abs(cf - mup))
                else:
                    comp_max = max(comp_max, mup)
            if max(stationarity, comp_max) <= tol * (1.0 + abs(tp)):
                converged[p] = True
                break
            if max(stationarity, comp_dev) <= barrier_tol * mup:
                mup = max(min(mu_factor * mup, mup**1.5), mu_min)
                mu[p] = mup
            # condensed Newton system (eq. of _newton_system)
            for i in range(5):
                for j in range(5):
                    m[i, j] = 0.0
            for f in range(4):
                w = z[p, f] / c[f]
                w1 = z[p, f] * inv[f]
                df = d[f] if np.isfinite(d[f]) else 0.0
                w2 = z[p, f] * df * inv[f] * inv[f]
                for i in range(4):
                    for j in range(4):
                        cross = w1 * (grad[f, i] * v[f, j] + grad[f, j] * v[f, i])
                        curv = w2 * (btb[p, f, 4 * i + j] - v[f, i] * v[f, j])
                        m[i, j] += w * grad[f, i] * grad[f, j] + cross + curv
                    m[i, 4] -= w * grad[f, i]
                m[4, 4] += w
            for i in range(4):
                m[4, i] = m[i, 4]
                m[i, i] += nu_lo[p, i] / s_lo[i] + nu_hi[p, i] / s_hi[i]
            rhs[4] = 1.0
            for i in range(4):
                rhs[i] = mup * (1.0 / s_lo[i] - 1.0 / s_hi[i])
            for f in range(4):
                mc = mup / c[f]
                rhs[4] -= mc
                for i in range(4):
                    rhs[i] += mc * grad[f, i]
            for k in range(4):
                if not free[p, k]:
                    for j in range(5):
                        m[k, j] = 0.0
                        m[j, k] = 0.0
                    m[k, k] = 1.0
                    rhs[k] = 0.0
            # Jacobi-scaled, damped solve; eigenvalues' absolute values where not a descent
            for i in range(5):
                scale[i] = 1.0 / np.sqrt(abs(m[i, i]) + 1e-300)
            for i in range(5):
                rs[i] = rhs[i] * scale[i]
                for j in range(5):
                    ms[i, j] = m[i, j] * scale[i] * scale[j]
                ms[i, i] += damping
            a_copy = ms.copy()
            b_copy = rs.copy()
            ok = _lu_solve_n(a_copy, b_copy, x, 5)
            slope_s = 0.0
            finite = True
            for i in range(5):
                slope_s += x[i] * rs[i]
                finite = finite and np.isfinite(x[i])
            if not (ok and finite and slope_s > 0.0):
                for i in range(5):
                    ms[i, i] -= damping
                lam, vec = np.linalg.eigh(ms)
                for j in range(5):
                    coef = 0.0
                    for i in range(5):
                        coef += rs[i] * vec[i, j]
                    lam[j] = coef / max(abs(lam[j]) + damping, 1e-14)
                for i in range(5):
                    s = 0.0
                    for j in range(5):
                        s += vec[i, j] * lam[j]
                    x[i] = s
            for i in range(5):
                x[i] *= scale[i]
            dt = x[4]
            for f in range(4):
                s = -dt
                for k in range(4):
                    s += grad[f, k] * x[k]
                dc[f] = s
            for f in range(4):
                dz[f] = mup / c[f] - z[p, f] - z[p, f] / c[f] * dc[f]
            for k in range(4):
                if free[p, k]:
                    dl[k] = mup / s_lo[k] - nu_lo[p, k] - nu_lo[p, k] / s_lo[k] * x[k]
                    dh[k] = mup / s_hi[k] - nu_hi[p, k] + nu_hi[p, k] / s_hi[k] * x[k]
                else:
                    dl[k] = 0.0
                    dh[k] = 0.0
            alpha_dual = 1.0
            alpha_max = 1.0
            for f in range(4):
                if dz[f] < 0.0:
                    alpha_dual = min(alpha_dual, -kappa * z[p, f] / dz[f])
            for k in range(4):
                if dl[k] < 0.0:
                    alpha_dual = min(alpha_dual, -kappa * nu_lo[p, k] / dl[k])
                if dh[k] < 0.0:
                    alpha_dual = min(alpha_dual, -kappa * nu_hi[p, k] / dh[k])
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
                a_try = alpha_max * 0.5**j
                for k in range(4):
                    trial_tau[k] = tau[p, k] + (a_try * x[k] if free[p, k] else 0.0)
                t_try = tp + a_try * dt
                _min_distance_minus(rows[p], nz[p], trial_tau, t_try, trial_c)
                feasible = True
                for f in range(4):
                    if not trial_c[f] >= (1.0 - kappa) * c[f]:
                        feasible = False
                for k in range(4):
                    if free[p, k]:
                        trial_lo[k] = trial_tau[k] - lo[p, k]
                        trial_hi[k] = hi[p, k] - trial_tau[k]
                    else:
                        trial_lo[k] = 1.0
                        trial_hi[k] = 1.0
                merit = _barrier(t_try, trial_c, trial_lo, trial_hi, mup)
                if feasible and merit <= merit0 + armijo * a_try * slope:
                    alpha = a_try
                    break
            for k in range(4):
                if free[p, k]:
                    tau[p, k] += alpha * x[k]
            t[p] = tp + alpha * dt
            for f in range(4):
                z[p, f] += alpha_dual * dz[f]
            for k in range(4):
                nu_lo[p, k] += alpha_dual * dl[k]
                nu_hi[p, k] += alpha_dual * dh[k]
            iterations[p] += 1
            if alpha < 0.5 * alpha_max:
                damping = max(10.0 * damping, damp0)
            elif alpha >= 0.99 * alpha_max:
                damping = 0.1 * damping
            if not damping < max_damping:
                break


@njit
def _lu_solve_n(a, b, x, n):
    """``a x = b`` (n x n) by Gaussian elimination with partial pivoting; False if singular."""
    for k in range(n):
        p = k
        for i in range(k + 1, n):
            if abs(a[i, k]) > abs(a[p, k]):
                p = i
        if a[p, k] == 0.0:
            return False
        if p != k:
            for j in range(n):
                a[k, j], a[p, j] = a[p, j], a[k, j]
            b[k], b[p] = b[p], b[k]
        for i in range(k + 1, n):
            f = a[i, k] / a[k, k]
            for j in range(k, n):
                a[i, j] -= f * a[k, j]
            b[i] -= f * b[k]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= a[i, j] * x[j]
        x[i] = s / a[i, i]
    return True


@njit
def newton_all(rows, nz, btb, x, active, fixed, bound, steps):
    """``structure_newton``'s Newton steps on every problem's 9 x 9 system (x in place)."""
    d = np.empty(4)
    grad = np.empty((4, 4))
    v = np.empty((4, 4))
    inv = np.empty(4)
    hess = np.empty((4, 4))
    res = np.empty(9)
    jac = np.empty((9, 9))
    step = np.empty(9)
    for p in range(x.shape[0]):
        for _ in range(steps):
            tau = x[p, :4]
            _faces(rows[p], nz[p], tau, d, grad, v, inv)
            for i in range(4):
                for j in range(4):
                    hess[i, j] = 0.0
            for f in range(4):
                mu = x[p, 4 + f]
                w1 = mu * inv[f]
                w2 = mu * (d[f] if np.isfinite(d[f]) else 0.0) * inv[f] * inv[f]
                for i in range(4):
                    for j in range(4):
                        cross = w1 * (grad[f, i] * v[f, j] + grad[f, j] * v[f, i])
                        hess[i, j] -= cross + w2 * (btb[p, f, 4 * i + j] - v[f, i] * v[f, j])
            for i in range(9):
                for j in range(9):
                    jac[i, j] = 0.0
            for f in range(4):
                if active[p, f]:
                    res[f] = d[f] - x[p, 8]
                    for m in range(4):
                        jac[f, m] = grad[f, m]
                    jac[f, 8] = -1.0
                else:
                    res[f] = x[p, 4 + f]
                    jac[f, 4 + f] = 1.0
            total = -1.0
            for f in range(4):
                total += x[p, 4 + f]
                jac[8, 4 + f] = 1.0
            res[8] = total
            for m in range(4):
                if fixed[p, m]:
                    res[4 + m] = x[p, m] - bound[p, m]
                    jac[4 + m, m] = 1.0
                else:
                    s = 0.0
                    for f in range(4):
                        s += x[p, 4 + f] * grad[f, m]
                        jac[4 + m, 4 + f] = grad[f, m]
                    res[4 + m] = s
                    for k in range(4):
                        jac[4 + m, k] = hess[m, k]
            finite = True
            biggest = 0.0
            for i in range(9):
                finite = finite and np.isfinite(res[i])
                biggest = max(biggest, abs(res[i]))
                for j in range(9):
                    finite = finite and np.isfinite(jac[i, j])
            if not finite or biggest <= 1e-15:
                break
            a = jac.copy()
            b = res.copy()
            ok = _lu_solve_n(a, b, step, 9)
            err = 0.0
            jmax = 0.0
            smax = 0.0
            for i in range(9):
                r = -res[i]
                for j in range(9):
                    r += jac[i, j] * step[j]
                    jmax = max(jmax, abs(jac[i, j]))
                err = max(err, abs(r))
                smax = max(smax, abs(step[i]))
            if not ok or not err <= backward_tol * (jmax * smax + biggest):
                step[:] = np.linalg.pinv(jac, rcond=pinv_rcond) @ res
            for i in range(9):
                x[p, i] -= step[i]


backward_tol = 1e-10  # structure_newton.BACKWARD_TOL (numba freezes globals at compile time)
pinv_rcond = 1e-12  # structure_newton.PINV_RCOND
