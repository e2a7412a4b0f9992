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

from libc.math cimport INFINITY, fabs, sqrt
from libc.stdlib cimport free, malloc

import numpy as np


cdef extern from "cones.h" nogil:
    void cones_cone_wrenches(double angle, double torque, double distance, double friction,
                             double *plus, double *minus)


cdef void _nearest(const double* points, Py_ssize_t m, const long[:, ::1] triples,
                   double tol, double* radius, long* facet) noexcept nogil:
    """The least signed distance from the origin to a supporting plane through three of
    ``points (m, 3)`` (row-major; ``inf`` when none) and the first triple at it."""
    cdef Py_ssize_t n_t = triples.shape[0], t, q, i, j, l
    cdef double scale = 0.0, best = INFINITY, ax, ay, az, bx, by, bz, nx, ny, nz, norm
    cdef double offset, eps, side, top, low, signed, d
    cdef long best_t = 0
    for q in range(m):
        scale = max(scale, fabs(points[3 * q]), fabs(points[3 * q + 1]),
                    fabs(points[3 * q + 2]))
    for t in range(n_t):
        i, j, l = triples[t, 0], triples[t, 1], triples[t, 2]
        ax = points[3 * j] - points[3 * i]
        ay = points[3 * j + 1] - points[3 * i + 1]
        az = points[3 * j + 2] - points[3 * i + 2]
        bx = points[3 * l] - points[3 * i]
        by = points[3 * l + 1] - points[3 * i + 1]
        bz = points[3 * l + 2] - points[3 * i + 2]
        nx = ay * bz - az * by
        ny = az * bx - ax * bz
        nz = ax * by - ay * bx
        norm = sqrt(nx * nx + ny * ny + nz * nz)
        if not norm > 1e-13 * scale * scale:  # three points on one line
            continue
        offset = nx * points[3 * i] + ny * points[3 * i + 1] + nz * points[3 * i + 2]
        eps = tol * norm * scale
        top = -INFINITY
        low = INFINITY
        for q in range(m):
            side = (nx * points[3 * q] + ny * points[3 * q + 1]
                    + nz * points[3 * q + 2]) - offset
            top = max(top, side)
            low = min(low, side)
        signed = offset / norm
        d = INFINITY
        if top <= eps:  # the hull below the plane
            d = signed
        if low >= -eps and -signed < d:  # above it (both: a flat hull)
            d = -signed
        if d < best:
            best = d
            best_t = t
    radius[0] = best
    facet[0] = best_t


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
