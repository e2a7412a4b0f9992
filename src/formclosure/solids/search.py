"""The solid search: best-first branch and bound over multisets of seven cells (``cells``).

A node holds one cell per contact, sorted (the contacts are unordered, so every multiset of
cells is one node and two contacts may share a cell).  Splitting the largest cell ``c`` that
the node holds ``m`` times gives the ``m + 1`` nodes with ``a`` halves of one kind and
``m - a`` of the other: the children cover the node and never overlap.  Nodes are bounded by
``bounds`` (the hull bound; the level test when the cells are small); the representative
placement of every node (a point of each cell) is evaluated, and a node whose cells each lie on
one face starts the local climb (``local``) on its face set.  The proof is complete when no
open node's bound exceeds the incumbent by more than the gap; the largest open bound is the
certified ``upper_bound_global``.
"""

from __future__ import annotations

import heapq
import itertools
import time
from dataclasses import dataclass, field

import numpy as np

from formclosure.solids.bounds import fixed_directions, level_test, support
from formclosure.solids.cells import CellTree
from formclosure.solids.local import climb
from formclosure.solids.quality import SIMPLEX, simplex_facets, simplex_quality

GAP = 1e-6  # relative: a node whose bound is within this of the incumbent is proven
BATCH = 32  # nodes split per step
CACHE = 48  # facet normals of recent bounds tried on every node
CLIMBS_PER_SET = 3  # local climbs per face set, from different nodes
SAMPLES = 4096  # random placements drawn at the start (area-weighted, as Dex-Net samples)
MAX_OPEN = 1_000_000  # open nodes: beyond, the search stops with its gap


@dataclass
class SearchStats:
    nodes: int = 0
    split: int = 0
    climbs: int = 0
    level_tests: int = 0
    level_proofs: int = 0
    samples: int = 0


@dataclass
class SolidSearchResult:
    quality: float
    faces: tuple[int, ...]
    positions: np.ndarray  # (7, 2)
    upper_bound_global: float
    finished: bool
    stopped: str | None
    stats: SearchStats = field(default_factory=SearchStats)


class SolidSearch:
    """One search (see the module): ``run(time_limit)``."""

    def __init__(
        self,
        part,
        lam: float,
        margin: float,
        allowed=None,
        fixed=(),
        gap=GAP,
        progress=None,
        seed: int = 0,
        zones=(),
    ) -> None:
        self.part = part
        self.directions = fixed_directions()
        self.tree = CellTree(part, part.pieces(margin, zones), lam, self.directions, allowed)
        self.start = None  # the root node, when not every face (face_optimal)
        self.gap = gap
        self.progress = progress
        self.stats = SearchStats()
        self.cache = np.zeros((0, 6))
        self.best_q, self.best = 0.0, None  # best: (faces (7,), positions (7, 2))
        self.climbed: dict[tuple[int, ...], int] = {}
        self.heap: list = []
        self.counter = itertools.count()
        self.rng = np.random.default_rng(seed)
        self.fixed = [self.tree.point_cell(f, st) for f, st in fixed]

    # -- the incumbent ---------------------------------------------------------------------
    def offer(self, q: float, faces, positions) -> None:
        if q > self.best_q:
            self.best_q = float(q)
            self.best = (tuple(int(f) for f in faces), np.array(positions, dtype=float))

    def sample(self, count: int = SAMPLES) -> None:
        """Random placements, area-weighted over the usable pieces (the sampling planner's
        way): a first incumbent, and the face sets the first climbs start on."""
        tree = self.tree
        pieces = [c for c in range(len(tree.points)) if tree.corners[c] is not None]
        if not pieces:
            return
        corners = np.array([tree.corners[c] for c in pieces])
        faces = np.array([tree.face[c] for c in pieces])
        area = 0.5 * np.abs(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]))
        free = SIMPLEX - len(self.fixed)
        pick = self.rng.choice(len(pieces), size=(count, free), p=area / area.sum())
        r = self.rng.random((count, free, 2))
        flip = r.sum(axis=2) > 1.0
        r[flip] = 1.0 - r[flip]
        c = corners[pick]
        st = c[..., 0, :] + r[..., :1] * (c[..., 1, :] - c[..., 0, :])
        st = st + r[..., 1:] * (c[..., 2, :] - c[..., 0, :])
        f = faces[pick]
        if self.fixed:
            ff = np.array([tree.face[c] for c in self.fixed])
            fs = np.array([tree.rep[c] for c in self.fixed])
            f = np.concatenate([np.broadcast_to(ff, (count, len(ff))), f], axis=1)
            st = np.concatenate([np.broadcast_to(fs, (count,) + fs.shape), st], axis=1)
        w = tree.a[f] + np.einsum("nkij,nkj->nki", tree.b[f], st)
        q = simplex_quality(w)
        self.stats.samples += count
        for n in np.argsort(-q)[:8].tolist():
            if q[n] <= 0.0:
                break
            self.offer(q[n], f[n], st[n])
            self._climb(f[n], st[n], [tree.regions.get(x) for x in f[n]], c[n])

    def _climb(self, faces, start, regions, corners=None) -> None:
        key = tuple(sorted(int(f) for f in faces))
        if self.climbed.get(key, 0) >= CLIMBS_PER_SET:
            return
        self.climbed[key] = self.climbed.get(key, 0) + 1
        if any(r is None for r in regions):
            from formclosure.solids.local import convex_region

            regions = [
                r if r is not None else convex_region(int(f), corners[k])
                for k, (r, f) in enumerate(zip(regions, faces, strict=True))
            ]
        self.stats.climbs += 1
        q, x = climb(self.tree.a, self.tree.b, regions, np.asarray(start))
        self.offer(q, faces, x)

    # -- nodes -----------------------------------------------------------------------------
    def bound(self, node: tuple[int, ...], parent: float) -> float:
        tree = self.tree
        h = np.max([tree.support[c] for c in node], axis=0)
        b = min(parent, float(h.min()))
        faces = [tree.rep_face[c] for c in node]
        st = np.array([tree.rep[c] for c in node])
        w = tree.a[faces] + np.einsum("kij,kj->ki", tree.b[faces], st)
        d, u, ok, _ = simplex_facets(w)
        if ok:
            q = float(d.min())
            if q > 0.0:
                self.offer(q, faces, st)
        dirs = np.concatenate([u, self.cache]) if ok else self.cache
        if len(dirs):
            hd = support([tree.points[c] for c in node], dirs)
            j = int(np.argmin(hd))
            if hd[j] < b:
                b = float(hd[j])
                if ok and j < SIMPLEX:
                    self.cache = np.concatenate([dirs[j : j + 1], self.cache])[:CACHE]
        return b

    def push(self, node, bound) -> None:
        heapq.heappush(self.heap, (-bound, next(self.counter), node))

    def root(self) -> tuple[int, ...]:
        if self.start is not None:
            return self.start
        free = SIMPLEX - len(self.fixed)
        return tuple(sorted(self.fixed + [self.tree.root] * free))

    def level(self) -> float:
        return self.best_q * (1.0 + self.gap)

    def run(self, time_limit: float | None) -> SolidSearchResult:
        start = time.perf_counter()
        tree = self.tree
        if tree.root is None:
            return self._result(0.0, True, None)
        self.sample()
        root = self.root()
        self.push(root, self.bound(root, np.inf))
        stopped = None
        top = np.inf
        while self.heap:
            top = -self.heap[0][0]
            if top <= self.level():
                break
            if time_limit is not None and time.perf_counter() - start > time_limit:
                stopped = "time limit"
                break
            if len(self.heap) > MAX_OPEN:
                stopped = "node limit"
                break
            batch = []
            while self.heap and len(batch) < BATCH:
                nb, _, node = heapq.heappop(self.heap)
                if -nb <= self.level():
                    break
                batch.append((-nb, node))
            children = []
            for b, node in batch:
                self.stats.split += 1
                self._maybe_climb(node)
                children.extend(self._split(node, b))
            self._prune_by_level(children)
            if self.progress is not None:
                self.progress(
                    {
                        "quality": self.best_q,
                        "upper_bound": max(top, self.best_q),
                        "solved": self.stats.climbs,
                    }
                )
        if not self.heap or top <= self.level():
            return self._result(self.best_q, True, None)
        top = max(-self.heap[0][0], top) if stopped is None else -self.heap[0][0]
        return self._result(max(top, self.best_q), False, stopped)

    def _maybe_climb(self, node) -> None:
        tree = self.tree
        faces = [tree.face[c] for c in node]
        if min(faces) < 0 or self.best_q <= 0.0 and False:
            return
        regions = [tree.region_of[c] for c in node]
        starts = np.array([tree.rep[c] for c in node])
        self._climb(faces, starts, regions)

    def _split(self, node, bound) -> list:
        tree = self.tree
        cells = sorted(set(node), key=lambda c: -tree.size[c])
        c = next((c for c in cells if tree.splittable(c)), None)
        if c is None:
            return []
        m = node.count(c)
        rest = [x for x in node if x != c]
        left, right = tree.split(c)
        out = []
        for a in range(m + 1):
            child = tuple(sorted(rest + [left] * a + [right] * (m - a)))
            self.stats.nodes += 1
            b = self.bound(child, bound)
            if b > self.level():
                out.append((b, child))
        return out

    def _prune_by_level(self, children) -> None:
        """The level test on the children whose cells are all small pieces; the others (and
        those it does not prove) are pushed."""
        tree = self.tree
        small = [
            k
            for k, (_, node) in enumerate(children)
            if all(tree.corners[c] is not None or tree.children[c] == [] for c in node)
        ]
        proven = np.zeros(len(children), dtype=bool)
        if small and self.best_q > 0.0:
            centres = np.array([[self._centre(c) for c in children[k][1]] for k in small])
            corners = [[tree.points[c] for c in children[k][1]] for k in small]
            self.stats.level_tests += len(small)
            hit = level_test(centres, corners, self.level())
            proven[np.array(small)[hit]] = True
            self.stats.level_proofs += int(hit.sum())
        for k, (b, node) in enumerate(children):
            if not proven[k] and b > self.level():
                self.push(node, b)

    def _centre(self, c: int) -> np.ndarray:
        return self.tree.points[c].mean(axis=0)

    def _result(self, upper, finished, stopped) -> SolidSearchResult:
        if self.best is None:
            return SolidSearchResult(
                0.0, (), np.zeros((0, 2)), upper, finished, stopped, self.stats
            )
        faces, x = self.best
        return SolidSearchResult(
            self.best_q, faces, x, max(upper, self.best_q), finished, stopped, self.stats
        )
