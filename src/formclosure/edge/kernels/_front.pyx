# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True
# cython: initializedcheck=False
"""The first two stages of the batched Algorithm 2 compiled ahead of time (Cython, no GIL).

The twin of the NumPy reference in ``edge_optimal``: stage 1 (force
space: the largest gap, Q_f of eq. 6 and the case s of Prop. 2), the face planes of eq. 5
(``face_affine.face_planes``) and stage 2 (``closure_region.class_margins``: the 16 box
vertices and the 32 bounding-pair points per set), one edge set at a time, with the same
candidates, tolerances and tie-breaking.  The formulas are the generated C kernels
(``generated/c``, from ``derivation/``); ``tests/test_compiled.py`` compares the values.
"""

from libc.math cimport INFINITY, M_PI, copysign, fabs, fmod, sqrt
from libc.stdint cimport int64_t

import numpy as np

from formclosure.edge.closure_region import _PAIR_ROLES, _box_points
from formclosure.model.wrench import FACE_SIGN, FACES


cdef extern from "faces.h" nogil:
    void faces_face_plane_affine(const double *angles, double *offset, double *jacobian)

cdef extern from "force_space.h" nogil:
    void force_space_upper_bound(double gap, double *upper_bound)
    void force_space_internal_bound(const double *angles, double *internal_bound)


# the constants of the references, copied once into C arrays
cdef int _VERTICES[16][4]
cdef int _FREE[32]
cdef int _BASE[32]
cdef int _ROLES[6][4]
cdef int _FACES[4][3]
cdef double _SIGN[4]


def _load_constants():
    vertices, free, base = _box_points()
    for v in range(16):
        for m in range(4):
            _VERTICES[v][m] = int(vertices[v, m])
    for e in range(32):
        _FREE[e], _BASE[e] = int(free[e]), int(base[e])
    for p in range(6):
        for r in range(4):
            _ROLES[p][r] = int(_PAIR_ROLES[p, r])
    for f in range(4):
        _SIGN[f] = float(FACE_SIGN[f])
        for r in range(3):
            _FACES[f][r] = int(FACES[f, r])


_load_constants()


cdef inline double _wrap(double a) noexcept nogil:
    """``a % (2 pi)`` with Python's semantics (the result takes the divisor's sign)."""
    cdef double two_pi = 2.0 * M_PI
    cdef double r = fmod(a, two_pi)
    if r != 0.0:
        if r < 0.0:
            r += two_pi
    else:
        r = copysign(0.0, two_pi)
    return r


cdef inline void _swap_if(double *x, int i, int j) noexcept nogil:
    cdef double t
    if x[i] > x[j]:
        t = x[i]
        x[i] = x[j]
        x[j] = t


cdef double _sorted_angles(const double *a, double *w) noexcept nogil:
    """Four angles wrapped to ``[0, 2 pi)`` and sorted (the sorting network of ``front``)
    into ``w``; returns the largest gap between consecutive ones (the last wraps around)."""
    cdef int k
    for k in range(4):
        w[k] = _wrap(a[k])
    _swap_if(w, 0, 1)
    _swap_if(w, 2, 3)
    _swap_if(w, 0, 2)
    _swap_if(w, 1, 3)
    _swap_if(w, 1, 2)
    return max(w[0] + 2.0 * M_PI - w[3], w[1] - w[0], w[2] - w[1], w[3] - w[2])


cdef double q_f(double gap) noexcept nogil:
    """Q_f (eq. 6) of the largest gap, the generated ``upper_bound`` (any gap)."""
    cdef double q
    force_space_upper_bound(gap, &q)
    return q


cdef void _force_space(const double *a, double *gap, double *q_f, int64_t *case) noexcept nogil:
    """Largest gap, Q_f and the case s of four angles (``force_space.bounds_and_case``)."""
    cdef double s[4]
    cdef double pair[2]
    cdef double q = 0.0, c13, c24
    cdef double g = _sorted_angles(a, s)
    if g < M_PI:
        force_space_upper_bound(min(g, M_PI), &q)
        q = max(q, 0.0)
    pair[0], pair[1] = s[0], s[2]
    force_space_internal_bound(pair, &c13)
    pair[0], pair[1] = s[1], s[3]
    force_space_internal_bound(pair, &c24)
    case[0] = 0
    if g < M_PI:
        case[0] = 1 + (c13 < q - 1e-12) + (c24 < q - 1e-12)
    gap[0] = g
    q_f[0] = q


cdef void _face_planes(
    const double *a, double *det_rows, double *normal_rows, double *normal_z
) noexcept nogil:
    """eq. 5 for the four faces (``face_affine.face_planes``, from the generated
    ``face_plane_affine``): ``(-1)^l det_l = det_rows[l] . tau``, ``n_l = B_l tau + n_z``.
    ``det_rows (4, 4)``, ``normal_rows (4, 2, 4)``, ``normal_z (4,)`` of one set."""
    cdef double three[3]
    cdef double offset[4]
    cdef double jac[12]
    cdef int f, q, v, c
    for f in range(4):
        for v in range(3):
            three[v] = a[_FACES[f][v]]
        faces_face_plane_affine(three, offset, jac)
        for q in range(4):
            det_rows[4 * f + q] = 0.0
            normal_rows[8 * f + q] = 0.0
            normal_rows[8 * f + 4 + q] = 0.0
        for v in range(3):
            c = _FACES[f][v]
            det_rows[4 * f + c] = _SIGN[f] * jac[v]
            normal_rows[8 * f + c] = jac[3 + v]
            normal_rows[8 * f + 4 + c] = jac[6 + v]
        normal_z[f] = offset[3]


cdef void _class_margins(
    const double *rows, const double *lo, const double *hi, double *margin, double *point
) noexcept nogil:
    """``class_margins`` of one set: the best of 48 candidates per class (``margin (2,)``,
    ``point (2, 4)``)."""
    cdef double g[4][4]
    cdef double gram[4][4]
    cdef double corner[16][4]
    cdef double h_corner[16][4]
    cdef double h[4]
    cdef double value[2]
    cdef double shift[2]
    cdef int best[2]
    cdef bint degenerate = False
    cdef int f, m, p, r, v, e, c, b, fa, fb, fc, pa, pb, best_pair = 0
    cdef double norm, gamma, det, worst, u, w, best_worst = -INFINITY
    cdef double x, gap, slope, low, high, acc
    for f in range(4):
        norm = 0.0
        for m in range(4):
            norm += rows[4 * f + m] * rows[4 * f + m]
        norm = sqrt(norm)
        if norm > 0.0:
            for m in range(4):
                g[f][m] = rows[4 * f + m] / norm
        else:
            degenerate = True
            for m in range(4):
                g[f][m] = rows[4 * f + m]
    for f in range(4):
        for c in range(4):
            acc = 0.0
            for m in range(4):
                acc += g[f][m] * g[c][m]
            gram[f][c] = acc
    # the bounding pair (closure_region.bounding_pair)
    for p in range(6):
        fa, fb = _ROLES[p][0], _ROLES[p][1]
        gamma = gram[fa][fb]
        det = max(1.0 - gamma * gamma, 1e-300)
        worst = INFINITY
        for r in range(2, 4):
            fc = _ROLES[p][r]
            u, w = gram[fc][fa], gram[fc][fb]
            worst = min(worst, min(u - gamma * w, w - gamma * u) / det)
        if worst > best_worst:
            best_pair, best_worst = p, worst
    pa, pb = _ROLES[best_pair][0], _ROLES[best_pair][1]
    for v in range(16):
        for m in range(4):
            corner[v][m] = hi[m] if _VERTICES[v][m] else lo[m]
        for f in range(4):
            acc = 0.0
            for m in range(4):
                acc += corner[v][m] * g[f][m]
            h_corner[v][f] = acc
    best[0] = best[1] = 0
    value[0] = value[1] = -INFINITY
    shift[0] = shift[1] = 0.0
    for e in range(48):
        x = 0.0
        if e < 16:
            for f in range(4):
                h[f] = h_corner[e][f]
        else:
            b, m = _BASE[e - 16], _FREE[e - 16]
            gap = h_corner[b][pa] - h_corner[b][pb]
            slope = g[pa][m] - g[pb][m]
            if not fabs(slope) > 1e-14:
                continue
            x = -gap / slope
            if not (x >= 0.0 and x <= hi[m] - lo[m]):
                continue
            for f in range(4):
                h[f] = h_corner[b][f] + g[f][m] * x
        low = min(min(h[0], h[1]), min(h[2], h[3]))
        high = max(max(h[0], h[1]), max(h[2], h[3]))
        if low > value[0]:
            value[0], best[0], shift[0] = low, e, x
        if -high > value[1]:
            value[1], best[1], shift[1] = -high, e, x
    for c in range(2):
        e = best[c]
        if e < 16:
            for m in range(4):
                point[4 * c + m] = corner[e][m]
        else:
            for m in range(4):
                point[4 * c + m] = corner[_BASE[e - 16]][m]
            point[4 * c + _FREE[e - 16]] += shift[c]
        margin[c] = 0.0 if degenerate else value[c]


def force_space_all(
    const double[:, ::1] angles, double[::1] out_gap, double[::1] out_qf, int64_t[::1] out_case
):
    """Stage 1 for ``(S, 4)`` angles into the outputs."""
    cdef Py_ssize_t k
    with nogil:
        for k in range(angles.shape[0]):
            _force_space(&angles[k, 0], &out_gap[k], &out_qf[k], &out_case[k])


def closure_all(
    const double[:, ::1] angles,
    const double[:, ::1] lo,
    const double[:, ::1] hi,
    double[:, :, ::1] det_rows,
    double[:, :, :, ::1] normal_rows,
    double[:, ::1] normal_z,
    double[:, ::1] margin,
    double[:, :, ::1] point,
):
    """Face planes and stage 2 for ``(S, 4)`` edge sets into the outputs."""
    cdef Py_ssize_t k
    with nogil:
        for k in range(angles.shape[0]):
            _face_planes(&angles[k, 0], &det_rows[k, 0, 0], &normal_rows[k, 0, 0, 0], &normal_z[k, 0])
            _class_margins(&det_rows[k, 0, 0], &lo[k, 0], &hi[k, 0], &margin[k, 0], &point[k, 0, 0])


def bounds_and_case(angles):
    """``force_space.bounds_and_case`` for ``(S, 4)`` angles."""
    a = np.ascontiguousarray(angles, dtype=float).reshape(-1, 4)
    n = a.shape[0]
    gap, q_f, case = np.empty(n), np.empty(n), np.empty(n, np.int64)
    force_space_all(a, gap, q_f, case)
    return gap, q_f, case


def planes_and_margins(angles, lo, hi):
    """``face_planes`` and ``class_margins`` of ``(S, 4)`` edge sets: planes, margin, point."""
    a = np.ascontiguousarray(angles, dtype=float).reshape(-1, 4)
    n = a.shape[0]
    det_rows, normal_rows = np.empty((n, 4, 4)), np.empty((n, 4, 2, 4))
    normal_z, margin, point = np.empty((n, 4)), np.empty((n, 2)), np.empty((n, 2, 4))
    closure_all(
        a,
        np.ascontiguousarray(lo, dtype=float).reshape(-1, 4),
        np.ascontiguousarray(hi, dtype=float).reshape(-1, 4),
        det_rows,
        normal_rows,
        normal_z,
        margin,
        point,
    )
    from formclosure.model.face_affine import FacePlanes  # (the staged steps' type)

    return FacePlanes(det_rows, normal_rows, normal_z), margin, point
