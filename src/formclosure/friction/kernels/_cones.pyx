# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True
# cython: initializedcheck=False
"""The frictional model's kernels compiled ahead of time (Cython, no GIL): the twins of
``cones._nearest_facet`` (the ball radius of point hulls), ``cones.quality`` and the hull of
``cones.box_bound`` (the ball radius of a grasp's or a box's primitive wrenches, built by the
derivation's C kernel ``cones_cone_wrenches``, ``generated/c/cones.h``).  The NumPy functions
stay the reference (``tests/test_friction.py`` compares them): the same wrenches, planes,
tolerances and choice of facet.

Every plane through three of the points that has all of them on one side is a facet's plane;
the radius is the least signed distance from the origin to them (a point set's batch at a
time, one triple after another).
"""

from libc.math cimport INFINITY
from libc.stdlib cimport free, malloc

from formclosure.friction.kernels._hull cimport plane, scale_of

import numpy as np


cdef extern from "cones.h" nogil:
    void cones_cone_wrenches(double angle, double torque, double distance, double friction,
                             double *plus, double *minus)


cdef void _nearest(const double* points, Py_ssize_t m, const long[:, ::1] triples,
                   double tol, double* radius, long* facet) noexcept nogil:
    """The least signed distance from the origin to a supporting plane through three of
    ``points (m, 3)`` (row-major; ``inf`` when none) and the first triple at it."""
    cdef Py_ssize_t n_t = triples.shape[0], t
    cdef double scale = scale_of(points, m), best = INFINITY, norm, offset, signed, d
    cdef double ea[3]
    cdef double eb[3]
    cdef double n[3]
    cdef bint below, above
    cdef long best_t = 0
    for t in range(n_t):
        if not plane(points, m, triples[t, 0], triples[t, 1], triples[t, 2], scale, tol,
                     ea, eb, n, &norm, &offset, &below, &above):
            continue
        signed = offset / norm
        d = INFINITY
        if below:  # the hull below the plane
            d = signed
        if above and -signed < d:  # above it (both: a flat hull)
            d = -signed
        if d < best:
            best = d
            best_t = t
    radius[0] = best
    facet[0] = best_t


cdef void _grasp_points(const double[::1] angles, const double[::1] distances,
                        const double[::1] torques, double mu, double* points) noexcept nogil:
    """The ``2k`` primitive wrenches of one grasp (``cones.wrenches``' order)."""
    cdef Py_ssize_t c, p
    cdef double plus[3]
    cdef double minus[3]
    for c in range(angles.shape[0]):
        cones_cone_wrenches(angles[c], torques[c], distances[c], mu, plus, minus)
        for p in range(3):
            points[3 * (2 * c) + p] = plus[p]
            points[3 * (2 * c + 1) + p] = minus[p]


def grasp_facets(const double[::1] angles, const double[::1] distances,
                 const double[::1] torques, double mu, const long[:, ::1] triples,
                 double tol):
    """``(below (T,), above (T,))`` of one grasp's ``2k`` primitive wrenches: per triple of
    ``triples`` whether every wrench lies below its plane, above it (``local._structure``
    from ``cones.supporting_planes``; neither for three points on one line)."""
    cdef Py_ssize_t m = 2 * angles.shape[0], n_t = triples.shape[0], t
    below = np.zeros(n_t, dtype=bool)
    above = np.zeros(n_t, dtype=bool)
    cdef unsigned char[::1] lo_side = below.view(np.uint8)
    cdef unsigned char[::1] hi_side = above.view(np.uint8)
    cdef double* points = <double*> malloc(3 * m * sizeof(double))
    cdef double scale, norm, offset
    cdef double ea[3]
    cdef double eb[3]
    cdef double n[3]
    cdef bint b, a
    if points == NULL:
        raise MemoryError("the wrenches of a grasp")
    with nogil:
        _grasp_points(angles, distances, torques, mu, points)
        scale = scale_of(points, m)
        for t in range(n_t):
            plane(points, m, triples[t, 0], triples[t, 1], triples[t, 2], scale, tol,
                  ea, eb, n, &norm, &offset, &b, &a)
            lo_side[t] = b
            hi_side[t] = a
    free(points)
    return below, above


def nearest_facet(const double[:, :, ::1] points, const long[:, ::1] triples, double tol):
    """``(radius (B,), facet (B,))`` of ``points (B, m, 3)``: the least signed distance from
    the origin to a supporting plane through three of them (``inf`` when none: flat or too
    few), and the index into ``triples (T, 3)`` of the first plane at that distance."""
    cdef Py_ssize_t n_b = points.shape[0], m = points.shape[1], b
    radius = np.empty(n_b)
    facet = np.zeros(n_b, dtype=np.int64)
    cdef double[::1] r = radius
    cdef long[::1] f = facet
    if n_b == 0 or m == 0:
        r[:] = INFINITY
        return radius, facet
    with nogil:
        for b in range(n_b):
            _nearest(&points[b, 0, 0], m, triples, tol, &r[b], &f[b])
    return radius, facet


cdef _radius(const double[:, ::1] angles, const double[:, ::1] distances,
             const double[:, ::1] lo, const double[:, ::1] hi, double mu,
             const long[:, ::1] triples, double tol, bint box):
    cdef Py_ssize_t n_b = angles.shape[0], k = angles.shape[1], b, c, p
    cdef Py_ssize_t m = (4 if box else 2) * k
    radius = np.empty(n_b)
    facet = np.zeros(n_b, dtype=np.int64)
    cdef double[::1] r = radius
    cdef long[::1] f = facet
    cdef double* points = <double*> malloc(3 * m * sizeof(double))
    cdef double plus[3]
    cdef double minus[3]
    cdef double plus_hi[3]
    cdef double minus_hi[3]
    if points == NULL:
        raise MemoryError("the wrenches of a grasp or a box")
    with nogil:
        for b in range(n_b):
            for c in range(k):
                cones_cone_wrenches(angles[b, c], lo[b, c], distances[b, c], mu, plus, minus)
                if box:
                    cones_cone_wrenches(angles[b, c], hi[b, c], distances[b, c], mu,
                                        plus_hi, minus_hi)
                    for p in range(3):
                        points[3 * (4 * c) + p] = plus[p]
                        points[3 * (4 * c + 1) + p] = plus_hi[p]
                        points[3 * (4 * c + 2) + p] = minus[p]
                        points[3 * (4 * c + 3) + p] = minus_hi[p]
                else:
                    for p in range(3):
                        points[3 * (2 * c) + p] = plus[p]
                        points[3 * (2 * c + 1) + p] = minus[p]
            _nearest(points, m, triples, tol, &r[b], &f[b])
    free(points)
    return radius, facet


def grasp_radius(const double[:, ::1] angles, const double[:, ::1] distances,
                 const double[:, ::1] torques, double mu, const long[:, ::1] triples,
                 double tol):
    """``(radius (B,), facet (B,))`` of each grasp's ``2k`` primitive wrenches
    (``cones.wrenches``: ``w+``, ``w-`` of each contact in turn; ``triples`` of ``2k``)."""
    return _radius(angles, distances, torques, torques, mu, triples, tol, False)


def box_radius(const double[:, ::1] angles, const double[:, ::1] distances,
               const double[:, ::1] lo, const double[:, ::1] hi, double mu,
               const long[:, ::1] triples, double tol):
    """``(radius (B,), facet (B,))`` of each box's ``4k`` wrenches (``cones.box_wrenches``:
    each contact's ``w+`` at ``lo`` and at ``hi``, then its ``w-``; ``triples`` of ``4k``)."""
    return _radius(angles, distances, lo, hi, mu, triples, tol, True)


def box_bound(const double[:, ::1] angles, const double[:, ::1] distances,
              const double[:, ::1] lo, const double[:, ::1] hi, double mu,
              const long[:, ::1] triples, double tol, double ratio):
    """``cones.box_bound``: per box its bound (``box_radius``, 0 where no plane supports the
    hull or the origin is outside) and the contact to split (``cones._split_numpy``'s rule:
    the widest interval of the nearest facet's contacts, or the widest of all when that one
    is ``ratio`` times narrower; -1 for a point)."""
    radius, facet = _radius(angles, distances, lo, hi, mu, triples, tol, True)
    cdef Py_ssize_t n_b = angles.shape[0], k = angles.shape[1], b, c, j
    split = np.empty(n_b, dtype=np.int64)
    cdef double[::1] r = radius
    cdef long[::1] f = facet
    cdef long[::1] s = split
    cdef double top, width, best
    cdef long widest, pick
    with nogil:
        for b in range(n_b):
            if not r[b] < INFINITY or r[b] < 0.0:  # (also NaN)
                r[b] = 0.0
            top = -INFINITY
            widest = 0
            for c in range(k):
                width = hi[b, c] - lo[b, c]
                if width > top:
                    top = width
                    widest = c
            best = -INFINITY
            pick = 0
            for j in range(3):
                c = triples[f[b], j] // 4
                width = hi[b, c] - lo[b, c]
                if width > best:
                    best = width
                    pick = c
            if not best >= top / ratio:
                pick = widest
            s[b] = pick if top > 0.0 else -1
    return radius, split
