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
def _vertex_systems() -> list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """Candidate vertices grouped by the number k of active faces.

    Per group: active faces ``(S, k)``, fixed contacts ``(S, 5 - k)``, free contacts
    ``(S, k - 1)`` and the extremes of the fixed contacts ``(2^(5-k), 5 - k)`` (1 = upper).
    """
    out = []
    for k in range(1, 5):
        rows = [
            (faces, fixed, tuple(m for m in range(4) if m not in fixed))
            for faces in combinations(range(4), k)
            for fixed in combinations(range(4), 5 - k)
        ]
        faces, fixed, free = (np.array([r[i] for r in rows], dtype=int) for i in range(3))
        sides = np.array(list(product((0, 1), repeat=5 - k)), dtype=bool)
        out.append((faces, fixed, free.reshape(len(rows), k - 1), sides))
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
    taus = []
    for faces, fixed, free, sides in _vertex_systems():
        n_sys, n_sides = fixed.shape[0], sides.shape[0]
        tau = np.zeros((n_sys, n_sides, 4))
        vals = np.where(sides[None], hi[fixed][:, None, :], lo[fixed][:, None, :])
        np.put_along_axis(tau, np.repeat(fixed[:, None, :], n_sides, axis=1), vals, axis=2)
        if free.shape[1]:
            gf = g[faces]  # (S, k, 4)
            # g_f . tau - t = 0 on the active faces: unknowns tau_free and t
            mat = np.concatenate(
                [
                    np.take_along_axis(gf, free[:, None, :].repeat(gf.shape[1], 1), axis=2),
                    -np.ones(gf.shape[:2] + (1,)),
                ],
                axis=2,
            )
            g_fixed = np.take_along_axis(gf, fixed[:, None, :].repeat(gf.shape[1], 1), axis=2)
            rhs = -np.einsum("skf,snf->skn", g_fixed, vals)
            ok = np.abs(np.linalg.det(mat)) > 1e-14
            sol = np.full((n_sys, mat.shape[1], n_sides), np.nan)
            if ok.any():
                sol[ok] = np.linalg.solve(mat[ok], rhs[ok])
            free_vals = np.transpose(sol[:, :-1, :], (0, 2, 1))
            np.put_along_axis(tau, np.repeat(free[:, None, :], n_sides, axis=1), free_vals, axis=2)
        taus.append(tau.reshape(-1, 4))
    tau = np.concatenate(taus)
    inside = np.all((tau >= lo - 1e-12) & (tau <= hi + 1e-12), axis=1)
    tau = np.clip(tau[inside], lo, hi)
    values = np.min(tau @ g.T, axis=1)
    k = int(np.argmax(values))
    return float(values[k]), tau[k]
