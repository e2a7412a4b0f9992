"""Best-first branch and bound over the edge sets of a part (the whole-part search).

Parts of at most ``BAND_EDGES`` edges start with the band search (``bands``: every set that
can beat a level listed at once by the cover test, solved in order of bound), which proves
most of them alone; a band too large hands over to the branch and bound below.

The candidate sets are those of Algorithm 1: four edges, or three edges with two contacts on
one of them. With the edges in a cluster order (``cluster_order``), a *node* is four index
ranges (one per contact, in non-decreasing order, any two equal or disjoint) and stands for
every set drawn one edge from each range. A priority queue holds nodes and single sets keyed by
an upper bound on their Q (``bounds``): the hull of all the node's wrench segments
(``GroupBound``) for a node, the exact hull radius r(H) for a set. A set whose r(H) exceeds
the incumbent is kept only if the level test (``level_test``: a linear relaxation of the faces
at the incumbent) cannot prove it below, and the test is repeated before a queued set is
solved; a kept set whose r(H) is far above the incumbent queues under the least of a few
higher levels the test proves (``level_test.tightened``). Each round pops the most promising
entries, solves the sets among them with the batched edge-optimal solver (a few sets popped
under a node of higher bound wait for that node's children, so that one call takes both),
then splits the nodes (halving their widest range), bounds their large children as groups and
expands the small ones into their sets at once; a child of at most ``COVER_EDGES`` edges that
its group bound keeps (or a small one, before it is expanded) goes through the cover test
(``GroupBound.excluded``: can one edge per group keep every grid direction's support above the
incumbent?), which halves what is bounded at 32-128 edges.  Two primal heuristics give the
incumbent: dives (follow the best child to a leaf, solve its best sets; ``DIVES`` in a row,
from the best nodes in turn) and, once after the first dives, the datum sets (two contacts on
the edge of widest torque range, ``datum_sets``), solved where their bounds are well above
the incumbent: on a flat among short arc chords the dives find
poor sets for most of the search. The queue is a ``heapq`` list (``_HeapQueue``, the
reference) or, with the compiled backend, an array heap in compiled code (``_ArrayQueue``,
``search_compiled``); both take the same steps in the same order.
Entries whose bound does not exceed the incumbent are dropped. The search ends with a proof:
nothing left has a bound above the incumbent; otherwise (time limit) it reports the largest
bound still open, so ``upper_bound_global - Q`` is a certified gap.
"""

from __future__ import annotations

import heapq
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from itertools import combinations_with_replacement, product
from math import comb

import numpy as np

from formclosure.base.backend import OtherLoad, backend_in_use, cores
from formclosure.geometry.edge_table import EdgeTable
from formclosure.model.wrench import sphere_directions
from formclosure.search.bands import BAND_EDGES, MAX_EDGES, BandSearch
from formclosure.search.bounds import GroupBound, distinct_sizes, hull_bound
from formclosure.search.constants import COVER_EDGES
from formclosure.search.level_test import below_level, tightened

DIRECTIONS = 512  # lattice directions of the group bound (plus an equator ring and the poles)
# ... and of the band search's cover test: half as many.  Its bands hold more sets (on the
# 32-edge star 126 at the optimum's Q instead of 83), but listing a band and the support
# table cost half: 9-13 % fewer instructions a solve on parts of 8 to 64 edges (callgrind)
BAND_DIRECTIONS = 256
LEAF_SETS = 96  # a node with at most this many sets is expanded into them
ROUND_NODES = 64  # nodes split per round
ROUND_SETS = (4, 512)  # sets solved per round: the first round's, doubling up to the last
DIVE_SETS = 8  # sets a dive solves at its leaf
DIVES = 2  # dives in a row (from the best nodes in turn), their sets solved together
DIVE_AFTER = 20  # rounds without a solve that start a dive
HOLD_SETS = 8  # fewer popped sets than this wait for the children of a node above them
DATUM_GAIN = 1.1  # the datum sets are solved when their best bound is this far above ...
DATUM_CHUNK = 1 << 18  # ... the incumbent (bounded in chunks of this many sets)
PRUNE_TOL = 1e-12  # an entry must beat the incumbent by more than this to be kept
_DIRECTIONS = sphere_directions(DIRECTIONS)
_DIRECTIONS.flags.writeable = False
_BAND_DIRECTIONS = sphere_directions(BAND_DIRECTIONS)
_BAND_DIRECTIONS.flags.writeable = False
# memory (issue 28): the group bounds' table (levels x edges x directions doubles) gets a
# coarser lattice where the full one would not fit in TABLE_BYTES (about 21,000 edges and
# more), down to COARSEST; the compiled queue stops growing at QUEUE_BYTES and the search
# ends there with its certified gap, like a time limit (with the queue's growth, one array
# at a time, the search stays within about 3.5 GiB)
TABLE_BYTES = 3 << 29  # 1.5 GiB
COARSEST = 64
QUEUE_BYTES = 3 << 29  # 1.5 GiB: ~12 million entries
_ENTRY_BYTES = 8 + 8 + 8 + 1 + 64 + 24 + 8 + 8  # heap, payload, free and pending slots


def directions_count(lattice: int) -> int:
    """The group bound's directions for a lattice of ``lattice`` (``sphere_directions``)."""
    return lattice + lattice // 4 + 2


def table_bytes(edges: int, lattice: int) -> int:
    """The group bounds' table for ``edges`` edges and a lattice of ``lattice`` directions."""
    return max(edges, 1).bit_length() * edges * directions_count(lattice) * 8


def max_search_edges() -> int:
    """The most usable edges whose table fits ``TABLE_BYTES`` on the coarsest lattice."""
    lo, hi = 1, 1 << 24
    while lo < hi:
        mid = (lo + hi + 1) // 2
        lo, hi = (mid, hi) if table_bytes(mid, COARSEST) <= TABLE_BYTES else (lo, mid - 1)
    return lo


def search_directions(edges: int) -> np.ndarray | None:
    """The group bound's directions for a part of ``edges`` usable edges: the full lattice,
    or the finest coarser one (halving) whose table fits ``TABLE_BYTES``; None when not even
    ``COARSEST`` does."""
    lattice = DIRECTIONS
    while table_bytes(edges, lattice) > TABLE_BYTES:
        lattice //= 2
        if lattice < COARSEST:
            return None
    return _DIRECTIONS if lattice == DIRECTIONS else sphere_directions(lattice)


@dataclass
class SearchStats:
    bounded: int = 0  # nodes and sets whose bound was computed
    solved: int = 0  # sets passed to the edge-optimal solver
    nodes: int = 0  # nodes split, and nodes the band search's listing visited
    rounds: int = 0  # rounds, and bands listed


@dataclass(frozen=True)
class SearchResult:
    best_set: tuple[int, ...] | None  # table indices, sorted
    best: object | None  # the solver's result for it
    quality: float
    upper_bound_global: float  # no set has Q above this (the proof)
    finished: bool  # False: stopped by the time limit or an interrupt
    stats: SearchStats
    stopped: str = ""  # "time limit" or "interrupted" when not finished


def set_count(n: int, fixed: int = 0) -> int:
    """Candidate sets of Algorithm 1 on n edges: C(n, 4) + 3 C(n, 3); with ``fixed`` of the
    rows in every set, the sets of ``r = 4 - fixed`` of the others (one may be doubled)."""
    m, r = n - fixed, 4 - fixed
    return comb(m, r) + (m * comb(m - 1, r - 2) if r >= 2 else 0)


def root(n: int, fixed: int = 0) -> tuple[tuple[int, int], ...]:
    """The node of every candidate set: four ranges over the ``n - fixed`` free edges, the
    fixed rows (last in the search's order) one range each."""
    m = n - fixed
    return ((0, m),) * (4 - fixed) + tuple((m + j, m + j + 1) for j in range(fixed))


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


def datum_sets(lo: np.ndarray, hi: np.ndarray):
    """The sets with two contacts on the edge of widest torque range (the datum edge, where
    the 3-2-1 rule of fixture design puts two locators) and one on each of two other edges,
    in lexicographic order, in chunks of at most about ``DATUM_CHUNK``."""
    n = lo.size
    datum = int(np.argmax(hi - lo))
    others = np.delete(np.arange(n), datum)
    rows = max(1, DATUM_CHUNK // n)  # pairs (i, j > i) of ``others``, a block of i at a time
    for start in range(0, n - 2, rows):
        i = np.arange(start, min(start + rows, n - 2))
        row, j = np.nonzero(np.arange(n - 1)[None, :] > i[:, None])
        sets = np.empty((row.size, 4), dtype=np.int64)
        sets[:, :2] = datum
        sets[:, 2], sets[:, 3] = others[i[row]], others[j]
        yield np.sort(sets, axis=1)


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


def cluster_order(
    angles: np.ndarray, lo: np.ndarray, hi: np.ndarray, compiled: bool = False
) -> np.ndarray:
    """An order of the edges in which every range that halving produces is a tight cluster.

    Recursive bisection (a k-d tree) in ``(cos a, sin a, tau_min, tau_max)``, the space of the
    wrench segments: each range ``[s, e)`` is sorted (stably) along the coordinate of largest
    spread and split at ``s + (e - s) // 2``, the same halving the search applies, so the
    search's groups are the tree's nodes and their hulls stay small.  One level of the tree at
    a time: its ranges are disjoint, so they are sorted together (by range, then key).
    """
    features = np.column_stack([np.cos(angles), np.sin(angles), lo, hi])
    order = np.arange(len(angles))
    if compiled:  # the same order (search_compiled.cluster_order)
        from formclosure.search.kernels._queue import cluster_order as kernel

        kernel(features, order)
        return order
    starts, stops = np.array([0]), np.array([len(angles)])
    while True:
        wide = stops - starts > 1
        starts, stops = starts[wide], stops[wide]
        if not starts.size:
            return order
        sizes = stops - starts
        first = np.cumsum(sizes) - sizes  # where each range begins in ``pos``
        seg = np.repeat(np.arange(starts.size), sizes)
        pos = starts[seg] + np.arange(seg.size) - first[seg]
        f = features[order[pos]]
        spread = np.maximum.reduceat(f, first) - np.minimum.reduceat(f, first)
        key = f[np.arange(seg.size), np.argmax(spread, axis=1)[seg]]
        order[pos] = order[pos][np.lexsort((key, seg))]
        mid = starts + sizes // 2
        starts, stops = np.concatenate([starts, mid]), np.concatenate([mid, stops])


class Bounds:
    """The bounds of nodes and sets in the search's edge order, NumPy or compiled."""

    def __init__(self, angles, lo, hi, backend, ranges: bool = True, directions=None) -> None:
        self.angles, self.lo, self.hi = angles, lo, hi
        self.compiled = backend_in_use(backend) == "compiled"
        # (``ranges=False``: single sets and the band search only, no nodes)
        u = _DIRECTIONS if directions is None else directions
        self.groups = GroupBound(angles, lo, hi, u, self.compiled, ranges)
        if self.compiled:
            from formclosure.search.kernels import _bounds as bounds_compiled

            self.kernels = bounds_compiled
            self.table, self.lengths = self.groups.table, self.groups.lengths
            if ranges:  # (the nodes' cover test; the band search lists its own masks)
                k = self.groups.directions.shape[0]
                self.masks = np.zeros((len(angles), (k + 63) // 64), dtype=np.uint64)
                self.mask_level = np.array([np.nan])  # the level of ``masks``
                self.full = bounds_compiled.full_mask(k, self.masks.shape[1])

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
        where r(H) exceeds it but ``level_test`` proves the set below it; a set kept above
        ``level`` with a loose r(H) gets a lower level the test proves (``tightened``).
        Where r(H) is at most ``level`` (the set is dropped), the compiled kernel stops at
        the first bound that shows it, so only ``<= level`` is common to both."""
        if not self.compiled:
            a, lo, hi = self.angles[sets], self.lo[sets], self.hi[sets]
            out = hull_bound(a, lo, hi)
            above = np.flatnonzero(out > level)
            proven = below_level(a[above], lo[above], hi[above], level)
            out[above[proven]] = level
            kept = above[~proven]
            out[kept] = tightened(a[kept], lo[kept], hi[kept], level, out[kept])
            return out
        out = np.empty(sets.shape[0])
        self.kernels.hull_level_bounds(self.angles, self.groups.points, sets, level, out)
        return out

    def below(self, sets: np.ndarray, level: float) -> np.ndarray:
        """``level_test.below_level`` of sets (edge indices in the search's order)."""
        a, lo, hi = self.angles[sets], self.lo[sets], self.hi[sets]
        if not self.compiled:
            return below_level(a, lo, hi, level)
        out = np.empty(sets.shape[0], dtype=bool)
        self.kernels.below_level_all(a, lo, hi, np.full(sets.shape[0], level), out)
        return out

    def excluded(self, ranges: np.ndarray, level: float) -> np.ndarray:
        """The cover test (``GroupBound.excluded``) of nodes ``ranges (N, 4, 2)`` at ``level``."""
        if not self.compiled:
            return self.groups.excluded(ranges, level)
        out = np.empty(ranges.shape[0], dtype=bool)
        masks, full = self.cover_masks(level)
        self.kernels.excluded(masks, full, np.ascontiguousarray(ranges, dtype=np.int64), out)
        return out

    def cover_masks(self, level: float) -> tuple[np.ndarray, np.ndarray]:
        """The edges' masks of covered grid directions at ``level`` (kept until it changes),
        and the mask of all directions (compiled)."""
        if self.mask_level[0] != level:
            self.kernels.cover_masks(self.table, level, self.masks)
            self.mask_level[0] = level
        return self.masks, self.full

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


class _HeapQueue:
    """The queue on ``heapq``: nodes and sets as tuples ``(-bound, seq, kind, item, direction)``
    (kind 0: a node, ``item`` its ranges; kind 1: a set), bounded by ``Bounds``."""

    def __init__(self, bounds: Bounds, top: tuple, stats: SearchStats, threads: int = 1) -> None:
        self.bounds, self.stats = bounds, stats  # (the reference: one thread)
        self.heap: list = [(-np.inf, 0, 0, top, (0.0, 0.0, 1.0))]
        self.seq = 1
        self.pending: list = []

    def __len__(self) -> int:
        return len(self.heap)

    def room(self) -> bool:
        return True  # (the reference: no memory limit)

    def top(self) -> float:
        return -self.heap[0][0] if self.heap else -np.inf

    def top_is_node(self) -> bool:
        return bool(self.heap) and self.heap[0][2] == 0

    def count_bounded(self, count: int) -> None:
        """Count sets bounded outside the queue."""
        self.stats.bounded += count

    def _push(self, bound: float, kind: int, item, direction) -> None:
        heapq.heappush(self.heap, (-bound, self.seq, kind, item, direction))
        self.seq += 1

    def pop_round(self, prune: float, max_nodes: int, max_sets: int):
        """Pop up to ``max_nodes`` nodes (kept for :meth:`split_pending`) and ``max_sets``
        sets (returned with their bounds); an entry at most ``prune`` ends the search."""
        sets, bounds = [], []
        self.pending = []
        while self.heap and len(self.pending) < max_nodes and len(sets) < max_sets:
            neg, _, kind, item, direction = heapq.heappop(self.heap)
            if -neg <= prune:
                self.heap.clear()
                break
            if kind == 0:
                self.pending.append((item, direction))
            else:
                sets.append(item)
                bounds.append(-neg)
        return np.array(sets, dtype=np.int64).reshape(-1, 4), np.array(bounds)

    def _children(self, ranges, direction, prune: float, follow: bool):
        """Split a node: queue its large children above ``prune`` (but, with ``follow`` and no
        small children, return the best one instead) and return its small children."""
        self.stats.nodes += 1
        children = _split(ranges)
        small = [c for c in children if _node_sets(c) <= LEAF_SETS]
        large = [c for c in children if _node_sets(c) > LEAF_SETS]
        chosen = None
        if large:
            parents = np.array([direction] * len(large))
            ub, dirs = self.bounds.nodes(np.array(large, dtype=np.int64), parents, prune)
            self.stats.bounded += len(large)
            above = np.flatnonzero(ub > prune)
            if above.size:  # the cover test, where the hull's bound does not exclude them
                cut = self.bounds.excluded(np.array(large, dtype=np.int64)[above], prune)
                ub[above[cut]] = prune
            best = int(np.argmax(ub))
            for k in np.flatnonzero(ub > prune):
                if follow and not small and k == best:
                    chosen = (large[k], tuple(dirs[k]))
                    continue
                self._push(float(ub[k]), 0, large[k], tuple(dirs[k]))
        return small, chosen

    def _leaf_sets(self, small, direction, prune: float):
        """The sets of small children whose bound exceeds ``prune``, with their bounds."""
        if small:  # the cover test
            ranges = np.array(small, dtype=np.int64)
            self.stats.bounded += int((distinct_sizes(ranges) <= COVER_EDGES).sum())
            cut = self.bounds.excluded(ranges, prune)
            small = [c for c, out in zip(small, cut, strict=True) if not out]
        if not small:
            return np.empty((0, 4), dtype=np.int64), np.empty(0)
        sets = self.bounds.expand(small, np.array([direction] * len(small)), prune)
        ub = self.bounds.sets(sets, prune) if len(sets) else np.empty(0)
        self.stats.bounded += len(sets)
        return sets, ub

    def split_pending(self, prune: float) -> None:
        """Split the nodes :meth:`pop_round` popped and queue what beats ``prune``."""
        for ranges, direction in self.pending:
            small, _ = self._children(ranges, direction, prune, False)
            sets, ub = self._leaf_sets(small, direction, prune)
            for k in np.flatnonzero(ub > prune):
                self._push(float(ub[k]), 1, tuple(sets[k]), None)
        self.pending = []

    def dive(self, prune: float, dive_sets: int):
        """Follow the best child of the top node down to its leaves; queue every sibling and
        every set beyond the best ``dive_sets`` (returned with their bounds), so that nothing
        is dropped that a bound does not exclude."""
        _, _, _, ranges, direction = heapq.heappop(self.heap)
        while True:
            small, chosen = self._children(ranges, direction, prune, True)
            if chosen is None:
                break
            ranges, direction = chosen
        sets, ub = self._leaf_sets(small, direction, prune)
        rank = [k for k in np.argsort(-ub, kind="stable") if ub[k] > prune]
        for k in rank[dive_sets:]:
            self._push(float(ub[k]), 1, tuple(sets[k]), None)
        now = np.array(rank[:dive_sets], dtype=np.int64)
        return sets[now].reshape(-1, 4), ub[now]


class Pacer:
    """How many threads a round runs on: the faster of one thread and ``threads``, as measured
    on the search's own rounds (seconds per node split: a moving average of the one in use),
    the slower tried again now and then, less often each time it loses (every 8 rounds, then
    16, ... up to every 1,024; a try replaces its stale average).  On a busy machine (another
    program keeping a core) the threads wait for each other at every round's end, and one
    thread is then the faster; on rounds too small to share, too.  Before measuring, the
    pacer looks: while other processes keep busy the cores the threads would need (``load``,
    ``base.backend.OtherLoad``: sampled every ``LOOK`` seconds, a moving average), a round
    runs on one thread without trying more.  Every thread count takes the same steps to the
    same answer: the choice changes only the time."""

    WEIGHT = 0.3  # of the newest round in each moving average
    FIRST_PROBE, LAST_PROBE = 8, 1024  # rounds between tries of the slower count
    LOOK = 0.05  # seconds between readings of the other processes' load
    SPARE = 0.5  # of a core: the load elsewhere that still leaves the threads their cores

    def __init__(self, threads: int, load=None) -> None:
        self.threads = threads
        self.load = load  # an OtherLoad, or None: the measured rounds alone decide
        self.others = None if load is None else load.first()
        self.looked = time.perf_counter()
        self.free = max(0, (os.cpu_count() or threads) - threads)  # cores beyond the threads'

        self.rate: dict[int, float | None] = {1: None, threads: None}
        self.rounds = 0
        self.interval = self.FIRST_PROBE
        self.next_probe = self.FIRST_PROBE
        self.best = threads

    def crowded(self) -> bool:
        """Whether other processes keep busy the cores the threads would run on."""
        if self.load is None:
            return False
        now = time.perf_counter()
        if now - self.looked >= self.LOOK:
            self.looked = now
            seen = self.load.sample()
            if seen is not None:
                self.others = seen if self.others is None else 0.5 * (self.others + seen)
        return self.others is not None and self.others > self.free + self.SPARE

    def choose(self, pending: int) -> int:
        """The thread count of the next round of ``pending`` nodes."""
        if self.threads == 1 or pending < 2 or self.crowded():
            return 1
        self.rounds += 1
        for count in (self.threads, 1):  # each measured once first
            if self.rate[count] is None:
                return count
        if self.rounds >= self.next_probe:
            return self.threads if self.best == 1 else 1
        return self.best

    def record(self, threads: int, pending: int, seconds: float) -> None:
        """A round of ``pending`` nodes on ``threads`` threads took ``seconds``."""
        if self.threads == 1 or pending < 2:
            return
        rate, old = seconds / pending, self.rate[threads]
        if old is None or threads != self.best:  # a probe: its old average is stale
            self.rate[threads] = rate
        else:
            self.rate[threads] = (1 - self.WEIGHT) * old + self.WEIGHT * rate
        one, many = self.rate[1], self.rate[self.threads]
        if one is None or many is None:
            return
        best = 1 if one < many else self.threads
        if threads != self.best:  # a probe: the slower lost again, or it takes over
            self.interval = (
                self.FIRST_PROBE if best != self.best else min(2 * self.interval, self.LAST_PROBE)
            )
            self.next_probe = self.rounds + self.interval
        self.best = best


class _ArrayQueue:
    """The same queue compiled (``search_compiled``): the heap in arrays that grow by
    doubling, the bounds of ``Bounds``' compiled kernels."""

    def __init__(self, bounds: Bounds, top: tuple, stats: SearchStats, threads: int = 1) -> None:
        from formclosure.search.kernels import _queue as search_compiled

        self.kernels, self.stats = search_compiled, stats
        self.threads = min(threads, cores())  # (more threads than cores only wait for them)
        g = bounds.groups
        arrays = (bounds.table, bounds.lengths, g.directions, g.points) + (
            bounds.angles,
            bounds.lo,
            bounds.hi,
            bounds.masks,
            bounds.mask_level,
            bounds.full,
        )
        self.work = search_compiled.Work(arrays, LEAF_SETS, self.threads)
        # a round's nodes bounded side by side on ``threads`` threads, queued in order; the
        # pacer picks one thread for the rounds where that is faster
        self.split = search_compiled.Split(ROUND_NODES, LEAF_SETS) if self.threads > 1 else None
        self.pacer = Pacer(self.threads, OtherLoad() if self.threads > 1 else None)
        self.counters = np.zeros(7, dtype=np.int64)
        self.counters[search_compiled.NODES] = stats.nodes  # (the band search's, if any)
        self.counters[search_compiled.BOUNDED] = stats.bounded
        self.heap = self._arrays(1 << 12)  # grows by doubling
        top = np.array(top, dtype=np.int64)
        self.kernels._push(*self.heap, self.counters, np.inf, 0, top, np.array([0.0, 0.0, 1.0]))
        self.out_sets = np.empty((ROUND_SETS[1] + DIVE_SETS, 4), dtype=np.int64)
        self.out_bounds = np.empty(ROUND_SETS[1] + DIVE_SETS)

    @staticmethod
    def _arrays(cap: int) -> tuple:
        """The heap (bound, insertion number, payload slot), the payload by slot (kind,
        ranges, direction), the free slots and the popped nodes' slots."""
        return (
            np.empty(cap),
            np.empty(cap, dtype=np.int64),
            np.empty(cap, dtype=np.int64),
            np.empty(cap, dtype=np.int8),
            np.empty((cap, 4, 2), dtype=np.int64),
            np.empty((cap, 3)),
            np.empty(cap, dtype=np.int64),
            np.empty(cap, dtype=np.int64),
        )

    def _reserve(self, entries: int) -> bool:
        """Room for ``entries`` more pushes (every slot in use may be a new one); False when
        that would take the queue beyond ``QUEUE_BYTES``."""
        used, cap = int(self.counters[self.kernels.USED]), self.heap[0].shape[0]
        if used + entries < cap:
            return True
        size = max(2 * cap, used + 2 * entries)
        if size * _ENTRY_BYTES > QUEUE_BYTES:
            size = QUEUE_BYTES // _ENTRY_BYTES
            if used + entries >= size:
                return False
        heap, self.heap = list(self.heap), ()
        for k, old in enumerate(heap):  # one array at a time: each old one goes as it is copied
            grown = np.empty((size, *old.shape[1:]), dtype=old.dtype)
            grown[:used] = old[:used]
            heap[k] = grown
            del old
        self.heap = tuple(heap)
        return True

    def room(self) -> bool:
        """Room for a round or a dive within ``QUEUE_BYTES``."""
        return self._reserve(ROUND_NODES * (5 * LEAF_SETS + 5) + ROUND_NODES)

    def _sync(self) -> None:
        self.stats.nodes = int(self.counters[self.kernels.NODES])
        self.stats.bounded = int(self.counters[self.kernels.BOUNDED])

    def __len__(self) -> int:
        return int(self.counters[self.kernels.SIZE])

    def top(self) -> float:
        return float(self.heap[0][0]) if len(self) else -np.inf

    def top_is_node(self) -> bool:
        return len(self) > 0 and self.heap[3][self.heap[2][0]] == 0

    def count_bounded(self, count: int) -> None:
        self.counters[self.kernels.BOUNDED] += count
        self._sync()

    def pop_round(self, prune: float, max_nodes: int, max_sets: int):
        self._reserve(max_nodes * (5 * LEAF_SETS + 5) + max_nodes)
        k = self.kernels.pop_round(
            self.heap, self.counters, prune, max_nodes, max_sets, self.out_sets, self.out_bounds
        )
        return self.out_sets[:k].copy(), self.out_bounds[:k].copy()

    def split_pending(self, prune: float) -> None:
        pending = int(self.counters[self.kernels.PENDING])
        threads = self.pacer.choose(pending)
        start = time.perf_counter()
        self.kernels.split_pending(
            self.heap, self.counters, self.work, prune, LEAF_SETS, threads, self.split
        )
        self.pacer.record(threads, pending, time.perf_counter() - start)
        self._sync()

    def dive(self, prune: float, dive_sets: int):
        self._reserve(5 * LEAF_SETS + 5 * 4 * 64)
        k = self.kernels.dive(
            self.heap,
            self.counters,
            self.work,
            prune,
            LEAF_SETS,
            dive_sets,
            self.out_sets,
            self.out_bounds,
        )
        self._sync()
        return self.out_sets[:k].copy(), self.out_bounds[:k].copy()


class Incumbent:
    """The best set solved so far, and the largest bound solved sets leave open (a set whose
    optimum the solver did not prove keeps the smaller of its bounds in the proof)."""

    def __init__(self, solve, known: float, stats: SearchStats) -> None:
        self.solve, self.stats = solve, stats
        self.quality, self.best_set, self.best = max(float(known), 0.0), None, None
        self.open_bound = 0.0
        self.order: np.ndarray | None = None  # search order -> table rows (None: the same)

    @property
    def prune(self) -> float:
        """An entry must beat this to be kept."""
        return self.quality + PRUNE_TOL

    def proven(self) -> float:
        return max(self.quality, self.open_bound)

    def evaluate(self, sets: np.ndarray, ub: np.ndarray) -> None:
        """Solve sets (search order) and keep the best."""
        rows = sets if self.order is None else self.order[sets]
        idx = np.sort(rows, axis=1)  # table indices, sorted as Algorithm 1 lists them
        quality, results = self.solve(idx, self.prune if self.quality > 0 else None)
        self.stats.solved += len(sets)
        quality, ub = np.asarray(quality, float).tolist(), np.asarray(ub, float).tolist()
        for k, (q, bound) in enumerate(zip(quality, ub, strict=True)):
            proven = q + getattr(results[k], "gap", 0.0)
            self.open_bound = max(self.open_bound, min(bound, proven))
            if q > self.quality:
                self.quality, self.best_set, self.best = q, tuple(idx[k].tolist()), results[k]


class Clock:
    """The time limit (None: none)."""

    def __init__(self, time_limit: float | None) -> None:
        self.time_limit, self.start = time_limit, time.perf_counter()

    def expired(self) -> bool:
        return self.time_limit is not None and time.perf_counter() - self.start > self.time_limit


class Bands:
    """The band search first (``bands.BandSearch``), on parts of few edges: it ends the search
    (proved, or stopped with its bound) or hands over to the branch and bound."""

    def __init__(self, bounds: Bounds, incumbent: Incumbent, clock: Clock, progress) -> None:
        self.search = BandSearch(bounds, incumbent.evaluate, lambda: incumbent.quality, PRUNE_TOL)
        self.incumbent, self.clock = incumbent, clock
        if progress is not None:
            self.search.report = lambda: progress(
                {
                    "quality": incumbent.quality,
                    "upper_bound": max(self.search.upper, incumbent.proven()),
                    "solved": incumbent.stats.solved,
                    "bounded": incumbent.stats.bounded + self.search.bounded,
                }
            )

    def run(self, stats: SearchStats) -> tuple[float, str] | None:
        """``(upper, stopped)`` when the band search ends the search (``stopped`` empty:
        proved), None when it hands over; its counts go to ``stats``."""
        try:
            outcome = self.search.run(self.clock.expired)
        except KeyboardInterrupt:
            outcome = "interrupted"
        stats.bounded += self.search.bounded
        stats.nodes += self.search.nodes
        stats.rounds += self.search.bands
        if outcome == "handed over":
            return None
        return self.search.upper, "" if outcome == "proved" else outcome


class Dives:
    """The primal heuristic: after ``DIVE_AFTER`` rounds without a solve (or at once while
    there is no incumbent), follow the best child of the top node down to a leaf and solve its
    best sets (``DIVES`` in a row, from the best nodes in turn: on 12-128 edges the first
    incumbent is then better often enough to save 5-28 % of the time); siblings stay queued."""

    def __init__(self) -> None:
        self.nodes_only = 0  # rounds in a row that solved no set

    def due(self, incumbent: float) -> bool:
        return self.nodes_only >= DIVE_AFTER or (incumbent == 0.0 and self.nodes_only > 0)

    def counted(self, solved_sets: int) -> None:
        """A round popped ``solved_sets`` sets."""
        self.nodes_only = 0 if solved_sets else self.nodes_only + 1

    def dive(self, queue, prune: float) -> tuple[np.ndarray, np.ndarray]:
        sets, ub = queue.dive(prune, DIVE_SETS)
        for _ in range(DIVES - 1):
            if not queue.top_is_node():
                break
            more, more_ub = queue.dive(prune, DIVE_SETS)
            sets, ub = np.concatenate([sets, more]), np.concatenate([ub, more_ub])
        self.nodes_only = 0
        return sets, ub


class DatumSets:
    """The other primal heuristic, once after the first dives: two contacts on the datum edge
    (``datum_sets``); where hull radii are loose (a flat among arc chords) the dives find poor
    sets for a long time.  The ``DIVE_SETS`` of highest bound above ``DATUM_GAIN`` x the
    incumbent are solved."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray, enabled: bool) -> None:
        self.lo, self.hi, self.done = lo, hi, not enabled

    def best(self, bounds: Bounds, queue, incumbent: float, clock: Clock):
        self.done = True
        level = DATUM_GAIN * incumbent + PRUNE_TOL
        top_sets, top_ub = np.empty((0, 4), dtype=np.int64), np.empty(0)
        for chunk in datum_sets(self.lo, self.hi):
            if clock.expired():
                break
            chunk_ub = bounds.sets(chunk, level)
            queue.count_bounded(len(chunk))
            above = chunk_ub > level
            top_sets = np.concatenate([top_sets, chunk[above]])
            top_ub = np.concatenate([top_ub, chunk_ub[above]])
            keep = np.argsort(-top_ub, kind="stable")[:DIVE_SETS]
            top_sets, top_ub = top_sets[keep], top_ub[keep]
        return top_sets, top_ub


class Held:
    """Sets popped but not yet solved: a few wait while a node above them is split
    (best-first order allows it), so that one solver call takes them with the sets its
    children bring.  They stay in the proof until solved."""

    def __init__(self) -> None:
        self.sets, self.ub = np.empty((0, 4), dtype=np.int64), np.empty(0)

    def __len__(self) -> int:
        return len(self.ub)

    def top(self, empty: float = -np.inf) -> float:
        return float(self.ub.max(initial=empty))

    def add(self, sets: np.ndarray, ub: np.ndarray) -> None:
        self.sets, self.ub = np.concatenate([self.sets, sets]), np.concatenate([self.ub, ub])

    def wait(self, node_first: bool, in_flight: float) -> bool:
        return len(self) < HOLD_SETS and node_first and in_flight > self.top(0.0)

    def take(self) -> tuple[np.ndarray, np.ndarray]:
        sets, ub = self.sets, self.ub
        self.sets, self.ub = sets[:0], ub[:0]
        return sets, ub


class BranchAndBound:
    """The whole-part search with its state explicit: the queue of nodes and sets, the
    incumbent, what is in flight and held, the statistics; the band search, dives, datum sets
    and the level test are its strategies.  :meth:`run` is the loop the module describes."""

    def __init__(
        self, table: EdgeTable, solve, time_limit, progress, backend, known, bands, threads=1
    ) -> None:
        n, fixed = len(table), np.array(table.fixed, dtype=np.int64)
        if bands and n > MAX_EDGES:
            raise ValueError(f"the band search takes at most {MAX_EDGES} edges, the table has {n}")
        if bands and fixed.size:
            raise ValueError("the band search does not take fixed rows; use bands=False")
        self.table, self.n, self.fixed, self.backend = table, n, fixed, backend
        self.threads = threads
        self.progress = progress
        self.stats = SearchStats()
        self.incumbent = Incumbent(solve, known, self.stats)
        self.clock = Clock(time_limit)
        self.use_bands = (
            n >= 3 and not fixed.size and (bands if bands is not None else n <= BAND_EDGES)
        )
        self.queue: _HeapQueue | _ArrayQueue | None = None
        self.bounds: Bounds | None = None
        self.dives = Dives()
        self.datum = DatumSets(table.tau_min, table.tau_max, n >= 4 and not fixed.size)
        self.held = Held()
        self.round_sets = ROUND_SETS[0]
        # what a round takes off the queue is bounded by the top until it is done (an
        # interrupt in between must not lose it from the proof)
        self.in_flight = -np.inf
        self.stopped = ""

    # -- set-up ------------------------------------------------------------------------------

    def band_search(self) -> SearchResult | None:
        """The band search's result when it ends the search."""
        t = self.table
        bounds = Bounds(
            t.angles, t.tau_min, t.tau_max, self.backend, ranges=False, directions=_BAND_DIRECTIONS
        )
        outcome = Bands(bounds, self.incumbent, self.clock, self.progress).run(self.stats)
        if outcome is None:
            return None
        upper, self.stopped = outcome
        return self.result(max(upper, self.incumbent.proven()))

    def build_queue(self) -> None:
        """The root node over the edges in cluster order (its groups are ranges of it)."""
        t, fixed = self.table, self.fixed
        compiled = backend_in_use(self.backend) == "compiled"
        keep = np.ones(self.n, dtype=bool)
        keep[fixed] = False
        free = np.flatnonzero(keep)  # (all rows, in order, without fixed; no np.unique)
        sub = cluster_order(t.angles[free], t.tau_min[free], t.tau_max[free], compiled)
        order = np.concatenate([free[sub], fixed])
        self.incumbent.order = order
        angles, lo, hi = t.angles[order], t.tau_min[order], t.tau_max[order]
        self.datum.lo, self.datum.hi = lo, hi
        directions = search_directions(len(angles))
        if directions is None:
            raise ValueError(f"{len(angles)} edges: the group bounds' table does not fit")
        self.bounds = Bounds(angles, lo, hi, self.backend, directions=directions)
        top = root(self.n, fixed.size)
        queue = _ArrayQueue if self.bounds.compiled else _HeapQueue
        self.queue = queue(self.bounds, top, self.stats, self.threads)

    # -- the loop ----------------------------------------------------------------------------

    def run(self) -> SearchResult:
        if self.use_bands:
            done = self.band_search()
            if done is not None:
                return done
        if self.n >= 3:
            self.build_queue()
        try:
            while self.queue is not None and (len(self.queue) or len(self.held)):
                if max(self.queue.top(), self.held.top()) <= self.incumbent.prune:
                    break  # proved
                if self.clock.expired():
                    self.stopped = "time limit"
                    break
                if not self.queue.room():
                    self.stopped = "memory limit"
                    break
                self.stats.rounds += 1
                self.in_flight = self.queue.top()
                if self.dives.due(self.incumbent.quality) and self.queue.top_is_node():
                    self.dive()
                else:
                    self.round()
                    self.report()
        except KeyboardInterrupt:  # an interrupt ends the search like a time limit
            self.stopped = "interrupted"
        # everything dropped had a bound at most the incumbent of its time; what is left is
        # bounded by the top of the queue
        top = self.queue.top() if self.queue is not None else -np.inf
        upper = max(self.incumbent.proven(), top, self.in_flight, self.held.top())
        return self.result(float(upper))

    def dive(self) -> None:
        """The dives, then (once) the datum sets, their sets solved."""
        sets, ub = self.dives.dive(self.queue, self.incumbent.prune)
        if len(sets):
            self.incumbent.evaluate(sets, ub)
        self.in_flight = -np.inf
        if not self.datum.done:
            sets, ub = self.datum.best(self.bounds, self.queue, self.incumbent.quality, self.clock)
            if len(sets):
                self.incumbent.evaluate(sets, ub)

    def round(self) -> None:
        """Pop the most promising entries, solve the sets (unless they wait for a node above
        them), split the nodes."""
        node_first = self.queue.top_is_node()
        sets, ub = self.queue.pop_round(self.incumbent.prune, ROUND_NODES, self.round_sets)
        # the level test at the incumbent first (the sets were queued before it rose)
        if len(sets) and self.incumbent.quality > 0.0:
            keep = ~self.bounds.below(sets, self.incumbent.prune)
            sets, ub = sets[keep], ub[keep]
        self.dives.counted(len(sets))
        self.held.add(sets, ub)
        if len(self.held) and not self.held.wait(node_first, self.in_flight):
            self.round_sets = min(2 * self.round_sets, ROUND_SETS[1])
            self.incumbent.evaluate(*self.held.take())
        # split the nodes; small children become sets, the others are bounded as groups
        self.queue.split_pending(self.incumbent.prune)
        self.in_flight = -np.inf

    def report(self) -> None:
        if self.progress is not None:
            inc = self.incumbent
            upper = max(self.queue.top(), inc.quality, inc.open_bound, self.held.top(0.0))
            self.progress(
                {
                    "quality": inc.quality,
                    "upper_bound": upper,
                    "solved": self.stats.solved,
                    "bounded": self.stats.bounded,
                }
            )

    def result(self, upper: float) -> SearchResult:
        inc = self.incumbent
        finished = not self.stopped
        return SearchResult(
            inc.best_set, inc.best, inc.quality, upper, finished, self.stats, self.stopped
        )


def best_first(
    table: EdgeTable,
    solve: Callable[[np.ndarray], tuple[np.ndarray, list]],
    time_limit: float | None = None,
    progress: Callable[[dict], None] | None = None,
    backend: str | None = None,
    known: float = 0.0,
    bands: bool | None = None,
    threads: int = 1,
) -> SearchResult:
    """The best edge set of ``table`` by best-first branch and bound (``BranchAndBound``).

    ``solve(sets (S, 4), cutoff) -> (quality (S,), results)`` evaluates edge sets (table
    indices), and may stop on a set proven unable to reach ``cutoff``; a result's ``gap``
    attribute, when present, is its proven distance to its optimum (or to the cutoff).
    ``known``: a quality some set is known to reach (the search starts with it as the
    incumbent; when no set beats it the result has no set and ``quality = known``): with the
    optimum given, the search is the proof alone (the benchmark times it so).
    ``bands``: start with the band search (``bands.BandSearch``; default: on parts of at most
    ``BAND_EDGES`` edges, ``True`` takes up to ``MAX_EDGES``); the branch and bound takes over
    from it when a band is too large.  The table's ``fixed`` rows (fixed contacts) are in
    every set: the branch and bound alone, from a root whose ranges hold them one each.
    ``threads``: the nodes of a round are split and bounded on this many threads (the
    compiled queue; the NumPy reference runs one), and queued in the order one thread
    queues them: every thread count takes the same steps to the same result.
    """
    search = BranchAndBound(table, solve, time_limit, progress, backend, known, bands, threads)
    return search.run()
