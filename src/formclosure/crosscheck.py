"""Independent optimisers for cross-checking the analytic edge-optimal grasp.

- :func:`ipopt_edge_optimal`: IPOPT on ``max t  s.t.  c (-1)^l det_l(tau) >= t |n_l(tau)|``
  built from the generated CasADi face kernels, once per orientation class ``c``, each started
  from the best point of a fixed grid in the torque box (never from the analytic answer).  Inside
  a class the feasible sets are second-order cones (MATH.md), so every local optimum with
  ``t > 0`` is the class optimum and the better class is the global edge optimum.
- :func:`ipopt_robust_contacts`: the same for the robust-optimal placement (``robust``): IPOPT
  on the epigraph ``max t  s.t.  D_l(tau + delta) >= t`` over the 8 corner shifts ``delta`` of
  every face, per orientation class and per clipping regime of the boxes (each contact inside,
  or at an end of its usable range with its box clipped there), from a grid start.
- :func:`brute_force_edge_optimal`: the paper's check, every combination of ``samples`` points
  per edge, vectorised.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cache
from itertools import product

import casadi as ca
import numpy as np

from formclosure.edge.closure_region import class_margin
from formclosure.edge.result import EdgeOptimalResult
from formclosure.generated.casadi import cones as cones_ca
from formclosure.generated.casadi import faces as faces_ca
from formclosure.geometry.edge_table import EdgeTable
from formclosure.model.force_space import force_space
from formclosure.model.wrench import (
    FACE_SIGN,
    FACES,
    ORIENTATIONS,
    class_quality,
    face_planes,
    quality,
)

START_GRID = 5  # points per torque in the grid that seeds IPOPT


IPOPT_OPTIONS = {
    "print_time": False,
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "ipopt.tol": 1e-12,
    "ipopt.constr_viol_tol": 1e-12,
    "ipopt.bound_relax_factor": 0.0,
    "ipopt.max_iter": 500,
}


def _face_constraint(ang, trq, sign, t):
    """``sign det(F) - t |n(F)| >= 0``: face F of three contacts at distance at least t."""
    plane = faces_ca.face_plane(ang, trq)
    return sign * plane[0] - t * ca.sqrt(ca.sumsqr(plane[1:4]))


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
        cons.append(_face_constraint(ang, trq, par[4] * FACE_SIGN[l_face], t))
    nlp = {"x": ca.vertcat(tau, t), "p": par, "f": -t, "g": ca.vertcat(*cons)}
    return ca.nlpsol("formclosure_ipopt", "ipopt", nlp, IPOPT_OPTIONS)


@cache
def _robust_solver() -> ca.Function:
    """IPOPT on the epigraph of the worst case; parameters: angles, c, shifts below, above."""
    tau = ca.SX.sym("tau", 4)
    t = ca.SX.sym("t")
    par = ca.SX.sym("p", 13)
    below, above = par[5:9], par[9:13]
    cons = []
    for l_face, verts in enumerate(FACES):
        ang = ca.vertcat(*[par[v] for v in verts])
        for signs in product((-1, 1), repeat=3):
            shift = [below[v] if s < 0 else above[v] for v, s in zip(verts, signs, strict=True)]
            trq = ca.vertcat(*[tau[v] + d for v, d in zip(verts, shift, strict=True)])
            cons.append(_face_constraint(ang, trq, par[4] * FACE_SIGN[l_face], t))
    nlp = {"x": ca.vertcat(tau, t), "p": par, "f": -t, "g": ca.vertcat(*cons)}
    return ca.nlpsol("formclosure_ipopt_robust", "ipopt", nlp, IPOPT_OPTIONS)


def _clipping_regimes(lo, hi, h, clipped: bool):
    """Per contact: inside (nominal in ``[lo + h, hi - h]``, box ``+-h``), or, when boxes are
    clipped, at an end (the nominal torque there, its box clipped to ``[lo, lo + h]`` or
    ``[hi - h, hi]``)."""
    options = []
    for a, b in zip(lo, hi, strict=True):
        w = min(h, b - a)
        per = [(a, a, 0.0, w), (b, b, -w, 0.0)] if clipped else []
        if a + h <= b - h:
            per.append((a + h, b - h, -h, h))
        options.append(per)
    for combo in product(*options):
        yield tuple(np.array(v) for v in zip(*combo, strict=True))


def _deepest_corner_start(angles, c, n_lo, n_hi, below, above, corners) -> np.ndarray | None:
    """A nominal placement every corner of whose box holds closure in class ``c``, as deep as
    possible (an LP: the determinants are affine in the torques), or None."""
    from scipy.optimize import linprog

    d0 = face_planes(angles, np.zeros(4))[:, 0]
    rows = np.array([face_planes(angles, e)[:, 0] - d0 for e in np.eye(4)]).T  # (4 faces, 4)
    norm = np.linalg.norm(rows, axis=1)
    if np.any(norm == 0.0):
        return None
    sign = (c * FACE_SIGN)[:, None]
    a_ub, b_ub = [], []
    for corner in corners:
        delta = np.where(corner == 1, above, below)
        # c (-1)^l (d0 + G (tau + delta)) >= s |G|
        a_ub.append(np.hstack([-sign * rows, norm[:, None]]))
        b_ub.append(sign[:, 0] * (d0 + rows @ delta))
    res = linprog(
        np.array([0, 0, 0, 0, -1.0]),
        A_ub=np.vstack(a_ub),
        b_ub=np.concatenate(b_ub),
        bounds=[(n_lo[m], n_hi[m]) for m in range(4)] + [(None, None)],
        method="highs",
    )
    return res.x[:4] if res.status == 0 and -res.fun > 0.0 else None


def ipopt_robust_contacts(angles, lo, hi, shift, boxes="clipped") -> tuple[float, np.ndarray]:
    """IPOPT's robust optimum of four contacts for the torque tolerance ``shift``
    (lambda r; ``boxes`` as ``robust``): (worst-case quality, nominal torques)."""
    angles = np.asarray(angles, dtype=float)
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    corners = np.array(list(product((0, 1), repeat=4)))  # 1: the upper shift
    best = (0.0, 0.5 * (lo + hi))
    for n_lo, n_hi, below, above in _clipping_regimes(lo, hi, float(shift), boxes == "clipped"):
        grid = _grid(n_lo, n_hi, START_GRID)
        for c in ORIENTATIONS:
            # start: the best of a grid and of the deepest point of the linear closure region
            deep = _deepest_corner_start(angles, c, n_lo, n_hi, below, above, corners)
            starts = grid if deep is None else np.vstack([grid, deep])
            box = np.where(corners[None] == 1, above, below) + starts[:, None, :]  # (G, 16, 4)
            worst = class_quality(angles, box, c).min(axis=1)
            k = int(np.argmax(worst))
            if not worst[k] > 0.0:
                continue
            sol = _robust_solver()(
                x0=np.append(starts[k], worst[k]),
                p=np.concatenate([angles, [c], below, above]),
                lbx=np.append(n_lo, 0.0),
                ubx=np.append(n_hi, np.inf),
                lbg=0.0,
                ubg=np.inf,
            )
            tau = np.clip(np.array(sol["x"]).ravel()[:4], n_lo, n_hi)
            value = float(
                class_quality(angles, np.where(corners == 1, above, below) + tau, c).min()
            )
            if value > best[0]:
                best = (value, tau)
    return best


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


@cache
def _friction_solver(k: int, facets: tuple) -> ca.Function:
    """IPOPT on ``max q`` over the torques of ``k`` frictional contacts with the facet
    structure ``facets`` held: triples of the ``2k`` primitive wrenches (``cones_ca``, ``w+``
    then ``w-`` of each contact) with their orientations; each keeps every wrench behind its
    plane and the origin at least ``q`` inside it.  Parameters: angles, distances, mu."""
    tau, q = ca.SX.sym("tau", k), ca.SX.sym("q")
    p = ca.SX.sym("p", 2 * k + 1)
    angles, distances, mu = p[:k], p[k : 2 * k], p[2 * k]
    w = []
    for i in range(k):
        plus, minus = cones_ca.cone_wrenches(angles[i], tau[i], distances[i], mu)
        w += [plus, minus]
    g = []
    for (i, j, l_), sign in facets:
        normal = sign * ca.cross(w[j] - w[i], w[l_] - w[i])
        g.append(ca.dot(normal, w[i]) - q * ca.norm_2(normal))  # q <= the facet's distance
        g += [ca.dot(normal, w[i] - x) for x in w if x is not w[i]]  # still a supporting plane
    nlp = {"x": ca.vertcat(tau, q), "p": p, "f": -q, "g": ca.vertcat(*g)}
    return ca.nlpsol("friction", "ipopt", nlp, IPOPT_OPTIONS)


def ipopt_friction_contacts(
    angles, distances, lo, hi, mu: float, starts
) -> tuple[float, np.ndarray]:
    """The best placement IPOPT reaches from each start ``(N, k)`` with form closure, the facet
    structure at the start (Qhull's) held: ``(Q, torques)``, Q evaluated again from the
    placement (``friction.cones.quality``); ``(0, centre)`` when no start has closure."""
    from scipy.spatial import ConvexHull, QhullError

    from formclosure.friction.cones import quality, wrenches

    angles, distances = np.asarray(angles, float), np.asarray(distances, float)
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    k = len(angles)
    best = (0.0, 0.5 * (lo + hi))
    for tau0 in np.atleast_2d(starts):
        w0 = wrenches(angles, distances, tau0, mu)
        q0 = float(quality(angles[None], distances[None], tau0[None], mu)[0])
        if not q0 > 0.0:
            continue
        try:
            simplices = ConvexHull(w0).simplices
        except QhullError:
            continue
        facets = []
        for tri in simplices:
            t = tuple(sorted(int(x) for x in tri))
            a, b, c = w0[list(t)]
            facets.append((t, 1.0 if np.dot(np.cross(b - a, c - a), a) > 0.0 else -1.0))
        sol = _friction_solver(k, tuple(sorted(facets)))(
            x0=np.append(tau0, q0),
            p=np.concatenate([angles, distances, [mu]]),
            lbx=np.append(lo, 0.0),
            ubx=np.append(hi, np.inf),
            lbg=0.0,
            ubg=np.inf,
        )
        tau = np.clip(np.array(sol["x"]).ravel()[:k], lo, hi)
        value = float(quality(angles[None], distances[None], tau[None], mu)[0])
        if value > best[0]:
            best = (value, tau)
    return best


# -- solids (MATH.md, "Solids"): IPOPT on seven contacts, each in a piece of its face -------

SOLID_STARTS = 20  # random starts per face set
SIMPLEX = 7


@cache
def _facet_signs() -> np.ndarray:
    """``c_l``: the inward distance of facet ``l`` (the six wrenches but ``w_l``, in order) is
    ``sign(V) c_l N_l . w_j1 / |N_l|`` (``facet_plane``); fixed by the vertex order, found
    once on a regular simplex about the origin."""
    from formclosure.generated.numpy import solids as solids_np

    w = np.vstack([np.eye(6), -np.ones((1, 6)) / np.sqrt(6.0)])  # the origin inside
    w = w - w.mean(axis=0)
    v = np.linalg.det(np.vstack([np.ones(SIMPLEX), w.T]))
    out = []
    for l_ in range(SIMPLEX):
        rest = np.delete(w, l_, axis=0)
        _, _, d = solids_np.facet_plane(rest.ravel())
        out.append(np.sign(v) * np.sign(d))
    return np.array(out)


@cache
def _solid_solver() -> ca.Function:
    """IPOPT on ``max t`` s.t. ``sigma c_l N_l . w / |N_l| >= t``, each contact's position
    the barycentric weights of a triangle ``(alpha, beta >= 0, alpha + beta <= 1)``."""
    from formclosure.generated.casadi import solids as solids_ca

    z = ca.SX.sym("z", 2 * SIMPLEX + 1)  # (alpha_k, beta_k) ..., t
    p = ca.SX.sym("p", SIMPLEX * 12 + 1)  # per contact: w at corner 0, its moment's changes
    sigma = p[-1]
    w = []
    for k in range(SIMPLEX):
        base = p[12 * k : 12 * k + 6]
        da = p[12 * k + 6 : 12 * k + 9]  # the moment's change along the triangle's two sides
        db = p[12 * k + 9 : 12 * k + 12]
        w.append(base + z[2 * k] * ca.vertcat(0, 0, 0, da) + z[2 * k + 1] * ca.vertcat(0, 0, 0, db))
    signs = _facet_signs()
    g = []
    for l_ in range(SIMPLEX):
        rest = ca.vertcat(*[w[j] for j in range(SIMPLEX) if j != l_])
        _, _, d = solids_ca.facet_plane(rest)
        g.append(sigma * float(signs[l_]) * d - z[-1])
    for k in range(SIMPLEX):
        g.append(1 - z[2 * k] - z[2 * k + 1])
    nlp = {"x": z, "p": p, "f": -z[-1], "g": ca.vertcat(*g)}
    return ca.nlpsol("solid", "ipopt", nlp, IPOPT_OPTIONS)


def ipopt_solid(
    part, faces, lam: float, margin: float = 0.0, starts: int = SOLID_STARTS, seed: int = 0
) -> tuple[float, list]:
    """The best Q that IPOPT finds for seven contacts on ``faces`` (0-based, repeats allowed)
    from ``starts`` random starts: each start puts every contact in a random piece of its
    face (area-weighted), at a random point, in the orientation class of that point.
    Returns ``(Q, [(face, (s, t)), ...])`` (Q 0 when no start reaches closure)."""
    pieces = part.pieces(margin)
    a_map, b_map = part.wrench_maps(lam)
    rng = np.random.default_rng(seed)
    solver = _solid_solver()
    best_q, best = 0.0, []
    lbg = np.r_[np.zeros(SIMPLEX), np.zeros(SIMPLEX)]
    for _ in range(starts):
        params, tris, x0 = [], [], []
        for f in faces:
            rows = np.flatnonzero(pieces.face == f)
            c = pieces.corners[rows]
            d1, d2 = c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]
            area = 0.5 * np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
            tri = c[rng.choice(len(rows), p=area / area.sum())]
            w0 = a_map[f] + b_map[f] @ tri[0]
            params += [w0, (b_map[f] @ (tri[1] - tri[0]))[3:], (b_map[f] @ (tri[2] - tri[0]))[3:]]
            r = rng.random(2)
            if r.sum() > 1.0:
                r = 1.0 - r
            tris.append(tri)
            x0.append(r)
        x0 = np.concatenate(x0)
        wrench = np.array(
            [
                a_map[f] + b_map[f] @ (t[0] + x[0] * (t[1] - t[0]) + x[1] * (t[2] - t[0]))
                for f, t, x in zip(faces, tris, x0.reshape(SIMPLEX, 2), strict=True)
            ]
        )
        v = np.linalg.det(np.vstack([np.ones(SIMPLEX), wrench.T]))
        p = np.concatenate([np.concatenate(params), [np.sign(v) or 1.0]])
        sol = solver(
            x0=np.r_[x0, 0.0],
            p=p,
            lbx=np.r_[np.zeros(2 * SIMPLEX), -np.inf],
            ubx=np.r_[np.ones(2 * SIMPLEX), np.inf],
            lbg=lbg,
            ubg=np.inf,
        )
        x = np.clip(np.asarray(sol["x"]).ravel()[:-1], 0.0, 1.0).reshape(SIMPLEX, 2)
        st = [
            t[0] + xi[0] * (t[1] - t[0]) + xi[1] * (t[2] - t[0])
            for t, xi in zip(tris, x, strict=True)
        ]
        wrench = np.array([a_map[f] + b_map[f] @ s for f, s in zip(faces, st, strict=True)])
        q = _simplex_q(wrench)
        if q > best_q:
            best_q, best = q, [(int(f), s) for f, s in zip(faces, st, strict=True)]
    return best_q, best


def _simplex_q(w: np.ndarray) -> float:
    """Q of seven wrenches from their convex hull (Qhull), independent of the solver."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(w)
    except (QhullError, ValueError):
        return 0.0
    return max(0.0, float(-hull.equations[:, -1].max()))


# -- frictional solids (MATH.md, "Friction in 3-D"): IPOPT on the hull's facets --------------

FRICTION_FACETS = 32  # facets near the origin per IPOPT round
FRICTION_ROUNDS = 4  # rounds per start: the hull's facets taken afresh at IPOPT's last point


@cache
def _solid_friction_solver(contacts: int) -> ca.Function:
    """IPOPT on ``max t`` s.t. ``sigma_F d_F >= t`` for ``FRICTION_FACETS`` facets, ``d_F`` the
    generated ``facet_plane``'s distance of the hyperplane through the facet's six primitive
    wrenches.  Each contact's position is the barycentric weights ``(alpha, beta)`` of a
    triangle; a facet's vertex is ``w0 + alpha_c da + beta_c db`` of its contact ``c`` (given
    one-hot) and pyramid edge (``w0, da, db`` in the parameters)."""
    from formclosure.generated.casadi import solids as solids_ca

    k, f = contacts, FRICTION_FACETS
    per = 18 + k  # a vertex: w0, da, db, its contact one-hot
    z = ca.SX.sym("z", 2 * k + 1)
    p = ca.SX.sym("p", f * 6 * per + f)
    alpha, beta = z[0 : 2 * k : 2], z[1 : 2 * k : 2]
    g = []
    for facet in range(f):
        points = []
        for i in range(6):
            o = (facet * 6 + i) * per
            w0, da, db = p[o : o + 6], p[o + 6 : o + 12], p[o + 12 : o + 18]
            owner = p[o + 18 : o + per]
            points.append(w0 + ca.dot(owner, alpha) * da + ca.dot(owner, beta) * db)
        _, _, d = solids_ca.facet_plane(ca.vertcat(*points))
        g.append(p[f * 6 * per + facet] * d - z[-1])
    for c in range(k):
        g.append(1 - alpha[c] - beta[c])
    nlp = {"x": z, "p": p, "f": -z[-1], "g": ca.vertcat(*g)}
    # (the exact Hessian of 32 facet distances costs 80 ms a solve; quasi-Newton does not)
    options = {**IPOPT_OPTIONS, "ipopt.hessian_approximation": "limited-memory"}
    return ca.nlpsol("solid_friction", "ipopt", nlp, options)


def ipopt_solid_friction(
    part,
    faces,
    lam: float,
    mu: float,
    edges: int = 8,
    margin: float = 0.0,
    starts: int = SOLID_STARTS,
    seed: int = 0,
) -> tuple[float, list]:
    """The best Q that IPOPT finds for frictional fingers on ``faces`` (0-based, repeats
    allowed; ``m = edges`` of the pyramid) from ``starts`` random starts (each finger at a
    random point of a random piece of its face, area-weighted).  Each start runs
    ``FRICTION_ROUNDS`` IPOPT solves on the facets of the hull nearest the origin (Qhull at
    the last point), and its Q is the hull's at IPOPT's point (Qhull again).  Returns
    ``(Q, [(face, (s, t)), ...])``."""
    from scipy.spatial import ConvexHull, QhullError

    from formclosure.generated.numpy import solids as solids_np

    k, m, f = len(faces), int(edges), FRICTION_FACETS
    pieces = part.pieces(margin)
    pa, pb = part.pyramid_maps(lam, mu, m)
    rng = np.random.default_rng(seed)
    solver = _solid_friction_solver(k)
    owner = np.repeat(np.eye(k), m, axis=0)  # (k m, k): each primitive wrench's contact
    best_q, best = 0.0, []

    def hull_of(tris, x):
        st = [
            t[0] + a * (t[1] - t[0]) + b * (t[2] - t[0]) for t, (a, b) in zip(tris, x, strict=True)
        ]
        w = np.concatenate([pa[c] + pb[c] @ s for c, s in zip(faces, st, strict=True)])
        try:
            hull = ConvexHull(w)
        except (QhullError, ValueError):
            return w, st, None, 0.0
        return w, st, hull, max(0.0, float(-hull.equations[:, -1].max()))

    for _ in range(starts):
        tris, geometry = [], []
        for c in faces:
            rows = np.flatnonzero(pieces.face == c)
            corners = pieces.corners[rows]
            d1, d2 = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
            area = 0.5 * np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
            tri = corners[rng.choice(len(rows), p=area / area.sum())]
            tris.append(tri)
            w0 = pa[c] + pb[c] @ tri[0]  # (m, 6)
            da, db = pb[c] @ (tri[1] - tri[0]), pb[c] @ (tri[2] - tri[0])
            geometry.append(np.concatenate([w0, da, db], axis=1))
        vertex = np.concatenate([np.concatenate(geometry), owner], axis=1)  # (k m, 18 + k)
        x = rng.random((k, 2))
        x[x.sum(axis=1) > 1.0] = 1.0 - x[x.sum(axis=1) > 1.0]
        for _ in range(FRICTION_ROUNDS + 1):
            w, st, hull, q = hull_of(tris, x)
            if q > best_q:
                best_q, best = q, [(int(a), s) for a, s in zip(faces, st, strict=True)]
            if hull is None:
                break
            p = w[hull.simplices]
            scale = np.prod(np.linalg.norm(p, axis=2), axis=1)
            keep = np.flatnonzero(np.abs(np.linalg.det(p)) > 1e-12 * scale)
            if not len(keep):
                break
            near = keep[np.argsort(-hull.equations[keep, -1], kind="stable")[:f]]
            near = np.resize(near, f)  # (repeats pad the facets)
            normal, _, _ = solids_np.facet_plane(p[near].reshape(f, 36))
            outward = hull.equations[near, :-1]
            sigma = np.where(np.einsum("fi,fi->f", normal, outward) < 0.0, -1.0, 1.0)
            sol = solver(
                x0=np.r_[x.ravel(), 0.0],
                p=np.concatenate([vertex[hull.simplices[near]].ravel(), sigma]),
                lbx=np.r_[np.zeros(2 * k), -np.inf],
                ubx=np.r_[np.ones(2 * k), np.inf],
                lbg=np.zeros(f + k),
                ubg=np.inf,
            )
            x = np.clip(np.asarray(sol["x"]).ravel()[:-1], 0.0, 1.0).reshape(k, 2)
            over = x.sum(axis=1) > 1.0
            x[over] /= x[over].sum(axis=1, keepdims=True)
    return best_q, best
