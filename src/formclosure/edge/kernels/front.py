"""The numba helpers of stages 1-2 that the search's numba kernels (``search.kernels.bounds``)
call: sorted angles, Q_f and the face planes of eq. 5, one edge set at a time.

Stages 1-2 of the batched Algorithm 2 themselves run compiled ahead of time
(``_front.pyx``); these go when the search's bound kernels are compiled ahead of time too.
The formulas are the generated scalar kernels (``generated/scalar``, from ``derivation/``).
"""

from __future__ import annotations

import numpy as np

from formclosure.base.kernel_cache import njit
from formclosure.generated.scalar import faces as faces_kernels
from formclosure.generated.scalar import force_space as force_kernels
from formclosure.model.face_affine import FACE_SIGN, FACES

_FACES = np.ascontiguousarray(FACES)
_SIGN = np.ascontiguousarray(FACE_SIGN)
# the generated scalar kernels, compiled
_face_plane_affine = njit(faces_kernels.face_plane_affine)
_q_f = njit(force_kernels.upper_bound)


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
