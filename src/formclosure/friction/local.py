"""The local maximum of one set's Q (MATH.md, "Friction"): with the facet structure at a
placement held fixed, Q is the least of the facets' distances ``dist_f = g_f / |N_f|`` (``g_f``
and ``N_f`` affine in the torques), whose superlevel sets are convex, so a local climb reaches
the structure's maximum: sequential linear programming in a trust region (each step maximises
the least linearised distance over the region's box, the certificate's own programme; the
region grows after good steps and shrinks after bad ones).  Compiled (``kernels._programme``)
unless ``FORMCLOSURE_BACKEND=numpy``, which keeps ``_climb_numpy`` (SciPy's HiGHS for each
step).  The point it returns is only a candidate: its Q is evaluated again
(``cones.quality``) and becomes the search's incumbent only when it is better, so the climb's
tolerances never reach a bound.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from formclosure.friction.cones import (
    SUPPORT_TOL,
    _triples,
    compiled,
    quality,
    supporting_planes,
    wrenches,
)
from formclosure.generated.numpy import cones as cone_kernels

ROUNDS = 3  # structures followed (the structure at the solver's answer, when it changed)


@cache
def _triple_rows(m: int) -> dict:
    """Each triple's row in ``cones._triples(m)``."""
    return {tuple(t): i for i, t in enumerate(_triples(m).tolist())}


def _structure(angles, distances, torques, mu: float):
    """The facets of the hull of the grasp's primitive wrenches: triples ``(F, 3)`` of
    ``cones._triples(2k)`` and orientations ``(F,)`` (1: the hull below the plane)."""
    tri = _triples(2 * len(angles))
    kernel = compiled("_cones")
    if kernel is not None:
        below, above = kernel.grasp_facets(
            *(np.ascontiguousarray(x, dtype=float) for x in (angles, distances, torques)),
            float(mu),
            tri,
            SUPPORT_TOL,
        )
    else:
        _, _, _, below, above = supporting_planes(wrenches(angles, distances, torques, mu)[None])
        below, above = below[0], above[0]
    keep = below | above
    return tri[keep], np.where(below[keep], 1.0, -1.0)


def _distances(angles, distances, mu, tri, orient):
    """``dist(tau) (F,)``, its Jacobian ``(F, k)`` and where each is defined ``(F,)`` (three
    points not on one line; elsewhere ``inf`` and 0) for the facets ``tri`` (oriented), from
    the derivation's ``facet_distance``; the last point's values are kept (a climb asks for
    them again)."""
    k = len(angles)
    dz = np.repeat(np.eye(k), 2, axis=0)  # (m, k): each point moves with its contact's torque
    w0 = wrenches(angles, distances, np.zeros(k), mu)  # the torque coordinate is affine in tau
    last: dict = {}

    def fun(tau):
        key = tau.tobytes()
        if key in last:
            return last[key]
        w = w0.copy()
        w[:, 2] += dz @ tau
        with np.errstate(divide="ignore", invalid="ignore"):  # (a line: not ok below)
            dist, grad, norm = cone_kernels.facet_distance(w[tri].reshape(len(tri), 9))
        ok = norm > 1e-13 * np.abs(w).max() ** 2
        jac = orient[:, None] * np.einsum("fq,fqk->fk", grad, dz[tri])
        last.clear()
        last[key] = (np.where(ok, orient * dist, np.inf), np.where(ok[:, None], jac, 0.0), ok)
        return last[key]

    return fun, w0


def _climb_numpy(fun, lo, hi, start, iterations: int = 100):
    """The reference of ``kernels._programme.climb``: ``(tau, y, steps)``, the same trust
    region and steps, each step's programme solved by SciPy's HiGHS (``max t`` with
    ``t <= dist_f + grad_f . delta`` over the region's box; ``y`` its multipliers)."""
    from scipy.optimize import linprog

    tau = np.clip(np.asarray(start, dtype=float), lo, hi)
    k = len(tau)
    rho = 0.25 * (hi - lo)
    dist, grad, ok = fun(tau)
    y = np.zeros(len(dist))
    steps = 0
    q = dist.min(initial=np.inf)
    for _ in range(iterations):
        if not q < np.inf:
            break
        low, up = np.maximum(lo - tau, -rho), np.minimum(hi - tau, rho)
        mid, width = 0.5 * (low + up), 0.5 * (up - low)
        lin = np.where(ok, dist, 0.0) + grad @ mid
        res = linprog(
            np.r_[np.zeros(k), -1.0],
            A_ub=np.hstack([-grad[ok], np.ones((int(ok.sum()), 1))]),
            b_ub=lin[ok],
            bounds=[(-w, w) for w in width.tolist()] + [(None, None)],
            method="highs",
        )
        if res.status != 0:
            break
        y_lp = np.zeros(len(dist))
        y_lp[ok] = np.maximum(-res.ineqlin.marginals, 0.0)
        y_lp /= max(y_lp.sum(), 1e-300)
        predicted = -res.fun - q
        if predicted <= 1e-14 * (1.0 + abs(q)):  # (a local maximum: its multipliers)
            y = y_lp
            break
        trial = np.clip(tau + mid + np.clip(res.x[:k], -width, width), lo, hi)
        new = fun(trial)
        q_new = new[0].min(initial=np.inf)
        if q_new < np.inf and q_new - q >= 0.1 * predicted:
            if q_new - q >= 0.75 * predicted:
                rho = np.minimum(2.0 * rho, hi - lo)
            tau, (dist, grad, ok), q, y = trial, new, q_new, y_lp
            steps += 1
        else:
            rho = 0.25 * rho
            if np.all(rho < 1e-14 * (1.0 + hi - lo)):
                break
    return tau, y, steps


def _climb(angles, distances, mu, tri, orient, lo, hi, start):
    """The structure's climb from ``start``: ``(tau, y (F,))``, compiled unless
    ``FORMCLOSURE_BACKEND=numpy``."""
    kernel = compiled("_programme")
    if kernel is not None:
        tau, y, _ = kernel.climb(
            wrenches(angles, distances, np.zeros(len(angles)), mu),  # (affine in tau)
            np.ascontiguousarray(tri, dtype=np.int64),
            np.ascontiguousarray(orient, dtype=float),
            np.asarray(lo, dtype=float),
            np.asarray(hi, dtype=float),
            np.asarray(start, dtype=float),
        )
    else:
        fun, _ = _distances(angles, distances, mu, tri, orient)
        with np.errstate(all="ignore"):
            tau, y, _ = _climb_numpy(fun, lo, hi, start)
    return tau, y


def local_maximum(angles, distances, lo, hi, mu: float, start, weights: bool = False):
    """A placement of one set (``lo <= tau <= hi``) at least as good as ``start``, and its Q
    (evaluated exactly): the climb on the facet structure at the current point, followed for
    up to ``ROUNDS`` structures.  ``weights``: also the climb's multipliers of the facets at
    the last structure climbed, ``(T,)`` over ``cones._triples(2k)`` (sum 1; zeros when
    none): the structure certificate's candidate ``y`` for boxes around the placement."""
    best = np.asarray(start, dtype=float)
    best_q = float(quality(angles[None], distances[None], best[None], mu)[0])
    k = len(best)
    y = np.zeros(len(_triples(2 * k)))
    tri, orient = _structure(angles, distances, best, mu)
    for _ in range(ROUNDS):
        if not len(tri):
            break
        tau, m = _climb(angles, distances, mu, tri, orient, lo, hi, best)
        if not np.all(np.isfinite(tau)):
            break
        q = float(quality(angles[None], distances[None], tau[None], mu)[0])
        if q <= best_q:
            break
        best, best_q = tau, q
        if m.sum() > 0.0:
            y = np.zeros_like(y)
            rows = _triple_rows(2 * k)
            y[[rows[tuple(t)] for t in tri.tolist()]] = m / m.sum()
        used = (tri, orient)
        tri, orient = _structure(angles, distances, best, mu)
        if len(tri) == len(used[0]) and np.array_equal(tri, used[0]):
            if np.array_equal(orient, used[1]):  # (its maximum is reached: no other to follow)
                break
    return (best_q, best, y) if weights else (best_q, best)
