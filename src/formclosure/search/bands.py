"""The band search, for parts of few edges: every set that can beat a level, listed at once.

A set's support in grid direction ``u_k`` is the largest of its edges' supports there, so its
Q is at most ``level`` unless its edges' bit sets of covered directions (``GroupBound``'s cover
masks) together cover the whole grid (the cover test of ``bounds``).  ``covering_sets`` lists
the sets that do (the *band* at ``level``) by a depth-first search that picks an edge for the
rarest uncovered direction (the edges tried before it at that node are excluded below it, so
each set is found once): on a random 32-edge part 126 of its 50,840 sets at the optimum's Q,
in about 250 nodes (on the grid of ``branch_and_bound.BAND_DIRECTIONS``).  Their bounds
(r(H), the level test) leave a handful above the level.

``BandSearch.run`` lists bands from the hull of all segments down, ``BAND_STEP`` apart, until
one has a set bounded above its level (the compiled kernels list these in one call), and
solves those sets in order of bound (``SOLVE_SETS`` per call, the level test at the risen
incumbent in between).  Once the incumbent reaches the band's level the search is proven:
every set outside the band is at most the level.  Otherwise the next band is at the incumbent
(``BAND_STEP`` lower while there is none), which closes the proof.  With an incumbent given,
its band is the proof alone.  A band of more than ``BAND_SETS`` sets hands the search over to
the branch and bound (``search.best_first``), with the incumbent found so far.
"""

from __future__ import annotations

from collections.abc import Callable
from itertools import combinations

import numpy as np

MAX_EDGES = 64  # the compiled listing keeps a node's edges in one 64-bit word
BAND_EDGES = 64  # parts with at most this many edges start with the band search (<= MAX_EDGES)
BAND_STEP = 0.8  # each band is this fraction of the one above while none has a set above it
BAND_SETS = 1 << 13  # a band of more sets than this goes to the branch and bound
SOLVE_SETS = 8  # sets per solver call, highest bounds first
BAND_FLOOR = 1e-6  # ... and so does a band below this fraction of the first level
BUFFER_SETS = 256  # the compiled listing's first buffers (a larger band: listed again)


def covering_sets(masks: list[int], full: int, limit: int = BAND_SETS) -> tuple[np.ndarray, int]:
    """The candidate sets (sorted rows: four edges, or three with one doubled) whose edges'
    ``masks`` (bit k: the edge's support in grid direction k exceeds the level) together
    cover ``full``, and the number of nodes the depth-first search visited; the search stops
    once it has more than ``limit`` sets (the rows found by then are returned).

    Each node takes the uncovered direction with fewest covering edges (over all edges, ties
    by index) and branches on its covering edges in order, excluding the ones tried before
    from the branch (a node with three edges keeps the candidates that finish the cover); a
    node whose edges cover everything yields them with every completion from the edges it
    may still use (``_completions``).
    """
    n, k_dir = len(masks), full.bit_length()
    count = [sum(m >> k & 1 for m in masks) for k in range(k_dir)]
    order = sorted(range(k_dir), key=lambda k: count[k])
    rows: list[tuple[int, ...]] = []
    nodes = 0

    def visit(picks: list[int], covered: int, excluded: set[int]) -> None:
        nonlocal nodes
        if len(rows) > limit:
            return
        nodes += 1
        if covered == full:
            allowed = [e for e in range(n) if e not in excluded and e not in picks]
            rows.extend(_completions(picks, allowed))
            return
        k = next(k for k in order if not covered >> k & 1)
        cands = [e for e in range(n) if masks[e] >> k & 1 and e not in excluded | set(picks)]
        if len(picks) == 3:  # the last pick: the candidates that finish the cover
            rows.extend(tuple(sorted([*picks, e])) for e in cands if covered | masks[e] == full)
            return
        for j, e in enumerate(cands):
            visit([*picks, e], covered | masks[e], excluded | set(cands[:j]))

    visit([], 0, set())
    return np.array(rows, dtype=np.int64).reshape(-1, 4), nodes


def _completions(picks: list[int], allowed: list[int]):
    """The sets holding ``picks``: with four distinct edges, then with three, each doubled in
    turn (sorted rows, in the compiled kernel's order)."""
    for more in combinations(allowed, 4 - len(picks)):
        yield tuple(sorted([*picks, *more]))
    if len(picks) <= 3:
        for more in combinations(allowed, 3 - len(picks)):
            edges = [*picks, *more]
            for m in range(3):
                yield tuple(sorted([*edges, edges[m]]))


class BandSearch:
    """The band search on ``bounds`` (``search._Bounds``), solving through ``evaluate(sets,
    bounds)`` (the caller's, which keeps the incumbent, read back with ``incumbent()``).

    With the incumbent, ``upper`` bounds every set not solved yet at every moment (an interrupt
    keeps the proof); ``report()`` is called after each solver call; ``bounded``, ``nodes``
    and ``bands`` count what it did.
    """

    def __init__(
        self,
        bounds,
        evaluate: Callable,
        incumbent: Callable[[], float],
        tol: float,
        report: Callable[[], None] | None = None,
    ) -> None:
        self.bounds, self.evaluate, self.incumbent, self.tol = bounds, evaluate, incumbent, tol
        self.report = report
        support = bounds.groups.table[0]
        self.support = support
        self.upper = float(support.max(axis=0).min()) if len(support) else 0.0
        self.bounded = self.nodes = self.bands = 0
        self.solved: set[tuple[int, ...]] = set()
        self.floor = BAND_FLOOR * self.upper  # a band below this level hands over
        self._counters = np.zeros(6, dtype=np.int64)
        self._out, self._ub = np.empty((BUFFER_SETS, 4), dtype=np.int64), np.empty(BUFFER_SETS)
        self._blocks = None  # the compiled listing's block_maxima, made at the first band

    def band(self, level: float, descend: bool) -> tuple[np.ndarray, np.ndarray, float] | None:
        """The band's sets bounded above ``level``, with their bounds (highest first, ties in
        listing order) and its level, or None when it holds more than ``BAND_SETS`` sets or
        the level falls below the floor.  ``descend``: while a band has no set above its
        level, the next one ``BAND_STEP`` lower (one compiled call lists them all)."""
        step = BAND_STEP if descend else 1.0
        if self.bounds.compiled:
            descent = self.bounds.kernels.band_descent
            if self._blocks is None:
                self._blocks = self.bounds.kernels.block_maxima(self.support)
            c = self._counters
            while True:
                level = descent(
                    self.support,
                    self._blocks,
                    self.bounds.angles,
                    self.bounds.groups.points,
                    level,
                    step,
                    self.floor,
                    BAND_SETS,
                    self._out,
                    self._ub,
                    c,
                )
                self.bands += int(c[3])
                self.nodes += int(c[1])
                self.bounded += int(c[4])
                if c[5] != 3:
                    break
                total = int(c[0])  # a band larger than the buffers: again, with room for it
                self._out, self._ub = np.empty((total, 4), dtype=np.int64), np.empty(total)
            if c[5] in (1, 2):
                return None
            kept = int(c[2])
            sets, ub = self._out[:kept], self._ub[:kept]
        else:
            while True:
                if not level >= self.floor:
                    return None
                found = self._band_numpy(level)
                if found is None:
                    return None
                sets, ub = found
                if len(sets) or not descend:
                    break
                level *= step
        if len(ub) < 2:
            return sets.copy(), ub.copy(), level
        rank = np.argsort(-ub, kind="stable")
        return sets[rank], ub[rank], level

    def _band_numpy(self, level: float) -> tuple[np.ndarray, np.ndarray] | None:
        """One band by the reference (``covering_sets``, ``bounds.sets``), counted."""
        self.bands += 1
        groups = self.bounds.groups
        full = (1 << groups.directions.shape[0]) - 1
        sets, nodes = covering_sets(groups.cover_masks(level), full)
        self.nodes += nodes
        if len(sets) > BAND_SETS:
            return None
        self.bounded += len(sets)
        ub = self.bounds.sets(sets, level) if len(sets) else np.empty(0)
        return sets[ub > level], ub[ub > level]

    def solve(self, sets: np.ndarray, ub: np.ndarray, level: float) -> None:
        """Solve the band's sets not solved before, ``SOLVE_SETS`` at a time; those whose
        bound the risen incumbent (or its level test) reaches are dropped."""
        new = [k for k, s in enumerate(map(tuple, sets.tolist())) if s not in self.solved]
        sets, ub = sets[new], ub[new]
        while len(sets):
            prune = self.incumbent() + self.tol
            keep = ub > prune
            if prune > self.tol and keep.any():
                keep[keep] = ~self.bounds.below(sets[keep], prune)
            sets, ub = sets[keep], ub[keep]
            if not len(sets):
                break
            self.upper = max(level, float(ub[0]))
            self.evaluate(sets[:SOLVE_SETS], ub[:SOLVE_SETS])
            self.solved.update(map(tuple, sets[:SOLVE_SETS].tolist()))
            if self.report is not None:
                self.report()
            sets, ub = sets[SOLVE_SETS:], ub[SOLVE_SETS:]
        self.upper = level

    def run(self, expired: Callable[[], bool]) -> str:
        """``"proved"`` (no set is above the incumbent), ``"handed over"`` (a band too large)
        or ``"time limit"``.  With an incumbent already, its band is the only one."""
        level = self.incumbent()
        if not level > 0.0:
            level = BAND_STEP * self.upper
        while True:
            if expired():
                return "time limit"
            if not level > 0.0:  # (no band above nil: every torque range nil, say)
                return "handed over"
            found = self.band(level, descend=not self.incumbent() > 0.0)
            if found is None:
                return "handed over"
            sets, ub, level = found
            self.solve(sets, ub, level)
            incumbent = self.incumbent()
            if level <= incumbent + self.tol:
                return "proved"
            level = incumbent if incumbent > 0.0 else BAND_STEP * level
