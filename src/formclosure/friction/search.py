"""The frictional search: best-first branch and bound over groups of edge sets (the set tree,
``groups``), edge sets and boxes of one set's placements, in one order of bounds.

Groups are bounded by range maxima of the rows' support table, sets by their own support
bound (``cones.set_bounds``), boxes by the ball of the hull of their wrenches' ends
(``cones.box_bound``).  The incumbent is the best box centre evaluated, a leading set climbed
to its structure's local maximum (``local``); boxes split deep enough try the structure
certificate (``certificate``), which closes optima on ridges of the hull that splitting alone
approaches slowly.  The proof is complete when no open node's bound exceeds the incumbent by
more than ``GAP``.
"""

from __future__ import annotations

import heapq
import itertools
import math
import time
from dataclasses import dataclass, field
from functools import cache

import numpy as np

from formclosure.base.errors import InvalidEdgeSet, InvalidEdgeTable, InvalidFriction, LimitExceeded
from formclosure.friction.certificate import structure_bounds_below
from formclosure.friction.cones import (
    CONTACTS,
    _triples,
    box_bound,
    edge_supports,
    quality,
    set_bounds,
)
from formclosure.friction.groups import LEAF_SETS, SetTree, z_order
from formclosure.friction.local import local_maximum
from formclosure.geometry.edge_table import MAX_TORQUE, EdgeTable
from formclosure.model.wrench import sphere_directions

GAP = 1e-9  # a node whose bound exceeds the incumbent by at most this is proven
BATCH = 64  # nodes split per vectorised step
GROUP_BATCH = 1024  # nodes of the set tree split per step (besides BATCH boxes and sets)
DIVES = 4  # at the start, walks down the set tree along the best child, their sets opened
CERTIFY_DEPTH = 3  # a node split this many times per contact tries the structure certificate
DEFAULT_TIME_LIMIT = 60.0  # seconds, when optimal_grasp is given none (ridges prove slowly)
MAX_OPEN = 2_000_000  # open nodes (about 0.5 GiB): beyond, the search stops with its gap
MAX_SETS = 2_000_000  # edge sets listed at once by ``edge_sets`` (about 0.2 GiB of boxes)
MAX_LISTED = 2_000_000  # sets the set tree lists (about 0.4 GiB): beyond, the search stops
SET_DIRECTIONS = 256  # lattice directions of the sets' support bound (``cones.set_bounds``)


@cache
def _set_directions() -> np.ndarray:
    """The sets' support directions (read-only: one array for every search)."""
    directions = sphere_directions(SET_DIRECTIONS)
    directions.flags.writeable = False
    return directions


def edge_sets(n: int, k: int, fixed: tuple[int, ...] = ()) -> np.ndarray:
    """``(S, k)``: every multiset of ``k`` table rows (two contacts may share an edge) holding
    every fixed row once."""
    free = [e for e in range(n) if e not in fixed]
    rest = k - len(fixed)
    if rest < 0:
        raise InvalidFriction(f"{len(fixed)} fixed contacts for a {k}-contact grasp")
    count = math.comb(len(free) + rest - 1, rest) if rest else 1
    if count > MAX_SETS:
        raise LimitExceeded(
            f"{count:,} sets of {k} contacts on {n} usable edges; the frictional search "
            f"takes at most {MAX_SETS:,} (give fewer contacts, allowed_edges, fixed contacts "
            "or a coarser outline)"
        )
    combos = list(itertools.combinations_with_replacement(free, rest))
    sets = np.array([tuple(fixed) + c for c in combos], dtype=np.int64).reshape(-1, k)
    return np.sort(sets, axis=1)


def table_columns(table: EdgeTable):
    """angles, distances, tau_min, tau_max of the table; friction needs the distances."""
    if table.distances is None:
        raise InvalidEdgeTable(
            "friction needs each edge's signed distance from the centre to its line (the "
            "table's distances column, which Polygon.edge_table fills): give "
            "EdgeTable(..., distances=...)"
        )
    return table.angles, table.distances, table.tau_min, table.tau_max


OPEN, GROUP = -2, -3  # queue entries that are a set not opened yet, or a node of the set tree


@dataclass
class FrictionSearch:
    """The best-first search's state: the queue of open nodes keyed by their bound (boxes of a
    set's placements, sets not opened yet, and groups of sets of the set tree), the incumbents
    and the statistics.  ``shared``: one incumbent for all sets (the object optimum);
    otherwise each set is proven on its own (edge optima of many sets at once).  Without
    ``sets`` the sets of ``k`` contacts come from the set tree (``groups.SetTree``) as the
    search reaches them; per-set arrays hold the sets listed so far."""

    table: EdgeTable
    mu: float
    sets: np.ndarray | None = None
    shared: bool = True
    gap: float = GAP
    k: int = 0
    fixed: tuple = ()
    queue: list = field(default_factory=list)  # boxes and groups of sets
    waiting: list = field(default_factory=list)  # sets listed, not opened yet
    bounded: int = 0
    nodes: int = 0
    certificates: int = 0  # structure certificates tried (on nodes split deep enough)
    certified: int = 0  # nodes it closed
    climbs: int = 0  # local maxima climbed (``_climb``)
    groups: int = 0  # nodes of the set tree split or listed
    unlisted: float = 0.0  # the largest bound of a group of sets dropped before listing
    incumbent: float = 0.0  # the best Q of any set so far
    weights: dict = field(default_factory=dict)  # per climbed set: its maximum's multipliers
    _count: itertools.count = field(default_factory=itertools.count)

    def __post_init__(self):
        self.angles, self.distances, self.t_lo, self.t_hi = table_columns(self.table)
        self.supports = edge_supports(
            self.angles,
            self.distances,
            self.t_lo,
            self.t_hi,
            self.mu,
            _set_directions(),
        )
        k = self.k if self.sets is None else self.sets.shape[1]
        self.size, self.capacity = 0, 0
        self.columns = {
            "listed": np.zeros((0, k), dtype=np.int64),
            **{name: np.zeros((0, k)) for name in ("lo", "hi", "a", "d", "best_torques")},
            **{name: np.zeros(0) for name in ("best_q", "pruned", "climbed", "bound")},
        }
        if self.sets is None:
            key = z_order(self.angles, self.t_lo, self.t_hi)  # (ranges close in both)
            self.tree = SetTree(self.supports, self.angles, k, self.fixed, key)
            a, b = self.tree.root()
            for _ in range(DIVES):  # an incumbent before the tree is split wide
                a, b = self._dive(a, b)
                if not len(a):
                    break
            self._push_groups(a, b, self.tree.bounds(a, b))
            return
        self.tree = None
        idx = self._register(np.asarray(self.sets, dtype=np.int64))
        if self.shared:  # sets are opened (their whole box bounded) best support bound first
            self.waiting = [
                (-float(b), next(self._count), int(s), None, None, OPEN, 0)
                for s, b in zip(idx.tolist(), self.bound[idx].tolist(), strict=True)
            ]
            heapq.heapify(self.waiting)
        else:  # (every set needs its own proof)
            self._add(idx, self.lo[idx], self.hi[idx])

    def __getattr__(self, name):
        columns = self.__dict__.get("columns")
        if columns is not None and name in columns:
            return columns[name][: self.size]
        raise AttributeError(name)

    def _register(self, sets: np.ndarray) -> np.ndarray:
        """List new sets: their per-set arrays, their support bounds; their indices."""
        n = self.size + len(sets)
        if n > self.capacity:
            self.capacity = max(n, 2 * self.capacity, 256)
            for name, old in self.columns.items():
                new = np.zeros((self.capacity, *old.shape[1:]), dtype=old.dtype)
                new[: self.size] = old[: self.size]
                self.columns[name] = new
        idx = np.arange(self.size, n)
        c = self.columns
        c["listed"][idx] = sets
        c["lo"][idx], c["hi"][idx] = self.t_lo[sets], self.t_hi[sets]
        c["a"][idx], c["d"][idx] = self.angles[sets], self.distances[sets]
        c["best_torques"][idx] = 0.5 * (c["lo"][idx] + c["hi"][idx])
        c["best_q"][idx], c["pruned"][idx], c["climbed"][idx] = 0.0, 0.0, -np.inf
        c["bound"][idx] = set_bounds(self.supports, sets)
        self.size = n
        return idx

    def _push_groups(self, a, b, bound) -> None:
        """Queue the set tree's nodes still above the level (``unlisted`` keeps the rest)."""
        keep = bound > self.level_all() + self.gap
        self.unlisted = max(self.unlisted, float(bound[~keep].max(initial=0.0)))
        for x, y, v in zip(a[keep], b[keep], bound[keep].tolist(), strict=True):
            heapq.heappush(self.queue, (-v, next(self._count), -1, x, y, GROUP, 0))

    def _dive(self, a, b) -> tuple[np.ndarray, np.ndarray]:
        """From the best of the nodes ``(a, b)`` down to a leaf along the best child, the
        others queued; the leaf's sets are listed and opened.  Returns the next best node
        (taken off the queue) to dive from, or none."""
        bound = self.tree.bounds(a, b)
        while len(a):
            best = int(np.argmax(bound))
            rest = np.arange(len(a)) != best
            self._push_groups(a[rest], b[rest], bound[rest])
            a, b, top = a[best : best + 1], b[best : best + 1], bound[best]
            if self.tree.sizes(a, b)[0] <= LEAF_SETS:
                self.groups += 1
                idx = self._register(self.tree.sets(a, b))
                self._add(idx, self.columns["lo"][idx], self.columns["hi"][idx])
                break
            if top <= self.level_all() + self.gap:
                self.unlisted = max(self.unlisted, float(top))
                break
            self.groups += 1
            a, b = self.tree.children(a, b)
            bound = self.tree.bounds(a, b)
        while self.queue and self.queue[0][5] == GROUP:
            node = heapq.heappop(self.queue)
            if -node[0] > self.level_all() + self.gap:
                return node[3][None], node[4][None]
            self._drop(node)
        return a[:0], b[:0]

    def _expand(self, groups) -> None:
        """Split the popped nodes of the set tree; list the sets of the small ones and queue
        them to be opened (their support bound first)."""
        a = np.array([g[0] for g in groups])
        b = np.array([g[1] for g in groups])
        self.groups += len(groups)
        leaf = self.tree.sizes(a, b) <= LEAF_SETS
        if (~leaf).any():
            ca, cb = self.tree.children(a[~leaf], b[~leaf])
            self._push_groups(ca, cb, self.tree.bounds(ca, cb))
        if leaf.any():
            idx = self._register(self.tree.sets(a[leaf], b[leaf]))
            bound = self.columns["bound"][idx]
            keep = bound > self.level_all() + self.gap
            self.columns["pruned"][idx[~keep]] = bound[~keep]
            for s, v in zip(idx[keep].tolist(), bound[keep].tolist(), strict=True):
                heapq.heappush(self.waiting, (-v, next(self._count), s, None, None, OPEN, 0))

    def level_all(self) -> float:
        """The shared incumbent: the best Q of any set."""
        return self.incumbent

    def level(self, sets) -> np.ndarray:
        """The incumbent a node of each set must beat."""
        if self.shared:
            return np.full(len(sets), self.level_all())
        return self.best_q[np.asarray(sets, dtype=np.int64)]

    def _add(self, sets, lo, hi, depth=None):
        """Bound the boxes, evaluate their centres (the incumbents), queue those still open."""
        c = self.columns
        a, d = c["a"][sets], c["d"][sets]
        bound, split = box_bound(a, d, lo, hi, self.mu)
        centre = 0.5 * (lo + hi)
        q = quality(a, d, centre, self.mu)
        self.bounded += len(sets)
        order = np.lexsort((-q, sets))  # per set its best new centre first
        ordered = sets[order]
        first = order[np.concatenate(([True], ordered[1:] != ordered[:-1]))]
        better = first[q[first] > c["best_q"][sets[first]]]
        c["best_q"][sets[better]] = q[better]
        c["best_torques"][sets[better]] = centre[better]
        if len(better):
            self.incumbent = max(self.incumbent, float(q[better].max()))
        self._climb(sets[better])
        keep = bound > self.level(sets) + self.gap
        depth = np.zeros(len(sets), dtype=np.int64) if depth is None else depth
        np.maximum.at(c["pruned"], sets[~keep], bound[~keep])
        for i in np.flatnonzero(keep & (split >= 0)).tolist():  # (a point's bound is its Q)
            entry = (
                -float(bound[i]),
                next(self._count),
                int(sets[i]),
                lo[i],
                hi[i],
                split[i],
                int(depth[i]),
            )
            heapq.heappush(self.queue, entry)

    def _climb(self, improved) -> None:
        """A set whose best centre improved on what its last climb reached, and that leads
        (``shared``; otherwise every such set), is climbed to its structure's local maximum
        (``local.local_maximum``): its incumbent then needs no splitting to converge."""
        c = self.columns
        if self.shared and len(improved):  # (only a set at the incumbent leads)
            improved = improved[c["best_q"][improved] >= self.incumbent][:1]
        for s in improved[c["best_q"][improved] > c["climbed"][improved] + self.gap].tolist():
            q, tau, y = local_maximum(
                c["a"][s], c["d"][s], c["lo"][s], c["hi"][s], self.mu, c["best_torques"][s], True
            )
            self.climbs += 1
            if q > c["best_q"][s]:
                c["best_q"][s], c["best_torques"][s] = q, tau
                self.incumbent = max(self.incumbent, q)
                self.weights[s] = y  # (the certificate's first try on this set's boxes)
            c["climbed"][s] = c["best_q"][s]

    def _certified(self, nodes) -> np.ndarray:
        """Per node, its box proven below the level by its facet structure (then dropped)."""
        c = self.columns
        sets = np.array([p[2] for p in nodes], dtype=np.int64)
        lo, hi = np.array([p[3] for p in nodes]), np.array([p[4] for p in nodes])
        level = self.level(sets) + self.gap
        anchor = c["best_torques"][sets]  # (the box's point nearest each set's best placement)
        none = np.zeros(len(_triples(2 * c["a"].shape[1])))
        weights = np.array([self.weights.get(s, none) for s in sets.tolist()])
        done = structure_bounds_below(
            c["a"][sets], c["d"][sets], lo, hi, self.mu, level, anchor, weights
        )
        np.maximum.at(c["pruned"], sets[done], level[done])
        self.certificates += len(nodes)
        self.certified += int(done.sum())
        return done

    def _drop(self, node) -> None:
        """A node below the level: its bound stays in the proof's record."""
        if node[2] < 0:
            self.unlisted = max(self.unlisted, -node[0])
        else:
            self.columns["pruned"][node[2]] = max(self.columns["pruned"][node[2]], -node[0])

    def upper_bound(self) -> np.ndarray:
        """Per listed set: no placement has Q above this (the largest bound open or dropped);
        ``unlisted`` then holds the bound of the sets not listed."""
        out = np.maximum(self.best_q, self.pruned)
        for node in self.queue + self.waiting:
            if node[2] < 0:
                self.unlisted = max(self.unlisted, -node[0])
            else:
                out[node[2]] = max(out[node[2]], -node[0])
        return out

    def _pop(self, heap: list, count: int, groups: int = 0) -> list:
        """The best entries of ``heap`` above the level: up to ``count`` sets or boxes and
        ``groups`` groups; those below it are dropped (all of them when ``shared``)."""
        out, n_groups = [], 0
        while heap and len(out) - n_groups < count and n_groups < max(groups, 1):
            node = heapq.heappop(heap)
            if -node[0] <= self.level([max(node[2], 0)])[0] + self.gap:
                self._drop(node)
                if self.shared:  # (every entry left is below it too)
                    for other in heap:
                        self._drop(other)
                    heap.clear()
                continue
            out.append(node)
            n_groups += node[5] == GROUP
        return out

    def step(self) -> bool:
        """Take up to ``BATCH`` of the best open nodes: split groups of sets, open sets, split
        boxes at the middle of the chosen interval and bound the halves (boxes split deep
        enough first try the structure certificate); False when the proof is complete."""
        opening = [node[2] for node in self._pop(self.waiting, BATCH)]
        popped, groups = [], []
        for node in self._pop(self.queue, BATCH, GROUP_BATCH):
            if node[5] == GROUP:
                groups.append((node[3], node[4]))
            else:
                popped.append(node)
        if not (popped or opening or groups):
            return False
        if groups:
            self._expand(groups)
        if opening:
            idx = np.array(opening, dtype=np.int64)
            self._add(idx, self.columns["lo"][idx], self.columns["hi"][idx])
        deep = [i for i, p in enumerate(popped) if p[6] >= CERTIFY_DEPTH * len(p[3])]
        if deep:
            done = set(np.array(deep)[self._certified([popped[i] for i in deep])].tolist())
            popped = [p for i, p in enumerate(popped) if i not in done]
        if not popped:
            return True
        self.nodes += len(popped)
        sets = np.array([p[2] for p in popped] * 2)
        lo = np.array([p[3] for p in popped] * 2)
        hi = np.array([p[4] for p in popped] * 2)
        split = np.array([p[5] for p in popped])
        half = len(popped)
        rows = np.arange(half)
        middle = 0.5 * (lo[rows, split] + hi[rows, split])
        hi[rows, split] = middle  # the lower halves, then the upper halves
        lo[half + rows, split] = middle
        depth = np.array([p[6] + 1 for p in popped] * 2)
        self._add(sets, lo, hi, depth)
        return True


@dataclass(frozen=True)
class FrictionOutcome:
    """What the search proved: per set its best Q, torques and bound; ``best`` the winner."""

    quality: np.ndarray  # (S,)
    torques: np.ndarray  # (S, k)
    upper_bound: np.ndarray  # (S,)
    finished: bool
    stopped: str
    stats: dict
    sets: np.ndarray | None = None  # (S, k): the sets (the listed ones, from the set tree)
    unlisted: float = 0.0  # no set the tree never listed has Q above this

    @property
    def upper_bound_global(self) -> float:
        return max(float(self.upper_bound.max(initial=0.0)), self.unlisted)

    @property
    def best(self) -> int:
        return int(np.argmax(self.quality)) if len(self.quality) else -1


def best_first(
    table: EdgeTable,
    mu: float,
    sets: np.ndarray | None,
    time_limit: float | None = None,
    progress=None,
    gap: float = GAP,
    shared: bool = True,
    k: int = 0,
    fixed: tuple = (),
) -> FrictionOutcome:
    """The certified frictional optimum over ``sets (S, k)`` of table rows (``shared``), or
    every set's own optimum; ``sets=None``: over every set of ``k`` contacts holding the
    ``fixed`` rows, from the set tree (``groups.SetTree``)."""
    t0 = time.perf_counter()
    check_reach(table, mu)
    if sets is not None:
        sets = np.asarray(sets, dtype=np.int64)
    elif not shared:
        raise ValueError("the set tree serves the shared search only")
    finished, stopped = True, ""
    state = None
    try:
        state = FrictionSearch(table, mu, sets, shared, gap, k, tuple(fixed))
        while state.step():
            if progress is not None:
                q = state.level_all()
                top = max([-h[0][0] for h in (state.queue, state.waiting) if h], default=q)
                progress({"quality": q, "solved": state.bounded, "upper_bound": max(top, q)})
            if time_limit is not None and time.perf_counter() - t0 > time_limit:
                finished, stopped = False, "time limit"
                break
            if len(state.queue) > MAX_OPEN:
                finished, stopped = False, f"node limit ({MAX_OPEN:,} open boxes)"
                break
            if state.size > MAX_LISTED:
                finished, stopped = False, f"set limit ({MAX_LISTED:,} edge sets listed)"
                break
    except KeyboardInterrupt:  # an interrupt ends the search like a time limit
        finished, stopped = False, "interrupted"
    if state is None:  # interrupted before the first bounds: nothing is proven
        shape = sets.shape if sets is not None else (0, k)
        return FrictionOutcome(
            np.zeros(shape[0]),
            np.zeros(shape),
            np.full(shape[0], np.inf),
            False,
            stopped,
            {"edge_sets": shape[0], "bounded": 0, "nodes": 0},
            sets if sets is not None else np.zeros(shape, dtype=np.int64),
            np.inf if sets is None else 0.0,
        )
    stats = {
        "edge_sets": len(sets) if sets is not None else state.tree.count(),
        "bounded": state.bounded,
        "nodes": state.nodes,
        "certificates": state.certificates,
        "certified": state.certified,
        "climbs": state.climbs,
    }
    if sets is None:
        stats["listed_sets"], stats["set_groups"] = state.size, state.groups
    upper = state.upper_bound()
    return FrictionOutcome(
        state.best_q.copy(),
        state.best_torques.copy(),
        upper,
        finished,
        stopped,
        stats,
        state.listed.copy(),
        state.unlisted,
    )


def check_reach(table: EdgeTable, mu: float) -> None:
    """Torques ``tau ∓ mu delta`` this large would overflow the squares of the facet normals."""
    reach = mu * float(np.abs(table_columns(table)[1]).max(initial=0.0))
    if not reach <= MAX_TORQUE:
        raise InvalidFriction(
            f"friction {mu:g} makes the tangential torques reach {reach:.3g} (at most "
            f"{MAX_TORQUE:g} can be solved in floating point): use a smaller coefficient"
        )


def edge_sets_of(table: EdgeTable, edges) -> np.ndarray:
    """``(1, k)``: the rows of the given contact edges (labels or indices, repeats allowed)."""
    if isinstance(edges, str) or len(edges) not in CONTACTS:
        raise InvalidEdgeSet(f"give two, three or four contact edges, got {edges!r}")
    return np.array([[table.index(e) for e in edges]], dtype=np.int64)
