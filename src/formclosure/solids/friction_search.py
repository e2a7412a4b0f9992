"""The frictional grasp of a solid: best-first branch and bound over multisets of ``k`` cells
(2, 3 or 4 fingers), as the seven-locator search (``search``) with the pyramid's wrenches.

Every cell keeps the primitive wrenches of its corners (``cells``, with friction), so the hull
bound of a node — the least support of its corner wrenches over a set of directions — bounds
every placement in it (MATH.md, "Friction in 3-D": each primitive wrench is affine in the
contact's position).  The hull bound lets every direction choose its own placement; the
**game bound** makes them share one.  For any weights ``lambda`` on directions ``u``,
``Q(x) = min_u h(u, x) <= sum_u lambda_u h(u, x)`` with ``h(u, x) = max_i u . w_i(x)``, a convex
function of the placement; its maximum over the node is at a combination of the cells'
corners.  So ``Q <= min_lambda max_corners sum_u lambda_u h(u, corners)``: the value of a
matrix game (rows the corner combinations, columns the directions), a linear programme;
any weights the solver returns give a valid bound, evaluated exactly.

A placement's Q is its hull's (Qhull); the climb (``friction.climb``) follows the facets near
the origin.  The second-order level test of the seven-locator search has no analogue here (the
facet structure varies), so a node's bound tightens only as its cells shrink: the result is
the best placement with its certified gap, ``"optimal"`` when the gap closes.
"""

from __future__ import annotations

import numpy as np

from formclosure.solids.friction import climb, hull, primitive_wrenches
from formclosure.solids.search import SolidSearch

SAMPLES = 4096  # random placements at the start, screened by their support bound
SCREENED = 64  # of them, Q computed (Qhull)
SAMPLE_CLIMBS = 8
HULL_POINTS = 32  # nodes with at most this many corner wrenches get their hull's own facets
COMBOS = 512  # nodes with at most this many corner combinations get the game bound
GAME_DIRECTIONS = 48  # directions of the game bound: those whose hull bounds are least
NEAREST = 8  # facets of a placement's hull (nearest the origin) tried as bound directions


class FrictionSolidSearch(SolidSearch):
    """One search over ``contacts`` frictional fingers (see the module)."""

    def __init__(self, part, lam, margin, contacts, mu, edges, **kw) -> None:
        self.contacts = int(contacts)
        self.mu, self.edges = float(mu), int(edges)
        self.pa, self.pb = part.pyramid_maps(lam, mu, edges)
        super().__init__(part, lam, margin, primitive=(self.pa, self.pb), **kw)

    def local_climb(self, regions, start):
        return climb(self.pa, self.pb, regions, start)

    def hop(self) -> None:
        """Half the hops as the seven-locator search's (one finger moved); the others start
        every movable finger afresh on its own face (area-weighted) and climb: the
        incumbent's face set from random starts, as a multi-start optimiser would."""
        if self.best is None or self.best_regions is None or self.rng.random() < 0.5:
            return super().hop()
        tree = self.tree
        faces, x = list(self.best[0]), self.best[1].copy()
        regions = list(self.best_regions)
        for k, region in enumerate(regions):
            if region.pinned:
                continue
            cell = self.piece_cells[self._on_face(faces[k], 1)[0]]
            regions[k], x[k] = tree.region_of[cell], self.random_point(cell)
        self.stats.climbs += 1
        self.stats.hops += 1
        q, y = self.local_climb(regions, x)
        self.offer(q, faces, y, regions)

    def evaluate(self, faces, st):
        """The hull of a placement's primitive wrenches: ``(Q, facet normals nearest the
        origin)``."""
        h = hull(primitive_wrenches(self.pa, self.pb, faces, st))
        if h is None:
            return 0.0, np.zeros((0, 6))
        near = np.argsort(h[3], kind="stable")[:NEAREST]
        return max(h[0], 0.0), h[1][near]

    def spans(self, node) -> bool:
        """Contacts all on one planar face never hold the part (no force leaves its normal's
        half-space)."""
        faces = {self.tree.face[c] for c in node}
        return not (len(faces) == 1 and min(faces) >= 0)

    def bound(self, node, parent: float) -> float:
        tree = self.tree
        if not self.spans(node):
            return 0.0
        h = np.max([tree.support[c] for c in node], axis=0)
        b = min(parent, float(h.min()))
        dirs = self.cache
        if min(tree.face[c] for c in node) >= 0:  # a face set: its representative placement
            faces = [tree.rep_face[c] for c in node]
            st = np.array([tree.rep[c] for c in node])
            q, u = self.evaluate(faces, st)
            if q > self.best_q:
                self.offer(q, faces, st, [tree.region_of[c] for c in node])
            dirs = np.concatenate([u, dirs])
        b, dirs = self.support_bound(node, dirs, b, HULL_POINTS)
        if b > self.level():
            b = min(b, self.game_bound(node, np.concatenate([dirs, self.directions])))
        return b

    def game_bound(self, node, dirs: np.ndarray) -> float:
        """The game bound of the node (see the module) on the directions ``dirs``; inf when
        its cells have too many corner combinations."""
        tree = self.tree
        blocks = [tree.corner_blocks(c) for c in node]
        if np.prod([len(x) for x in blocks], dtype=float) > COMBOS:
            return np.inf
        # h(u) at each corner of each cell: its largest primitive wrench along u
        per = [np.einsum("vmi,ui->vmu", x, dirs).max(axis=1) for x in blocks]  # (V_c, U)
        least = np.max([p.max(axis=0) for p in per], axis=0)  # each direction's hull bound
        keep = np.argsort(least, kind="stable")[:GAME_DIRECTIONS]
        h = per[0][:, keep]
        for p in per[1:]:
            h = np.maximum(
                h[..., None, :], p[:, keep].reshape((1,) * (h.ndim - 1) + p[:, keep].shape)
            )
        h = h.reshape(-1, len(keep))  # (corner combinations, directions)
        weights = _game(h)
        self.stats.game_bounds += 1
        return float((h @ weights).max())

    def sample(self, count: int = SAMPLES, climbs: int = SAMPLE_CLIMBS, deadline=None) -> None:
        """Random placements, area-weighted over the usable pieces; the best by their support
        bound get their Q, and the climbs start from the best of those."""
        tree = self.tree
        if not len(self.piece_cells):
            return
        f, st, cells = self.placements(count)
        w = self.pa[f] + np.einsum("nkmij,nkj->nkmi", self.pb[f], st)  # (N, k, m, 6)
        estimate = (w.reshape(count, -1, 6) @ self.directions.T).max(axis=1).min(axis=1)
        self.stats.samples += count
        done = 0
        for n in np.argsort(-estimate, kind="stable")[:SCREENED].tolist():
            if estimate[n] <= 0.0:
                break
            q, _ = self.evaluate(f[n], st[n])
            if q <= 0.0:
                continue
            regions = [tree.region_of[x] for x in cells[n]]
            self.offer(q, f[n], st[n], regions)
            if done < climbs and self._climb(f[n], st[n], regions):
                done += 1

    def _prune_by_level(self, children) -> None:
        for b, node in children:
            if b > self.level():
                self.push(node, b)


def _game(h: np.ndarray) -> np.ndarray:
    """Weights ``lambda`` (on the columns of ``h``) of least ``max_rows h lambda``: the linear
    programme ``min t`` s.t. ``h lambda <= t``, ``sum lambda = 1``, ``lambda >= 0`` (HiGHS);
    the best single column when it fails."""
    from scipy.optimize import linprog

    rows, cols = h.shape
    cost = np.zeros(cols + 1)
    cost[-1] = 1.0
    done = linprog(
        cost,
        A_ub=np.hstack([h, -np.ones((rows, 1))]),
        b_ub=np.zeros(rows),
        A_eq=np.r_[np.ones(cols), 0.0][None, :],
        b_eq=[1.0],
        bounds=[(0, None)] * cols + [(None, None)],
        method="highs",
    )
    if done.status != 0:
        weights = np.zeros(cols)
        weights[int(np.argmin(h.max(axis=0)))] = 1.0
        return weights
    weights = np.clip(done.x[:-1], 0.0, None)
    return weights / weights.sum()
