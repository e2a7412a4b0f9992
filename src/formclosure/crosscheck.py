"""Independent optimisers for cross-checking the analytic edge-optimal grasp.

- :func:`ipopt_edge_optimal`: IPOPT on ``max t  s.t.  c (-1)^l det_l(tau) >= t |n_l(tau)|``
  built from the generated CasADi face kernels, once per orientation class ``c``, each started
  from the best point of a fixed grid in the torque box (never from the analytic answer).  Inside
  a class the feasible sets are second-order cones (MATH.md), so every local optimum with
  ``t > 0`` is the class optimum and the better class is the global edge optimum.
- :func:`brute_force_edge_optimal`: the paper's check, every combination of ``samples`` points
  per edge, vectorised.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cache
from itertools import product

import casadi as ca
import numpy as np

from formclosure.closure_region import class_margin
from formclosure.edge_optimal import EdgeOptimalResult
from formclosure.edge_table import EdgeTable
from formclosure.force_space import force_space
from formclosure.generated.casadi import faces as faces_ca
from formclosure.wrench import FACE_SIGN, FACES, ORIENTATIONS, class_quality, quality

START_GRID = 5  # points per torque in the grid that seeds IPOPT


@cache
def _solver() -> ca.Function:
    """IPOPT for one class; parameters: four angles and the orientation c."""
    tau = ca.SX.sym("tau", 4)
    t = ca.SX.sym("t")
    par = ca.SX.sym("p", 5)
    cons = []
    for l_face, verts in enumerate(FACES):
        ang = ca.vertcat(*[par[v] for v in verts])
        trq = ca.vertcat(*[tau[v] for v in verts])
        plane = faces_ca.face_plane(ang, trq)
        norm = ca.sqrt(ca.sumsqr(plane[1:4]))
        cons.append(par[4] * FACE_SIGN[l_face] * plane[0] - t * norm)
    nlp = {"x": ca.vertcat(tau, t), "p": par, "f": -t, "g": ca.vertcat(*cons)}
    opts = {
        "print_time": False,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "ipopt.tol": 1e-12,
        "ipopt.constr_viol_tol": 1e-12,
        "ipopt.bound_relax_factor": 0.0,
        "ipopt.max_iter": 500,
    }
    return ca.nlpsol("formclosure_ipopt", "ipopt", nlp, opts)


def _grid(lo: np.ndarray, hi: np.ndarray, n: int) -> np.ndarray:
    axes = [np.linspace(a, b, n) for a, b in zip(lo, hi, strict=True)]
    return np.array(list(product(*axes)))


def ipopt_contacts(angles, lo, hi) -> tuple[float, np.ndarray, str]:
    """IPOPT optimum of four contacts: (quality, torques, status)."""
    angles = np.asarray(angles, dtype=float)
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    grid = _grid(lo, hi, START_GRID)
    best = (0.0, 0.5 * (lo + hi), "no form closure found from the start grid")
    for c in ORIENTATIONS:
        # start: the best of a fixed grid and of the deepest point of the linear closure region
        starts = np.vstack([grid, class_margin(angles, lo, hi, c)[1]])
        q = class_quality(angles, starts, c)
        k = int(np.argmax(q))
        if not q[k] > 0.0:
            continue
        sol = _solver()(
            x0=np.append(starts[k], q[k]),
            p=np.append(angles, c),
            lbx=np.append(lo, 0.0),
            ubx=np.append(hi, np.inf),
            lbg=0.0,
            ubg=np.inf,
        )
        tau = np.clip(np.array(sol["x"]).ravel()[:4], lo, hi)
        value = float(class_quality(angles, tau, c))
        status = _solver().stats()["return_status"]
        if value > best[0]:
            best = (value, tau, f"ipopt: {status}")
    return best


def ipopt_edge_optimal(table: EdgeTable, edges: Sequence[int | str]) -> EdgeOptimalResult:
    """Edge-optimal grasp by IPOPT, one solve per orientation class (same result type)."""
    idx, angles, lo, hi = table.contact_data(edges)
    value, tau, status = ipopt_contacts(angles, lo, hi)
    return EdgeOptimalResult(value, tau, idx, status, force_space(angles).upper_bound)


def brute_force_contacts(angles, lo, hi, samples: int = 50) -> tuple[float, np.ndarray]:
    """Best of ``samples`` evenly spaced points per edge over all combinations."""
    angles = np.asarray(angles, dtype=float)
    axes = [np.linspace(a, b, samples) for a, b in zip(lo, hi, strict=True)]
    rest = np.array(list(product(*axes[1:])))
    best_q, best_t = -1.0, np.asarray(lo, dtype=float).copy()
    for t0 in axes[0]:
        pts = np.column_stack([np.full(len(rest), t0), rest])
        q = quality(angles, pts)
        k = int(np.argmax(q))
        if q[k] > best_q:
            best_q, best_t = float(q[k]), pts[k]
    return max(best_q, 0.0), best_t


def brute_force_edge_optimal(
    table: EdgeTable, edges: Sequence[int | str], samples: int = 50
) -> EdgeOptimalResult:
    """The paper's brute-force check with ``samples`` points per edge (same result type)."""
    idx, angles, lo, hi = table.contact_data(edges)
    value, tau = brute_force_contacts(angles, lo, hi, samples)
    status = f"brute force, {samples} samples per edge"
    return EdgeOptimalResult(value, tau, idx, status, force_space(angles).upper_bound)
