# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True
# cython: initializedcheck=False
"""The frictional search's linear programmes compiled ahead of time (Cython, no GIL): the
structure certificate's programme (``multipliers``, the twin of ``certificate._multipliers``,
SciPy's HiGHS), the certificate box by box (``structure_bounds``, the twin of
``certificate._structure_bounds_below_numpy``) and the climb to a structure's local maximum
(``climb``, the twin of ``local._climb_numpy``); the NumPy functions stay the reference
(``tests/test_friction.py`` compares them).

Per box the programme finds the multipliers ``y`` (valid facets, ``y >= 0``, ``sum y = 1``)
that minimise ``a . y + sum_r half_r |(c^T y)_r|``: the revised simplex method on

    min  a . y + sum_r s_r
    s.t. +half_r (c^T y)_r - s_r + p_r = 0,   -half_r (c^T y)_r - s_r + q_r = 0,   sum y = 1

(``2k + 1`` rows, ``T + 3k`` columns, all variables ``>= 0``), started from the best single
facet (``y = e_j``: a basis that is feasible at once, no first phase) and pivoted by Bland's
rule (no cycling); each step solves the basis' own ``(2k + 1)``-square systems from the
programme's data, so no round-off is carried from step to step.  The programme is tiny
(``k <= 4`` contacts, ``T <= 56`` facets): one box at a time in plain loops beats a general
solver's set-up.  Any ``y`` it returns is feasible, and the certificate evaluates it again
in plain arithmetic: the programme's tolerances only decide how strong a certificate is,
never whether it holds.  Its duals are the displacement ``eta`` (``|eta_r| <= half_r``) that
maximises ``min_f a_f + c_f . eta``: the climb's step on the linearised facet distances.
"""

from libc.math cimport INFINITY, fabs, sqrt
from libc.stdlib cimport free, malloc

from formclosure.friction.kernels._hull cimport plane, scale_of

import numpy as np


cdef bint _solve(const double* a, double* x, Py_ssize_t n, bint transpose,
                 double* work) noexcept nogil:
    """``x <- A^-1 x`` (or ``A^-T x``) for the dense ``n x n`` matrix ``a`` (row-major), by
    Gaussian elimination with partial pivoting on a copy in ``work``; False when ``A`` is
    numerically singular (a pivot below 1e-12 of the largest entry)."""
    cdef Py_ssize_t i, j, col, best
    cdef double big = 0.0, factor, tmp
    for i in range(n):
        for j in range(n):
            work[i * n + j] = a[j * n + i] if transpose else a[i * n + j]
            big = max(big, fabs(work[i * n + j]))
    for col in range(n):
        best = col
        for i in range(col + 1, n):
            if fabs(work[i * n + col]) > fabs(work[best * n + col]):
                best = i
        if not fabs(work[best * n + col]) > 1e-12 * big:
            return False
        if best != col:
            for j in range(n):
                tmp = work[col * n + j]
                work[col * n + j] = work[best * n + j]
                work[best * n + j] = tmp
            tmp = x[col]
            x[col] = x[best]
            x[best] = tmp
        for i in range(col + 1, n):
            factor = work[i * n + col] / work[col * n + col]
            if factor != 0.0:
                for j in range(col, n):
                    work[i * n + j] -= factor * work[col * n + j]
                x[i] -= factor * x[col]
    for i in range(n - 1, -1, -1):
        tmp = x[i]
        for j in range(i + 1, n):
            tmp -= work[i * n + j] * x[j]
        x[i] = tmp / work[i * n + i]
    return True


cdef struct Space:
    # one programme's work space: the constraint matrix (rows x cols), the costs, the basis
    # matrix, the basic values, the duals, the entering column, the elimination's copy and
    # the basis (the current one and the last one solved)
    double* mat
    double* cost
    double* bmat
    double* xb
    double* dual
    double* step
    double* work
    Py_ssize_t* basis
    Py_ssize_t* best_basis


cdef bint _allocate(Space* sp, Py_ssize_t n_t, Py_ssize_t k) noexcept nogil:
    cdef Py_ssize_t rows = 2 * k + 1, cols = n_t + 3 * k
    sp.mat = <double*> malloc(rows * cols * sizeof(double))
    sp.cost = <double*> malloc(cols * sizeof(double))
    sp.bmat = <double*> malloc(rows * rows * sizeof(double))
    sp.xb = <double*> malloc(rows * sizeof(double))
    sp.dual = <double*> malloc(rows * sizeof(double))
    sp.step = <double*> malloc(rows * sizeof(double))
    sp.work = <double*> malloc(rows * rows * sizeof(double))
    sp.basis = <Py_ssize_t*> malloc(rows * sizeof(Py_ssize_t))
    sp.best_basis = <Py_ssize_t*> malloc(rows * sizeof(Py_ssize_t))
    return not (sp.mat == NULL or sp.cost == NULL or sp.bmat == NULL or sp.xb == NULL
                or sp.dual == NULL or sp.step == NULL or sp.work == NULL
                or sp.basis == NULL or sp.best_basis == NULL)


cdef void _release(Space* sp) noexcept nogil:
    free(sp.mat)
    free(sp.cost)
    free(sp.bmat)
    free(sp.xb)
    free(sp.dual)
    free(sp.step)
    free(sp.work)
    free(sp.basis)
    free(sp.best_basis)


cdef Py_ssize_t _programme(const double* a, const double* c, const double* half,
                           const unsigned char* valid, Py_ssize_t n_t, Py_ssize_t k,
                           Py_ssize_t max_pivots, Space* sp, double* y, double* eta,
                           double* value) noexcept nogil:
    """One box's programme (``a (T,)``, ``c (T, k)`` row-major, ``half (k,)``, ``valid
    (T,)``): its multipliers into ``y (T,)`` (sum 1), its value, and into ``eta (k,)`` (unless
    NULL) the displacement ``|eta_r| <= half_r`` that maximises ``min_f a_f + c_f . eta``
    (the duals: ``eta_r = half_r (pi_{r-} - pi_{r+})``).  Returns the pivots taken, -1 when
    no facet is valid (``y`` all 0)."""
    cdef Py_ssize_t rows = 2 * k + 1, cols = n_t + 3 * k
    cdef Py_ssize_t f, r, i, j, best_j = -1, enter, leave, steps = 0
    cdef double total, best = INFINITY, scale = 0.0, reduced, ratio, best_ratio, entry
    cdef bint solved = False
    cdef double* mat = sp.mat
    cdef double* cost = sp.cost
    cdef Py_ssize_t* basis = sp.basis
    for f in range(n_t):
        y[f] = 0.0
    if eta != NULL:
        for r in range(k):
            eta[r] = 0.0
    # the best single facet: y = e_j, a feasible basis
    for f in range(n_t):
        if not valid[f]:
            continue
        total = a[f]
        scale = max(scale, fabs(a[f]))
        for r in range(k):
            total += half[r] * fabs(c[f * k + r])
            scale = max(scale, half[r] * fabs(c[f * k + r]))
        if total < best:
            best = total
            best_j = f
    if best_j < 0:
        value[0] = INFINITY
        return -1
    scale = max(scale, 1.0e-300)
    # rows r+ (0..k-1), r- (k..2k-1), the sum (2k); columns y (0..T-1), s (T..T+k-1),
    # p (T+k..), q (T+2k..); everything over the scale
    for i in range(rows * cols):
        mat[i] = 0.0
    for j in range(cols):
        cost[j] = 0.0
    for f in range(n_t):
        if not valid[f]:
            continue
        for r in range(k):
            mat[r * cols + f] = half[r] * c[f * k + r] / scale
            mat[(k + r) * cols + f] = -half[r] * c[f * k + r] / scale
        mat[2 * k * cols + f] = 1.0
        cost[f] = a[f] / scale
    for r in range(k):
        mat[r * cols + n_t + r] = -1.0
        mat[(k + r) * cols + n_t + r] = -1.0
        mat[r * cols + n_t + k + r] = 1.0
        mat[(k + r) * cols + n_t + 2 * k + r] = 1.0
        cost[n_t + r] = 1.0
    # the starting basis: y_j, and per contact s_r with the slack of the side that is not
    # tight (p_r when (c_j)_r < 0, else q_r)
    basis[2 * k] = best_j
    for r in range(k):
        basis[r] = n_t + r
        basis[k + r] = n_t + 2 * k + r if c[best_j * k + r] >= 0.0 else n_t + k + r
    for i in range(rows):
        sp.best_basis[i] = basis[i]
    while steps <= max_pivots:
        # the basic values B x = e_sum and the duals B^T pi = c_B, from the programme's own
        # data at every step (no error carried over)
        for i in range(rows):
            for j in range(rows):
                sp.bmat[i * rows + j] = mat[i * cols + basis[j]]
            sp.xb[i] = 1.0 if i == 2 * k else 0.0
            sp.dual[i] = cost[basis[i]]
        if not _solve(sp.bmat, sp.xb, rows, False, sp.work):
            break
        if not _solve(sp.bmat, sp.dual, rows, True, sp.work):
            break
        for i in range(rows):
            sp.best_basis[i] = basis[i]
        solved = True
        if eta != NULL:  # (the last solved basis' duals: optimal when no column enters)
            for r in range(k):
                eta[r] = min(max(half[r] * (sp.dual[k + r] - sp.dual[r]), -half[r]), half[r])
        if steps == max_pivots:
            break
        enter = -1  # Bland: the first column whose reduced cost is negative
        for j in range(cols):
            if j < n_t and not valid[j]:
                continue
            reduced = cost[j]
            for i in range(rows):
                reduced -= sp.dual[i] * mat[i * cols + j]
            if reduced < -1e-12:
                enter = j
                break
        if enter < 0:
            break
        for i in range(rows):
            sp.step[i] = mat[i * cols + enter]
        if not _solve(sp.bmat, sp.step, rows, False, sp.work):
            break
        leave = -1
        best_ratio = INFINITY
        for i in range(rows):
            if sp.step[i] > 1e-9:
                ratio = max(sp.xb[i], 0.0) / sp.step[i]
                if ratio < best_ratio or (ratio == best_ratio and basis[i] < basis[leave]):
                    best_ratio = ratio
                    leave = i
        if leave < 0:  # (unbounded: cannot happen, the value is >= min a)
            break
        if basis[leave] == enter:  # (a column already basic: round-off)
            break
        basis[leave] = enter
        steps += 1
    # y of the last basis that was solved (feasible), normalised to sum 1
    total = 0.0
    if solved:
        for i in range(rows):
            for j in range(rows):
                sp.bmat[i * rows + j] = mat[i * cols + sp.best_basis[j]]
            sp.xb[i] = 1.0 if i == 2 * k else 0.0
        if _solve(sp.bmat, sp.xb, rows, False, sp.work):
            for i in range(rows):
                if sp.best_basis[i] < n_t and sp.xb[i] > 0.0:
                    y[sp.best_basis[i]] = sp.xb[i]
                    total += sp.xb[i]
    if total > 0.0:
        for f in range(n_t):
            y[f] /= total
    else:
        y[best_j] = 1.0
    # the value of the y returned, evaluated again
    total = 0.0
    for f in range(n_t):
        if y[f] != 0.0:
            total += a[f] * y[f]
    for r in range(k):
        entry = 0.0
        for f in range(n_t):
            entry += c[f * k + r] * y[f]
        total += half[r] * fabs(entry)
    value[0] = total
    return steps


def multipliers(const double[:, ::1] a, const double[:, :, ::1] c, const double[:, ::1] half,
                const unsigned char[:, ::1] valid, Py_ssize_t max_pivots=500):
    """``(y (B, T), value (B,), pivots (B,))``: per box the programme's multipliers (summing
    to 1 over valid facets; all 0 for a box without one), its value ``a . y + sum_r half_r
    |(c^T y)_r|`` and the pivots it took (``max_pivots`` reached, or a basis that lost its
    rank: the last feasible basis)."""
    cdef Py_ssize_t n_b = c.shape[0], n_t = c.shape[1], k = c.shape[2], b
    y_out = np.zeros((n_b, n_t))
    value_out = np.full(n_b, INFINITY)
    pivots_out = np.zeros(n_b, dtype=np.int64)
    cdef double[:, ::1] y = y_out
    cdef double[::1] value = value_out
    cdef long[::1] pivots = pivots_out
    cdef Space sp
    if n_b == 0 or n_t == 0:
        return y_out, value_out, pivots_out
    if not _allocate(&sp, n_t, k):
        _release(&sp)
        raise MemoryError("the certificate's linear programme")
    with nogil:
        for b in range(n_b):
            pivots[b] = _programme(&a[b, 0], &c[b, 0, 0], &half[b, 0], &valid[b, 0], n_t, k,
                                   max_pivots, &sp, &y[b, 0], NULL, &value[b])
    _release(&sp)
    return y_out, value_out, pivots_out


cdef extern from "cones.h" nogil:
    void cones_facet_distance(const double *points, double *distance, double *gradient,
                              double *normal_norm)


cdef double _facet_distances(const double[:, ::1] w0, const long[:, ::1] tri,
                             const double[::1] orient, const double* tau, Py_ssize_t k,
                             double* dist, double* grad, unsigned char* ok) noexcept nogil:
    """The distances ``dist (F,)`` from the origin to the planes of the facets ``tri``
    (oriented) and their gradients ``grad (F, k)`` along the torques (the derivation's
    ``cones_facet_distance``; the wrenches ``w0 (m, 3)`` at zero torque, point ``p`` moved by
    ``tau[p // 2]`` along the torque axis: the twin of ``local._distances``), ``ok`` where
    the plane is defined (three points not on one line); returns the least distance over
    those (``inf`` when none)."""
    cdef Py_ssize_t n_f = tri.shape[0], f, r, q, p
    cdef double scale = 0.0, least = INFINITY, d, norm
    cdef double points[9]
    cdef double gradient[3]
    for p in range(w0.shape[0]):
        scale = max(scale, fabs(w0[p, 0]), fabs(w0[p, 1]), fabs(w0[p, 2] + tau[p // 2]))
    for f in range(n_f):
        for q in range(3):
            p = tri[f, q]
            points[3 * q] = w0[p, 0]
            points[3 * q + 1] = w0[p, 1]
            points[3 * q + 2] = w0[p, 2] + tau[p // 2]
        cones_facet_distance(points, &d, gradient, &norm)
        for r in range(k):
            grad[f * k + r] = 0.0
        ok[f] = norm > 1e-13 * scale * scale
        if not ok[f]:
            dist[f] = INFINITY
            continue
        dist[f] = orient[f] * d
        least = min(least, dist[f])
        for q in range(3):  # (each point moves with its contact's torque)
            grad[f * k + tri[f, q] // 2] += orient[f] * gradient[q]
    return least


def climb(const double[:, ::1] w0, const long[:, ::1] tri, const double[::1] orient,
          const double[::1] lo, const double[::1] hi, const double[::1] start,
          Py_ssize_t iterations=100):
    """``(tau (k,), y (F,), steps)``: the facet structure ``tri`` (oriented) held fixed, a
    placement ``lo <= tau <= hi`` that maximises its least facet distance, by sequential
    linear programming in a trust region from ``start`` (each step the programme of the
    linearised distances on the region's box: ``_programme``), and the multipliers of its
    facets at the last step (sum 1; all 0 when no step was solved).  The twin of
    ``local._climb_numpy``."""
    cdef Py_ssize_t k = start.shape[0], n_f = tri.shape[0], r, f, it, steps = 0
    tau_out = np.clip(np.asarray(start, dtype=float), lo, hi)
    y_out = np.zeros(n_f)
    cdef double[::1] tau = tau_out
    cdef double[::1] y = y_out
    cdef double* rho = <double*> malloc(k * sizeof(double))
    cdef double* low = <double*> malloc(k * sizeof(double))
    cdef double* mid = <double*> malloc(k * sizeof(double))
    cdef double* width = <double*> malloc(k * sizeof(double))
    cdef double* eta = <double*> malloc(k * sizeof(double))
    cdef double* trial = <double*> malloc(k * sizeof(double))
    cdef double* dist = <double*> malloc(2 * n_f * sizeof(double))
    cdef double* grad = <double*> malloc(2 * n_f * k * sizeof(double))
    cdef double* lin = <double*> malloc(n_f * sizeof(double))
    cdef double* y_lp = <double*> malloc(n_f * sizeof(double))
    cdef unsigned char* ok = <unsigned char*> malloc(2 * n_f)
    cdef Space sp
    cdef bint fine = _allocate(&sp, n_f, k)
    cdef double q, q_new, value, predicted, up
    cdef bint small
    if not (fine and rho != NULL and low != NULL and mid != NULL and width != NULL
            and eta != NULL and trial != NULL and dist != NULL and grad != NULL
            and lin != NULL and y_lp != NULL and ok != NULL):
        fine = False
    if fine and n_f:
        with nogil:
            for r in range(k):
                rho[r] = 0.25 * (hi[r] - lo[r])
            q = _facet_distances(w0, tri, orient, &tau[0], k, dist, grad, ok)
            for it in range(iterations):
                if not q < INFINITY:
                    break
                for r in range(k):  # the region's box around tau, inside the bounds
                    low[r] = max(lo[r] - tau[r], -rho[r])
                    up = min(hi[r] - tau[r], rho[r])
                    mid[r] = 0.5 * (low[r] + up)
                    width[r] = 0.5 * (up - low[r])
                for f in range(n_f):
                    lin[f] = dist[f] if ok[f] else 0.0
                    for r in range(k):
                        lin[f] += grad[f * k + r] * mid[r]
                if _programme(lin, grad, width, ok, n_f, k, 500, &sp, y_lp, eta, &value) < 0:
                    break
                predicted = value - q
                if predicted <= 1e-14 * (1.0 + fabs(q)):  # (a local maximum: its multipliers)
                    for f in range(n_f):
                        y[f] = y_lp[f]
                    break
                for r in range(k):
                    trial[r] = min(max(tau[r] + mid[r] + eta[r], lo[r]), hi[r])
                q_new = _facet_distances(w0, tri, orient, trial, k, dist + n_f,
                                         grad + n_f * k, ok + n_f)
                if q_new < INFINITY and q_new - q >= 0.1 * predicted:
                    for r in range(k):
                        tau[r] = trial[r]
                    for f in range(n_f):
                        dist[f] = dist[n_f + f]
                        ok[f] = ok[n_f + f]
                        y[f] = y_lp[f]
                        for r in range(k):
                            grad[f * k + r] = grad[(n_f + f) * k + r]
                    if q_new - q >= 0.75 * predicted:
                        for r in range(k):
                            rho[r] = min(2.0 * rho[r], hi[r] - lo[r])
                    q = q_new
                    steps += 1
                else:
                    small = True
                    for r in range(k):
                        rho[r] *= 0.25
                        small = small and rho[r] < 1e-14 * (1.0 + hi[r] - lo[r])
                    if small:
                        break
    _release(&sp)
    free(rho); free(low); free(mid); free(width); free(eta); free(trial); free(dist)
    free(grad); free(lin); free(y_lp); free(ok)
    if not fine:
        raise MemoryError("the climb's linear programmes")
    return tau_out, y_out, steps


cdef extern from "cones.h" nogil:
    void cones_cone_wrenches(double angle, double torque, double distance, double friction,
                             double *plus, double *minus)


def structure_bounds(const double[:, ::1] angles, const double[:, ::1] distances,
                     const double[:, ::1] lo, const double[:, ::1] hi, double mu,
                     const double[::1] level, const double[:, ::1] anchor,
                     const double[:, ::1] weights, const long[:, ::1] triples,
                     double support_tol, double relative, bint programme=True):
    """``(B,)``: the boxes ``lo <= tau <= hi`` proven below ``level`` by the facet structure
    at their centres: the twin of ``certificate._structure_bounds_below_numpy`` (the same
    facets, over-estimators, candidate multipliers and programme; ``anchor (B, k)`` and
    ``weights (B, T)`` may have no rows: none given; ``programme=False``: the candidate
    multipliers only, as the tests ask)."""
    cdef Py_ssize_t n_b = angles.shape[0], k = angles.shape[1], m = 2 * k
    cdef Py_ssize_t n_t = triples.shape[0], b, t, q, r, c, i, j, l, p
    cdef bint use_anchor = anchor.shape[0] == n_b and n_b > 0
    cdef bint use_weights = weights.shape[0] == n_b and n_b > 0
    out_arr = np.zeros(n_b, dtype=bool)
    cdef unsigned char[::1] out = out_arr.view(np.uint8)
    cdef double* w = <double*> malloc(3 * m * sizeof(double))
    cdef double* centre = <double*> malloc(k * sizeof(double))
    cdef double* half = <double*> malloc(k * sizeof(double))
    cdef double* a_f = <double*> malloc(n_t * sizeof(double))
    cdef double* c_f = <double*> malloc(n_t * k * sizeof(double))
    cdef double* dn = <double*> malloc(k * 3 * sizeof(double))
    cdef double* y = <double*> malloc(n_t * sizeof(double))
    cdef unsigned char* valid = <unsigned char*> malloc(n_t)
    cdef Space sp
    cdef bint fine = _allocate(&sp, n_t, k)
    cdef double plus[3]
    cdef double minus[3]
    cdef double scale, cubed, tol, ax, ay, bx, by, nx, ny, nz, norm, offset
    cdef double orient, da, db, vx, vy, vz, d0, g, reach, ux, uy, uz, at
    cdef double g0, dg, dnu, total, value, combo
    cdef double ea[3]
    cdef double eb[3]
    cdef double nv[3]
    cdef bint below, above, any_valid, done, usable
    if not (fine and w != NULL and centre != NULL and half != NULL and a_f != NULL
            and c_f != NULL and dn != NULL and y != NULL and valid != NULL):
        fine = False
    if fine:
        with nogil:
            for b in range(n_b):
                for c in range(k):
                    centre[c] = 0.5 * (lo[b, c] + hi[b, c])
                    half[c] = 0.5 * (hi[b, c] - lo[b, c])
                    cones_cone_wrenches(angles[b, c], centre[c], distances[b, c], mu,
                                        plus, minus)
                    for p in range(3):
                        w[3 * (2 * c) + p] = plus[p]
                        w[3 * (2 * c + 1) + p] = minus[p]
                scale = scale_of(w, m)
                cubed = scale * scale * scale
                tol = relative * cubed
                any_valid = False
                done = False
                for t in range(n_t):
                    i, j, l = triples[t, 0], triples[t, 1], triples[t, 2]
                    plane(w, m, i, j, l, scale, support_tol, ea, eb, nv, &norm, &offset,
                          &below, &above)  # (neither for three points on one line)
                    ax, ay, bx, by = ea[0], ea[1], eb[0], eb[1]
                    nx, ny, nz = nv[0], nv[1], nv[2]
                    valid[t] = below or above
                    a_f[t] = INFINITY
                    for r in range(k):
                        c_f[t * k + r] = 0.0
                    if not valid[t]:
                        continue
                    orient = 1.0 if below else -1.0
                    nx, ny, nz = orient * nx, orient * ny, orient * nz
                    for r in range(k):  # dN / dtau_r (its z part 0)
                        da = (1.0 if j // 2 == r else 0.0) - (1.0 if i // 2 == r else 0.0)
                        db = (1.0 if l // 2 == r else 0.0) - (1.0 if i // 2 == r else 0.0)
                        dn[3 * r] = orient * (-da * by + db * ay)
                        dn[3 * r + 1] = orient * (da * bx - db * ax)
                        dn[3 * r + 2] = 0.0
                    # every other point stays behind the plane on the whole box
                    for q in range(m):
                        vx = w[3 * q] - w[3 * i]
                        vy = w[3 * q + 1] - w[3 * i + 1]
                        vz = w[3 * q + 2] - w[3 * i + 2]
                        d0 = nx * vx + ny * vy + nz * vz
                        reach = d0
                        for r in range(k):
                            g = dn[3 * r] * vx + dn[3 * r + 1] * vy + nz * (
                                (1.0 if q // 2 == r else 0.0) - (1.0 if i // 2 == r else 0.0))
                            reach += fabs(g) * half[r]
                        if not reach <= relative * cubed:
                            valid[t] = False
                            break
                    if not valid[t]:
                        continue
                    any_valid = True
                    # the unit normal at the anchor (N is affine in the torques)
                    ux, uy, uz = nx, ny, nz
                    if use_anchor:
                        for r in range(k):
                            at = min(max(anchor[b, r], lo[b, r]), hi[b, r]) - centre[r]
                            ux += dn[3 * r] * at
                            uy += dn[3 * r + 1] * at
                    at = sqrt(ux * ux + uy * uy + uz * uz)
                    if at > 0.0 and at < INFINITY:
                        ux, uy, uz = ux / at, uy / at, uz / at
                    else:
                        ux, uy, uz = 0.0, 0.0, 0.0
                    g0 = nx * w[3 * i] + ny * w[3 * i + 1] + nz * w[3 * i + 2]
                    a_f[t] = g0 - level[b] * norm
                    total = a_f[t]
                    for r in range(k):
                        dg = dn[3 * r] * w[3 * i] + dn[3 * r + 1] * w[3 * i + 1] + (
                            nz if i // 2 == r else 0.0)
                        dnu = dn[3 * r] * ux + dn[3 * r + 1] * uy
                        c_f[t * k + r] = dg - level[b] * dnu
                        total += fabs(c_f[t * k + r]) * half[r]
                    if total < -tol:  # one facet nearer everywhere
                        done = True
                if not done and use_weights:  # the candidate multipliers (a local maximum's)
                    done = _holds(a_f, c_f, half, valid, &weights[b, 0], n_t, k, tol)
                if not done and any_valid and programme:
                    _programme(a_f, c_f, half, valid, n_t, k, 500, &sp, y, NULL, &value)
                    done = _holds(a_f, c_f, half, valid, y, n_t, k, tol)
                out[b] = done
    _release(&sp)
    free(w); free(centre); free(half); free(a_f); free(c_f); free(dn); free(y); free(valid)
    if not fine:
        raise MemoryError("the structure certificate")
    return out_arr


cdef bint _holds(const double* a_f, const double* c_f, const double* half,
                 const unsigned char* valid, const double* y, Py_ssize_t n_t, Py_ssize_t k,
                 double tol) noexcept nogil:
    """The certificate of multipliers ``y``: only facets that stay facets, some weight, and
    ``sum y_f a_f + sum_r half_r |(c^T y)_r| < -tol`` in plain arithmetic."""
    cdef Py_ssize_t t, r
    cdef double total = 0.0, value = 0.0, combo
    for t in range(n_t):
        if y[t] > 0.0 and not valid[t]:
            return False
        total += y[t]
        if valid[t]:
            value += a_f[t] * y[t]
    if not total > 0.0:
        return False
    for r in range(k):
        combo = 0.0
        for t in range(n_t):
            combo += c_f[t * k + r] * y[t]
        value += fabs(combo) * half[r]
    return value < -tol
