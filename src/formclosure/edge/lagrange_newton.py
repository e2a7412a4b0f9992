"""Newton's method on the Lagrange system (eq. 26-27) of one optimality structure.

For free torques S and active faces A the optimum satisfies ``D_a = D_b`` on A and
``sum_l mu_l grad_S D_l = 0`` with ``sum mu = 1`` (eq. 26-27 with the objective one of the
faces): ``|S| + |A|`` equations in the unknowns ``tau_S`` and ``mu``.  Started from a candidate
whose structure is known up to one released bound, a few Newton steps land on the optimum of
that structure; the certificate then decides whether it is the global one.  Second derivatives
are central differences of the generated face gradients.
"""

from __future__ import annotations

import numpy as np

from formclosure.model.wrench import face_distances, face_gradients

STEP = 1e-6


def _system(angles, orientation, tau, mu, free, active):
    d = face_distances(angles, tau, orientation)
    g = face_gradients(angles, tau, orientation)
    eq_faces = d[active[0]] - d[active[1:]]
    eq_grad = mu @ g[active][:, free]
    return np.concatenate([eq_faces, eq_grad, [mu.sum() - 1.0]]), g


def solve_structure(
    angles, lo, hi, orientation: float, start: np.ndarray, free, active, iterations: int = 12
) -> np.ndarray | None:
    """Optimum of the structure (free torques, active faces) near ``start``, or None."""
    free = np.asarray(sorted(free), dtype=int)
    active = np.asarray(sorted(active), dtype=int)
    s, k = free.size, active.size
    if s == 0 or k < 2 or k > s + 1:
        return None
    tau = np.array(start, dtype=float)
    g = face_gradients(angles, tau, orientation)[active][:, free]
    # multipliers: least squares of sum mu g = 0, sum mu = 1
    mat = np.vstack([g.T, np.ones(k)])
    mu = np.linalg.lstsq(mat, np.append(np.zeros(s), 1.0), rcond=None)[0]
    for _ in range(iterations):
        res, grad = _system(angles, orientation, tau, mu, free, active)
        if not np.all(np.isfinite(res)):
            return None
        if np.max(np.abs(res)) < 1e-13:
            break
        jac = np.zeros((res.size, s + k))
        jac[: k - 1, :s] = grad[active[0]][free] - grad[active[1:]][:, free]
        for col, m in enumerate(free):
            h = STEP * (1.0 + abs(tau[m]))
            up, down = tau.copy(), tau.copy()
            up[m] += h
            down[m] -= h
            dg = face_gradients(angles, up, orientation) - face_gradients(angles, down, orientation)
            jac[k - 1 : k - 1 + s, col] = mu @ (dg[active][:, free] / (2 * h))
        jac[k - 1 : k - 1 + s, s:] = grad[active][:, free].T
        jac[-1, s:] = 1.0
        try:
            step = np.linalg.solve(jac, res)
        except np.linalg.LinAlgError:
            return None
        tau[free] -= step[:s]
        mu = mu - step[s:]
        if np.any(tau < lo - 1e-9) or np.any(tau > hi + 1e-9) or not np.all(np.isfinite(tau)):
            return None
    tau = np.clip(tau, lo, hi)
    return tau
