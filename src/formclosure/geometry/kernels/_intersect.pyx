# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True
# cython: initializedcheck=False
"""The self-intersection test of a mesh compiled (Cython, no GIL): the twin of
``geometry.intersect``'s pair loop and Moeller test (``FORMCLOSURE_BACKEND=numpy`` runs that
NumPy reference; ``tests/test_solids.py`` compares them).  The grid's cells are sorted by
NumPy; here every pair of triangles in a cell is tested once (in the lowest cell both boxes
meet) without building the pairs."""

from libc.math cimport fabs, sqrt
from libc.stdint cimport int64_t


cdef inline void _sub(const double *a, const double *b, double *out) noexcept nogil:
    out[0] = a[0] - b[0]
    out[1] = a[1] - b[1]
    out[2] = a[2] - b[2]


cdef inline void _cross3(const double *a, const double *b, double *out) noexcept nogil:
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


cdef inline double _dot(const double *a, const double *b) noexcept nogil:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


cdef void _unit_normal(const double *p, double *n) noexcept nogil:
    cdef double e1[3]
    cdef double e2[3]
    cdef double length
    _sub(&p[3], &p[0], e1)
    _sub(&p[6], &p[0], e2)
    _cross3(e1, e2, n)
    length = sqrt(_dot(n, n))
    if length < 1e-300:
        length = 1e-300
    n[0] /= length
    n[1] /= length
    n[2] /= length


cdef void _interval(const double *p, const double *d, const double *line,
                    double *lo, double *hi) noexcept nogil:
    cdef double proj[3]
    cdef int a, b
    cdef double f, x
    for a in range(3):
        proj[a] = _dot(&p[3 * a], line)
    lo[0] = 1e300
    hi[0] = -1e300
    for a in range(3):
        b = (a + 1) % 3
        if d[a] * d[b] < 0 or d[a] == 0:
            f = d[a] / (d[a] - d[b]) if d[a] * d[b] < 0 else 0.0
            x = proj[a] + f * (proj[b] - proj[a])
            if x < lo[0]:
                lo[0] = x
            if x > hi[0]:
                hi[0] = x


cdef bint _cross(const double *t1, const double *t2, double eps) noexcept nogil:
    """Moeller's interval test, as ``intersect._cross``."""
    cdef double n1[3]
    cdef double n2[3]
    cdef double d1[3]
    cdef double d2[3]
    cdef double v[3]
    cdef double line[3]
    cdef double lo1, hi1, lo2, hi2
    cdef int k, pos1 = 0, neg1 = 0, zero1 = 0, pos2 = 0, neg2 = 0, zero2 = 0
    _unit_normal(t1, n1)
    _unit_normal(t2, n2)
    for k in range(3):
        _sub(&t2[3 * k], &t1[0], v)
        d2[k] = _dot(n1, v)
        if fabs(d2[k]) <= eps:
            d2[k] = 0.0
        _sub(&t1[3 * k], &t2[0], v)
        d1[k] = _dot(n2, v)
        if fabs(d1[k]) <= eps:
            d1[k] = 0.0
        pos2 += d2[k] > 0
        neg2 += d2[k] < 0
        zero2 += d2[k] == 0
        pos1 += d1[k] > 0
        neg1 += d1[k] < 0
        zero1 += d1[k] == 0
    if pos2 == 3 or neg2 == 3 or pos1 == 3 or neg1 == 3:
        return False
    if zero1 == 3 or zero2 == 3:
        return False  # coplanar: not tested
    _cross3(n1, n2, line)
    _interval(t1, d1, line, &lo1, &hi1)
    _interval(t2, d2, line, &lo2, &hi2)
    return (hi1 if hi1 < hi2 else hi2) - (lo1 if lo1 > lo2 else lo2) > eps


def first_crossing(points, triangles, lo, hi, c0, cell, owner, starts, sizes, double eps):
    """A crossing pair ``(i, j)``, ``i < j`` (the first found), or ``(-1, -1)``: ``points (T, 9)`` the triangles'
    corners, ``triangles (T, 3)`` their vertices, ``lo, hi (T, 3)`` their boxes, ``c0
    (T, 3)`` their lowest cells; ``cell (M, 3)``, ``owner (M,)`` the insertions sorted by
    cell, and the groups of one cell at ``starts`` of ``sizes``."""
    cdef const double[:, ::1] p = points
    cdef const int64_t[:, ::1] t = triangles
    cdef const double[:, ::1] blo = lo
    cdef const double[:, ::1] bhi = hi
    cdef const int64_t[:, ::1] low = c0
    cdef const int64_t[:, ::1] cc = cell
    cdef const int64_t[::1] own = owner
    cdef const int64_t[::1] st = starts
    cdef const int64_t[::1] sz = sizes
    cdef Py_ssize_t g, a, b, i, j, k, m, first_i = -1, first_j = -1
    cdef bint skip
    with nogil:
        for g in range(st.shape[0]):
            if first_i >= 0:
                break
            for a in range(st[g], st[g] + sz[g]):
                if first_i >= 0:
                    break
                for b in range(a + 1, st[g] + sz[g]):
                    i, j = own[a], own[b]
                    skip = False
                    for k in range(3):  # the lowest cell both boxes meet: this one
                        m = low[i, k] if low[i, k] > low[j, k] else low[j, k]
                        if m != cc[a, k] or blo[i, k] > bhi[j, k] or blo[j, k] > bhi[i, k]:
                            skip = True
                            break
                    if skip:
                        continue
                    for k in range(3):
                        for m in range(3):
                            if t[i, k] == t[j, m]:
                                skip = True
                    if skip:
                        continue
                    if _cross(&p[i, 0], &p[j, 0], eps):
                        first_i = i if i < j else j
                        first_j = j if i < j else i
                        break
    return first_i, first_j
