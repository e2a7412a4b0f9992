# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True
# cython: initializedcheck=False
"""The search's bounds compiled ahead of time (Cython, no GIL): ``bounds.hull_bound``,
``GroupBound.bound``, the cover test ``GroupBound.excluded``, the level test, the expansion
of small nodes into their edge sets and the band search's listing, one item at a time.

Same quantities, tolerances and pattern search as the NumPy functions, which stay the reference
(``tests/test_search.py``, ``tests/test_bands.py`` and ``tests/test_level_test.py`` compare
them).  The face planes are those of ``face_plane`` (the plane through three wrench points:
normal (w_j - w_i) x (w_k - w_i), offset n . w_i).
"""

from libc.math cimport INFINITY, M_PI, fabs, sqrt
from libc.stdint cimport int64_t, uint64_t
from libc.stdlib cimport free, malloc

import numpy as np

from formclosure.edge.kernels._front cimport _face_planes, _sorted_angles, q_f
from formclosure.model.wrench import FACES
from formclosure.search.constants import (
    COVER_EDGES as _COVER_EDGES,
    COVER_STEPS as _COVER_STEPS,
    NEIGHBOURS as _NEIGHBOURS,
    REFINE_EDGES as _REFINE_EDGES,
    REFINE_REPEATS as _REFINE_REPEATS,
    REFINE_STEPS as _REFINE_STEPS,
    SIDE_TOL as _SIDE_TOL,
)
from formclosure.search.level_test import (
    PAIRS as _PAIRS,
    ROUND_TOL as _ROUND_TOL,
    TIGHTEN_GAP as _TIGHTEN_GAP,
    TIGHTEN_STEPS as _TIGHTEN_STEPS,
)

# the references' constants, copied once (the C arrays hold at most what the reference has)
cdef int FACES_C[4][3]
cdef int PAIRS_C[6][2]
cdef double NEIGHBOURS_C[8][2]
cdef double STEPS_C[16]
cdef int N_STEPS = len(_REFINE_STEPS)
cdef int COVER_EDGES = _COVER_EDGES
cdef int COVER_STEPS = _COVER_STEPS
cdef int REFINE_EDGES = _REFINE_EDGES
cdef int REFINE_REPEATS = _REFINE_REPEATS
cdef double SIDE_TOL = _SIDE_TOL
cdef double ROUND_TOL = _ROUND_TOL
cdef double TIGHTEN_GAP = _TIGHTEN_GAP
cdef int TIGHTEN_STEPS = _TIGHTEN_STEPS
cdef double REACH = _REFINE_REPEATS * sqrt(2.0)  # how far (a chord, per unit step) one size moves
cdef double KEEP_TOL = 1e-9  # relative slack of that cut for rounding
MAX_REFINE_EDGES = 64


def _load_constants():
    assert N_STEPS <= 16 and REFINE_EDGES <= MAX_REFINE_EDGES and len(_NEIGHBOURS) == 8
    for f in range(4):
        for r in range(3):
            FACES_C[f][r] = int(FACES[f, r])
    for p in range(6):
        for r in range(2):
            PAIRS_C[p][r] = int(_PAIRS[p, r])
    for k in range(8):
        for r in range(2):
            NEIGHBOURS_C[k][r] = float(_NEIGHBOURS[k, r])
    for k in range(N_STEPS):
        STEPS_C[k] = float(_REFINE_STEPS[k])


_load_constants()


cdef inline double _upper_bound(const double *a4) noexcept nogil:
    """Q_f (eq. 6) of four angles: cos(g / 2) for the largest gap g, 0 unless g < pi."""
    cdef double w[4]
    cdef double g = _sorted_angles(a4, w)
    return q_f(g) if g < M_PI else 0.0


cdef double _hull_side(
    const double *cx, const double *cy, const double *tz, bint upper, double side_tol,
    double level,
) noexcept nogil:
    """Least distance from the origin to the upper (lower) hull facets of four points, or a
    distance at most ``level`` as soon as a facet shows that the least one is."""
    cdef double best = INFINITY, biggest = 0.0
    cdef double ux, uy, uz, vx, vy, vz, nx, ny, nz, det, side, size, up, dist, norm
    cdef int m, f, i, j, k
    for m in range(4):
        biggest = max(biggest, fabs(cx[m]), fabs(cy[m]), fabs(tz[m]))
    for f in range(4):
        i, j, k = FACES_C[f][0], FACES_C[f][1], FACES_C[f][2]
        ux, uy, uz = cx[j] - cx[i], cy[j] - cy[i], tz[j] - tz[i]
        vx, vy, vz = cx[k] - cx[i], cy[k] - cy[i], tz[k] - tz[i]
        nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
        det = nx * cx[i] + ny * cy[i] + nz * tz[i]
        side = nx * cx[f] + ny * cy[f] + nz * tz[f] - det
        size = (fabs(nx) + fabs(ny) + fabs(nz)) * (1.0 + biggest)
        if fabs(nz) <= side_tol * size:
            continue
        up = 1.0 if nz > 0 else -1.0
        if upper:
            if not up * side <= side_tol * size:
                continue
            dist = up * det
        else:
            if not up * side >= -side_tol * size:
                continue
            dist = -up * det
        norm = sqrt(nx * nx + ny * ny + nz * nz)
        best = min(best, dist / norm if norm > 0 else dist)
        if best <= level:
            break
    return best


cdef void _hull_bounds_above(
    const double[::1] angles, const double[:, :, ::1] points, const int64_t[:, ::1] sets,
    double level, double[::1] out,
) noexcept nogil:
    """``hull_bounds`` where r(H) exceeds ``level``; elsewhere only some bound at most
    ``level`` (Q_f, then the top facets, then the bottom ones, each skipped once the least so
    far is at most ``level``: most sets of a search end there)."""
    cdef double cx[4]
    cdef double cy[4]
    cdef double a4[4]
    cdef double t_lo[4]
    cdef double t_hi[4]
    cdef double q
    cdef Py_ssize_t s, e
    cdef int m
    for s in range(sets.shape[0]):
        for m in range(4):
            e = sets[s, m]
            a4[m] = angles[e]
            cx[m] = points[e, 0, 0]
            cy[m] = points[e, 0, 1]
            t_lo[m] = points[e, 0, 2]
            t_hi[m] = points[e, 1, 2]
        q = _upper_bound(a4)
        if q > level:
            q = min(q, _hull_side(cx, cy, t_hi, True, SIDE_TOL, level))
            if q > level:
                q = min(q, _hull_side(cx, cy, t_lo, False, SIDE_TOL, level))
        out[s] = max(q, 0.0)


def hull_bounds(angles, points, sets, out):
    """``bounds.hull_bound`` of ``sets (M, 4)`` (edge indices) into ``out``; ``points (E, 2, 3)``
    are both ends ``(cos a, sin a, tau)`` of every edge's wrench segment (``GroupBound``)."""
    cdef const double[::1] a = angles
    cdef const double[:, :, ::1] p = points
    cdef const int64_t[:, ::1] s = sets
    cdef double[::1] o = out
    with nogil:
        _hull_bounds_above(a, p, s, -INFINITY, o)


cdef inline void _level_value(
    const double *c, const double *d, const double *mu, const double *lo, const double *hi,
    double *value, double *tol,
) noexcept nogil:
    """``max over the box of sum_l mu_l f_l`` and its rounding margin (``level_test``)."""
    cdef double top = 0.0, size = 0.0, scale = 0.0, coef, offset = 0.0
    cdef int m, f
    for m in range(4):
        coef = 0.0
        for f in range(4):
            coef += mu[f] * c[4 * f + m]
        top += max(coef * lo[m], coef * hi[m])
        size += fabs(coef)
        scale = max(scale, fabs(lo[m]), fabs(hi[m]))
    for f in range(4):
        offset += mu[f] * d[f]
    value[0] = top + offset
    tol[0] = ROUND_TOL * (1.0 + size * scale + fabs(offset))


cdef bint _below_level(
    const double *a4, const double *lo, const double *hi, double level
) noexcept nogil:
    """``level_test.below_level`` of one set."""
    cdef double planes[52]
    _face_planes(a4, planes, planes + 16, planes + 48)
    return _below_level_planes(planes, lo, hi, level)


cdef bint _below_level_planes(
    const double *planes, const double *lo, const double *hi, double level
) noexcept nogil:
    """``_below_level`` from the set's face planes (``_face_planes``: 16 det rows, 32
    normal rows, 4 normal z), which do not depend on the level."""
    cdef const double *det_rows = planes
    cdef const double *normal_rows = planes + 16
    cdef const double *normal_z = planes + 48
    cdef double c[16]
    cdef double d[4]
    cdef double mu[4]
    cdef double signs[2]
    cdef double sign, n0, n1, centre, nz, norm, inv, value, tol, den, lam
    cdef bint proven
    cdef int si, f, m, g, p, fa, fb
    signs[0], signs[1] = 1.0, -1.0
    for si in range(2):
        sign = signs[si]
        for f in range(4):
            n0 = 0.0
            n1 = 0.0
            for m in range(4):
                centre = 0.5 * (lo[m] + hi[m])
                n0 += normal_rows[8 * f + m] * centre
                n1 += normal_rows[8 * f + 4 + m] * centre
            nz = normal_z[f]
            norm = sqrt(n0 * n0 + n1 * n1 + nz * nz)
            inv = 1.0 / norm if norm > 0.0 else 0.0
            for m in range(4):
                c[4 * f + m] = sign * det_rows[4 * f + m] - level * inv * (
                    n0 * normal_rows[8 * f + m] + n1 * normal_rows[8 * f + 4 + m]
                )
            d[f] = -level * inv * nz * nz
        proven = False
        for f in range(4):  # one face alone
            for g in range(4):
                mu[g] = 1.0 if g == f else 0.0
            _level_value(c, d, mu, lo, hi, &value, &tol)
            if value < -tol:
                proven = True
                break
        for p in range(6):  # the breaks on each pair of faces
            if proven:
                break
            fa, fb = PAIRS_C[p][0], PAIRS_C[p][1]
            for m in range(4):
                den = c[4 * fa + m] - c[4 * fb + m]
                if den == 0.0:
                    continue
                lam = -c[4 * fb + m] / den
                if not (lam > 0.0 and lam < 1.0):
                    continue
                for g in range(4):
                    mu[g] = 0.0
                mu[fa] = lam
                mu[fb] = 1.0 - lam
                _level_value(c, d, mu, lo, hi, &value, &tol)
                if value < -tol:
                    proven = True
                    break
        if not proven:
            return False
    return True


def below_level_all(angles, lo, hi, level, out):
    """``level_test.below_level`` of ``(S, 4)`` sets at levels ``(S,)`` into ``out``."""
    cdef const double[:, ::1] a = np.ascontiguousarray(angles, dtype=float)
    cdef const double[:, ::1] l = np.ascontiguousarray(lo, dtype=float)
    cdef const double[:, ::1] h = np.ascontiguousarray(hi, dtype=float)
    cdef const double[::1] q = np.ascontiguousarray(level, dtype=float)
    cdef unsigned char[::1] o = out.view(np.uint8)
    cdef Py_ssize_t s
    with nogil:
        for s in range(a.shape[0]):
            o[s] = _below_level(&a[s, 0], &l[s, 0], &h[s, 0], q[s])


cdef void _hull_level_bounds(
    const double[::1] angles, const double[:, :, ::1] points, const int64_t[:, ::1] sets,
    double level, double[::1] out,
) noexcept nogil:
    cdef double a4[4]
    cdef double t_lo[4]
    cdef double t_hi[4]
    cdef double planes[52]
    cdef double bound, mid
    cdef Py_ssize_t s, e
    cdef int m, it
    _hull_bounds_above(angles, points, sets, level, out)
    for s in range(sets.shape[0]):
        if not out[s] > level:
            continue
        for m in range(4):
            e = sets[s, m]
            a4[m], t_lo[m], t_hi[m] = angles[e], points[e, 0, 2], points[e, 1, 2]
        _face_planes(a4, planes, planes + 16, planes + 48)
        if _below_level_planes(planes, t_lo, t_hi, level):
            out[s] = level
            continue
        bound = out[s]
        for it in range(TIGHTEN_STEPS):  # halve the gap to the level while the test proves it
            if not bound - level > TIGHTEN_GAP * bound:
                break
            mid = 0.5 * (bound + level)
            if not _below_level_planes(planes, t_lo, t_hi, mid):
                break
            bound = mid
        out[s] = bound


def hull_level_bounds(angles, points, sets, double level, out):
    """``hull_bounds``, and ``level`` where r(H) exceeds it but the set is proven below it;
    a set above ``level`` with a loose r(H) gets the least level the test proves
    (``level_test.tightened``); a set whose r(H) is at most ``level`` gets some bound at most
    ``level`` (``hull_bounds_above``)."""
    cdef const double[::1] a = angles
    cdef const double[:, :, ::1] p = points
    cdef const int64_t[:, ::1] s = sets
    cdef double[::1] o = out
    with nogil:
        _hull_level_bounds(a, p, s, level, o)


cdef extern from *:
    """
    #if defined(__SSE2__)
    #include <emmintrin.h>
    #endif
    /* row[k] = ce u0[k] + se u1[k] + max(he u2[k], le u2[k]) for k < count, two at a time:
       the reference's operations in its order (a NaN product is taken, as np.maximum does) */
    static inline void fc_support_row(
        double ce, double se, double le, double he, const double *u0, const double *u1,
        const double *u2, Py_ssize_t count, double *row
    ) {
        Py_ssize_t k = 0;
        double top, bottom, x;
    #if defined(__SSE2__)
        __m128d c = _mm_set1_pd(ce), s = _mm_set1_pd(se), l = _mm_set1_pd(le);
        __m128d h = _mm_set1_pd(he);
        for (; k + 2 <= count; k += 2) {
            __m128d w = _mm_loadu_pd(u2 + k);
            __m128d up = _mm_mul_pd(h, w), down = _mm_mul_pd(l, w);
            __m128d v = _mm_mul_pd(c, _mm_loadu_pd(u0 + k));
            v = _mm_add_pd(v, _mm_mul_pd(s, _mm_loadu_pd(u1 + k)));
            __m128d pick = _mm_or_pd(_mm_cmpgt_pd(up, down), _mm_cmpunord_pd(up, up));
            v = _mm_add_pd(v, _mm_or_pd(_mm_and_pd(pick, up), _mm_andnot_pd(pick, down)));
            _mm_storeu_pd(row + k, v);
        }
    #endif
        for (; k < count; k++) {
            top = he * u2[k];
            bottom = le * u2[k];
            x = ce * u0[k];
            x += se * u1[k];
            x += (top > bottom || top != top) ? top : bottom;
            row[k] = x;
        }
    }
    """
    void fc_support_row(
        double ce, double se, double le, double he, const double *u0, const double *u1,
        const double *u2, Py_ssize_t count, double *row
    ) nogil


cdef void _support_rows(
    const double *c, const double *sn, const double *l, const double *h, const double *u0,
    const double *u1, const double *u2, Py_ssize_t n, Py_ssize_t k_dir, double *t,
) noexcept nogil:
    """Level 0 of ``support_table``: ``t[e, k]`` for ``n`` edges and ``k_dir`` directions,
    in the reference's order of operations."""
    cdef Py_ssize_t e
    for e in range(n):
        fc_support_row(c[e], sn[e], l[e], h[e], u0, u1, u2, k_dir, t + e * k_dir)


def support_table(cos_a, sin_a, lo, hi, u, table):
    """``GroupBound``'s sparse table of range maxima (``table (L, E, K)``, zeros beyond each
    level's valid starts) in place: the same operations in the same order, one pass a level."""
    cdef const double[::1] c = np.ascontiguousarray(cos_a, dtype=float)
    cdef const double[::1] sn = np.ascontiguousarray(sin_a, dtype=float)
    cdef const double[::1] l = np.ascontiguousarray(lo, dtype=float)
    cdef const double[::1] h = np.ascontiguousarray(hi, dtype=float)
    cdef const double[:, ::1] cols = np.ascontiguousarray(np.asarray(u, dtype=float).T)
    cdef double[:, :, ::1] t = table
    cdef Py_ssize_t n = c.shape[0], k_dir = cols.shape[1], e, k, level, width
    cdef double av, bv
    if n == 0 or k_dir == 0:
        return
    with nogil:
        _support_rows(
            &c[0], &sn[0], &l[0], &h[0], &cols[0, 0], &cols[1, 0], &cols[2, 0], n, k_dir,
            &t[0, 0, 0],
        )
        width = 1
        for level in range(1, t.shape[0]):
            for e in range(n - 2 * width + 1):
                for k in range(k_dir):
                    av, bv = t[level - 1, e, k], t[level - 1, e + width, k]
                    t[level, e, k] = av if av > bv or av != av else bv
            width *= 2


cdef inline double _segment_support(
    const double *segments, int q, double u0, double u1, double u2
) noexcept nogil:
    """Support in ``u`` of segment ``q`` (a row ``(cos a, sin a, tau_min, tau_max)``): its end
    at tau_max when u2 >= 0, else the one at tau_min."""
    return (
        u0 * segments[4 * q] + u1 * segments[4 * q + 1]
        + u2 * segments[4 * q + (3 if u2 >= 0.0 else 2)]
    )


cdef inline double _node_support(
    const double *segments, const int64_t *kept, int count, double u0, double u1, double u2
) noexcept nogil:
    """Support in ``u`` of the node's segments ``segments[kept[:count]]`` (``kept`` NULL: the
    first ``count``)."""
    cdef double h = -INFINITY
    cdef int i
    for i in range(count):
        h = max(h, _segment_support(segments, i if kept == NULL else <int>kept[i], u0, u1, u2))
    return h


cdef int _keep_near(
    const double *segments, int count, int64_t *kept, double u0, double u1, double u2,
    double radius,
) noexcept nogil:
    """The segments whose support in ``u`` is within ``radius`` of the largest (into
    ``kept``; returns how many)."""
    cdef double h = _node_support(segments, NULL, count, u0, u1, u2)
    cdef int n = 0, q
    for q in range(count):
        if _segment_support(segments, q, u0, u1, u2) >= h - radius:
            kept[n] = q
            n += 1
    return n


cdef inline bint _same_range(const int64_t *r, int slot) noexcept nogil:
    """Slot ``slot`` of the node ``r (4, 2)`` repeats the previous slot's range."""
    return slot > 0 and r[2 * slot] == r[2 * slot - 2] and r[2 * slot + 1] == r[2 * slot - 1]


cdef void group_bound_one(
    const double[:, :, ::1] table, const double[:, ::1] directions,
    const double[:, :, ::1] points, const int64_t *r, const double *parent, double prune,
    double *out, double *out_dir,
) noexcept nogil:
    """``GroupBound.bound`` of one node ``r (4, 2)`` (see :func:`group_bounds`)."""
    cdef double segments[4 * 64]
    cdef int64_t kept[64]
    cdef Py_ssize_t n_dir = directions.shape[0], k, e
    cdef int count = 0, slot, lv, arg = 0, n_kept, rep, si
    cdef Py_ssize_t length, start_a, start_b
    cdef double t2 = 0.0, h0 = INFINITY, best, x, xa, xb, u0, u1, u2, size, step, radius
    cdef double r0, r1, r2, a0, a1, a2, b0, b1, b2, inv, h_best, w0, w1, w2, c1, c2
    cdef double v0, v1, v2, h, lo2, hi2
    cdef bint small
    cdef double *support = <double *>malloc(n_dir * sizeof(double))
    # the node's edges (equal ranges once)
    for slot in range(4):
        if _same_range(r, slot):
            continue
        for e in range(r[2 * slot], r[2 * slot + 1]):
            if count < REFINE_EDGES:
                segments[4 * count] = points[e, 0, 0]
                segments[4 * count + 1] = points[e, 0, 1]
                segments[4 * count + 2] = points[e, 0, 2]
                segments[4 * count + 3] = points[e, 1, 2]
                lo2, hi2 = points[e, 0, 2] * points[e, 0, 2], points[e, 1, 2] * points[e, 1, 2]
                t2 = max(t2, lo2, hi2)
            count += 1
    small = count <= REFINE_EDGES
    if small:
        h0 = _node_support(segments, NULL, count, parent[0], parent[1], parent[2])
        if h0 <= prune:
            out[0] = max(h0, 0.0)
            out_dir[0], out_dir[1], out_dir[2] = parent[0], parent[1], parent[2]
            free(support)
            return
    # the grid: support in every direction, a maximum of two table rows per range
    for k in range(n_dir):
        support[k] = -INFINITY
    for slot in range(4):
        if _same_range(r, slot):
            continue
        length = r[2 * slot + 1] - r[2 * slot]
        lv = 0
        while (2 << lv) <= length:
            lv += 1
        start_a, start_b = r[2 * slot], r[2 * slot + 1] - (1 << lv)
        for k in range(n_dir):
            xa, xb = table[lv, start_a, k], table[lv, start_b, k]
            x = xa if xa > xb else xb
            support[k] = x if x > support[k] else support[k]
    best = INFINITY
    for k in range(n_dir):
        if support[k] < best:
            best = support[k]
            arg = k
            if best <= prune:  # the node is excluded: its exact bound does not matter
                break
    free(support)
    u0, u1, u2 = directions[arg, 0], directions[arg, 1], directions[arg, 2]
    if small:
        if h0 < best:
            best = h0
            u0, u1, u2 = parent[0], parent[1], parent[2]
    if small and best > prune:
        size = sqrt(1.0 + t2)  # the largest |w| of the node's wrench points
        for si in range(N_STEPS):
            step = STEPS_C[si]
            # the directions tried at this step size are within REACH * step of u (each move
            # is at most sqrt(2) step): a segment whose support at u is more than twice that
            # (times |w|) below the largest is not the largest at any of them
            radius = (2.0 * REACH * step + KEEP_TOL) * size
            n_kept = _keep_near(segments, count, kept, u0, u1, u2, radius)
            for rep in range(REFINE_REPEATS):
                # a tangent basis (t1, t2) at u: t1 = u x r / |u x r|, t2 = u x t1
                if fabs(u0) < 0.9:
                    r0, r1, r2 = 1.0, 0.0, 0.0
                else:
                    r0, r1, r2 = 0.0, 1.0, 0.0
                a0, a1, a2 = u1 * r2 - u2 * r1, u2 * r0 - u0 * r2, u0 * r1 - u1 * r0
                inv = 1.0 / sqrt(a0 * a0 + a1 * a1 + a2 * a2)
                a0, a1, a2 = a0 * inv, a1 * inv, a2 * inv
                b0, b1, b2 = u1 * a2 - u2 * a1, u2 * a0 - u0 * a2, u0 * a1 - u1 * a0
                h_best = INFINITY
                w0, w1, w2 = u0, u1, u2
                for k in range(8):
                    c1, c2 = step * NEIGHBOURS_C[k][0], step * NEIGHBOURS_C[k][1]
                    v0 = u0 + c1 * a0 + c2 * b0
                    v1 = u1 + c1 * a1 + c2 * b1
                    v2 = u2 + c1 * a2 + c2 * b2
                    inv = 1.0 / sqrt(v0 * v0 + v1 * v1 + v2 * v2)
                    v0, v1, v2 = v0 * inv, v1 * inv, v2 * inv
                    h = _node_support(segments, kept, n_kept, v0, v1, v2)
                    if h < h_best:
                        h_best = h
                        w0, w1, w2 = v0, v1, v2
                if h_best < best:
                    best = h_best
                    u0, u1, u2 = w0, w1, w2
                if best <= prune:
                    break
            if best <= prune:
                break
    out[0] = max(best, 0.0)
    out_dir[0], out_dir[1], out_dir[2] = u0, u1, u2


def group_bounds(table, lengths, directions, points, ranges, parent, out, out_dir, double prune):
    """``GroupBound.bound`` of nodes ``ranges (N, 4, 2)`` into ``out`` (and the direction that
    gave it into ``out_dir``).

    ``table (L, E, K)`` is the sparse table of range maxima (level l valid for the first
    ``lengths[l]`` starts), ``points (E, 2, 3)`` both ends of every wrench segment, ``parent
    (N, 3)`` the direction of each node's parent bound.  A node whose bound is already at most
    ``prune`` (at the parent's direction, or on the grid) is not refined further.

    The pattern search of a step size only looks at the segments that can give the support
    anywhere it goes in that step (``_keep_near``): the same value, in fewer products.
    """
    cdef const double[:, :, ::1] t = table
    cdef const double[:, ::1] d = directions
    cdef const double[:, :, ::1] p = points
    cdef const int64_t[:, :, ::1] r = np.ascontiguousarray(ranges, dtype=np.int64)
    cdef const double[:, ::1] par = np.ascontiguousarray(parent, dtype=float)
    cdef double[::1] o = out
    cdef double[:, ::1] od = out_dir
    cdef Py_ssize_t i
    with nogil:
        for i in range(r.shape[0]):
            group_bound_one(t, d, p, &r[i, 0, 0], &par[i, 0], prune, &o[i], &od[i, 0])


cdef inline double _set_support(
    const double[:, :, ::1] points, int64_t i0, int64_t i1, int64_t i2, int64_t i3,
    const double *u,
) noexcept nogil:
    cdef double h = -INFINITY
    cdef int64_t es[4]
    cdef int j, end
    cdef int64_t e
    es[0], es[1], es[2], es[3] = i0, i1, i2, i3
    for j in range(4):
        e = es[j]
        for end in range(2):
            h = max(h, u[0] * points[e, end, 0] + u[1] * points[e, end, 1] + u[2] * points[e, end, 2])
    return h


cdef Py_ssize_t expand_one(
    const int64_t *r, int64_t[:, ::1] out, Py_ssize_t n, const double[:, :, ::1] points,
    const double *u, double prune,
) noexcept nogil:
    """The valid sets of one node ``r (4, 2)`` whose support in ``u`` exceeds ``prune``,
    appended to ``out`` from row ``n``; returns the new count."""
    cdef bint same1 = r[2] == r[0] and r[3] == r[1]
    cdef bint same2 = r[4] == r[2] and r[5] == r[3]
    cdef bint same3 = r[6] == r[4] and r[7] == r[5]
    cdef int64_t i0, i1, i2, i3
    cdef int distinct
    for i0 in range(r[0], r[1]):
        for i1 in range(i0 if same1 else r[2], r[3]):
            for i2 in range(i1 if same2 else r[4], r[5]):
                for i3 in range(i2 if same3 else r[6], r[7]):
                    distinct = 1 + (i1 != i0) + (i2 != i1) + (i3 != i2)
                    if distinct >= 3 and _set_support(points, i0, i1, i2, i3, u) > prune:
                        out[n, 0], out[n, 1], out[n, 2], out[n, 3] = i0, i1, i2, i3
                        n += 1
    return n


def expand(ranges, out, points, parent, double prune):
    """The valid sets (at least three distinct edges) of nodes ``ranges (N, 4, 2)`` whose
    support in their node's direction ``parent (N, 3)`` exceeds ``prune`` (the others are
    bounded below it already).

    Writes rows of ``out (capacity, 4)`` and returns how many; indices non-decreasing within
    equal ranges, as ``search._expand``.
    """
    cdef const int64_t[:, :, ::1] r = np.ascontiguousarray(ranges, dtype=np.int64)
    cdef int64_t[:, ::1] o = out
    cdef const double[:, :, ::1] p = points
    cdef const double[:, ::1] par = np.ascontiguousarray(parent, dtype=float)
    cdef Py_ssize_t i, n = 0
    with nogil:
        for i in range(r.shape[0]):
            n = expand_one(&r[i, 0, 0], o, n, p, &par[i, 0], prune)
    return n


cdef void _cover_masks(const double[:, :, ::1] table, double level, uint64_t[:, ::1] masks) noexcept nogil:
    cdef Py_ssize_t e, w, k
    cdef uint64_t one = 1
    for e in range(masks.shape[0]):
        for w in range(masks.shape[1]):
            masks[e, w] = 0
        for k in range(table.shape[2]):
            if table[0, e, k] > level:
                masks[e, k >> 6] |= one << (k & 63)


def cover_masks(table, double level, masks):
    """``GroupBound.cover_masks`` into ``masks (E, W)`` (uint64 words): bit k of edge e is set
    where its support in grid direction k (``table[0, e, k]``) exceeds ``level``."""
    cdef const double[:, :, ::1] t = table
    cdef uint64_t[:, ::1] m = masks
    with nogil:
        _cover_masks(t, level, m)


def full_mask(Py_ssize_t directions, Py_ssize_t words):
    """Every grid direction's bit set (``words`` uint64 words)."""
    full = np.zeros(words, dtype=np.uint64)
    cdef uint64_t[::1] f = full
    cdef uint64_t one = 1
    cdef Py_ssize_t k
    for k in range(directions):
        f[k >> 6] |= one << (k & 63)
    return full


cdef int _slot_masks(
    const uint64_t[:, ::1] masks, Py_ssize_t start, Py_ssize_t stop, uint64_t *buf, int words,
) noexcept nogil:
    """``bounds._undominated`` of the masks of edges ``start .. stop - 1`` into ``buf``
    (``(COVER_EDGES, words)`` rows; the same masks in the same order); returns how many."""
    cdef int count = 0, j, w, kept
    cdef Py_ssize_t e
    cdef bint contained, inside
    for e in range(start, stop):
        contained = False
        for j in range(count):
            contained = True
            for w in range(words):
                if masks[e, w] & ~buf[j * words + w] != 0:
                    contained = False
                    break
            if contained:
                break
        if contained:
            continue
        kept = 0  # drop the kept masks contained in this one, in order
        for j in range(count):
            inside = True
            for w in range(words):
                if buf[j * words + w] & ~masks[e, w] != 0:
                    inside = False
                    break
            if not inside:
                if kept != j:
                    for w in range(words):
                        buf[kept * words + w] = buf[j * words + w]
                kept += 1
        for w in range(words):
            buf[kept * words + w] = masks[e, w]
        count = kept + 1
    return count


cdef inline int _advance(
    uint64_t *need, int depth, const uint64_t *row, const uint64_t *rest, int words
) noexcept nogil:
    """``need[depth + 1] = need[depth] & ~row``: 0 if nothing is left to cover, 1 if the slots
    after this one together cannot cover what is left (``rest[depth + 1]``), 2 otherwise."""
    cdef bint left = False, cut = False
    cdef int w
    cdef uint64_t x
    for w in range(words):
        x = need[depth * words + w] & ~row[w]
        need[(depth + 1) * words + w] = x
        if x != 0:
            left = True
            if x & ~rest[(depth + 1) * words + w] != 0:
                cut = True
    if not left:
        return 0
    return 1 if cut else 2


cdef bint excluded_one(
    const uint64_t[:, ::1] masks, const uint64_t[::1] full, const int64_t *r, uint64_t *buf,
    uint64_t *rest, uint64_t *need,
) noexcept nogil:
    """``GroupBound.excluded`` of one node ``r (4, 2)`` (the same steps as ``bounds._covers``);
    ``buf (4, COVER_EDGES, words)``, ``rest`` and ``need (5, words)`` are work space."""
    cdef int words = full.shape[0]
    cdef Py_ssize_t size = 0
    cdef int counts[4]
    cdef int source[4]
    cdef int o[4]
    cdef int c[4]
    cdef int slot, i, j, w, a, b, k, dd, state, steps
    cdef uint64_t x
    cdef int stride = COVER_EDGES * words
    for slot in range(4):
        if slot == 0 or r[2 * slot] != r[2 * slot - 2] or r[2 * slot + 1] != r[2 * slot - 1]:
            size += r[2 * slot + 1] - r[2 * slot]
    if size > COVER_EDGES:
        return False
    for slot in range(4):
        if slot > 0 and r[2 * slot] == r[2 * slot - 2] and r[2 * slot + 1] == r[2 * slot - 1]:
            source[slot], counts[slot] = source[slot - 1], counts[slot - 1]
        else:
            source[slot] = slot
            counts[slot] = _slot_masks(masks, r[2 * slot], r[2 * slot + 1], buf + slot * stride, words)
    # the slots by count (a stable insertion sort): o[i] the buffer row of the i-th, c[i] its count
    for i in range(4):
        j = i
        while j > 0 and c[j - 1] > counts[i]:
            o[j], c[j] = o[j - 1], c[j - 1]
            j -= 1
        o[j], c[j] = source[i], counts[i]
    for w in range(words):
        rest[4 * words + w] = 0
    for i in range(3, -1, -1):
        for w in range(words):
            x = rest[(i + 1) * words + w]
            for j in range(c[i]):
                x |= buf[o[i] * stride + j * words + w]
            rest[i * words + w] = x
    for w in range(words):
        need[w] = full[w]
        if full[w] & ~rest[w] != 0:
            return True  # a grid direction no edge of the node covers
    # the four depths written out (``bounds._covers``)
    steps = 0
    for a in range(c[0]):
        steps += 1
        state = _advance(need, 0, buf + o[0] * stride + a * words, rest, words)
        if state == 0:
            return False
        if state == 1:
            continue
        for b in range(c[1]):
            steps += 1
            state = _advance(need, 1, buf + o[1] * stride + b * words, rest, words)
            if state == 0:
                return False
            if state == 1:
                continue
            for k in range(c[2]):
                steps += 1
                state = _advance(need, 2, buf + o[2] * stride + k * words, rest, words)
                if state == 0:
                    return False
                if state == 1:
                    continue
                if steps > COVER_STEPS:
                    return False  # given up: not excluded
                for dd in range(c[3]):
                    steps += 1
                    if _advance(need, 3, buf + o[3] * stride + dd * words, rest, words) == 0:
                        return False
    return True


cdef class CoverSpace:
    """Work space of the cover test for ``words`` mask words."""
    cdef uint64_t *buf
    cdef uint64_t *rest
    cdef uint64_t *need

    def __cinit__(self, int words):
        self.buf = <uint64_t *>malloc(4 * COVER_EDGES * words * sizeof(uint64_t))
        self.rest = <uint64_t *>malloc(5 * words * sizeof(uint64_t))
        self.need = <uint64_t *>malloc(5 * words * sizeof(uint64_t))
        if self.buf == NULL or self.rest == NULL or self.need == NULL:
            raise MemoryError()

    def __dealloc__(self):
        free(self.buf)
        free(self.rest)
        free(self.need)


def excluded(masks, full, ranges, out):
    """``GroupBound.excluded`` of nodes ``ranges (N, 4, 2)`` into ``out`` (``masks`` from
    ``cover_masks`` at the level)."""
    cdef const uint64_t[:, ::1] m = masks
    cdef const uint64_t[::1] f = full
    cdef const int64_t[:, :, ::1] r = np.ascontiguousarray(ranges, dtype=np.int64)
    cdef unsigned char[::1] o = out.view(np.uint8)
    cdef CoverSpace space = CoverSpace(f.shape[0])
    cdef Py_ssize_t p
    with nogil:
        for p in range(r.shape[0]):
            o[p] = excluded_one(m, f, &r[p, 0, 0], space.buf, space.rest, space.need)


cdef Py_ssize_t _emit(
    const int64_t *chosen, int c, const int64_t *allowed, int na, int need, bint double,
    int64_t[:, ::1] out, Py_ssize_t total,
) noexcept nogil:
    """``bands._completions``: the sets of edges ``chosen[:c]`` and every ``need`` of
    ``allowed[:na]`` (with ``double``, each of the three edges doubled in turn), sorted rows
    into ``out`` while it has room; returns the new count."""
    cdef int64_t idx[4]
    cdef int64_t row[4]
    cdef int64_t t[4]
    cdef int64_t x
    cdef int i, j, m, size
    if need > na:
        return total
    for i in range(need):
        idx[i] = i
    while True:
        for i in range(c):
            t[i] = chosen[i]
        for i in range(need):
            t[c + i] = allowed[idx[i]]
        for m in range(3 if double else 1):
            size = c + need
            for i in range(size):
                row[i] = t[i]
            if double:
                row[3] = t[m]
            for i in range(1, 4):  # insertion sort of the row
                x, j = row[i], i
                while j > 0 and row[j - 1] > x:
                    row[j] = row[j - 1]
                    j -= 1
                row[j] = x
            if total < out.shape[0]:
                out[total, 0], out[total, 1], out[total, 2], out[total, 3] = (
                    row[0], row[1], row[2], row[3]
                )
            total += 1
        i = need - 1  # the next combination
        while i >= 0 and idx[i] == na - need + i:
            i -= 1
        if i < 0:
            return total
        idx[i] += 1
        for j in range(i + 1, need):
            idx[j] = idx[j - 1] + 1


def block_maxima(support):
    """Per edge of ``support (E, K)``, the largest support in each block of 64 grid
    directions (NaN ignored): ``(E, ceil(K / 64))``, for ``band_descent`` (a block no larger than
    the level covers nothing there)."""
    cdef const double[:, ::1] sup = np.ascontiguousarray(support, dtype=float)
    cdef Py_ssize_t n = sup.shape[0], k_dir = sup.shape[1], words = (k_dir + 63) >> 6
    cdef Py_ssize_t e, w, k, stop
    cdef const double *row
    cdef double m0, m1, m2, m3
    out = np.full((n, words), -INFINITY)
    cdef double[:, ::1] o = out
    if n == 0 or k_dir == 0:
        return out
    with nogil:
        for e in range(n):
            row = &sup[e, 0]
            for w in range(words):
                stop = min((w + 1) << 6, k_dir)
                m0 = m1 = m2 = m3 = -INFINITY  # four chains: no wait on one comparison
                k = w << 6
                while k + 4 <= stop:
                    m0 = row[k] if row[k] > m0 else m0
                    m1 = row[k + 1] if row[k + 1] > m1 else m1
                    m2 = row[k + 2] if row[k + 2] > m2 else m2
                    m3 = row[k + 3] if row[k + 3] > m3 else m3
                    k += 4
                while k < stop:
                    m0 = row[k] if row[k] > m0 else m0
                    k += 1
                m0 = m1 if m1 > m0 else m0
                m2 = m3 if m3 > m2 else m2
                o[e, w] = m2 if m2 > m0 else m0
    return out


cdef extern from *:
    """
    #include <stdint.h>
    #if defined(__SSE2__)
    #include <emmintrin.h>
    #endif
    /* bit b: row[b] > level, for the count <= 64 values of one block (NaN: no bit) */
    static inline uint64_t fc_block_mask(const double *row, int count, double level) {
        uint64_t m = 0;
        int k = 0;
    #if defined(__SSE2__)
        __m128d lv = _mm_set1_pd(level);
        for (; k + 2 <= count; k += 2) {
            __m128d gt = _mm_cmpgt_pd(_mm_loadu_pd(row + k), lv);
            m |= (uint64_t)_mm_movemask_pd(gt) << k;
        }
    #endif
        for (; k < count; k++)
            m |= (uint64_t)(row[k] > level) << k;
        return m;
    }
    /* fc_block_mask of a whole block of 64 values, unrolled (four independent words) */
    static inline uint64_t fc_block_mask64(const double *row, double level) {
    #if defined(__SSE2__)
        __m128d lv = _mm_set1_pd(level);
        uint64_t m0 = 0, m1 = 0, m2 = 0, m3 = 0;
        int k;
        for (k = 0; k < 64; k += 8) {
            m0 |= (uint64_t)_mm_movemask_pd(_mm_cmpgt_pd(_mm_loadu_pd(row + k), lv)) << k;
            m1 |= (uint64_t)_mm_movemask_pd(_mm_cmpgt_pd(_mm_loadu_pd(row + k + 2), lv)) << (k + 2);
            m2 |= (uint64_t)_mm_movemask_pd(_mm_cmpgt_pd(_mm_loadu_pd(row + k + 4), lv)) << (k + 4);
            m3 |= (uint64_t)_mm_movemask_pd(_mm_cmpgt_pd(_mm_loadu_pd(row + k + 6), lv)) << (k + 6);
        }
        return m0 | m1 | m2 | m3;
    #else
        return fc_block_mask(row, 64, level);
    #endif
    }
    /* the number of bits set (SWAR: no call into libgcc without -mpopcnt) */
    static inline int fc_popcount(uint64_t x) {
        x = x - ((x >> 1) & 0x5555555555555555ULL);
        x = (x & 0x3333333333333333ULL) + ((x >> 2) & 0x3333333333333333ULL);
        x = (x + (x >> 4)) & 0x0F0F0F0F0F0F0F0FULL;
        return (int)((x * 0x0101010101010101ULL) >> 56);
    }
    /* a[r] bit c -> a[c] bit r: the 64 x 64 bit matrix transposed in place (bit 0 the least
       significant), by swapping off-diagonal blocks of 32, 16, ..., 1 */
    static inline void fc_transpose64(uint64_t *a) {
        uint64_t m = 0x00000000FFFFFFFFULL, t;
        int j, k;
        for (j = 32; j != 0; j >>= 1, m ^= m << j) {
            for (k = 0; k < 64; k = ((k | j) + 1) & ~j) {
                t = ((a[k] >> j) ^ a[k | j]) & m;
                a[k | j] ^= t;
                a[k] ^= t << j;
            }
        }
    }
    """
    uint64_t fc_block_mask(const double *row, int count, double level) nogil
    uint64_t fc_block_mask64(const double *row, double level) nogil
    int fc_popcount(uint64_t x) nogil
    void fc_transpose64(uint64_t *a) nogil
    int __builtin_ctzll(unsigned long long) nogil


cdef void _covering(
    const double *sup, const double *blocks, Py_ssize_t n, Py_ssize_t k_dir, double level,
    int64_t limit, int64_t[:, ::1] o, int64_t *counters,
) noexcept nogil:
    """``covering_sets`` on an ``(n, k_dir)`` row-major support table with its
    ``block_maxima``: the rows into ``o`` (as many as fit), ``counters[0]`` the sets,
    ``counters[1]`` the nodes (``-1``, ``-1``: out of memory)."""
    cdef int words = (k_dir + 63) >> 6
    cdef uint64_t *bits = <uint64_t *> malloc(
        ((2 * n + 9) * words + k_dir + 1) * sizeof(uint64_t)
    )
    cdef int64_t *allowed = <int64_t *> malloc((n + 1) * sizeof(int64_t))
    if bits == NULL or allowed == NULL:
        free(bits)
        free(allowed)
        counters[0] = counters[1] = -1
        return
    cdef uint64_t *masks = bits  # (n, words): bit k of edge e: it covers direction k
    cdef uint64_t *full = bits + n * words
    cdef uint64_t *covered = full + words  # (5, words): per depth
    # (n + 1, words): bit k of row c: direction k has c covering edges.  The reference takes
    # the uncovered direction of fewest covering edges, ties by index: the lowest bit of the
    # first row with an uncovered one
    cdef uint64_t *by_count = covered + 5 * words
    cdef uint64_t *missing = by_count + (n + 1) * words  # (2 words): at a last pick, pairs of
    # the directions still to cover in a word and the word's index
    cdef uint64_t *by_dir = missing + 2 * words  # (k_dir,): bit e: edge e covers it
    cdef const double *row
    cdef uint64_t block[64]
    cdef uint64_t chosen[5]
    cdef uint64_t excl[5]
    cdef uint64_t tried[5]
    cdef uint64_t cand[5]
    cdef int64_t picks[4]
    cdef Py_ssize_t scan[5]  # the fewest covering edges of an uncovered direction, per depth
    cdef uint64_t one = 1, bit, x
    cdef Py_ssize_t total = 0, nodes = 0, e, k, c
    cdef int depth = 0, w, na, nw
    cdef bint enter = True, done, finished
    for w in range(words * (2 * n + 8)):
        bits[w] = 0
    for k in range(k_dir):
        full[k >> 6] |= one << (k & 63)
    for e in range(n):
        row = sup + e * k_dir
        for w in range(words):
            if not blocks[e * words + w] > level:  # no direction of the block is covered
                continue
            if (w + 1) << 6 <= k_dir:
                masks[e * words + w] = fc_block_mask64(row + (w << 6), level)
            else:
                masks[e * words + w] = fc_block_mask(
                    row + (w << 6), <int> (k_dir - (w << 6)), level
                )
    for w in range(words):  # by_dir: each block of 64 directions' edge bits, transposed
        x = 0
        for e in range(64):
            block[e] = masks[e * words + w] if e < n else 0
            x |= block[e]
        if x:
            fc_transpose64(block)
        for k in range(w << 6, min((w + 1) << 6, k_dir)):
            by_dir[k] = block[k - (w << 6)]
            by_count[fc_popcount(by_dir[k]) * words + w] |= one << (k & 63)
    for w in range(5):
        chosen[w] = excl[w] = tried[w] = cand[w] = 0
        scan[w] = 0
    while depth >= 0:
        if enter:
            if total > limit:
                break
            enter = False
            nodes += 1
            cand[depth], tried[depth] = 0, 0
            done = True
            for w in range(words):
                if covered[depth * words + w] != full[w]:
                    done = False
                    break
            if done:
                na = 0
                for e in range(n):
                    if not ((excl[depth] | chosen[depth]) >> e) & one:
                        allowed[na] = e
                        na += 1
                total = _emit(picks, depth, allowed, na, 4 - depth, False, o, total)
                total = _emit(picks, depth, allowed, na, 3 - depth, True, o, total)
            else:
                # covered only grows with depth: the fewest covering edges of an uncovered
                # direction only grows, so the row of the parent's is where the search starts
                k = -1
                for c in range(scan[depth], n + 1):
                    for w in range(words):
                        x = by_count[c * words + w] & ~covered[depth * words + w]
                        if x:
                            k = (w << 6) + __builtin_ctzll(x)
                            break
                    if k >= 0:
                        scan[depth] = c
                        break
                cand[depth] = by_dir[k] & ~excl[depth] & ~chosen[depth]
                if depth == 3:  # the last pick: the candidates that finish the cover
                    nw = 0  # the words still to cover, packed with their indices
                    for w in range(words):
                        x = full[w] & ~covered[3 * words + w]
                        if x:
                            missing[2 * nw] = x
                            missing[2 * nw + 1] = w
                            nw += 1
                    x = cand[depth]
                    while x:
                        e = __builtin_ctzll(x)
                        x &= x - 1
                        finished = True
                        for w in range(nw):
                            k = <Py_ssize_t> missing[2 * w + 1]
                            if missing[2 * w] & ~masks[e * words + k]:
                                finished = False
                                break
                        if finished:
                            picks[3] = e
                            total = _emit(picks, 4, allowed, 0, 0, False, o, total)
                    cand[depth] = 0
        x = cand[depth] & ~tried[depth]  # the candidates not tried yet, lowest edge first
        if not x:
            depth -= 1
            continue
        e = __builtin_ctzll(x)
        bit = one << e
        picks[depth] = e
        chosen[depth + 1] = chosen[depth] | bit
        excl[depth + 1] = excl[depth] | tried[depth]  # the candidates tried before it
        tried[depth] |= bit
        scan[depth + 1] = scan[depth]
        for w in range(words):
            covered[(depth + 1) * words + w] = covered[depth * words + w] | masks[e * words + w]
        depth += 1
        enter = True
    counters[0], counters[1] = total, nodes
    free(bits)
    free(allowed)


def covering_sets(support, double level, int64_t limit, out, counters):
    """``bands.covering_sets`` from the edges' supports ``support (E, K)`` (E <= 64): the
    sets written to ``out`` (sorted rows, as many as fit, in the reference's order);
    ``counters`` gets how many there are (stopping once more than ``limit``) and the nodes
    the depth-first search visited."""
    cdef const double[:, ::1] sup = np.ascontiguousarray(support, dtype=float)
    cdef int64_t[:, ::1] o = out
    cdef int64_t[::1] cnt = counters
    if sup.shape[0] == 0 or sup.shape[1] == 0:
        cnt[0], cnt[1] = 0, 1
        return
    cdef const double[:, ::1] blocks = block_maxima(sup)
    with nogil:
        _covering(&sup[0, 0], &blocks[0, 0], sup.shape[0], sup.shape[1], level, limit, o, &cnt[0])
    if cnt[0] < 0:
        raise MemoryError("no memory for the band search's listing")


cdef Py_ssize_t _band_bounds(
    const double[::1] angles, const double[:, :, ::1] points, double level, Py_ssize_t total,
    int64_t[:, ::1] o, double[::1] u,
) noexcept nogil:
    """The band's ``total`` sets in ``o`` bounded (``_hull_level_bounds``), those above
    ``level`` moved to the front of ``o`` and ``u`` (in listing order); returns how many."""
    cdef Py_ssize_t kept = 0, i
    _hull_level_bounds(angles, points, o[:total], level, u)
    for i in range(total):
        if u[i] > level:
            o[kept, 0], o[kept, 1], o[kept, 2], o[kept, 3] = o[i, 0], o[i, 1], o[i, 2], o[i, 3]
            u[kept] = u[i]
            kept += 1
    return kept


def band_descent(
    support, blocks, angles, points, double level, double step, double floor, int64_t limit,
    out, ub, counters,
):
    """The band at ``level``: the sets ``covering_sets`` lists (``blocks``: the support
    table's ``block_maxima``) bounded by ``hull_level_bounds``, those above ``level`` first in
    ``out`` and ``ub`` (in listing order).  Then (``step`` < 1) the band at ``step`` times
    the level, and so on while a band has no set bounded above its level
    (``bands.BandSearch.run`` without an incumbent): one call for the empty bands at the
    top.  Returns the last band's level; ``counters``:
    that band's sets, the nodes of every band listed, its sets above the level, the bands
    listed, the sets they bounded, and why it stopped (0: a band with sets above its level,
    or the one band; 1: a band of more than ``limit`` sets; 2: the level fell below
    ``floor``; 3: a band of more sets than ``out`` holds, not counted: grow it and call again
    at the level returned)."""
    cdef const double[:, ::1] sup = support
    cdef const double[:, ::1] bl = blocks
    cdef const double[::1] a = angles
    cdef const double[:, :, ::1] p = points
    cdef int64_t[:, ::1] o = out
    cdef double[::1] u = ub
    cdef int64_t[::1] cnt = counters
    cdef int64_t band[2]
    cdef Py_ssize_t total, kept
    cdef int64_t bands = 0, nodes = 0, bounded = 0, state = 0
    total = kept = 0
    band[0] = band[1] = 0
    with nogil:
        while True:
            if not level >= floor:
                state = 2
                break
            if sup.shape[0] == 0 or sup.shape[1] == 0:
                band[0], band[1] = 0, 1
            else:
                _covering(&sup[0, 0], &bl[0, 0], sup.shape[0], sup.shape[1], level, limit, o, band)
                if band[0] < 0:
                    break
            total, kept = band[0], 0
            if total <= limit and total > o.shape[0]:
                state = 3
                break
            bands += 1
            nodes += band[1]
            if total > limit:
                state = 1
                break
            bounded += total
            if total:
                kept = _band_bounds(a, p, level, total, o, u)
            if kept or not step < 1.0:
                break
            level = step * level
    if band[0] < 0:
        raise MemoryError("no memory for the band search's listing")
    cnt[0], cnt[1], cnt[2], cnt[3], cnt[4], cnt[5] = total, nodes, kept, bands, bounded, state
    return level
