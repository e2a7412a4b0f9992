"""Primal-dual interior-point method for ``max t  s.t.  D_l(tau) >= t, tau in the box``.

Within one orientation class every ``D_l`` is pseudo-concave (MATH.md), so the super-level sets
of ``Q = min_l D_l`` are convex and a local method that climbs from a point with ``Q > 0`` ends
at the class optimum.  This is the step that finds *which* optimality structure of Algorithm 2
holds (which torques sit at an extreme, which faces are at distance Q) without enumerating
them; ``structure_newton`` then solves that structure's Lagrange system exactly and
``certificate`` proves it.

Many problems (edge set, class) are solved in lock-step.  Each iteration solves the condensed
Newton system ``M dx = rhs`` in ``x = (tau, t)`` (``M = H + J^T Z C^-1 J``) for all of them by
one batched eigendecomposition (eigenvalues replaced by their absolute values where the
Lagrangian Hessian makes ``M`` indefinite), then takes a fraction-to-the-boundary step with a
backtracking line search on the barrier function, trying eight step lengths at once.
Problems that have converged leave the batch.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from formclosure.base.backend import backend_in_use
from formclosure.edge.certificate import below_level
from formclosure.edge.constants import (  # (the compiled kernel reads the same ones)
    ARMIJO,
    BARRIER_TOL,
    DAMP0,
    FIXED_WIDTH,
    KAPPA,
    MAX_DAMPING,
    MAX_ITERATIONS,
    MU_FACTOR,
    MU_MIN,
    MU_START,
    TOLERANCE,
)
from formclosure.model.face_affine import ClassFaces

TRIALS = 0.5 ** np.arange(8)  # step lengths tried at once, as fractions of the longest


@dataclass(frozen=True)
class InteriorPointResult:
    """Per problem: the last iterate, its multipliers and whether the method converged."""

    tau: np.ndarray  # (N, 4)
    t: np.ndarray  # (N,)
    face_multipliers: np.ndarray  # (N, 4) z_l of D_l >= t
    lower_multipliers: np.ndarray  # (N, 4)
    upper_multipliers: np.ndarray  # (N, 4)
    converged: np.ndarray  # (N,) bool
    iterations: np.ndarray  # (N,) int
    below_cutoff: np.ndarray | None = None  # (N,) bool: proven not to reach the cutoff

    def take(self, rows: np.ndarray) -> InteriorPointResult:
        return InteriorPointResult(*(getattr(self, f)[rows] for f in self.__dataclass_fields__))


def fixed_torques(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Contacts whose torque range is a single value (``(N, 4)`` bool)."""
    return hi - lo <= FIXED_WIDTH * (1.0 + np.abs(lo) + np.abs(hi))


def interior_start(faces: ClassFaces, lo, hi, closure_point) -> np.ndarray:
    """A strictly interior starting point with ``Q > 0`` from a point of the closure region.

    The closure point may lie on the box boundary.  Moving it towards the box centre by less
    than the fraction at which the first (linear) determinant would reach zero keeps every
    ``D_l > 0``; the best of a few such moves is returned.
    """
    mid = 0.5 * (lo + hi)
    a_point = np.matmul(faces.g, closure_point[:, :, None])[..., 0]
    a_mid = np.matmul(faces.g, mid[:, :, None])[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        limit = np.where(a_mid < 0.0, a_point / (a_point - a_mid), np.inf).min(axis=1)
    fractions = np.minimum(limit, 1.0)[:, None] * np.array([0.02, 0.1, 0.25, 0.5, 0.75])
    trial = closure_point[:, None, :] + fractions[..., None] * (mid - closure_point)[:, None]
    q = faces.distances(trial).min(axis=2)
    best = np.argmax(np.where(np.isnan(q), -np.inf, q), axis=1)
    return trial[np.arange(lo.shape[0]), best]


def _newton_system(der, z, c, nu_lo, nu_hi, s_lo, s_hi, mu, free):
    """Condensed primal-dual matrix ``M (n, 5, 5)`` and right-hand side ``(n, 5)``."""
    n = z.shape[0]
    w = z / c
    wg = w[:, :, None] * der.grad
    m = np.zeros((n, 5, 5))
    m[:, :4, :4] = np.matmul(np.swapaxes(wg, 1, 2), der.grad) - der.weighted_hessian(z)
    m[:, :4, :4] += np.eye(4) * (nu_lo / s_lo + nu_hi / s_hi)[:, None, :]
    m[:, :4, 4] = m[:, 4, :4] = -wg.sum(axis=1)
    m[:, 4, 4] = w.sum(axis=1)
    rhs = np.empty((n, 5))
    mc = mu[:, None] / c
    rhs[:, :4] = np.matmul(mc[:, None, :], der.grad)[:, 0] + mu[:, None] * (1.0 / s_lo - 1.0 / s_hi)
    rhs[:, 4] = 1.0 - mc.sum(axis=1)
    # fixed torques do not move
    fixed = ~free
    if not fixed.any():
        return m, rhs
    m[:, :, :4] = np.where(fixed[:, None, :], 0.0, m[:, :, :4])
    m[:, :4, :] = np.where(fixed[:, :, None], 0.0, m[:, :4, :])
    m[:, :4, :4] += np.eye(4) * fixed[:, None, :]
    rhs[:, :4] = np.where(fixed, 0.0, rhs[:, :4])
    return m, rhs


def _solve(m: np.ndarray, rhs: np.ndarray, damping: np.ndarray) -> np.ndarray:
    """``(M + damping)^-1 rhs`` after Jacobi scaling (the scaled diagonal is 1).

    An LU solve serves where it gives a descent direction; where it does not (``M`` indefinite
    through the Lagrangian Hessian) the eigenvalues of the scaled matrix are replaced by their
    absolute values (plus the Levenberg-Marquardt damping), which always does.
    """
    scale = 1.0 / np.sqrt(np.abs(np.diagonal(m, axis1=1, axis2=2)) + 1e-300)
    ms = m * scale[:, :, None] * scale[:, None, :] + damping[:, None, None] * np.eye(5)
    rs = rhs * scale
    try:
        x = np.linalg.solve(ms, rs[:, :, None])[..., 0]
    except np.linalg.LinAlgError:
        x = np.full_like(rs, np.nan)
    bad = ~(np.isfinite(x).all(axis=1) & ((x * rs).sum(axis=1) > 0.0))
    if bad.any():
        lam, vec = np.linalg.eigh(ms[bad] - damping[bad, None, None] * np.eye(5))
        size = np.maximum(np.abs(lam) + damping[bad, None], 1e-14)
        coef = np.matmul(rs[bad][:, None, :], vec)[:, 0] / size
        x[bad] = np.matmul(vec, coef[:, :, None])[..., 0]
    return x * scale


def _longest_step(x: np.ndarray, dx: np.ndarray) -> np.ndarray:
    """Largest alpha <= 1 with ``x + alpha dx >= (1 - KAPPA) x`` (rows)."""
    ratio = np.where(dx < 0.0, -KAPPA * x / dx, np.inf)
    return np.minimum(1.0, ratio.min(axis=1))


def _barrier(t, c, s_lo, s_hi, mu):
    """The barrier function ``-t - mu sum log(slacks)`` (``[..., K]`` trials)."""
    logs = np.log(c).sum(axis=-1) + np.log(s_lo).sum(axis=-1) + np.log(s_hi).sum(axis=-1)
    return np.where(np.all(c > 0.0, axis=-1), -t - mu * logs, np.inf)


@dataclass
class _State:
    """The iterates of the problems still running (rows ``index`` of the full batch)."""

    index: np.ndarray
    faces: ClassFaces
    lo: np.ndarray
    hi: np.ndarray
    free: np.ndarray
    tau: np.ndarray
    t: np.ndarray
    z: np.ndarray
    nu_lo: np.ndarray
    nu_hi: np.ndarray
    mu: np.ndarray
    damping: np.ndarray
    cutoff: np.ndarray

    def take(self, rows: np.ndarray) -> _State:
        return _State(
            self.index[rows],
            self.faces.take(rows),
            *(getattr(self, f)[rows] for f in _FIELDS),
        )


_FIELDS = ("lo", "hi", "free", "tau", "t", "z", "nu_lo", "nu_hi", "mu", "damping", "cutoff")


@cache
def _compiled():
    """The compiled kernels (``edge/kernels/_interior_point.pyx``: the interior point and
    Newton's steps of ``structure_newton``)."""
    from formclosure.edge.kernels import _interior_point as kernels

    return kernels


def interior_point(
    faces: ClassFaces,
    lo: np.ndarray,
    hi: np.ndarray,
    start: np.ndarray,
    backend: str | None = None,
    cutoff: np.ndarray | None = None,
) -> InteriorPointResult:
    """Maximise ``min_l D_l`` over the box for ``N`` problems from interior points ``start``.

    Every iterate keeps ``D_l > t`` and the torques strictly inside the box.  The barrier
    parameter of a problem falls (``mu <- min(MU_FACTOR mu, mu^1.5)``) once its barrier problem
    is solved to ``BARRIER_TOL mu`` (IPOPT's monotone rule).  ``start (N, 4)`` must lie strictly
    inside the box in every contact that is not fixed and have ``min_l D_l > 0``.

    ``cutoff (N,)``: a problem stops as soon as the dual bound at its iterate proves that its
    optimum is below its cutoff (``below_cutoff``); the default never stops.
    """
    n_all = lo.shape[0]
    # a contiguous writable copy (a broadcast view is neither)
    cutoff = np.full(n_all, -np.inf) if cutoff is None else np.broadcast_to(cutoff, (n_all,))
    cutoff = np.array(cutoff, dtype=float)
    free = ~fixed_torques(lo, hi)
    tau = np.where(free, start, lo)
    d = faces.distances(tau)
    t = 0.5 * d.min(axis=1)
    c = d - t[:, None]
    s_lo = np.where(free, tau - lo, 1.0)
    s_hi = np.where(free, hi - tau, 1.0)
    mu = 1.0 / (1.0 / c).sum(axis=1)
    z = mu[:, None] / c
    nu_lo = np.where(free, mu[:, None] / s_lo, 0.0)
    nu_hi = np.where(free, mu[:, None] / s_hi, 0.0)
    out = InteriorPointResult(
        tau,
        t,
        z,
        nu_lo,
        nu_hi,
        np.zeros(n_all, dtype=bool),
        np.zeros(n_all, dtype=int),
        np.zeros(n_all, dtype=bool),
    )
    if backend_in_use(backend) == "compiled" and faces.nz.shape[1] == 4:
        params = (MAX_ITERATIONS, TOLERANCE, KAPPA, ARMIJO, BARRIER_TOL, MU_FACTOR, MU_MIN)
        params = tuple(float(x) for x in params + (MAX_DAMPING, DAMP0))
        tau, t, mu = tau.copy(), t.copy(), MU_START * mu
        with np.errstate(all="ignore"):
            _compiled().solve_all(
                np.ascontiguousarray(faces.rows),
                np.ascontiguousarray(faces.nz),
                np.ascontiguousarray(faces.btb),
                np.ascontiguousarray(lo, dtype=float),
                np.ascontiguousarray(hi, dtype=float),
                free,
                tau,
                t,
                z,
                nu_lo,
                nu_hi,
                mu,
                out.converged,
                out.iterations,
                params,
                cutoff,
                out.below_cutoff,
            )
        return InteriorPointResult(
            tau, t, z, nu_lo, nu_hi, out.converged, out.iterations, out.below_cutoff
        )
    st = _State(
        np.arange(n_all),
        faces,
        lo,
        hi,
        free,
        tau.copy(),
        t.copy(),
        z,
        nu_lo,
        nu_hi,
        MU_START * mu,
        np.zeros(n_all),
        cutoff,
    )
    live = np.isfinite(t) & (t > 0.0)
    if not live.all():
        st = st.take(np.flatnonzero(live))
    with np.errstate(all="ignore"):  # rows that fail show as non-finite and are damped
        for _ in range(MAX_ITERATIONS):
            if st.index.size == 0:
                break
            keep = _iterate(st, out)
            if keep.size < st.index.size:
                _store(st, out)
                if keep.size < 0.75 * st.index.size or keep.size == 0:
                    st = st.take(keep)
    _store(st, out)
    return out


def _store(st: _State, out: InteriorPointResult) -> None:
    k = st.index
    out.tau[k], out.t[k], out.face_multipliers[k] = st.tau, st.t, st.z
    out.lower_multipliers[k], out.upper_multipliers[k] = st.nu_lo, st.nu_hi


def _iterate(st: _State, out: InteriorPointResult) -> np.ndarray:
    """One primal-dual step for every running problem; returns the rows still running."""
    free, any_fixed = st.free, not st.free.all()
    der = st.faces.derivatives(st.tau)
    below = np.zeros(st.t.size, dtype=bool)
    if np.isfinite(st.cutoff).any():
        below = below_level(st.faces, der, st.z, st.lo, st.hi, st.cutoff)
        out.below_cutoff[st.index[below]] = True
    c = np.maximum(der.d - st.t[:, None], 1e-16 * (1.0 + np.abs(st.t))[:, None])
    s_lo, s_hi = st.tau - st.lo, st.hi - st.tau
    if any_fixed:
        s_lo, s_hi = np.where(free, s_lo, 1.0), np.where(free, s_hi, 1.0)
    dual = -np.matmul(st.z[:, None, :], der.grad)[:, 0] - st.nu_lo + st.nu_hi
    if any_fixed:
        dual = np.where(free, dual, 0.0)
    comp = np.concatenate([st.z * c, st.nu_lo * s_lo, st.nu_hi * s_hi], axis=1)
    if any_fixed:
        n_faces = st.z.shape[1]
        comp[:, n_faces:] = np.where(np.tile(free, 2), comp[:, n_faces:], st.mu[:, None])
    stationarity = np.maximum(np.abs(dual).max(axis=1), np.abs(st.z.sum(axis=1) - 1.0))
    done = np.maximum(stationarity, comp.max(axis=1)) <= TOLERANCE * (1.0 + np.abs(st.t))
    out.converged[st.index[done & ~below]] = True
    done |= below
    # the barrier problem of mu is solved: decrease mu
    centred = np.maximum(stationarity, np.abs(comp - st.mu[:, None]).max(axis=1))
    centred = centred <= BARRIER_TOL * st.mu
    st.mu = np.where(centred, np.maximum(np.minimum(MU_FACTOR * st.mu, st.mu**1.5), MU_MIN), st.mu)
    mu = st.mu
    m, rhs = _newton_system(der, st.z, c, st.nu_lo, st.nu_hi, s_lo, s_hi, mu, free)
    dx = _solve(m, rhs, st.damping)
    dtau, dt = dx[:, :4], dx[:, 4]
    dc = np.matmul(der.grad, dtau[:, :, None])[..., 0] - dt[:, None]
    dz = mu[:, None] / c - st.z - st.z / c * dc
    dl = mu[:, None] / s_lo - st.nu_lo - st.nu_lo / s_lo * dtau
    dh = mu[:, None] / s_hi - st.nu_hi + st.nu_hi / s_hi * dtau
    if any_fixed:
        dl, dh = np.where(free, dl, 0.0), np.where(free, dh, 0.0)
    duals = np.concatenate([st.z, st.nu_lo, st.nu_hi], axis=1)
    alpha_dual = _longest_step(duals, np.concatenate([dz, dl, dh], axis=1))
    slacks = np.concatenate([s_lo, s_hi], axis=1)
    alpha_max = _longest_step(slacks, np.concatenate([dtau, -dtau], axis=1))
    alpha = np.where(done, 0.0, _line_search(st, c, s_lo, s_hi, dtau, dt, rhs, dx, alpha_max))
    alpha_dual = np.where(done, 0.0, alpha_dual)
    st.tau = st.tau + alpha[:, None] * (dtau if not any_fixed else np.where(free, dtau, 0.0))
    st.t = st.t + alpha * dt
    st.z = st.z + alpha_dual[:, None] * dz
    st.nu_lo = st.nu_lo + alpha_dual[:, None] * dl
    st.nu_hi = st.nu_hi + alpha_dual[:, None] * dh
    out.iterations[st.index[~done]] += 1
    # Levenberg-Marquardt (on the scaled matrix, whose diagonal is 1): damp where the model was
    # poor, relax where it was good; a problem that cannot move even so has stalled
    poor, good = alpha < 0.5 * alpha_max, alpha >= 0.99 * alpha_max
    st.damping = np.where(
        poor, np.maximum(10.0 * st.damping, DAMP0), np.where(good, 0.1, 1.0) * st.damping
    )
    return np.flatnonzero(~done & (st.damping < MAX_DAMPING))


def _line_search(st: _State, c, s_lo, s_hi, dtau, dt, rhs, dx, alpha_max) -> np.ndarray:
    """Armijo steps on the barrier function that keep ``D_l > t`` (fraction to the boundary).

    The longest step is tried first; where it is rejected the shorter ones are tried, all at
    once.  Returns 0 where none is accepted.
    """
    merit0 = _barrier(st.t, c, s_lo, s_hi, st.mu)
    slope = np.minimum(-(rhs * dx).sum(axis=1), 0.0)
    alpha = np.zeros(st.t.size)
    todo = np.arange(st.t.size)
    for fractions in (TRIALS[:1], TRIALS[1:]):
        if todo.size == 0:
            break
        sub = todo.size < st.t.size
        rows = todo if sub else slice(None)

        def pick(a, rows=rows):
            return a[rows]

        alphas = pick(alpha_max)[:, None] * fractions[None, :]  # (n, K)
        step = pick(dtau) if st.free.all() else np.where(pick(st.free), pick(dtau), 0.0)
        trial_tau = pick(st.tau)[:, None, :] + alphas[..., None] * step[:, None, :]
        trial_t = pick(st.t)[:, None] + alphas * pick(dt)[:, None]
        faces = st.faces.take(todo) if sub else st.faces
        trial_c = faces.distances(trial_tau) - trial_t[..., None]
        trial_lo = trial_tau - pick(st.lo)[:, None]
        trial_hi = pick(st.hi)[:, None] - trial_tau
        if not st.free.all():
            f = pick(st.free)[:, None]
            trial_lo, trial_hi = np.where(f, trial_lo, 1.0), np.where(f, trial_hi, 1.0)
        merit = _barrier(trial_t, trial_c, trial_lo, trial_hi, pick(st.mu)[:, None])
        good = np.all(trial_c >= (1.0 - KAPPA) * pick(c)[:, None, :], axis=2) & (
            merit <= pick(merit0)[:, None] + ARMIJO * alphas * pick(slope)[:, None]
        )
        hit = good.any(axis=1)
        alpha[todo[hit]] = alphas[hit, np.argmax(good[hit], axis=1)]
        todo = todo[~hit]
    return alpha
