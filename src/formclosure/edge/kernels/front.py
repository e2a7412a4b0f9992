"""The first two stages of the batched Algorithm 2 compiled with numba, one edge set at a time.

Stage 1 (force space: the largest gap, Q_f of eq. 6 and the case s of Prop. 2), the face planes
of eq. 5 (``face_affine.face_planes``) and stage 2 (``closure_region.class_margins``: the
16 box vertices and the 32 bounding-pair points per set).  Same quantities, candidates,
tolerances and tie-breaking as the NumPy functions, which stay the reference
(``tests/test_compiled.py`` compares them); the NumPy path pays for about a hundred array
operations per call whatever the batch size, which is most of the time of a single set.
The formulas are the generated scalar kernels (``generated/scalar``, from ``derivation/``),
compiled here.
"""

from __future__ import annotations

import numpy as np

from formclosure.base.kernel_cache import njit
from formclosure.edge.closure_region import _PAIR_ROLES, _box_points
from formclosure.generated.scalar import faces as faces_kernels
from formclosure.generated.scalar import force_space as force_kernels
from formclosure.model.face_affine import FACE_SIGN, FACES, FacePlanes

_VERTICES, _FREE, _BASE = (np.ascontiguousarray(x) for x in _box_points())
_FACES = np.ascontiguousarray(FACES)
_ROLES = np.ascontiguousarray(_PAIR_ROLES)
_SIGN = np.ascontiguousarray(FACE_SIGN)
# the generated scalar kernels, compiled
_face_plane_affine = njit(faces_kernels.face_plane_affine)
_q_f = njit(force_kernels.upper_bound)
_internal_bound = njit(force_kernels.internal_bound)


@njit
def sorted_angles(a):
    """Four angles wrapped to ``[0, 2 pi)`` and sorted (a sorting network), and the largest
    gap between consecutive ones (the last wraps around)."""
    two_pi = 2.0 * np.pi
    w0, w1, w2, w3 = a[0] % two_pi, a[1] % two_pi, a[2] % two_pi, a[3] % two_pi
    if w0 > w1:
        w0, w1 = w1, w0
    if w2 > w3:
        w2, w3 = w3, w2
    if w0 > w2:
        w0, w2 = w2, w0
    if w1 > w3:
        w1, w3 = w3, w1
    if w1 > w2:
        w1, w2 = w2, w1
    return w0, w1, w2, w3, max(w0 + two_pi - w3, w1 - w0, w2 - w1, w3 - w2)


@njit
def _force_space(a, out_gap, out_qf, out_case, k):
    """Largest gap, Q_f and the case s of four angles (``force_space.bounds_and_case``)."""
    s0, s1, s2, s3, g = sorted_angles(a)
    q_f = max(_q_f(min(g, np.pi)), 0.0) if g < np.pi else 0.0
    c13 = _internal_bound((s0, s2))
    c24 = _internal_bound((s1, s3))
    case = 0
    if g < np.pi:
        case = 1 + int(c13 < q_f - 1e-12) + int(c24 < q_f - 1e-12)
    out_gap[k] = g
    out_qf[k] = q_f
    out_case[k] = case


@njit
def _face_planes(a, det_rows, normal_rows, normal_z, k):
    """eq. 5 for the four faces (``face_affine.face_planes``, from the generated
    ``face_plane_affine``): ``(-1)^l det_l = det_rows[l] . tau``, ``n_l = B_l tau + n_z``."""
    for f in range(4):
        i, j, m = _FACES[f, 0], _FACES[f, 1], _FACES[f, 2]
        offset, jac = _face_plane_affine((a[i], a[j], a[m]))
        for q in range(4):
            det_rows[k, f, q] = 0.0
            normal_rows[k, f, 0, q] = 0.0
            normal_rows[k, f, 1, q] = 0.0
        for v, c in enumerate((i, j, m)):
            det_rows[k, f, c] = _SIGN[f] * jac[v]
            normal_rows[k, f, 0, c] = jac[3 + v]
            normal_rows[k, f, 1, c] = jac[6 + v]
        normal_z[k, f] = offset[3]


@njit
def _class_margins(rows, lo, hi, margin, point, k):
    """``class_margins`` of one set: the best of 48 candidates per class."""
    g = np.zeros((4, 4))
    degenerate = False
    for f in range(4):
        norm = 0.0
        for m in range(4):
            norm += rows[f, m] * rows[f, m]
        norm = np.sqrt(norm)
        if norm > 0.0:
            for m in range(4):
                g[f, m] = rows[f, m] / norm
        else:
            degenerate = True
            for m in range(4):
                g[f, m] = rows[f, m]
    # the bounding pair (closure_region.bounding_pair)
    gram = g @ g.T
    best_pair, best_worst = 0, -np.inf
    for p in range(6):
        fa, fb = _ROLES[p, 0], _ROLES[p, 1]
        gamma = gram[fa, fb]
        det = max(1.0 - gamma * gamma, 1e-300)
        worst = np.inf
        for r in range(2, 4):
            fc = _ROLES[p, r]
            u, v = gram[fc, fa], gram[fc, fb]
            worst = min(worst, min(u - gamma * v, v - gamma * u) / det)
        if worst > best_worst:
            best_pair, best_worst = p, worst
    pa, pb = _ROLES[best_pair, 0], _ROLES[best_pair, 1]
    corner = np.empty((16, 4))
    h_corner = np.empty((16, 4))
    for v in range(16):
        for m in range(4):
            corner[v, m] = hi[m] if _VERTICES[v, m] else lo[m]
        for f in range(4):
            h = 0.0
            for m in range(4):
                h += corner[v, m] * g[f, m]
            h_corner[v, f] = h
    best = np.zeros(2, np.int64)
    value = np.full(2, -np.inf)
    shift = np.zeros(2)
    h = np.empty(4)
    for e in range(48):
        x = 0.0
        if e < 16:
            for f in range(4):
                h[f] = h_corner[e, f]
        else:
            b, m = _BASE[e - 16], _FREE[e - 16]
            gap = h_corner[b, pa] - h_corner[b, pb]
            slope = g[pa, m] - g[pb, m]
            if not abs(slope) > 1e-14:
                continue
            x = -gap / slope
            if not (x >= 0.0 and x <= hi[m] - lo[m]):
                continue
            for f in range(4):
                h[f] = h_corner[b, f] + g[f, m] * x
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
                point[k, c, m] = corner[e, m]
        else:
            for m in range(4):
                point[k, c, m] = corner[_BASE[e - 16], m]
            point[k, c, _FREE[e - 16]] += shift[c]
        margin[k, c] = 0.0 if degenerate else value[c]


@njit
def force_space_all(angles, out_gap, out_qf, out_case):
    """Stage 1 for ``(S, 4)`` angles into the outputs."""
    for k in range(angles.shape[0]):
        _force_space(angles[k], out_gap, out_qf, out_case, k)


@njit
def closure_all(angles, lo, hi, det_rows, normal_rows, normal_z, margin, point):
    """Face planes and stage 2 for ``(S, 4)`` edge sets into the outputs."""
    for k in range(angles.shape[0]):
        _face_planes(angles[k], det_rows, normal_rows, normal_z, k)
        _class_margins(det_rows[k], lo[k], hi[k], margin, point, k)


def bounds_and_case(angles: np.ndarray):
    """``force_space.bounds_and_case`` for ``(S, 4)`` angles."""
    n = angles.shape[0]
    gap, q_f, case = np.empty(n), np.empty(n), np.empty(n, np.int64)
    force_space_all(np.ascontiguousarray(angles, dtype=float), gap, q_f, case)
    return gap, q_f, case


def planes_and_margins(angles: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """``face_planes`` and ``class_margins`` of ``(S, 4)`` edge sets: planes, margin, point."""
    n = angles.shape[0]
    det_rows, normal_rows = np.empty((n, 4, 4)), np.empty((n, 4, 2, 4))
    normal_z, margin, point = np.empty((n, 4)), np.empty((n, 2)), np.empty((n, 2, 4))
    closure_all(
        np.ascontiguousarray(angles, dtype=float),
        np.ascontiguousarray(lo, dtype=float),
        np.ascontiguousarray(hi, dtype=float),
        det_rows,
        normal_rows,
        normal_z,
        margin,
        point,
    )
    return FacePlanes(det_rows, normal_rows, normal_z), margin, point
