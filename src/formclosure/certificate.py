"""Optimality certificate of a candidate (KKT conditions of max min_l D_l over the box).

Inside one orientation class each D_l is a positive affine function over the norm of an affine
one, hence pseudo-concave where positive; the minimum of pseudo-concave functions over a box is
globally maximised at any point where multipliers ``mu >= 0`` (``sum mu = 1``) on the active
faces make ``sum mu_l grad D_l`` a normal of the box.  Finding such multipliers (a non-negative
least-squares problem) certifies that no better grasp exists on these edges in this class.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import nnls

from formclosure.wrench import face_distances, face_gradients

FACE_TOL = 1e-8
BOUND_TOL = 1e-10
RESIDUAL_TOL = 1e-6


@dataclass(frozen=True)
class Certificate:
    certified: bool
    residual: float
    active_faces: tuple[int, ...]
    at_lower: tuple[int, ...]
    at_upper: tuple[int, ...]
    multipliers: tuple[float, ...]


def certify(angles, lo, hi, orientation: float, torques: np.ndarray) -> Certificate:
    """KKT certificate for ``torques`` in the given orientation class."""
    d = face_distances(angles, torques, orientation)
    q = float(np.min(d))
    active = np.flatnonzero(d <= q + FACE_TOL * max(1.0, abs(q)))
    width = np.maximum(hi - lo, 1e-300)
    at_lo = np.flatnonzero(torques - lo <= BOUND_TOL * np.maximum(1.0, width))
    at_hi = np.flatnonzero(hi - torques <= BOUND_TOL * np.maximum(1.0, width))
    if q <= 0:
        return Certificate(False, np.inf, tuple(active), tuple(at_lo), tuple(at_hi), ())
    grad = face_gradients(angles, torques, orientation)
    cols = [np.append(grad[f], 1.0) for f in active]
    cols += [np.append(np.eye(4)[m], 0.0) for m in at_lo]
    cols += [np.append(-np.eye(4)[m], 0.0) for m in at_hi]
    mat = np.array(cols).T
    target = np.array([0.0, 0.0, 0.0, 0.0, 1.0])
    sol, residual = nnls(mat, target)
    scale = max(1.0, float(np.max(np.abs(grad[active]))))
    ok = bool(residual <= RESIDUAL_TOL * scale)
    return Certificate(
        ok,
        float(residual),
        tuple(int(f) for f in active),
        tuple(int(m) for m in at_lo),
        tuple(int(m) for m in at_hi),
        tuple(float(v) for v in sol[: len(active)]),
    )
