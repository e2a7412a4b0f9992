"""Best-first branch and bound over the edge sets of a part (the whole-part search).

The candidate sets are those of Algorithm 1: four edges, or three edges with two contacts on
one of them. With the edges in a cluster order (``cluster_order``), a *node* is four index
ranges (one per contact, in non-decreasing order, any two equal or disjoint) and stands for
every set drawn one edge from each range. A priority queue holds nodes and single sets keyed by
an upper bound on their Q (``bounds``): the hull of all the node's wrench segments
(``GroupBound``) for a node, the exact hull radius r(H) for a set. A set whose r(H) exceeds
the incumbent is kept only if the level test (``level_test``: a linear relaxation of the faces
at the incumbent) cannot prove it below, and the test is repeated before a queued set is
solved. Each round pops the most promising entries, solves the sets among them with the
batched edge-optimal solver, splits the nodes (halving their widest range) and bounds the
children in one vectorised call; small children are expanded into their sets at once.
Entries whose bound does not exceed the incumbent are dropped. The search ends with a proof:
nothing left has a bound above the incumbent; otherwise (time limit) it reports the largest
bound still open, so ``upper_bound_global - Q`` is a certified gap.
"""

from __future__ import annotations

import heapq
import time
from collections.abc import Callable
from dataclasses import dataclass
from itertools import combinations_with_replacement, product
from math import comb

import numpy as np

from formclosure.bounds import GroupBound, hull_bound, sphere_directions
from formclosure.edge_table import EdgeTable
from formclosure.interior_point import backend_in_use
from formclosure.level_test import below_level

DIRECTIONS = 512  # lattice directions of the group bound (plus an equator ring and the poles)
LEAF_SETS = 96  # a node with at most this many sets is expanded into them
ROUND_NODES = 64  # nodes split per round
ROUND_SETS = (4, 512)  # sets solved per round: the first round's, doubling up to the last
DIVE_SETS = 8  # sets a dive solves at its leaf
DIVE_AFTER = 20  # rounds without a solve that start a dive
PRUNE_TOL = 1e-12  # an entry must beat the incumbent by more than this to be kept


@dataclass
class SearchStats:
    bounded: int = 0  # nodes and sets whose bound was computed
    solved: int = 0  # sets passed to the edge-optimal solver
    nodes: int = 0  # nodes split
    rounds: int = 0


@dataclass(frozen=True)
class SearchResult:
    best_set: tuple[int, ...] | None  # table indices, sorted
    best: object | None  # the solver's result for it
    quality: float
    upper_bound_global: float  # no set has Q above this (the proof)
    finished: bool  # False: stopped by the time limit or an interrupt
    stats: SearchStats
    stopped: str = ""  # "time limit" or "interrupted" when not finished


def set_count(n: int) -> int:
    """Candidate sets of Algorithm 1 on n edges: C(n, 4) + 3 C(n, 3)."""
    return comb(n, 4) + 3 * comb(n, 3)


def _node_sets(ranges: tuple[tuple[int, int], ...]) -> int:
    """Multisets drawn from the node (an upper estimate of its valid sets)."""
    total, k = 1, 0
    while k < 4:
        r = 1
        while k + r < 4 and ranges[k + r] == ranges[k]:
            r += 1
        size = ranges[k][1] - ranges[k][0]
        total *= comb(size + r - 1, r)
        k += r
    return total


def _expand(ranges: tuple[tuple[int, int], ...]) -> np.ndarray:
    """Every valid set of a small node, ``(M, 4)`` sorted indices (at least 3 distinct)."""
    groups, k = [], 0
    while k < 4:
        r = 1
        while k + r < 4 and ranges[k + r] == ranges[k]:
            r += 1
        groups.append(list(combinations_with_replacement(range(*ranges[k]), r)))
        k += r
    rows = [sum(parts, ()) for parts in product(*groups)]
    sets = np.array(rows, dtype=np.int64).reshape(-1, 4)
    distinct = 1 + (np.diff(sets, axis=1) != 0).sum(axis=1)
    return sets[distinct >= 3]


def _split(ranges: tuple[tuple[int, int], ...]) -> list[tuple[tuple[int, int], ...]]:
    """Halve the widest range; slots sharing it take the halves in non-decreasing order."""
    widest = max(range(4), key=lambda k: (ranges[k][1] - ranges[k][0], -k))
    start, stop = ranges[widest]
    mid = (start + stop) // 2
    slots = [k for k in range(4) if ranges[k] == ranges[widest]]
    children = []
    for n_left in range(len(slots), -1, -1):
        child = list(ranges)
        for j, k in enumerate(slots):
            child[k] = (start, mid) if j < n_left else (mid, stop)
        children.append(tuple(child))
    return children


def cluster_order(angles: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """An order of the edges in which every range that halving produces is a tight cluster.

    Recursive bisection (a k-d tree) in ``(cos a, sin a, tau_min, tau_max)``, the space of the
    wrench segments: each range ``[s, e)`` is split at ``s + (e - s) // 2`` along the
    coordinate of largest spread, the same halving the search applies, so the search's
    groups are the tree's nodes and their hulls stay small.
    """
    features = np.column_stack([np.cos(angles), np.sin(angles), lo, hi])
    order = np.arange(len(angles))
    stack = [(0, len(angles))]
    while stack:
        start, stop = stack.pop()
        if stop - start <= 1:
            continue
        part = order[start:stop]
        spread = np.ptp(features[part], axis=0)
        key = features[part, int(np.argmax(spread))]
        order[start:stop] = part[np.argsort(key, kind="stable")]
        mid = start + (stop - start) // 2
        stack += [(start, mid), (mid, stop)]
    return order


class _Bounds:
    """The bounds of nodes and sets in the search's edge order, NumPy or compiled."""

    def __init__(self, angles, lo, hi, backend) -> None:
        self.angles, self.lo, self.hi = angles, lo, hi
        self.groups = GroupBound(angles, lo, hi, sphere_directions(DIRECTIONS))
        self.compiled = backend_in_use(backend) == "compiled"
        if self.compiled:
            from formclosure import bounds_compiled

            self.kernels = bounds_compiled
            table = self.groups.table
            self.table = np.zeros((len(table),) + table[0].shape)
            for level, t in enumerate(table):
                self.table[level, : t.shape[0]] = t
            self.lengths = np.array([t.shape[0] for t in table])

    def nodes(self, ranges: np.ndarray, parent: np.ndarray, prune: float):
        """Bounds and their directions for nodes ``ranges (N, 4, 2)``."""
        if not self.compiled:
            return self.groups.bound(ranges, prune, parent)
        out, out_dir = np.empty(ranges.shape[0]), np.empty((ranges.shape[0], 3))
        g = self.groups
        self.kernels.group_bounds(
            self.table, self.lengths, g.directions, g.points, ranges, parent, out, out_dir, prune
        )
        return out, out_dir

    def sets(self, sets: np.ndarray, level: float) -> np.ndarray:
        """r(H) of single sets (which includes the torque-axis bound and Q_f), or ``level``
        where r(H) exceeds it but ``level_test`` proves the set below it."""
        if not self.compiled:
            a, lo, hi = self.angles[sets], self.lo[sets], self.hi[sets]
            out = hull_bound(a, lo, hi)
            above = np.flatnonzero(out > level)
            out[above[below_level(a[above], lo[above], hi[above], level)]] = level
            return out
        out = np.empty(sets.shape[0])
        self.kernels.hull_level_bounds(self.angles, self.lo, self.hi, sets, level, out)
        return out

    def below(self, sets: np.ndarray, level: float) -> np.ndarray:
        """``level_test.below_level`` of sets (edge indices in the search's order)."""
        a, lo, hi = self.angles[sets], self.lo[sets], self.hi[sets]
        if not self.compiled:
            return below_level(a, lo, hi, level)
        out = np.empty(sets.shape[0], dtype=bool)
        self.kernels.below_level_all(a, lo, hi, np.full(sets.shape[0], level), out)
        return out

    def expand(self, nodes: list, parent: np.ndarray, prune: float) -> np.ndarray:
        """The sets of small nodes whose support in their node's direction exceeds ``prune``."""
        if not self.compiled:
            sets, owner = [], []
            for k, r in enumerate(nodes):
                e = _expand(r)
                sets.append(e)
                owner.append(np.full(len(e), k))
            sets, owner = np.concatenate(sets), np.concatenate(owner)
            pts = self.groups.points[sets].reshape(len(sets), 8, 3)
            h = np.einsum("npc,nc->np", pts, parent[owner]).max(axis=1)
            return sets[h > prune]
        out = np.empty((sum(_node_sets(r) for r in nodes), 4), dtype=np.int64)
        count = self.kernels.expand(
            np.array(nodes, dtype=np.int64), out, self.groups.points, parent, prune
        )
        return out[:count]


def _dive(ranges, direction, bounds, order, solve, incumbent, heap, seq, stats) -> dict:
    """Split ``ranges`` down its best child until small children appear, solve the best sets
    of those, and push every sibling and every set left over back onto ``heap`` (nothing is
    dropped that a bound does not exclude)."""
    prune = incumbent + PRUNE_TOL
    while True:
        stats.nodes += 1
        children = _split(ranges)
        small = [c for c in children if _node_sets(c) <= LEAF_SETS]
        large = [c for c in children if _node_sets(c) > LEAF_SETS]
        follow = None
        if large:
            parents = np.array([direction] * len(large))
            ub, dirs = bounds.nodes(np.array(large, dtype=np.int64), parents, prune)
            stats.bounded += len(large)
            best = int(np.argmax(ub))
            for k in np.flatnonzero(ub > prune):
                if not small and k == best:
                    follow = (large[k], tuple(dirs[k]))
                    continue
                heapq.heappush(heap, (-float(ub[k]), seq, 0, large[k], tuple(dirs[k])))
                seq += 1
        if follow is None:
            break
        ranges, direction = follow
    solved = []
    sets = bounds.expand(small, np.array([direction] * len(small)), prune) if small else []
    if len(sets):
        ub = bounds.sets(sets, prune)
        stats.bounded += len(sets)
        rank = [k for k in np.argsort(-ub, kind="stable") if ub[k] > prune]
        now, later = rank[:DIVE_SETS], rank[DIVE_SETS:]
        if now:
            idx = np.sort(order[sets[now]], axis=1)
            quality, results = solve(idx, prune if incumbent > 0 else None)
            stats.solved += len(now)
            solved = [
                (float(q), tuple(i), r) for q, i, r in zip(quality, idx, results, strict=True)
            ]
        for k in later:
            heapq.heappush(heap, (-float(ub[k]), seq, 1, tuple(sets[k]), None))
            seq += 1
    return {"seq": seq, "solved": solved}


def best_first(
    table: EdgeTable,
    solve: Callable[[np.ndarray], tuple[np.ndarray, list]],
    time_limit: float | None = None,
    progress: Callable[[dict], None] | None = None,
    backend: str | None = None,
) -> SearchResult:
    """The best edge set of ``table`` by best-first branch and bound.

    ``solve(sets (S, 4), cutoff) -> (quality (S,), results)`` evaluates edge sets (table
    indices), and may stop on a set proven unable to reach ``cutoff``; a result's ``gap``
    attribute, when present, is its proven distance to its optimum (or to the cutoff).
    """
    n = len(table)
    order = cluster_order(table.angles, table.tau_min, table.tau_max)
    angles, lo, hi = table.angles[order], table.tau_min[order], table.tau_max[order]
    stats = SearchStats()
    heap: list = []
    seq = 0
    incumbent, best_set, best = 0.0, None, None
    open_bound = 0.0  # the largest bound of solved sets that are not proven optimal
    if n >= 3:
        bounds = _Bounds(angles, lo, hi, backend)
        root = ((0, n),) * 4
        heap.append((-np.inf, 0, 0, root, (0.0, 0.0, 1.0)))
        seq = 1
    start = time.perf_counter()
    finished = True
    round_sets = ROUND_SETS[0]
    nodes_only = 0  # rounds in a row that solved no set
    stopped = ""
    try:
        while heap:
            if -heap[0][0] <= incumbent + PRUNE_TOL:
                break
            if time_limit is not None and time.perf_counter() - start > time_limit:
                finished = False
                break
            stats.rounds += 1
            dive = nodes_only >= DIVE_AFTER or (incumbent == 0.0 and nodes_only > 0)
            if dive and heap[0][2] == 0:
                # a primal heuristic: follow the best child down to a leaf and solve its best
                # sets, so that there is an incumbent to prune with (siblings are kept)
                _, _, _, item, direction = heapq.heappop(heap)
                found = _dive(item, direction, bounds, order, solve, incumbent, heap, seq, stats)
                seq = found["seq"]
                nodes_only = 0
                for q, s_idx, res in found["solved"]:
                    open_bound = max(open_bound, q + getattr(res, "gap", 0.0))
                    if q > incumbent:
                        incumbent, best_set, best = q, s_idx, res
                continue
            nodes, sets = [], []
            while heap and len(nodes) < ROUND_NODES and len(sets) < round_sets:
                neg, _, kind, item, direction = heapq.heappop(heap)
                if -neg <= incumbent + PRUNE_TOL:
                    heap.clear()
                    break
                (nodes if kind == 0 else sets).append((-neg, item, direction))
            # solve the sets (table indices, sorted as Algorithm 1 lists them) that the level
            # test does not already exclude at the incumbent (they were queued before it rose)
            if sets and incumbent > 0.0:
                popped = np.array([s for _, s, _ in sets], dtype=np.int64)
                keep = ~bounds.below(popped, incumbent + PRUNE_TOL)
                sets = [x for x, k in zip(sets, keep, strict=True) if k]
            nodes_only = 0 if sets else nodes_only + 1
            if sets:
                round_sets = min(2 * round_sets, ROUND_SETS[1])
                idx = np.sort(order[np.array([s for _, s, _ in sets])], axis=1)
                quality, results = solve(idx, incumbent + PRUNE_TOL if incumbent > 0 else None)
                stats.solved += len(sets)
                for k in range(len(sets)):
                    # a set whose optimum is not proven keeps the smaller of its bounds open
                    proven = quality[k] + getattr(results[k], "gap", 0.0)
                    open_bound = max(open_bound, min(sets[k][0], proven))
                    if quality[k] > incumbent:
                        incumbent, best_set, best = float(quality[k]), tuple(idx[k]), results[k]
            # split the nodes; small children become sets, the others are bounded as groups
            children, small, parents, small_parents = [], [], [], []
            for _, ranges, direction in nodes:
                stats.nodes += 1
                for child in _split(ranges):
                    if _node_sets(child) <= LEAF_SETS:
                        small.append(child)
                        small_parents.append(direction)
                    else:
                        children.append(child)
                        parents.append(direction)
            prune = incumbent + PRUNE_TOL
            if children:
                ub, dirs = bounds.nodes(
                    np.array(children, dtype=np.int64), np.array(parents), prune
                )
                stats.bounded += len(children)
                for k in np.flatnonzero(ub > prune):
                    heapq.heappush(heap, (-float(ub[k]), seq, 0, children[k], tuple(dirs[k])))
                    seq += 1
            if small:
                cand = bounds.expand(small, np.array(small_parents), prune)
                if cand.size:
                    ub = bounds.sets(cand, prune)
                    stats.bounded += len(cand)
                    for k in np.flatnonzero(ub > prune):
                        heapq.heappush(heap, (-float(ub[k]), seq, 1, tuple(cand[k]), None))
                        seq += 1
            if progress is not None:
                top = -heap[0][0] if heap else incumbent
                progress(
                    {
                        "quality": incumbent,
                        "upper_bound": max(top, incumbent, open_bound),
                        "solved": stats.solved,
                        "bounded": stats.bounded,
                    }
                )
    except KeyboardInterrupt:  # an interrupt ends the search like a time limit
        finished, stopped = False, "interrupted"
    if not finished and not stopped:
        stopped = "time limit"

    # everything dropped had a bound at most the incumbent of its time; what is left is bounded
    # by the top of the queue
    top = -heap[0][0] if heap else -np.inf
    upper = max(incumbent, open_bound, top)
    return SearchResult(best_set, best, incumbent, float(upper), finished, stats, stopped)
