"""The frictional search: best-first branch and bound over (edge set, box of placements).

Nodes are keyed by the box bound (``cones.box_bound``); the incumbent is the best box centre
evaluated; boxes split deep enough try the structure certificate (``certificate``), which
closes optima on ridges of the hull that splitting alone approaches slowly.  The proof is
complete when no open node's bound exceeds the incumbent by more than ``GAP``.
"""

from __future__ import annotations

import heapq
import itertools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from formclosure.base.errors import InvalidEdgeSet, InvalidEdgeTable, InvalidFriction, LimitExceeded
from formclosure.friction.certificate import structure_bounds_below
from formclosure.friction.cones import CONTACTS, box_bound, edge_supports, quality, set_bounds
from formclosure.friction.local import local_maximum
from formclosure.geometry.edge_table import MAX_TORQUE, EdgeTable
from formclosure.model.wrench import sphere_directions

GAP = 1e-9  # a node whose bound exceeds the incumbent by at most this is proven
BATCH = 64  # nodes split per vectorised step
CERTIFY_DEPTH = 3  # a node split this many times per contact tries the structure certificate
DEFAULT_TIME_LIMIT = 60.0  # seconds, when optimal_grasp is given none (ridges prove slowly)
MAX_OPEN = 2_000_000  # open nodes (about 0.5 GiB): beyond, the search stops with its gap
MAX_SETS = 2_000_000  # edge sets bounded at the start (about 0.2 GiB of boxes)
SET_DIRECTIONS = 256  # lattice directions of the sets' support bound (``cones.set_bounds``)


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


@dataclass
class FrictionSearch:
    """The best-first search's state: the queue of open nodes (set, box) keyed by their bound,
    the incumbents and the statistics.  ``shared``: one incumbent for all sets (the object
    optimum); otherwise each set is proven on its own (edge optima of many sets at once)."""

    table: EdgeTable
    mu: float
    sets: np.ndarray
    shared: bool = True
    gap: float = GAP
    queue: list = field(default_factory=list)
    bounded: int = 0
    nodes: int = 0
    certificates: int = 0  # structure certificates tried (on nodes split deep enough)
    certified: int = 0  # nodes it closed
    climbs: int = 0  # local maxima climbed (``_climb``)
    _count: itertools.count = field(default_factory=itertools.count)

    def __post_init__(self):
        self.angles, self.distances, lo, hi = table_columns(self.table)
        self.lo, self.hi = lo[self.sets], hi[self.sets]
        self.a, self.d = self.angles[self.sets], self.distances[self.sets]
        n = len(self.sets)
        self.best_q = np.zeros(n)  # per set: the best centre's Q
        self.best_torques = 0.5 * (self.lo + self.hi)
        self.pruned = np.zeros(n)  # per set: the largest bound of a node dropped
        self._climbed = np.full(n, -np.inf)  # per set: the Q its last climb reached
        # every set's support bound over all its placements: in the shared search the sets
        # are opened (their whole box bounded) best bound first, and those the incumbent
        # passes never are
        supports = edge_supports(
            self.angles, self.distances, lo, hi, self.mu, sphere_directions(SET_DIRECTIONS)
        )
        self.set_bound = set_bounds(supports, self.sets)
        self.order = np.argsort(-self.set_bound, kind="stable")
        self.opened = 0  # sets opened: ``order[:opened]``
        if not self.shared:  # (every set needs its own proof)
            self._open(n)

    def _open(self, count: int) -> None:
        """Open the next ``count`` sets: bound their whole boxes and queue them."""
        sets = self.order[self.opened : self.opened + count]
        self.opened += len(sets)
        if len(sets):
            self._add(sets, self.lo[sets], self.hi[sets])

    def _open_sets(self) -> None:
        """Open the sets whose support bound beats the queue's best node (up to ``BATCH``);
        drop the rest once the incumbent passes their bound."""
        left = self.order[self.opened :]
        if not len(left):
            return
        bound = self.set_bound[left]
        level = float(self.level(left[:1])[0]) + self.gap
        alive = int(np.searchsorted(-bound, -level, side="left"))  # bound > level
        if alive == 0:
            np.maximum.at(self.pruned, left, bound)
            self.opened = len(self.order)
            return
        top = -self.queue[0][0] if self.queue else -np.inf
        beat = int(np.searchsorted(-bound[:alive], -top, side="right"))  # bound >= top
        self._open(min(max(beat, 1 if not self.queue else 0), BATCH))

    def level(self, sets) -> np.ndarray:
        """The incumbent a node of each set must beat."""
        return (
            np.full(len(sets), self.best_q.max(initial=0.0)) if self.shared else self.best_q[sets]
        )

    def _add(self, sets, lo, hi, depth=None):
        """Bound the boxes, evaluate their centres (the incumbents), queue those still open."""
        a, d = self.a[sets], self.d[sets]
        bound, split = box_bound(a, d, lo, hi, self.mu)
        centre = 0.5 * (lo + hi)
        q = quality(a, d, centre, self.mu)
        self.bounded += len(sets)
        order = np.lexsort((-q, sets))  # per set its best new centre first
        first = order[np.r_[True, sets[order][1:] != sets[order][:-1]]] if len(sets) else order
        better = first[q[first] > self.best_q[sets[first]]]
        self.best_q[sets[better]] = q[better]
        self.best_torques[sets[better]] = centre[better]
        self._climb(sets[better])
        keep = bound > self.level(sets) + self.gap
        depth = np.zeros(len(sets), dtype=np.int64) if depth is None else depth
        np.maximum.at(self.pruned, sets[~keep], bound[~keep])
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
        if self.shared and len(improved):
            lead = int(self.best_q.argmax())
            improved = np.array([lead]) if lead in set(improved.tolist()) else improved[:0]
        for s in improved[self.best_q[improved] > self._climbed[improved] + self.gap].tolist():
            q, tau = local_maximum(
                self.a[s], self.d[s], self.lo[s], self.hi[s], self.mu, self.best_torques[s]
            )
            self.climbs += 1
            if q > self.best_q[s]:
                self.best_q[s], self.best_torques[s] = q, tau
            self._climbed[s] = self.best_q[s]

    def _certified(self, nodes) -> np.ndarray:
        """Per node, its box proven below the level by its facet structure (then dropped)."""
        sets = np.array([p[2] for p in nodes], dtype=np.int64)
        lo, hi = np.array([p[3] for p in nodes]), np.array([p[4] for p in nodes])
        level = self.level(sets) + self.gap
        anchor = self.best_torques[sets]  # (the box's point nearest each set's best placement)
        done = structure_bounds_below(self.a[sets], self.d[sets], lo, hi, self.mu, level, anchor)
        np.maximum.at(self.pruned, sets[done], level[done])
        self.certificates += len(nodes)
        self.certified += int(done.sum())
        return done

    def upper_bound(self) -> np.ndarray:
        """Per set: no placement has Q above this (the largest bound open or dropped, and the
        support bound of a set never opened)."""
        out = np.maximum(self.best_q, self.pruned)
        left = self.order[self.opened :]
        out[left] = np.maximum(out[left], self.set_bound[left])
        for bound, _, s, *_ in self.queue:
            out[s] = max(out[s], -bound)
        return out

    def step(self) -> bool:
        """Split up to ``BATCH`` of the best open nodes at the middle of the chosen interval and
        bound the halves; False when the proof is complete."""
        self._open_sets()
        popped = []
        while self.queue and len(popped) < BATCH:
            node = heapq.heappop(self.queue)
            if -node[0] <= self.level([node[2]])[0] + self.gap:
                self.pruned[node[2]] = max(self.pruned[node[2]], -node[0])
                if self.shared:  # (every node left is below it too)
                    for other in self.queue:
                        self.pruned[other[2]] = max(self.pruned[other[2]], -other[0])
                    self.queue.clear()
                continue
            popped.append(node)
        if not popped:
            return self.opened < len(self.order)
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

    @property
    def best(self) -> int:
        return int(np.argmax(self.quality)) if len(self.quality) else -1


def best_first(
    table: EdgeTable,
    mu: float,
    sets: np.ndarray,
    time_limit: float | None = None,
    progress=None,
    gap: float = GAP,
    shared: bool = True,
) -> FrictionOutcome:
    """The certified frictional optimum over ``sets (S, k)`` of table rows (``shared``), or
    every set's own optimum."""
    t0 = time.perf_counter()
    check_reach(table, mu)
    sets = np.asarray(sets, dtype=np.int64)
    finished, stopped = True, ""
    state = None
    try:
        state = FrictionSearch(table, mu, sets, shared, gap)
        while state.step():
            if progress is not None:
                top = -state.queue[0][0] if state.queue else float(state.best_q.max())
                q = float(state.best_q.max())
                progress({"quality": q, "solved": state.bounded, "upper_bound": max(top, q)})
            if time_limit is not None and time.perf_counter() - t0 > time_limit:
                finished, stopped = False, "time limit"
                break
            if len(state.queue) > MAX_OPEN:
                finished, stopped = False, f"node limit ({MAX_OPEN} open boxes)"
                break
    except KeyboardInterrupt:  # an interrupt ends the search like a time limit
        finished, stopped = False, "interrupted"
    if state is None:  # interrupted before the first bounds: nothing is proven
        n = len(sets)
        return FrictionOutcome(
            np.zeros(n),
            np.zeros(sets.shape),
            np.full(n, np.inf),
            False,
            stopped,
            {"edge_sets": n, "bounded": 0, "nodes": 0},
        )
    stats = {
        "edge_sets": len(sets),
        "bounded": state.bounded,
        "nodes": state.nodes,
        "certificates": state.certificates,
        "certified": state.certified,
        "climbs": state.climbs,
    }
    return FrictionOutcome(
        state.best_q, state.best_torques, state.upper_bound(), finished, stopped, stats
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
