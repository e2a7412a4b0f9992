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

from formclosure.solids.bounds import fixed_directions, hull_directions, level_test, support
from formclosure.solids.cells import CellTree
from formclosure.solids.local import climb
from formclosure.solids.quality import SIMPLEX, simplex_facets, simplex_quality

GAP = 1e-6  # relative: a node whose bound is within this of the incumbent is proven
BATCH = 32  # nodes split per step
CACHE = 48  # facet normals of recent bounds tried on every node
CLIMBS_PER_SET = 3  # local climbs per face set, from different nodes
SAMPLES = 8192  # random placements drawn at the start (area-weighted, as Dex-Net samples)
SAMPLE_CLIMBS = 16  # climbs from the best samples, on distinct face sets
CLIMB_SHARE = 0.4  # of the search's time: basin hops from the incumbent (``hop``)
SAMPLE_SHARE = 0.15  # of the search's time: more random placements, SAMPLE_BATCH at a time
SAMPLE_BATCH = 8192
HULL_POINTS = 128  # nodes with at most this many corner wrenches get their hull's own facets
MAX_OPEN = 1_000_000  # open nodes: beyond, the search stops with its gap


@dataclass
class SearchStats:
    nodes: int = 0
    split: int = 0
    climbs: int = 0
    level_tests: int = 0
    level_proofs: int = 0
    samples: int = 0
    hops: int = 0
    game_bounds: int = 0  # (the frictional search's game bound: ``friction_search``)


@dataclass
class SolidSearchResult:
    quality: float
    faces: tuple[int, ...]
    positions: np.ndarray  # (7, 2)
    upper_bound_global: float
    finished: bool
    stopped: str | None
    stats: SearchStats = field(default_factory=SearchStats)


def turning_axis(part, pieces, lam: float) -> tuple[np.ndarray, float]:
    """The axis the part is nearest to turning freely about, and how little it resists: the
    unit ``a`` least aligned with the contacts' moments (the smallest singular direction of
    the pieces' corner moments) and ``max |a . lambda m|`` over them.  A solid of revolution
    has 0 (every moment is orthogonal to its axis): no placement has Q above this reach."""
    a, b = part.wrench_maps(lam)
    w = a[pieces.face][:, None, :] + np.einsum("pij,pkj->pki", b[pieces.face], pieces.corners)
    m = w.reshape(-1, 6)[:, 3:]
    _, _, vt = np.linalg.svd(m, full_matrices=False)
    axis = vt[-1] / np.linalg.norm(vt[-1])
    return axis, float(np.abs(m @ axis).max())


def _area(t: np.ndarray) -> float:
    d1, d2 = t[1] - t[0], t[2] - t[0]
    return 0.5 * abs(float(d1[0] * d2[1] - d1[1] * d2[0]))


class SolidSearch:
    """One search (see the module): ``run(time_limit)``."""

    contacts = SIMPLEX  # seven frictionless contacts (the frictional search: 2, 3 or 4)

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
        primitive=None,
    ) -> None:
        self.part = part
        pieces = part.pieces(margin, zones)
        self.axis, self.axis_reach = turning_axis(part, pieces, lam)
        turn = np.zeros((2, 6))
        turn[0, 3:], turn[1, 3:] = self.axis, -self.axis
        self.directions = np.concatenate([fixed_directions(), turn])
        self.tree = CellTree(part, pieces, lam, self.directions, allowed, primitive)
        self.start = None  # the root node, when not every face (face_optimal)
        self.gap = gap
        self.progress = progress
        self.stats = SearchStats()
        self.cache = np.zeros((0, 6))
        self.best_q, self.best = 0.0, None  # best: (faces (7,), positions (7, 2))
        self.best_regions = None  # the incumbent's regions (Region each), when known
        self.climbed: dict[tuple[int, ...], int] = {}
        self.heap: list = []
        self.counter = itertools.count()
        self.rng = np.random.default_rng(seed)
        self.fixed = [self.tree.point_cell(f, st) for f, st in fixed]
        tree = self.tree
        self.piece_cells = np.array(
            [c for c in range(len(tree.points)) if tree.corners[c] is not None], dtype=np.int64
        )
        area = np.array([_area(tree.corners[c]) for c in self.piece_cells])
        self.piece_weights = area / area.sum() if len(area) else area
        self.piece_faces = np.array([tree.face[c] for c in self.piece_cells], dtype=np.int64)
        self.face_set = None  # face_optimal: the faces of the contacts, in order

    # -- the incumbent ---------------------------------------------------------------------
    def offer(self, q: float, faces, positions, regions=None) -> None:
        if q > self.best_q:
            self.best_q = float(q)
            self.best = (tuple(int(f) for f in faces), np.array(positions, dtype=float))
            self.best_regions = regions

    def hop(self) -> None:
        """Basin hopping: the incumbent with one of its movable contacts put at a random point
        of the usable surface (area-weighted; half the time of its own face), then climbed."""
        if self.best is None or self.best_regions is None or not len(self.piece_cells):
            return
        faces, x = list(self.best[0]), self.best[1].copy()
        regions = list(self.best_regions)
        movable = [k for k, r in enumerate(regions) if not r.pinned]
        if not movable:
            return
        k = movable[int(self.rng.integers(len(movable)))]
        if self.face_set is None and self.rng.random() < 0.5:
            cell = self.piece_cells[self.rng.choice(len(self.piece_cells), p=self.piece_weights)]
        else:  # (half the hops, and face_optimal's: to another point of the same face)
            cell = self.piece_cells[self._on_face(faces[k], 1)[0]]
        tree = self.tree
        faces[k], regions[k] = tree.face[cell], tree.region_of[cell]
        x[k] = self.random_point(cell)
        self.stats.climbs += 1
        self.stats.hops += 1
        q, y = self.local_climb(regions, x)
        self.offer(q, faces, y, regions)

    def random_point(self, cell: int) -> np.ndarray:
        """``(s, t)``: a uniform random point of a piece's triangle."""
        r = self.rng.random(2)
        if r.sum() > 1.0:
            r = 1.0 - r
        t = self.tree.corners[cell]
        return t[0] + r[0] * (t[1] - t[0]) + r[1] * (t[2] - t[0])

    def placements(self, count: int):
        """``count`` random placements, area-weighted over the usable pieces (face_optimal:
        each contact on its own face), the fixed contacts first: faces ``(N, k)``, positions
        ``(N, k, 2)`` and cells ``(N, k)``."""
        tree = self.tree
        pieces = self.piece_cells
        corners = np.array([tree.corners[c] for c in pieces])
        faces = np.array([tree.face[c] for c in pieces])
        free = self.contacts - len(self.fixed)
        if self.face_set is None:
            pick = self.rng.choice(len(pieces), size=(count, free), p=self.piece_weights)
        else:  # face_optimal: each contact on its own face
            pick = np.stack([self._on_face(f, count) for f in self.face_set], axis=1)
        r = self.rng.random((count, free, 2))
        flip = r.sum(axis=2) > 1.0
        r[flip] = 1.0 - r[flip]
        c = corners[pick]
        st = c[..., 0, :] + r[..., :1] * (c[..., 1, :] - c[..., 0, :])
        st = st + r[..., 1:] * (c[..., 2, :] - c[..., 0, :])
        f = faces[pick]
        cells = np.array(pieces)[pick]
        if self.fixed:
            fixed = np.array(self.fixed)
            ff = np.array([tree.face[x] for x in self.fixed])
            fs = np.array([tree.rep[x] for x in self.fixed])
            f = np.concatenate([np.broadcast_to(ff, (count, len(ff))), f], axis=1)
            st = np.concatenate([np.broadcast_to(fs, (count,) + fs.shape), st], axis=1)
            cells = np.concatenate([np.broadcast_to(fixed, (count, len(fixed))), cells], axis=1)
        return f, st, cells

    def sample(self, count: int = SAMPLES, climbs: int = SAMPLE_CLIMBS, deadline=None) -> None:
        """Random placements, area-weighted over the usable pieces (the sampling planner's
        way): a first incumbent, and the climbs from the best of them on distinct face
        sets."""
        tree = self.tree
        if not len(self.piece_cells):
            return
        f, st, cells = self.placements(count)
        w = tree.a[f] + np.einsum("nkij,nkj->nki", tree.b[f], st)
        q = simplex_quality(w)
        self.stats.samples += count
        done = 0
        for n in np.argsort(-q, kind="stable").tolist():
            if q[n] <= 0.0 or done >= climbs:
                break
            if deadline is not None and time.perf_counter() > deadline:
                break
            regions = [tree.region_of[x] for x in cells[n]]
            self.offer(q[n], f[n], st[n], regions)
            if self._climb(f[n], st[n], regions):
                done += 1
        n = int(np.argmax(q))
        if q[n] > self.best_q:
            self.offer(q[n], f[n], st[n], [tree.region_of[x] for x in cells[n]])

    def _on_face(self, face: int, count: int) -> np.ndarray:
        """``count`` random pieces of one face (indices into ``piece_cells``), by area."""
        rows = np.flatnonzero(self.piece_faces == face)
        w = self.piece_weights[rows]
        return rows[self.rng.choice(len(rows), size=count, p=w / w.sum())]

    def _climb(self, faces, start, regions) -> bool:
        """The local climb from ``start`` on these faces (at most ``CLIMBS_PER_SET`` per face
        set); False when it was not run."""
        key = tuple(sorted(int(f) for f in faces))
        if self.climbed.get(key, 0) >= CLIMBS_PER_SET:
            return False
        self.climbed[key] = self.climbed.get(key, 0) + 1
        self.stats.climbs += 1
        q, x = self.local_climb(regions, np.asarray(start))
        self.offer(q, faces, x, regions)
        return True

    def local_climb(self, regions, start):
        """The local climb from ``start`` in ``regions``: ``(Q, positions)``."""
        return climb(self.tree.a, self.tree.b, regions, start)

    # -- nodes -----------------------------------------------------------------------------
    def bound(self, node: tuple[int, ...], parent: float) -> float:
        tree = self.tree
        if not self.spans(node):
            return 0.0
        h = np.max([tree.support[c] for c in node], axis=0)
        b = min(parent, float(h.min()))
        faces = [tree.rep_face[c] for c in node]
        st = np.array([tree.rep[c] for c in node])
        w = tree.a[faces] + np.einsum("kij,kj->ki", tree.b[faces], st)
        d, u, ok, _ = simplex_facets(w)
        if ok:
            q = float(d.min())
            if q > self.best_q:
                regions = [tree.region_of[c] for c in node]
                self.offer(q, faces, st, None if None in regions else regions)
        dirs = np.concatenate([u, self.cache]) if ok else self.cache
        return self.support_bound(node, dirs, b)[0]

    def support_bound(self, node, dirs: np.ndarray, b: float, hull_points: int = HULL_POINTS):
        """``(bound, directions)``: the least of ``b`` and the node's support on ``dirs`` (and
        on its own hull's facets when it has at most ``hull_points`` corner wrenches); the
        direction that lowered it joins the cache of recent proofs."""
        points = [self.tree.points[c] for c in set(node)]
        if sum(len(p) for p in points) <= hull_points:
            dirs = np.concatenate([hull_directions(np.concatenate(points)), dirs])
        if len(dirs):
            hd = support(points, dirs)
            j = int(np.argmin(hd))
            if hd[j] < b:
                b = float(hd[j])
                self.cache = np.concatenate([dirs[j : j + 1], self.cache])[:CACHE]
        return b, dirs

    def spans(self, node) -> bool:
        """Whether the node's contacts can span R^6 at all: the wrenches of a cell lie in an
        affine space of ``span - 1`` dimensions (a face's in a plane), so ``m`` contacts in
        it add at most ``min(m, span)`` affinely independent wrenches, and closure needs
        seven (four contacts on one planar face: never)."""
        tree = self.tree
        independent = 0
        for c in set(node):
            independent += min(node.count(c), tree.span[c])
        if independent < SIMPLEX:
            return False
        faces = [tree.face[c] for c in node if tree.face[c] >= 0]
        return all(faces.count(f) <= 3 for f in set(faces))

    def push(self, node, bound) -> None:
        heapq.heappush(self.heap, (-bound, next(self.counter), node))

    def root(self) -> tuple[int, ...]:
        if self.start is not None:
            return self.start
        free = self.contacts - len(self.fixed)
        return tuple(sorted(self.fixed + [self.tree.root] * free))

    def level(self) -> float:
        return self.best_q * (1.0 + self.gap)

    def run(self, time_limit: float | None) -> SolidSearchResult:
        start = time.perf_counter()
        tree = self.tree
        if tree.root is None:
            return self._result(0.0, True, None)
        self.sample(deadline=None if time_limit is None else start + 0.5 * time_limit)
        root = self.root()
        self.push(root, self.bound(root, np.inf))
        stopped = None
        top = np.inf
        climbing = sampling = 0.0  # seconds of hops and of further samples
        while self.heap:
            elapsed = time.perf_counter() - start
            if climbing < CLIMB_SHARE * elapsed:
                t0 = time.perf_counter()
                self.hop()
                climbing += time.perf_counter() - t0
            if sampling < SAMPLE_SHARE * elapsed:
                t0 = time.perf_counter()
                self.sample(SAMPLE_BATCH, climbs=1)
                sampling += time.perf_counter() - t0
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
        """A node whose cells each lie on one face: the climb on its face set, from the
        cells' representative points."""
        tree = self.tree
        faces = [tree.face[c] for c in node]
        if min(faces) < 0:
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
