"""Upper bounds on Q over a node of the solid search (seven cells, one per contact).

- **Hull bound** (MATH.md, "Solids", bound i): every contact of the node has its wrench in
  the hull of its cell's corner wrenches, so for every unit ``u``,
  ``Q <= max_i u . w_i <= max over the node's corner wrenches of u . p``: the support of the
  node.  Any set of unit directions gives a valid bound; the search takes fixed ones, the
  facet normals of the node's own representative simplex and of recent proofs.
- **Level test** (second order, for small cells): if ``Q >= q`` then the point ``q u_l``
  lies in the simplex for each facet normal ``u_l``, so its barycentric coordinates are
  non-negative.  With ``M`` the simplex matrix at the cells' centres and ``E_k`` the change of
  contact ``k``'s column (``M^-1 [0; dw_k]``, linear in the contact's position), the
  coordinate ``j`` of ``y = q u_l`` is ``det(I + F) / det(I + E)`` where ``F`` is ``E`` with
  column ``j`` set to ``beta = M^-1 [1; y]``.  Its linear part is exact and the rest is
  bounded by Hadamard's inequality, ``|beta| (prod (1 + e_k) - 1 - sum e_k)`` with
  ``e_k = max |E_k|`` over the cell's corners; ``prod (1 + e_k) < 2`` keeps ``det(I + E)``
  positive.  A linear programme over the cells then proves that no placement reaches ``q``
  (HiGHS, one programme for a batch of nodes, each node's slack its own).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog
from scipy.sparse import coo_matrix

from formclosure.solids.quality import SIMPLEX, simplex_facets

FIXED_DIRECTIONS = 256  # unit directions of the hull bound every node is bounded on
LEVEL_REACH = 0.5  # the level test runs on nodes whose prod (1 + e_k) - 1 is below this


def fixed_directions(count: int = FIXED_DIRECTIONS) -> np.ndarray:
    """``(K, 6)`` unit directions: the twelve axes, the force and moment diagonals, and a
    seeded random set (the same every run)."""
    axes = np.concatenate([np.eye(6), -np.eye(6)])
    signs = np.array(np.meshgrid(*[[-1.0, 1.0]] * 3)).reshape(3, -1).T / np.sqrt(3.0)
    zeros = np.zeros_like(signs)
    diagonals = np.concatenate([np.hstack([signs, zeros]), np.hstack([zeros, signs])])
    rng = np.random.default_rng(7)
    rest = rng.normal(size=(max(count - len(axes) - len(diagonals), 0), 6))
    rest /= np.linalg.norm(rest, axis=1, keepdims=True)
    return np.concatenate([axes, diagonals, rest])


def support(points: list[np.ndarray], directions: np.ndarray) -> np.ndarray:
    """``(D,)``: the largest ``u . p`` over the cells' corner wrenches ``points`` for each
    direction ``u``."""
    return np.max([(p @ directions.T).max(axis=0) for p in points], axis=0)


def hull_directions(points: np.ndarray, count: int = 4) -> np.ndarray:
    """``(<= count, 6)``: the unit normals of the facets of the points' convex hull nearest
    the origin (Qhull); the hull bound evaluates them on the node's corners itself, so an
    inexact facet of Qhull's only weakens the bound, never makes it wrong.  None when the
    hull is flat (its points do not span R^6; then no placement has closure)."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(points)
    except (QhullError, ValueError):
        return np.zeros((0, 6))
    eq = hull.equations  # n . x + offset <= 0 inside, |n| = 1
    pick = np.argsort(-eq[:, -1], kind="stable")[:count]
    return eq[pick, :-1]


def level_test(centres: np.ndarray, corners: list[list[np.ndarray]], level: float) -> np.ndarray:
    """``(N,)`` True where no placement of the node reaches ``Q >= level``, proven by the
    second-order test (see the module).  ``centres (N, 7, 6)``: the wrenches at the cells'
    centres; ``corners[n][k] (P, 6)``: cell k's corner wrenches."""
    n = len(centres)
    _, u, ok, inverse = simplex_facets(centres)
    proven = np.zeros(n, dtype=bool)
    blocks = []
    for s in np.flatnonzero(ok).tolist():
        block = _block(centres[s], corners[s], u[s], inverse[s], level)
        if block is not None:
            blocks.append((s, block))
    if not blocks:
        return proven
    rows, cols, vals, rhs, eq_rows, eq_cols = [], [], [], [], [], []
    var, row, eq = 0, 0, 0
    slack_of = []
    for _, (a_ub, b_ub, sizes) in blocks:
        m, nv = a_ub.shape
        r, c = np.nonzero(a_ub)
        rows.append(r + row)
        cols.append(c + var)
        vals.append(a_ub[r, c])
        # the node's slack t >= 0: a_ub theta - t <= b_ub
        rows.append(np.arange(m) + row)
        cols.append(np.full(m, var + nv))
        vals.append(-np.ones(m))
        rhs.append(b_ub)
        start = var
        for size in sizes:
            eq_rows.append(np.full(size, eq))
            eq_cols.append(np.arange(start, start + size))
            start += size
            eq += 1
        slack_of.append(var + nv)
        var += nv + 1
        row += m
    a_ub = coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(row, var)
    )
    a_eq = coo_matrix(
        (np.ones(sum(len(r) for r in eq_rows)), (np.concatenate(eq_rows), np.concatenate(eq_cols))),
        shape=(eq, var),
    )
    cost = np.zeros(var)
    cost[slack_of] = 1.0
    done = linprog(
        cost,
        A_ub=a_ub.tocsr(),
        b_ub=np.concatenate(rhs),
        A_eq=a_eq.tocsr(),
        b_eq=np.ones(eq),
        bounds=(0, None),
        method="highs",
    )
    if done.status != 0:
        return proven
    slack = done.x[slack_of]
    for (s, _), t in zip(blocks, slack.tolist(), strict=True):
        proven[s] = t > 1e-9
    return proven


def _block(centre, corners, u, inverse, level):
    """One node's constraints ``a theta <= b`` over the weights ``theta`` of its cells'
    corners (each cell's weights sum to one), or None when its cells are too large."""
    k = SIMPLEX
    e_cols = []
    e_max = np.zeros(k)
    for i in range(k):
        d = corners[i] - centre[i]  # (P, 6)
        e = inverse[:, 1:] @ d.T  # (7, P): the column change at each corner
        e_cols.append(e)
        e_max[i] = np.linalg.norm(e, axis=0).max() if e.size else 0.0
    if np.prod(1.0 + e_max) - 1.0 > LEVEL_REACH:
        return None
    y = level * u  # (7 facets, 6)
    beta = (inverse[:, :1] + inverse[:, 1:] @ y.T).T  # (facet l, coordinate)
    sizes = [c.shape[1] for c in e_cols]
    offsets = np.cumsum([0] + sizes)
    a_rows, b_rows = [], []
    for l_ in range(k):
        bl = beta[l_]
        norm = float(np.linalg.norm(bl))
        for j in range(k):
            others = [i for i in range(k) if i != j]
            rest = norm * (np.prod(1.0 + e_max[others]) - 1.0 - e_max[others].sum())
            row = np.zeros(offsets[-1])
            for i in others:
                row[offsets[i] : offsets[i + 1]] = bl[j] * e_cols[i][i] - bl[i] * e_cols[i][j]
            # coordinate j of y >= 0 needs  bl_j + row . theta + rest >= 0
            a_rows.append(-row)
            b_rows.append(bl[j] + rest)
    return np.array(a_rows), np.array(b_rows), sizes
