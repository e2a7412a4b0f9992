# The hull's plane test shared by ``_cones.pyx`` and ``_programme.pyx`` (inline, cimported):
# ``cones.supporting_planes`` in C, one plane at a time.
from libc.math cimport INFINITY, fabs, sqrt


cdef inline double scale_of(const double* points, Py_ssize_t m) noexcept nogil:
    """The largest coordinate of ``points (m, 3)`` in magnitude."""
    cdef double scale = 0.0
    cdef Py_ssize_t q
    for q in range(3 * m):
        scale = max(scale, fabs(points[q]))
    return scale


cdef inline bint plane(const double* points, Py_ssize_t m, long i, long j, long l,
                       double scale, double tol, double* a, double* b, double* n,
                       double* norm, double* offset, bint* below,
                       bint* above) noexcept nogil:
    """The plane through points ``i, j, l`` of ``points (m, 3)``: its edges ``a = w_j - w_i``,
    ``b = w_l - w_i``, normal ``n = a x b``, ``|n|`` and offset ``n . w_i``, and whether every
    point lies below it, above it (to ``tol * |n| * scale``); False (neither) for three points
    on one line.  The points are left as soon as they lie on both sides (most planes are no
    facet's plane): the same answer."""
    cdef double eps, side, top = -INFINITY, low = INFINITY
    cdef Py_ssize_t q
    a[0] = points[3 * j] - points[3 * i]
    a[1] = points[3 * j + 1] - points[3 * i + 1]
    a[2] = points[3 * j + 2] - points[3 * i + 2]
    b[0] = points[3 * l] - points[3 * i]
    b[1] = points[3 * l + 1] - points[3 * i + 1]
    b[2] = points[3 * l + 2] - points[3 * i + 2]
    n[0] = a[1] * b[2] - a[2] * b[1]
    n[1] = a[2] * b[0] - a[0] * b[2]
    n[2] = a[0] * b[1] - a[1] * b[0]
    norm[0] = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
    offset[0] = n[0] * points[3 * i] + n[1] * points[3 * i + 1] + n[2] * points[3 * i + 2]
    below[0] = False
    above[0] = False
    if not norm[0] > 1e-13 * scale * scale:  # three points on one line
        return False
    eps = tol * norm[0] * scale
    for q in range(m):
        side = (n[0] * points[3 * q] + n[1] * points[3 * q + 1]
                + n[2] * points[3 * q + 2]) - offset[0]
        top = max(top, side)
        low = min(low, side)
        if top > eps and low < -eps:
            break
    below[0] = top <= eps
    above[0] = low >= -eps
    return True
