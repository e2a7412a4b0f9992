"""The local climb on one face set: seven contacts, each in a convex region of its face,
moved to a local maximum of Q (a KKT point of ``max t`` subject to ``D_l >= t``).

Q is not quasi-concave here (MATH.md, "Solids": a facet's determinant is affine in each
contact but of degree three jointly), so the climb finds a local optimum only; the search's
bounds prove how far it can be from the best.  Sequential quadratic programming (SciPy's
SLSQP) with the facets' exact gradients (``quality.facet_gradients``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from formclosure.solids.quality import SIMPLEX, facet_gradients, simplex_quality

MAX_ITERATIONS = 200
TOLERANCE = 1e-13


@dataclass(frozen=True)
class Region:
    """A convex region of a face, ``A (s, t) <= b``, with a point inside it."""

    face: int
    a: np.ndarray  # (m, 2)
    b: np.ndarray  # (m,)
    inside: np.ndarray  # (2,)
    pinned: bool = False  # a fixed contact: a point


def convex_region(face: int, corners: np.ndarray) -> Region:
    """The region of a convex polygon's corners ``(m, 2)`` (either orientation)."""
    c = np.asarray(corners, dtype=float)
    x, y = c[:, 0], c[:, 1]
    orient = np.sign(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    d = np.roll(c, -1, axis=0) - c
    normal = orient * np.column_stack([d[:, 1], -d[:, 0]])  # outward
    length = np.linalg.norm(normal, axis=1)
    keep = length > 0
    normal = normal[keep] / length[keep, None]
    return Region(face, normal, np.einsum("ij,ij->i", normal, c[keep]), c.mean(axis=0))


def climb(a: np.ndarray, b: np.ndarray, regions: list[Region], start: np.ndarray):
    """From ``start (7, 2)``: the local maximum ``(Q, positions (7, 2))`` of seven contacts in
    ``regions`` whose wrenches are ``a[f] + b[f] (s, t)`` (``Polyhedron.wrench_maps``)."""
    faces = np.array([r.face for r in regions])
    af, bf = a[faces], b[faces]

    def wrenches(x):
        return af + np.einsum("kij,kj->ki", bf, x.reshape(SIMPLEX, 2))

    last: dict = {}

    def evaluated(z):
        """The facets and their gradients at ``z``, once per point (SLSQP asks for both)."""
        key = z.tobytes()
        if last.get("key") != key:
            d, grad = facet_gradients(wrenches(z[1:]))
            last.update(key=key, d=d, grad=grad)
        return last["d"], last["grad"]

    def facets(z):
        d, _ = evaluated(z)
        return np.where(np.isfinite(d), d, -1.0) - z[0]

    def facets_jacobian(z):
        _, grad = evaluated(z)  # (l, i, 6)
        jac = np.einsum("lic,icj->lij", grad, bf).reshape(SIMPLEX, 2 * SIMPLEX)
        return np.hstack([-np.ones((SIMPLEX, 1)), jac])

    rows = [np.zeros((len(r.b), 1 + 2 * SIMPLEX)) for r in regions]
    for k, r in enumerate(regions):
        rows[k][:, 1 + 2 * k : 3 + 2 * k] = r.a
    lin_a = np.vstack(rows)
    lin_b = np.concatenate([r.b for r in regions])
    constraints = [
        {"type": "ineq", "fun": facets, "jac": facets_jacobian},
        {"type": "ineq", "fun": lambda z: lin_b - lin_a @ z, "jac": lambda z: -lin_a},
    ]
    x0 = np.asarray(start, dtype=float).reshape(-1)
    q0 = float(simplex_quality(wrenches(x0)))
    z0 = np.concatenate([[q0], x0])
    best_q, best_x = q0, x0.reshape(SIMPLEX, 2)
    with np.errstate(all="ignore"):
        done = minimize(
            lambda z: -z[0],
            z0,
            jac=lambda z: np.r_[-1.0, np.zeros(2 * SIMPLEX)],
            constraints=constraints,
            method="SLSQP",
            options={"maxiter": MAX_ITERATIONS, "ftol": TOLERANCE},
        )
    x = done.x[1:]
    # the climb's point, projected into the regions (SLSQP may end a hair outside)
    x = np.stack([_clip(r, p) for r, p in zip(regions, x.reshape(SIMPLEX, 2), strict=True)])
    q = float(simplex_quality(wrenches(x.ravel())))
    if q > best_q:
        best_q, best_x = q, x
    return best_q, best_x


def _clip(region: Region, p: np.ndarray) -> np.ndarray:
    """``p`` moved inside the region when it is outside by rounding (towards its inside
    point, by bisection)."""
    if np.all(region.a @ p <= region.b):
        return p
    lo, hi = 0.0, 1.0  # fraction of the way from the inside point to p
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        q = region.inside + mid * (p - region.inside)
        if np.all(region.a @ q <= region.b):
            lo = mid
        else:
            hi = mid
    return region.inside + lo * (p - region.inside)
