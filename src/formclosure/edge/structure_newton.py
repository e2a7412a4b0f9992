"""Newton's method on the Lagrange system (eq. 26-27) of an identified optimality structure.

A structure of Algorithm 2 is a set A of active faces (at the common distance t = Q) and a set
of torques fixed at an extreme; the rest S are free.  Its optimum solves

    D_l(tau) - t = 0            for l in A                (the faces at equal distance)
    sum_l mu_l dD_l / dtau_m = 0  for m in S                (eq. 26-27, objective one face)
    sum_l mu_l = 1,  tau_m = its extreme for m not in S,  mu_l = 0 for l not in A

in the unknowns ``x = (tau, mu, t)``: nine equations for nine unknowns whatever the structure,
so all problems are solved by one batched linear solve per step.  Started at an interior-point
iterate (which knows A, S and the multipliers to about 1e-9), two or three steps reach machine
precision.  Where a structure is degenerate (more active faces than the free torques need)
the Jacobian is singular and the step is the least-squares one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from formclosure.base.backend import backend_in_use
from formclosure.edge.constants import STEPS
from formclosure.edge.interior_point import _compiled
from formclosure.model.face_affine import ClassFaces

PINV_RCOND = 1e-12
BACKWARD_TOL = 1e-10  # relative backward error above which a solve counts as singular


@dataclass(frozen=True)
class Structure:
    """Which faces are active and which torques sit at which extreme, per problem."""

    active: np.ndarray  # (N, 4) bool, faces at distance Q
    at_lower: np.ndarray  # (N, 4) bool
    at_upper: np.ndarray  # (N, 4) bool

    @property
    def fixed(self) -> np.ndarray:
        return self.at_lower | self.at_upper


THRESHOLDS = (1e-6, 1e-4, 1e-2)  # relative distances read as "active" by the retries


def identify(faces: ClassFaces, lo, hi, ipm) -> Structure:
    """The structure an interior-point iterate points at: a face or bound is active where its
    multiplier exceeds its slack (strict complementarity at the limit)."""
    c = faces.distances(ipm.tau) - ipm.t[:, None]
    return Structure(
        ipm.face_multipliers > c,
        ipm.lower_multipliers > ipm.tau - lo,
        ipm.upper_multipliers > hi - ipm.tau,
    )


def nearby_structures(faces: ClassFaces, lo, hi, tau) -> list[Structure]:
    """Structures read from distances alone: faces within ``eps`` (relative) of the least one
    and torques within ``eps`` of the range's width from an extreme, for each threshold."""
    d = faces.distances(tau)
    q = d.min(axis=1, keepdims=True)
    width = np.maximum(hi - lo, 1e-300)
    out = []
    for eps in THRESHOLDS:
        out.append(
            Structure(
                d - q <= eps * np.maximum(np.abs(q), 1e-300),
                tau - lo <= eps * width,
                hi - tau <= eps * width,
            )
        )
    return out


def _residual_and_jacobian(faces: ClassFaces, x, structure: Structure, bound):
    n = x.shape[0]
    tau, mu, t = x[:, :4], x[:, 4:8], x[:, 8]
    der = faces.derivatives(tau)
    active, fixed = structure.active, structure.fixed
    eye = np.eye(4)
    res = np.empty((n, 9))
    jac = np.zeros((n, 9, 9))
    # face rows: D_l - t on active faces, mu_l elsewhere
    res[:, :4] = np.where(active, der.d - t[:, None], mu)
    jac[:, :4, :4] = np.where(active[:, :, None], der.grad, 0.0)
    jac[:, :4, 4:8] = np.where(active[:, :, None], 0.0, eye)
    jac[:, :4, 8] = np.where(active, -1.0, 0.0)
    # torque rows: stationarity in the free torques, tau_m - extreme for the fixed ones
    hess = der.weighted_hessian(mu)
    res[:, 4:8] = np.where(fixed, tau - bound, np.matmul(mu[:, None, :], der.grad)[:, 0])
    jac[:, 4:8, :4] = np.where(fixed[:, :, None], eye, hess)
    jac[:, 4:8, 4:8] = np.where(fixed[:, :, None], 0.0, np.swapaxes(der.grad, 1, 2))
    res[:, 8] = mu.sum(axis=1) - 1.0
    jac[:, 8, 4:8] = 1.0
    return res, jac


def _least_squares_step(jac: np.ndarray, res: np.ndarray) -> np.ndarray:
    """Least-squares (minimum-norm) solutions of ``jac step = res`` by batched SVD."""
    return np.matmul(np.linalg.pinv(jac, rcond=PINV_RCOND), res[:, :, None])[..., 0]


def _newton_steps(faces: ClassFaces, x: np.ndarray, structure: Structure, bound) -> np.ndarray:
    """``STEPS`` Newton steps on every problem's system (the NumPy reference)."""
    for _ in range(STEPS):
        res, jac = _residual_and_jacobian(faces, x, structure, bound)
        finite = np.all(np.isfinite(res), axis=1) & np.all(np.isfinite(jac), axis=(1, 2))
        res = np.where(finite[:, None], res, 0.0)
        jac = np.where(finite[:, None, None], jac, np.eye(9))
        if np.abs(res).max(initial=0.0) <= 1e-15:  # an empty batch too
            break
        singular = np.linalg.det(jac) == 0.0
        step = np.zeros_like(res)
        ok = np.flatnonzero(~singular)
        step[ok] = np.linalg.solve(jac[ok], res[ok][:, :, None])[..., 0]
        # backward error of the solve: a near-singular (degenerate) structure takes the
        # least-squares step instead
        err = np.abs(np.matmul(jac, step[:, :, None])[..., 0] - res).max(axis=1)
        size = np.abs(jac).max(axis=(1, 2)) * np.abs(step).max(axis=1) + np.abs(res).max(axis=1)
        bad = singular | ~(err <= BACKWARD_TOL * size)
        if bad.any():
            step[bad] = _least_squares_step(jac[bad], res[bad])
        x = x - step
    return x


def polish(
    faces: ClassFaces,
    lo: np.ndarray,
    hi: np.ndarray,
    tau: np.ndarray,
    mu: np.ndarray,
    t: np.ndarray,
    structure: Structure,
    backend: str | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Newton steps on the structure's Lagrange system; returns torques and multipliers.

    A step is kept only where it does not lower the quality ``min_l D_l`` by more than
    rounding, so a wrongly identified structure leaves the start as it was.
    """
    # a free torque in no active face does not matter to the structure: keep it where it is
    in_active = (structure.active[:, :, None] & (np.arange(4)[None, :, None] != np.arange(4))).any(
        axis=1
    )
    structure = Structure(
        structure.active,
        structure.at_lower | ~in_active & ~structure.at_upper,
        structure.at_upper,
    )
    bound = np.where(structure.at_upper, hi, np.where(in_active, lo, tau))
    x = np.concatenate([np.where(structure.fixed, bound, tau), mu, t[:, None]], axis=1)
    start_q = faces.distances(np.clip(tau, lo, hi)).min(axis=1)
    if backend_in_use(backend) == "compiled":
        x = np.ascontiguousarray(x)
        with np.errstate(all="ignore"):
            _compiled().newton_all(
                np.ascontiguousarray(faces.rows),
                np.ascontiguousarray(faces.nz),
                np.ascontiguousarray(faces.btb),
                x,
                np.ascontiguousarray(structure.active),
                np.ascontiguousarray(structure.fixed),
                np.ascontiguousarray(bound, dtype=float),
                STEPS,
            )
    else:
        x = _newton_steps(faces, x, structure, bound)
    new_tau = np.clip(x[:, :4], lo, hi)
    new_q = faces.distances(new_tau).min(axis=1)
    better = np.where(np.isnan(new_q), -np.inf, new_q) >= start_q - 1e-14 * (1.0 + np.abs(start_q))
    out_tau = np.where(better[:, None], new_tau, np.clip(tau, lo, hi))
    out_mu = np.where(better[:, None], x[:, 4:8], mu)
    return out_tau, out_mu
