"""Q of frictional contacts on a solid and the local climb on one face set (MATH.md, "Friction
in 3-D").

A contact at ``(s, t)`` on face ``f`` pushes within the ``m``-edge pyramid of its friction
cone; its ``m`` primitive wrenches are ``a_fj + B_fj (s, t)`` (``Polyhedron.pyramid_maps``).
``Q`` is the radius of the largest origin-centred ball in the hull of the ``k m`` primitive
wrenches of ``k`` contacts (Qhull).  Which six wrenches make the hull's facets changes with the
placement, so the climb works on the facets near the origin at its current point: the signed
distance ``d_F`` of the origin from the hyperplane through facet ``F``'s six wrenches is smooth
there, and moving its vertex ``w_i`` by ``dw`` moves it by ``b_i u_F . dw`` (``b_i`` the
barycentric coordinate of the foot point ``d_F u_F`` at ``w_i``).  Each round maximises
``min_F d_F`` over those facets within a trust region (SLSQP), then the hull is recomputed and
the round is kept only when the true Q grew: a local optimum, never an overstatement.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize
from scipy.spatial import ConvexHull, QhullError

from formclosure.solids.quality import hull_quality

ROUNDS = 5  # of the climb: facets taken, maximised, hull recomputed
ACTIVE = 48  # facets nearest the origin kept per round
REACH = 0.25  # of the trust region, in the regions' own size, at the first round
MAX_ITERATIONS = 100
SINGULAR = 1e-12  # |det P| / prod |rows| below this: the facet's plane meets the origin


def primitive_wrenches(pa, pb, faces, st) -> np.ndarray:
    """``(k m, 6)``: the primitive wrenches of contacts at ``st (k, 2)`` on ``faces (k,)``."""
    faces = np.asarray(faces)
    w = pa[faces] + np.einsum("kmij,kj->kmi", pb[faces], np.asarray(st, dtype=float))
    return w.reshape(-1, 6)


def hull(points: np.ndarray):
    """``(depth, normals (F, 6), simplices (F, 6))`` of the points' hull: ``depth`` the least
    signed distance of the origin from a facet (Q when positive), None when the points do not
    span R^6."""
    try:
        h = ConvexHull(points)
    except (QhullError, ValueError):
        return None
    d = -h.equations[:, -1]  # n . x + offset <= 0 inside, |n| = 1
    return float(d.min()), h.equations[:, :-1], h.simplices, d


quality = hull_quality  # Q of the primitive wrenches (Qhull), as for any wrenches in R^6


def facet_distances(w: np.ndarray, simplices: np.ndarray, normals: np.ndarray):
    """For the wrenches ``w (N, 6)`` and facets ``simplices (F, 6)`` (their orientation from
    ``normals (F, 6)``): the signed distances ``d (F,)`` of the origin and their gradients
    ``(F, 6 vertices, 6)`` in the vertices (see the module).

    With ``P`` the facet's vertices (rows), its plane is ``v . y = 1`` for ``v = P^-1 1``: the
    origin lies ``1 / |v|`` from it, inside when ``v`` points along the outward normal; the
    foot point's barycentric coordinates are ``P^-T (d u)``."""
    p = w[simplices]  # (F, 6, 6)
    regular = _regular(p)
    inverse = np.empty_like(p)
    inverse[regular] = np.linalg.inv(p[regular])
    if not regular.all():  # a plane through the origin (d = 0 there)
        inverse[~regular] = np.linalg.pinv(p[~regular])
    v = inverse.sum(axis=2)  # P^-1 1
    norm = np.sqrt(np.einsum("fi,fi->f", v, v))
    norm = np.where(norm > 0.0, norm, np.inf)
    sign = np.where(np.einsum("fi,fi->f", v, normals) < 0.0, -1.0, 1.0)
    d = sign / norm
    u = sign[:, None] * v / norm[:, None]
    bary = np.einsum("fji,fj->fi", inverse, d[:, None] * u)  # P^-T (d u)
    return d, bary[:, :, None] * u[:, None, :]


def _regular(p: np.ndarray) -> np.ndarray:
    """``(F,)``: the facets ``p (F, 6, 6)`` whose vertex matrix is invertible."""
    scale = np.prod(np.sqrt(np.einsum("fij,fij->fi", p, p)), axis=1)
    return np.abs(np.linalg.det(p)) > SINGULAR * scale


def climb(pa, pb, regions, start: np.ndarray):
    """From ``start (k, 2)``: a local maximum ``(Q, positions (k, 2))`` of ``k`` frictional
    contacts in ``regions`` (``solids.local.Region`` each), never below the start's Q."""
    faces = np.array([r.face for r in regions])
    k, m = len(regions), pa.shape[1]
    af, bf = pa[faces], pb[faces]  # (k, m, 6), (k, m, 6, 2)
    owner = np.repeat(np.arange(k), m)  # the contact of each primitive wrench

    def wrenches(x):
        return (af + np.einsum("kmij,kj->kmi", bf, x.reshape(k, 2))).reshape(-1, 6)

    x = np.asarray(start, dtype=float).reshape(k, 2)
    best = hull(wrenches(x))
    if best is None:
        return 0.0, x
    best_q = best[0]
    rows = [np.zeros((len(r.b), 1 + 2 * k)) for r in regions]
    for c, r in enumerate(regions):
        rows[c][:, 1 + 2 * c : 3 + 2 * c] = r.a
    lin_a, lin_b = np.vstack(rows), np.concatenate([r.b for r in regions])
    pinned = np.array([r.pinned for r in regions])
    # the regions' size: twice the farthest of their sides from their inside points
    size = max([2.0 * float(np.max(r.b - r.a @ r.inside)) for r in regions] + [1e-12])
    reach = REACH * size
    flat_b = bf.reshape(k * m, 6, 2)
    for _ in range(ROUNDS):
        depth, normals, simplices, d = best
        # Qhull's triangulation of a facet with more than six vertices may hold flat
        # simplices (four wrenches of one pyramid): the facet's regular simplices carry it
        keep = np.flatnonzero(_regular(wrenches(x)[simplices]))
        near = keep[np.argsort(d[keep], kind="stable")[:ACTIVE]]
        if not len(near):
            break
        sims, norms = simplices[near], normals[near]
        vert_owner = owner[sims]  # (F, 6)

        def facets(z, sims=sims, norms=norms):
            dist, _ = facet_distances(wrenches(z[1:]), sims, norms)
            return dist - z[0]

        def facets_jacobian(z, sims=sims, norms=norms, vert_owner=vert_owner):
            _, grad = facet_distances(wrenches(z[1:]), sims, norms)  # (F, 6, 6)
            per = np.einsum("fvc,fvcj->fvj", grad, flat_b[sims])  # (F, 6, 2)
            jac = np.zeros((len(sims), k, 2))
            np.add.at(jac, (np.arange(len(sims))[:, None], vert_owner), per)
            jac[:, pinned] = 0.0
            return np.hstack([-np.ones((len(sims), 1)), jac.reshape(len(sims), 2 * k)])

        x0 = x.ravel()
        lo = np.where(np.repeat(pinned, 2), x0, x0 - reach)
        hi = np.where(np.repeat(pinned, 2), x0, x0 + reach)
        z0 = np.concatenate([[depth], x0])
        with np.errstate(all="ignore"):
            done = minimize(
                lambda z: -z[0],
                z0,
                jac=lambda z: np.r_[-1.0, np.zeros(2 * k)],
                constraints=[
                    {"type": "ineq", "fun": facets, "jac": facets_jacobian},
                    {"type": "ineq", "fun": lambda z: lin_b - lin_a @ z, "jac": lambda z: -lin_a},
                ],
                bounds=[(None, None), *zip(lo, hi, strict=True)],
                method="SLSQP",
                options={"maxiter": MAX_ITERATIONS, "ftol": 1e-14},
            )
        y = np.stack([_clip(r, p) for r, p in zip(regions, done.x[1:].reshape(k, 2), strict=True)])
        found = hull(wrenches(y))
        if found is None or found[0] <= best_q * (1.0 + 1e-12) + 1e-15:
            reach *= 0.25
            if reach < 1e-9 * size:
                break
            continue
        best, best_q, x = found, found[0], y
    return max(best_q, 0.0), x


def _clip(region, p: np.ndarray) -> np.ndarray:
    from formclosure.solids.local import _clip as clip

    return region.inside.copy() if region.pinned else clip(region, p)
