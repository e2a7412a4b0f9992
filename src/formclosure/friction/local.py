"""The local maximum of one set's Q (MATH.md, "Friction"): with the facet structure at a
placement held fixed, Q is the least of the facets' distances ``dist_f = g_f / |N_f|`` (``g_f``
and ``N_f`` affine in the torques), whose superlevel sets are convex, so a local solver
(SLSQP on ``max t, dist_f(tau) >= t``) climbs to the structure's maximum.  The point it
returns is only a candidate: its Q is evaluated again (``cones.quality``) and becomes the
search's incumbent only when it is better, so the solver's tolerances never reach a bound.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from formclosure.friction.cones import (
    _triples,
    normal_derivatives,
    quality,
    supporting_planes,
    wrenches,
)

ROUNDS = 3  # structures followed (the structure at the solver's answer, when it changed)


@cache
def _triple_rows(m: int) -> dict:
    """Each triple's row in ``cones._triples(m)``."""
    return {tuple(t): i for i, t in enumerate(_triples(m).tolist())}


def _structure(w: np.ndarray):
    """The facets of the hull of ``w (m, 3)``: triples ``(F, 3)`` and orientations ``(F,)``."""
    _, _, _, below, above = supporting_planes(w[None])
    keep = (below | above)[0]
    return _triples(len(w))[keep], np.where(below[0][keep], 1.0, -1.0)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise ``a x b`` of ``(F, 3)`` arrays (``np.cross`` costs more than it does here)."""
    return np.column_stack(
        [
            a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
            a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0],
        ]
    )


def _distances(angles, distances, mu, tri, orient):
    """``dist(tau) (F,)`` and its Jacobian ``(F, k)`` for the facets ``tri`` (oriented); the
    last point's values are kept (the solver asks for both at each point)."""
    k = len(angles)
    dz = np.repeat(np.eye(k), 2, axis=0)  # (m, k)
    w0 = wrenches(angles, distances, np.zeros(k), mu)  # the torque coordinate is affine in tau
    i, j, l_ = tri.T
    da, db = dz[j] - dz[i], dz[l_] - dz[i]
    last: dict = {}

    def fun(tau):
        key = tau.tobytes()
        if key in last:
            return last[key]
        w = w0.copy()
        w[:, 2] += dz @ tau
        a, b = w[j] - w[i], w[l_] - w[i]
        n = orient[:, None] * _cross(a, b)
        dn = orient[:, None, None] * normal_derivatives(a, b, da, db)  # (F, k, 3), z part 0
        norm = np.sqrt((n * n).sum(axis=1))
        wi = w[i]
        g = (n * wi).sum(axis=1)
        dg = dn[..., 0] * wi[:, 0:1] + dn[..., 1] * wi[:, 1:2] + n[:, 2:3] * dz[i]
        dnorm = (dn[..., 0] * n[:, 0:1] + dn[..., 1] * n[:, 1:2]) / norm[:, None]
        dist = g / norm
        last.clear()
        last[key] = (dist, (dg - dist[:, None] * dnorm) / norm[:, None])
        return last[key]

    return fun


def local_maximum(angles, distances, lo, hi, mu: float, start, weights: bool = False):
    """A placement of one set (``lo <= tau <= hi``) at least as good as ``start``, and its Q
    (evaluated exactly): SLSQP on the facet structure at the current point, followed for up
    to ``ROUNDS`` structures.  ``weights``: also the solver's multipliers of the facets at
    the last structure solved, ``(T,)`` over ``cones._triples(2k)`` (sum 1; zeros when none):
    the structure certificate's candidate ``y`` for boxes around the placement."""
    from scipy.optimize import minimize

    best = np.asarray(start, dtype=float)
    best_q = float(quality(angles[None], distances[None], best[None], mu)[0])
    k = len(best)
    y = np.zeros(len(_triples(2 * k)))
    bounds = [(float(a), float(b)) for a, b in zip(lo, hi, strict=True)] + [(None, None)]
    tri, orient = _structure(wrenches(angles, distances, best, mu))
    for _ in range(ROUNDS):
        if not len(tri):
            break
        fun = _distances(angles, distances, mu, tri, orient)
        column = -np.ones((len(tri), 1))
        cons = {
            "type": "ineq",
            "fun": lambda x, fun=fun: fun(x[:k])[0] - x[k],
            "jac": lambda x, fun=fun, column=column: np.hstack([fun(x[:k])[1], column]),
        }
        x0 = np.append(best, best_q)
        with np.errstate(all="ignore"):
            res = minimize(
                lambda x: -x[k],
                x0,
                jac=lambda x: np.append(np.zeros(k), -1.0),
                bounds=bounds,
                constraints=[cons],
                method="SLSQP",
                options={"maxiter": 50, "ftol": 1e-15},
            )
        tau = np.clip(res.x[:k], lo, hi)
        if not np.all(np.isfinite(tau)):
            break
        q = float(quality(angles[None], distances[None], tau[None], mu)[0])
        if q <= best_q:
            break
        best, best_q = tau, q
        m = np.maximum(np.asarray(getattr(res, "multipliers", ())).ravel()[: len(tri)], 0.0)
        if len(m) == len(tri) and m.sum() > 0.0:
            y = np.zeros_like(y)
            rows = _triple_rows(2 * k)
            y[[rows[tuple(t)] for t in tri.tolist()]] = m / m.sum()
        used = (tri, orient)
        tri, orient = _structure(wrenches(angles, distances, best, mu))
        if len(tri) == len(used[0]) and np.array_equal(tri, used[0]):
            if np.array_equal(orient, used[1]):  # (its maximum is reached: no other to follow)
                break
    return (best_q, best, y) if weights else (best_q, best)
