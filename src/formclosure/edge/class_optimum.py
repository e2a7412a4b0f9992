"""The optimum of many problems (edge set, orientation class) at once, certified.

1. ``interior_point`` climbs from a point of the closure region to the class optimum; its
   multipliers say which optimality structure of Algorithm 2 holds (which faces are at the
   common distance Q, which torques sit at an extreme);
2. ``structure_newton`` solves that structure's Lagrange system (eq. 26-27) to machine
   precision;
3. ``certificate`` checks the KKT conditions, which are sufficient inside a class, and gives a
   proven upper bound on the class optimum from the multipliers (``class_upper_bound``).

Where the certificate fails (a bound or face that is active with a zero multiplier, or an
interior-point run that had not finished), the structures read from nearby distances are solved
and certified too, all failing problems together; the certified best is kept.  Problems that
are still not certified are reported as such: the caller hands them to the enumeration.

With the compiled backend, stages 1-3 (the certificate from Newton's multipliers) run in one
kernel for all problems (``kernels/_class_optimum.pyx``); the few problems it leaves uncertified
take the NumPy path from their interior-point iterate on (:func:`_finish`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from formclosure.base.backend import backend_in_use
from formclosure.edge.certificate import (
    Certificates,
    certify_many,
    class_upper_bound,
)
from formclosure.edge.constants import kernel_constants
from formclosure.edge.interior_point import (
    InteriorPointResult,
    fixed_torques,
    interior_point,
    interior_start,
)
from formclosure.edge.structure_newton import Structure, identify, nearby_structures, polish
from formclosure.model.face_affine import ClassFaces, face_planes


@dataclass(frozen=True)
class ClassOptima:
    """Per problem: the best certified point found, or the best point when none certified."""

    quality: np.ndarray  # (N,)
    torques: np.ndarray  # (N, 4)
    certificates: Certificates
    upper_bound: np.ndarray  # (N,) proven bound on the class optimum (``class_upper_bound``)
    iterations: np.ndarray  # (N,) interior-point iterations
    retried: np.ndarray  # (N,) bool: the nearby structures were needed
    below_cutoff: np.ndarray  # (N,) bool: proven below the cutoff, not solved further


def _merge(better: np.ndarray, rows: np.ndarray, target: Certificates, source: Certificates):
    for name in ("certified", "residual", "quality", "active", "at_lower", "at_upper"):
        getattr(target, name)[rows[better]] = getattr(source, name)[better]
    target.multipliers[rows[better]] = source.multipliers[better]


def class_optima(
    angles: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    orientation: np.ndarray,
    closure_point: np.ndarray,
    planes=None,
    backend: str | None = None,
    cutoff: np.ndarray | None = None,
) -> ClassOptima:
    """Certified optima of ``N`` problems: four contacts ``(N, 4)`` in class ``orientation (N,)``.

    ``closure_point (N, 4)`` is a point of the class's closure region (``class_margins``);
    ``planes`` the problems' ``FacePlanes`` when already computed; ``backend`` that of the
    interior-point method (``interior_point.backend_in_use``).  With ``cutoff (N,)`` a problem
    proven to stay below its cutoff stops early: its ``upper_bound`` is the cutoff, its point
    only a lower bound (``below_cutoff``), not certified.
    """
    faces = ClassFaces.build(face_planes(angles) if planes is None else planes, orientation)
    if backend_in_use(backend) == "compiled":
        return _compiled_class_optima(faces, lo, hi, closure_point, backend, cutoff)
    start = interior_start(faces, lo, hi, closure_point)
    ipm = interior_point(faces, lo, hi, start, backend, cutoff)
    below = ipm.below_cutoff
    if not below.any():
        return _finish(faces, lo, hi, ipm, backend, below)
    live = np.flatnonzero(~below)
    part = _finish(faces.take(live), lo[live], hi[live], ipm.take(live), backend, below[live])
    n = lo.shape[0]
    z = np.maximum(ipm.face_multipliers, 0.0)
    quality = np.maximum(faces.distances(ipm.tau).min(axis=1), 0.0)
    cert = Certificates(
        np.zeros(n, bool),
        np.full(n, np.inf),
        quality,
        np.zeros((n, 4), bool),
        np.zeros((n, 4), bool),
        np.zeros((n, 4), bool),
        z / np.maximum(z.sum(axis=1, keepdims=True), 1e-300),
    )
    for name in Certificates.__dataclass_fields__:
        getattr(cert, name)[live] = getattr(part.certificates, name)
    tau = ipm.tau.copy()
    tau[live] = part.torques
    bound = np.broadcast_to(np.inf if cutoff is None else cutoff, (n,)).astype(float)
    bound[live] = part.upper_bound
    retried = np.zeros(n, dtype=bool)
    retried[live] = part.retried
    return ClassOptima(cert.quality.copy(), tau, cert, bound, ipm.iterations, retried, below)


def _finish(faces, lo, hi, ipm, backend, below) -> ClassOptima:
    """Structure, Newton polish, certificate (and the nearby structures where it fails)."""
    fixed = fixed_torques(lo, hi)
    structure = identify(faces, lo, hi, ipm)
    structure = Structure(structure.active, structure.at_lower | fixed, structure.at_upper & ~fixed)
    z = np.maximum(ipm.face_multipliers, 0.0)
    mu = z / np.maximum(z.sum(axis=1, keepdims=True), 1e-300)
    tau, mu = polish(faces, lo, hi, ipm.tau, mu, ipm.t, structure, backend)
    cert = certify_many(faces, lo, hi, tau, mu)
    retry = np.flatnonzero(~cert.certified)
    retried = np.zeros(lo.shape[0], dtype=bool)
    if retry.size:
        retried[retry] = True
        sub = faces.take(retry)
        lo_r, hi_r, fixed_r = lo[retry], hi[retry], fixed[retry]
        hyps = nearby_structures(sub, lo_r, hi_r, ipm.tau[retry])
        h = len(hyps)
        stacked = Structure(
            np.concatenate([s.active for s in hyps]),
            np.concatenate([s.at_lower | fixed_r for s in hyps]),
            np.concatenate([s.at_upper & ~fixed_r for s in hyps]),
        )
        rep = np.tile(np.arange(retry.size), h)
        sub_h = sub.take(rep)
        tau_h, mu_h = polish(
            sub_h,
            lo_r[rep],
            hi_r[rep],
            ipm.tau[retry][rep],
            mu[retry][rep],
            ipm.t[retry][rep],
            stacked,
            backend,
        )
        cert_h = certify_many(sub_h, lo_r[rep], hi_r[rep], tau_h, mu_h)
        # per problem, the certified hypothesis of largest quality
        score = np.where(cert_h.certified, cert_h.quality, -np.inf).reshape(h, retry.size)
        pick = np.argmax(score, axis=0)
        rows = pick * retry.size + np.arange(retry.size)
        found = np.isfinite(score[pick, np.arange(retry.size)])
        chosen = Certificates(
            *(getattr(cert_h, f)[rows] for f in Certificates.__dataclass_fields__)
        )
        _merge(found, retry, cert, chosen)
        tau[retry[found]] = tau_h[rows[found]]
    # a certified point is the class optimum; the others get the multipliers' proven bound
    bound = cert.quality.copy()
    open_ = np.flatnonzero(~cert.certified)
    if open_.size:
        bound[open_] = class_upper_bound(
            faces.take(open_), lo[open_], hi[open_], tau[open_], cert.multipliers[open_]
        )
    return ClassOptima(cert.quality.copy(), tau, cert, bound, ipm.iterations, retried, below)


def _compiled_class_optima(faces, lo, hi, closure_point, backend, cutoff) -> ClassOptima:
    """``class_optima`` by ``kernels/_class_optimum.pyx`` (the same steps); the problems that
    Newton's multipliers do not certify are finished by :func:`_finish`."""
    from formclosure.edge.kernels import _class_optimum as kernels

    n = lo.shape[0]
    lo, hi = np.ascontiguousarray(lo, dtype=float), np.ascontiguousarray(hi, dtype=float)
    cut = np.full(n, -np.inf) if cutoff is None else np.broadcast_to(cutoff, (n,))
    cut = np.array(cut, dtype=float)  # writable, so one kernel signature (interior_point)
    fixed_width, mu_start, params, steps, tols = kernel_constants()
    ipm = InteriorPointResult(
        np.empty((n, 4)),
        np.empty(n),
        np.empty((n, 4)),
        np.empty((n, 4)),
        np.empty((n, 4)),
        np.empty(n, dtype=bool),
        np.empty(n, dtype=np.int64),
        np.empty(n, dtype=bool),
    )
    tau = np.empty((n, 4))
    cert = Certificates(
        np.empty(n, dtype=bool),
        np.empty(n),
        np.empty(n),
        np.empty((n, 4), dtype=bool),
        np.empty((n, 4), dtype=bool),
        np.empty((n, 4), dtype=bool),
        np.empty((n, 4)),
    )
    with np.errstate(all="ignore"):
        kernels.class_optima_all(
            np.ascontiguousarray(faces.rows),
            np.ascontiguousarray(faces.nz),
            np.ascontiguousarray(faces.btb),
            lo,
            hi,
            np.ascontiguousarray(closure_point, dtype=float),
            cut,
            fixed_width,
            mu_start,
            params,
            steps,
            tols,
            ipm.tau,
            ipm.t,
            ipm.face_multipliers,
            ipm.lower_multipliers,
            ipm.upper_multipliers,
            ipm.converged,
            ipm.iterations,
            ipm.below_cutoff,
            tau,
            cert.quality,
            cert.residual,
            cert.active,
            cert.at_lower,
            cert.at_upper,
            cert.multipliers,
            cert.certified,  # settled: certified, or below the cutoff
        )
    below = ipm.below_cutoff
    settled = cert.certified.copy()
    cert.certified[below] = False
    bound = np.where(below, cut, cert.quality)
    retried = np.zeros(n, dtype=bool)
    open_ = np.flatnonzero(~settled)
    if open_.size:
        part = _finish(
            faces.take(open_), lo[open_], hi[open_], ipm.take(open_), backend, below[open_]
        )
        for name in Certificates.__dataclass_fields__:
            getattr(cert, name)[open_] = getattr(part.certificates, name)
        tau[open_] = part.torques
        bound[open_] = part.upper_bound
        retried[open_] = part.retried
    return ClassOptima(cert.quality.copy(), tau, cert, bound, ipm.iterations, retried, below)
