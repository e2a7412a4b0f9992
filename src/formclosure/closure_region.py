"""Does an orientation class hold any form-closure grasp on the edges? (exact, closed form)

Inside class ``c`` the origin is strictly inside P_w exactly when ``c (-1)^l det_l(tau) > 0`` for
the four faces, and each ``det_l`` is linear in the torques (eq. 5).  So the class holds a
form-closure grasp iff the linear programme ``max t  s.t.  t <= g_l . tau,  tau in the box``
(``g_l`` the normalised face determinants) has a positive optimum.  Its optimum is at a vertex:
five active constraints among the four ``g_l`` and the torque bounds.  All vertices are
enumerated and solved as small linear systems; no iterative solver is involved.
"""

from __future__ import annotations

from functools import cache
from itertools import combinations, product

import numpy as np

from formclosure.wrench import FACE_SIGN, face_planes

POSITIVE_TOL = 1e-12


def determinant_rows(angles: np.ndarray) -> np.ndarray:
    """``(4, 4)``: det_l(tau) = rows[l] . tau for the four faces."""
    eye = np.eye(4)
    return np.stack([face_planes(angles, eye[m])[:, 0] for m in range(4)], axis=-1)


@cache
def _vertex_systems():
    """(active faces, fixed contacts, free contacts) of every candidate vertex."""
    out = []
    for k in range(1, 5):
        for faces in combinations(range(4), k):
            for fixed in combinations(range(4), 5 - k):
                free = tuple(m for m in range(4) if m not in fixed)
                out.append((faces, fixed, free))
    return out


def class_margin(angles, lo, hi, orientation: float) -> tuple[float, np.ndarray]:
    """max over the box of min_l of the normalised signed determinants, and a maximiser.

    A positive margin means form closure in this class; the maximiser is a point deep inside
    the closure region, found from the linear structure alone.
    """
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    rows = orientation * FACE_SIGN[:, None] * determinant_rows(np.asarray(angles, dtype=float))
    norms = np.linalg.norm(rows, axis=1)
    if np.any(norms == 0.0):
        return 0.0, 0.5 * (lo + hi)
    g = rows / norms[:, None]
    best, best_tau = -np.inf, 0.5 * (lo + hi)
    for faces, fixed, free in _vertex_systems():
        sides = np.array(list(product((0, 1), repeat=len(fixed))), dtype=bool)
        tau = np.zeros((len(sides), 4))
        tau[:, list(fixed)] = np.where(sides, hi[list(fixed)], lo[list(fixed)])
        if free:
            gf = g[list(faces)]
            # g_f . tau - t = 0 on the active faces: unknowns tau_free and t
            mat = np.hstack([gf[:, list(free)], -np.ones((len(faces), 1))])
            if abs(np.linalg.det(mat)) < 1e-14:
                continue
            rhs = -(tau[:, list(fixed)] @ gf[:, list(fixed)].T)
            sol = np.linalg.solve(mat, rhs.T).T
            tau[:, list(free)] = sol[:, :-1]
            ok = np.all((tau >= lo - 1e-12) & (tau <= hi + 1e-12), axis=1)
            tau = np.clip(tau[ok], lo, hi)
        if tau.shape[0] == 0:
            continue
        values = np.min(tau @ g.T, axis=1)
        k = int(np.argmax(values))
        if values[k] > best:
            best, best_tau = float(values[k]), tau[k]
    return best, best_tau


def class_has_closure(angles, lo, hi, orientation: float) -> bool:
    """True when some torques in the box give form closure in this orientation class."""
    return class_margin(angles, lo, hi, orientation)[0] > POSITIVE_TOL
