# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True
# cython: initializedcheck=False
"""The ball radius of point hulls compiled ahead of time (Cython, no GIL): the twin of
``cones._nearest_facet``, the same planes, tolerances and choice of facet, which stays the
reference (``tests/test_friction.py`` compares them).

Every plane through three of the points that has all of them on one side is a facet's plane;
the radius is the least signed distance from the origin to them (a point set's batch at a
time, one triple after another).
"""

from libc.math cimport INFINITY, fabs, sqrt

import numpy as np


def nearest_facet(const double[:, :, ::1] points, const long[:, ::1] triples, double tol):
    """``(radius (B,), facet (B,))`` of ``points (B, m, 3)``: the least signed distance from
    the origin to a supporting plane through three of them (``inf`` when none: flat or too
    few), and the index into ``triples (T, 3)`` of the first plane at that distance."""
    cdef Py_ssize_t n_b = points.shape[0], m = points.shape[1], n_t = triples.shape[0]
    radius = np.empty(n_b)
    facet = np.zeros(n_b, dtype=np.int64)
    cdef double[::1] r = radius
    cdef long[::1] f = facet
    cdef Py_ssize_t b, t, q, i, j, l
    cdef double scale, best, ax, ay, az, bx, by, bz, nx, ny, nz, norm, offset, eps, side
    cdef double top, low, signed, d
    cdef long best_t
    with nogil:
        for b in range(n_b):
            scale = 0.0
            for q in range(m):
                scale = max(scale, fabs(points[b, q, 0]), fabs(points[b, q, 1]),
                            fabs(points[b, q, 2]))
            best = INFINITY
            best_t = 0
            for t in range(n_t):
                i, j, l = triples[t, 0], triples[t, 1], triples[t, 2]
                ax = points[b, j, 0] - points[b, i, 0]
                ay = points[b, j, 1] - points[b, i, 1]
                az = points[b, j, 2] - points[b, i, 2]
                bx = points[b, l, 0] - points[b, i, 0]
                by = points[b, l, 1] - points[b, i, 1]
                bz = points[b, l, 2] - points[b, i, 2]
                nx = ay * bz - az * by
                ny = az * bx - ax * bz
                nz = ax * by - ay * bx
                norm = sqrt(nx * nx + ny * ny + nz * nz)
                if not norm > 1e-13 * scale * scale:  # three points on one line
                    continue
                offset = nx * points[b, i, 0] + ny * points[b, i, 1] + nz * points[b, i, 2]
                eps = tol * norm * scale
                top = -INFINITY
                low = INFINITY
                for q in range(m):
                    side = (nx * points[b, q, 0] + ny * points[b, q, 1]
                            + nz * points[b, q, 2]) - offset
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
            r[b] = best
            f[b] = best_t
    return radius, facet
