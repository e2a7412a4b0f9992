# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True
# cython: initializedcheck=False
"""The outline's steps around the search compiled ahead of time (Cython, no GIL): the twins of
``Polygon.edge_table``'s rows and ``Polygon.contact_points`` (``FORMCLOSURE_BACKEND=numpy``
runs those NumPy references), with the same operations in the same order.  The contact torque
is the generated C kernel (``generated/c/faces.h``, from ``derivation/wrench_faces.py``);
``tests/test_polygon.py`` compares the values."""

from libc.math cimport atan2, fabs
from libc.stdint cimport int64_t


cdef extern from "faces.h" nogil:
    void faces_contact_torque(const double *point, const double *center, double angle, double *torque)


cdef void _check_edges(const int64_t[::1] idx, Py_ssize_t n) except *:
    """The edges' indices within the outline's ``n`` (the loops read by them unchecked)."""
    cdef Py_ssize_t j
    for j in range(idx.shape[0]):
        if not 0 <= idx[j] < n:
            raise IndexError(f"edge index {idx[j]} is outside 0..{n - 1}")


def edge_rows(start, inward, angle, k, p0, p1, center, double lam, rows):
    """The Fig. 6 rows of the usable edges ``k``: ``rows (4, U)`` gets the inward normal
    angle, tau_min, tau_max (lambda times the torques at the usable part's ends ``p0``,
    ``p1``) and lambda times the signed distance from the centre to the edge's line; returns
    the largest |torque| (NaN when a torque is not a number)."""
    cdef const double[:, ::1] s = start
    cdef const double[:, ::1] n = inward
    cdef const double[::1] ang = angle
    cdef const int64_t[::1] idx = k
    cdef const double[:, ::1] a0 = p0
    cdef const double[:, ::1] a1 = p1
    cdef const double[::1] c = center
    cdef double[:, ::1] o = rows
    cdef Py_ssize_t j, e
    cdef double a, t0, t1, reach = 0.0
    _check_edges(idx, s.shape[0])
    with nogil:
        for j in range(idx.shape[0]):
            e = idx[j]
            a = atan2(n[e, 1], n[e, 0])
            faces_contact_torque(&a0[j, 0], &c[0], a, &t0)
            faces_contact_torque(&a1[j, 0], &c[0], a, &t1)
            t0, t1 = lam * t0, lam * t1
            o[0, j] = ang[e]
            o[1, j] = t0 if t0 < t1 or t0 != t0 else t1  # np.minimum (NaN propagates)
            o[2, j] = t0 if t0 > t1 or t0 != t0 else t1
            o[3, j] = lam * ((c[0] - s[e, 0]) * n[e, 0] + (c[1] - s[e, 1]) * n[e, 1])
            if not fabs(t0) <= reach and reach == reach:  # (a NaN stays, as in np.max)
                reach = fabs(t0)
            if not fabs(t1) <= reach and reach == reach:
                reach = fabs(t1)
    return reach


def contact_points(
    start, inward, direction, k, torques, center, double lam, at_start, at_end, points
):
    """The points of edges ``k`` whose contact forces have the (scaled) ``torques``, kept
    within the arc lengths ``at_start .. at_end`` from each edge's start: ``points (N, 2)``."""
    cdef const double[:, ::1] s = start
    cdef const double[:, ::1] n = inward
    cdef const double[:, ::1] d = direction
    cdef const int64_t[::1] idx = k
    cdef const double[::1] tau = torques
    cdef const double[::1] c = center
    cdef const double[::1] lo = at_start
    cdef const double[::1] hi = at_end
    cdef double[:, ::1] o = points
    cdef Py_ssize_t j, e
    cdef double slope, a, t0, arc
    _check_edges(idx, s.shape[0])
    with nogil:
        for j in range(idx.shape[0]):
            e = idx[j]
            slope = d[e, 0] * n[e, 1] - d[e, 1] * n[e, 0]  # d tau / d s = +-1
            a = atan2(n[e, 1], n[e, 0])
            faces_contact_torque(&s[e, 0], &c[0], a, &t0)
            arc = (tau[j] / lam - t0) / slope
            arc = arc if arc > lo[j] else lo[j]  # np.clip
            arc = arc if arc < hi[j] else hi[j]
            o[j, 0] = s[e, 0] + arc * d[e, 0]
            o[j, 1] = s[e, 1] + arc * d[e, 1]
