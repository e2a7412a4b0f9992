# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True
# cython: initializedcheck=False
"""The structure certificate's linear programme compiled ahead of time (Cython, no GIL): the
twin of ``certificate._multipliers_highs`` (SciPy's HiGHS), which stays the reference
(``tests/test_friction.py`` compares their optima).

Per box: the multipliers ``y`` (valid facets, ``y >= 0``, ``sum y = 1``) that minimise
``a . y + sum_r half_r |(c^T y)_r|``: the revised simplex method on

    min  a . y + sum_r s_r
    s.t. +half_r (c^T y)_r - s_r + p_r = 0,   -half_r (c^T y)_r - s_r + q_r = 0,   sum y = 1

(``2k + 1`` rows, ``T + 3k`` columns, all variables ``>= 0``), started from the best single
facet (``y = e_j``: a basis that is feasible at once, no first phase) and pivoted by Bland's
rule (no cycling); each step solves the basis' own ``(2k + 1)``-square systems from the
programme's data, so no round-off is carried from step to step.  The programme is tiny
(``k <= 4`` contacts, ``T <= 56`` facets): one box at a time in plain loops beats a general
solver's set-up.  Any ``y`` it returns is feasible, and the certificate evaluates it again
in plain arithmetic: the programme's tolerances only decide how strong a certificate is,
never whether it holds.
"""

from libc.math cimport INFINITY, fabs
from libc.stdlib cimport free, malloc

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


def multipliers(const double[:, ::1] a, const double[:, :, ::1] c, const double[:, ::1] half,
                const unsigned char[:, ::1] valid, Py_ssize_t max_pivots=500):
    """``(y (B, T), value (B,), pivots (B,))``: per box the programme's multipliers (summing
    to 1 over valid facets; all 0 for a box without one), its value ``a . y + sum_r half_r
    |(c^T y)_r|`` and the pivots it took (``max_pivots`` reached, or a basis that lost its
    rank: the last feasible basis)."""
    cdef Py_ssize_t n_b = c.shape[0], n_t = c.shape[1], k = c.shape[2]
    cdef Py_ssize_t rows = 2 * k + 1, cols = n_t + 3 * k
    y_out = np.zeros((n_b, n_t))
    value_out = np.full(n_b, INFINITY)
    pivots_out = np.zeros(n_b, dtype=np.int64)
    cdef double[:, ::1] y = y_out
    cdef double[::1] value = value_out
    cdef long[::1] pivots = pivots_out
    # per box: the constraint matrix (rows x cols), the costs, the basis matrix, the basic
    # values, the duals, the entering column and the elimination's work space
    cdef double* mat = <double*> malloc(rows * cols * sizeof(double))
    cdef double* cost = <double*> malloc(cols * sizeof(double))
    cdef double* bmat = <double*> malloc(rows * rows * sizeof(double))
    cdef double* xb = <double*> malloc(rows * sizeof(double))
    cdef double* dual = <double*> malloc(rows * sizeof(double))
    cdef double* step = <double*> malloc(rows * sizeof(double))
    cdef double* work = <double*> malloc(rows * rows * sizeof(double))
    cdef Py_ssize_t* basis = <Py_ssize_t*> malloc(rows * sizeof(Py_ssize_t))
    cdef Py_ssize_t* best_basis = <Py_ssize_t*> malloc(rows * sizeof(Py_ssize_t))
    if (mat == NULL or cost == NULL or bmat == NULL or xb == NULL or dual == NULL
            or step == NULL or work == NULL or basis == NULL or best_basis == NULL):
        free(mat); free(cost); free(bmat); free(xb); free(dual); free(step); free(work)
        free(basis); free(best_basis)
        raise MemoryError("the certificate's linear programme")
    cdef Py_ssize_t b, f, r, i, j, best_j, enter, leave, steps
    cdef double total, best, scale, reduced, ratio, best_ratio, entry
    try:
        with nogil:
            for b in range(n_b):
                # the best single facet: y = e_j, a feasible basis
                best_j = -1
                best = INFINITY
                scale = 0.0
                for f in range(n_t):
                    if not valid[b, f]:
                        continue
                    total = a[b, f]
                    scale = max(scale, fabs(a[b, f]))
                    for r in range(k):
                        total += half[b, r] * fabs(c[b, f, r])
                        scale = max(scale, half[b, r] * fabs(c[b, f, r]))
                    if total < best:
                        best = total
                        best_j = f
                if best_j < 0:
                    continue
                scale = max(scale, 1.0e-300)
                # rows r+ (0..k-1), r- (k..2k-1), the sum (2k); columns y (0..T-1),
                # s (T..T+k-1), p (T+k..), q (T+2k..); everything over the scale
                for i in range(rows * cols):
                    mat[i] = 0.0
                for j in range(cols):
                    cost[j] = 0.0
                for f in range(n_t):
                    if not valid[b, f]:
                        continue
                    for r in range(k):
                        mat[r * cols + f] = half[b, r] * c[b, f, r] / scale
                        mat[(k + r) * cols + f] = -half[b, r] * c[b, f, r] / scale
                    mat[2 * k * cols + f] = 1.0
                    cost[f] = a[b, f] / scale
                for r in range(k):
                    mat[r * cols + n_t + r] = -1.0
                    mat[(k + r) * cols + n_t + r] = -1.0
                    mat[r * cols + n_t + k + r] = 1.0
                    mat[(k + r) * cols + n_t + 2 * k + r] = 1.0
                    cost[n_t + r] = 1.0
                # the starting basis: y_j, and per contact s_r with the slack of the side
                # that is not tight (p_r when (c_j)_r < 0, else q_r)
                basis[2 * k] = best_j
                for r in range(k):
                    basis[r] = n_t + r
                    basis[k + r] = n_t + 2 * k + r if c[b, best_j, r] >= 0.0 else n_t + k + r
                for i in range(rows):
                    best_basis[i] = basis[i]
                steps = 0
                while steps < max_pivots:
                    # the basic values B x = e_sum and the duals B^T pi = c_B, from the
                    # programme's own data at every step (no error carried over)
                    for i in range(rows):
                        for j in range(rows):
                            bmat[i * rows + j] = mat[i * cols + basis[j]]
                        xb[i] = 1.0 if i == 2 * k else 0.0
                        dual[i] = cost[basis[i]]
                    if not _solve(bmat, xb, rows, False, work):
                        break
                    if not _solve(bmat, dual, rows, True, work):
                        break
                    for i in range(rows):
                        best_basis[i] = basis[i]
                    enter = -1  # Bland: the first column whose reduced cost is negative
                    for j in range(cols):
                        if j < n_t and not valid[b, j]:
                            continue
                        reduced = cost[j]
                        for i in range(rows):
                            reduced -= dual[i] * mat[i * cols + j]
                        if reduced < -1e-12:
                            enter = j
                            break
                    if enter < 0:
                        break
                    for i in range(rows):
                        step[i] = mat[i * cols + enter]
                    if not _solve(bmat, step, rows, False, work):
                        break
                    leave = -1
                    best_ratio = INFINITY
                    for i in range(rows):
                        if step[i] > 1e-9:
                            ratio = max(xb[i], 0.0) / step[i]
                            if ratio < best_ratio or (
                                ratio == best_ratio and basis[i] < basis[leave]
                            ):
                                best_ratio = ratio
                                leave = i
                    if leave < 0:  # (unbounded: cannot happen, the value is >= min a)
                        break
                    if basis[leave] == enter:  # (a column already basic: round-off)
                        break
                    basis[leave] = enter
                    steps += 1
                pivots[b] = steps
                # y of the last basis that was solved (feasible), normalised to sum 1
                for i in range(rows):
                    for j in range(rows):
                        bmat[i * rows + j] = mat[i * cols + best_basis[j]]
                    xb[i] = 1.0 if i == 2 * k else 0.0
                if not _solve(bmat, xb, rows, False, work):
                    y[b, best_j] = 1.0
                else:
                    total = 0.0
                    for i in range(rows):
                        if best_basis[i] < n_t and xb[i] > 0.0:
                            y[b, best_basis[i]] = xb[i]
                            total += xb[i]
                    if total > 0.0:
                        for f in range(n_t):
                            y[b, f] /= total
                    else:
                        y[b, best_j] = 1.0
                # the value of the y returned, evaluated again
                total = 0.0
                for f in range(n_t):
                    if y[b, f] != 0.0:
                        total += a[b, f] * y[b, f]
                for r in range(k):
                    entry = 0.0
                    for f in range(n_t):
                        entry += c[b, f, r] * y[b, f]
                    total += half[b, r] * fabs(entry)
                value[b] = total
    finally:
        free(mat); free(cost); free(bmat); free(xb); free(dual); free(step); free(work)
        free(basis); free(best_basis)
    return y_out, value_out, pivots_out
