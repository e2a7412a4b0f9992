"""Upper bounds on Q for edge sets and for whole families of them (MATH.md, "Beyond the paper").

Contact ``m`` can only produce wrenches on the segment ``S_m = {(cos a_m, sin a_m, t) : t in
[tau_min_m, tau_max_m]}``, so every tetrahedron P_w(tau) lies in ``H = conv(S_1 .. S_4)`` and
Q is at most the radius ``r(H)`` of the largest origin-centred ball in H.  With the support
function ``h(u) = max over H of u . w``, ``r(H) = min over unit u of h(u)`` and any direction
gives a bound: ``(0, 0, +-1)`` the torque-axis bound, horizontal ones Q_f (eq. 6).

- :func:`hull_bound` computes r(H) of single edge sets exactly.  H is a prism over P_f: its
  vertical facets are at distance Q_f, its top is the upper hull of the four points at
  ``tau_max`` (two triangles, or one plane) and its bottom the lower hull of those at
  ``tau_min``; each triangle's plane is a face of P_w with all torques at one extreme, so the
  generated face kernel gives it.
- :class:`GroupBound` bounds every set drawn from four groups of edges at once: the hull of all
  their segments contains every P_w of every such set, and its support function in a fixed set
  of directions is a maximum over the groups' edges (range maxima, O(1) per group).  For
  groups of few edges the best grid direction is then refined by a pattern search on the
  sphere (any direction gives a valid bound; the refined one is within a few per cent of the
  hull's exact radius, the grid's within about 20 %).
- :meth:`GroupBound.excluded` is the cover test, tighter than any single direction: a set takes
  one edge from each group, so its support in direction ``u_k`` is the largest of its four
  edges' supports there, and its Q is at most ``level`` when one of the grid directions has
  all four at most ``level``.  Every set of the node is below ``level`` unless one edge per
  group covers the whole grid (each direction has an edge whose support exceeds ``level``);
  the test decides that exactly, over the edges' bit sets of covered directions.  The hull
  of a node's segments is a few tens of per cent wider than the hull of any of its sets (the
  sets' hulls are thin in different directions), which no single direction can see.
"""

from __future__ import annotations

import numpy as np

from formclosure.generated.numpy import faces as faces_kernels
from formclosure.model.force_space import upper_bounds
from formclosure.model.wrench import FACES
from formclosure.search.constants import (
    COVER_EDGES,
    COVER_STEPS,
    NEIGHBOURS,
    REFINE_EDGES,
    REFINE_REPEATS,
    REFINE_STEPS,
    SIDE_TOL,
)


def torque_axis_bound(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``min(max_m tau_max_m, -min_m tau_min_m)``: (0, 0, +-Q) must lie in P_w."""
    return np.minimum(hi.max(axis=-1), -lo.min(axis=-1))


def _hull_side(angles: np.ndarray, torques: np.ndarray, upper: bool) -> np.ndarray:
    """Least distance from the origin to the upper (lower) hull facets of four points."""
    plane = faces_kernels.face_plane(angles[..., FACES], torques[..., FACES])  # (S, 4, 4)
    det, normal = plane[..., 0], plane[..., 1:]
    points = np.stack([np.cos(angles), np.sin(angles), torques], axis=-1)  # (S, 4, 3)
    other = np.einsum("sfc,sfc->sf", normal, points)  # the left-out point l = face index
    side = other - det  # > 0: the fourth point is on the normal's side of the plane
    up = np.sign(normal[..., 2])
    size = np.abs(normal).sum(axis=-1) * (1.0 + np.abs(points).max(axis=(-2, -1)))[..., None]
    vertical = np.abs(normal[..., 2]) <= SIDE_TOL * size
    if upper:  # facet of the upper hull: the fourth point is not above it
        facet = ~vertical & (up * side <= SIDE_TOL * size)
        dist = up * det
    else:
        facet = ~vertical & (up * side >= -SIDE_TOL * size)
        dist = -up * det
    norm = np.linalg.norm(normal, axis=-1)
    dist = np.where(facet, dist / np.where(norm > 0, norm, 1.0), np.inf)
    return dist.min(axis=-1)


def hull_bound(angles: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """r(H) for ``(S, 4)`` edge sets: exact, at most Q_f and the torque-axis bound.

    0 where the origin is not strictly inside H (no closure on these edges).
    """
    angles = np.asarray(angles, dtype=float)
    _, q_f = upper_bounds(angles)
    top = _hull_side(angles, np.asarray(hi, dtype=float), upper=True)
    bottom = _hull_side(angles, np.asarray(lo, dtype=float), upper=False)
    return np.maximum(np.minimum(q_f, np.minimum(top, bottom)), 0.0)


class GroupBound:
    """Bounds for groups of edges given as index ranges of ``order`` (edges sorted by angle).

    ``support[e, k]`` is the support of edge e's wrench segment in direction ``u_k``; a sparse
    table of range maxima answers "max over the edges of a range" in two look-ups.
    """

    def __init__(
        self, angles, lo, hi, directions: np.ndarray, compiled: bool = False, ranges: bool = True
    ) -> None:
        u = directions
        n = len(angles)
        # level l holds maxima over 2**l edges (``ranges=False``: the edges' own, level 0)
        levels = max(n, 1).bit_length() if ranges else 1
        # (L, E, K): level l is valid for the first ``lengths[l]`` starts (the rest is padding)
        # (level 0 is filled whole: zeros only for the padding of the levels above it)
        table = (np.zeros if levels > 1 else np.empty)((levels, n, u.shape[0]))
        cos_a, sin_a = np.cos(angles), np.sin(angles)
        if compiled:  # the same values, in one pass (bounds_compiled.support_table)
            from formclosure.search.kernels._bounds import support_table

            support_table(cos_a, sin_a, lo, hi, u, table)
        else:
            planar = np.multiply(cos_a[:, None], u[None, :, 0], out=table[0])
            planar += sin_a[:, None] * u[None, :, 1]
            planar += np.maximum(hi[:, None] * u[None, :, 2], lo[:, None] * u[None, :, 2])
            width = 1
            for level in range(1, levels):
                valid = n - width + 1  # starts of level - 1
                np.maximum(
                    table[level - 1, : valid - width],
                    table[level - 1, width:valid],
                    out=table[level, : valid - width],
                )
                width *= 2
        self.table = table
        self.lengths = np.array([n - (1 << level) + 1 for level in range(levels)], dtype=np.int64)
        self.directions = directions
        points = np.empty((n, 2, 3))  # (E, 2, 3): both ends of each wrench segment
        points[:, :, 0], points[:, :, 1] = cos_a[:, None], sin_a[:, None]
        points[:, 0, 2], points[:, 1, 2] = lo, hi
        self.points = points
        self._masks: list[int] = []  # ``cover_masks`` at ``_mask_level``
        self._mask_level: float | None = None

    def range_max(self, start: np.ndarray, stop: np.ndarray) -> np.ndarray:
        """``(N, K)``: max support over the edges ``start .. stop - 1`` of each range."""
        length = stop - start
        level = np.floor(np.log2(np.maximum(length, 1))).astype(int)
        out = np.empty((start.size, self.directions.shape[0]))
        for lv in np.unique(level):
            sel = np.flatnonzero(level == lv)
            t = self.table[lv]
            out[sel] = np.maximum(t[start[sel]], t[stop[sel] - (1 << lv)])
        return out

    def bound(
        self, ranges: np.ndarray, prune: float = -np.inf, parent: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Bounds for nodes ``ranges (N, 4, 2)`` (start, stop per slot) and their directions.

        ``parent (N, 3)``: the direction of each node's parent bound, tried first on nodes of
        few edges; a node whose bound is already at most ``prune`` there (or on the grid) is
        not refined further.
        """
        n = ranges.shape[0]
        starts, stops = ranges[..., 0].reshape(-1), ranges[..., 1].reshape(-1)
        support = self.range_max(starts, stops).reshape(n, 4, -1).max(axis=1)  # (N, K)
        best = np.argmin(support, axis=1)
        value = support[np.arange(n), best]
        direction = self.directions[best]
        sizes = distinct_sizes(ranges)
        small = np.flatnonzero(sizes <= REFINE_EDGES)
        if small.size and parent is not None:
            h0 = self.support(ranges[small], parent[small])
            use = h0 < value[small]
            value[small] = np.where(use, h0, value[small])
            direction[small] = np.where(use[:, None], parent[small], direction[small])
        small = small[value[small] > prune]
        if small.size:
            refined, u = self.refine(ranges[small], direction[small], value[small], prune)
            better = refined < value[small]
            value[small] = np.where(better, refined, value[small])
            direction[small] = np.where(better[:, None], u, direction[small])
        return np.maximum(value, 0.0), direction

    def cover_masks(self, level: float) -> list[int]:
        """Per edge, the grid directions where its support exceeds ``level`` (bit k: ``u_k``)."""
        if self._mask_level != level:
            bits = np.packbits(self.table[0] > level, axis=1, bitorder="little")
            self._masks = [int.from_bytes(row.tobytes(), "little") for row in bits]
            self._mask_level = level
        return self._masks

    def excluded(self, ranges: np.ndarray, level: float) -> np.ndarray:
        """The cover test of nodes ``ranges (N, 4, 2)``: True where no choice of one edge per
        slot covers every grid direction, so every set of the node has a direction in which
        all its supports are at most ``level`` (its Q is at most ``level``).  Nodes of more
        than ``COVER_EDGES`` edges are not tested, and a test that needs more than about
        ``COVER_STEPS`` steps gives up (False: a valid answer, only a weaker one)."""
        masks = self.cover_masks(level)
        full = (1 << self.directions.shape[0]) - 1
        sizes = distinct_sizes(ranges)
        out = np.zeros(ranges.shape[0], dtype=bool)
        for p in np.flatnonzero(sizes <= COVER_EDGES):
            slots = [_undominated(masks[start:stop]) for start, stop in ranges[p]]
            out[p] = not _covers(slots, full)
        return out

    def support(self, ranges: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Support of each node's segments in its direction ``u (N, 3)`` (nodes of few edges)."""
        edges = _node_edges(ranges)
        pts = self.points[np.maximum(edges, 0)].reshape(ranges.shape[0], -1, 3)
        valid = np.repeat(edges >= 0, 2, axis=1)
        return np.where(valid, np.einsum("npc,nc->np", pts, u), -np.inf).max(axis=1)

    def refine(
        self, ranges: np.ndarray, start: np.ndarray, value: np.ndarray, prune: float = -np.inf
    ) -> tuple[np.ndarray, np.ndarray]:
        """Pattern search from directions ``start (N, 3)`` for a smaller support of the node's
        segments (all nodes in lock-step; the edges of each node padded to a common count).
        A node stops once its bound is at most ``prune`` (it is excluded either way)."""
        n = ranges.shape[0]
        edges = _node_edges(ranges)  # (N, M) with -1 padding
        pts = self.points[np.maximum(edges, 0)].reshape(n, -1, 3)  # (N, 2M, 3)
        valid = np.repeat(edges >= 0, 2, axis=1)
        u = start.copy()
        best = value.copy()
        for step in REFINE_STEPS:
            for _ in range(REFINE_REPEATS):
                t1, t2 = _tangents(u)
                trial = u[:, None, :] + step * (
                    NEIGHBOURS[None, :, :1] * t1[:, None, :]
                    + NEIGHBOURS[None, :, 1:] * t2[:, None, :]
                )
                trial /= np.linalg.norm(trial, axis=2, keepdims=True)
                h = np.where(valid[:, None, :], np.einsum("nkc,npc->nkp", trial, pts), -np.inf)
                h = h.max(axis=2)  # (N, 8)
                k = np.argmin(h, axis=1)
                hk = h[np.arange(n), k]
                better = (hk < best) & (best > prune)
                best = np.where(better, hk, best)
                u = np.where(better[:, None], trial[np.arange(n), k], u)
        return best, u


def _undominated(masks: list[int]) -> list[int]:
    """The distinct masks not contained in another (a choice of a contained one covers no
    more), in order of first appearance."""
    kept: list[int] = []
    for m in masks:
        if any(m | k == k for k in kept):
            continue
        kept = [k for k in kept if k | m != m]
        kept.append(m)
    return kept


def _covers(slots: list[list[int]], full: int) -> bool:
    """Does one mask from each slot cover ``full``?  Depth-first over the slots in order of
    size, a branch cut where the slots after it together cannot cover what is left; after
    ``COVER_STEPS`` masks tried it gives up and answers yes (the node stays)."""
    lists = [slots[i] for i in sorted(range(4), key=lambda i: len(slots[i]))]
    rest = [0] * 5
    for i in range(3, -1, -1):
        rest[i] = rest[i + 1]
        for m in lists[i]:
            rest[i] |= m
    if full & ~rest[0]:
        return False  # a grid direction no edge of the node covers
    pick, need = [0] * 4, [full, 0, 0, 0]  # the mask tried at each depth, what is left
    steps, depth = 0, 0
    while depth >= 0:
        if pick[depth] == len(lists[depth]):  # this depth is done: back up
            depth -= 1
            if depth >= 0:
                pick[depth] += 1
            continue
        steps += 1
        left = need[depth] & ~lists[depth][pick[depth]]
        if not left:
            return True
        if left & ~rest[depth + 1]:  # (rest[4] = 0: a depth-3 mask must finish the cover)
            pick[depth] += 1
            continue
        if depth == 2 and steps > COVER_STEPS:
            return True
        need[depth + 1] = left
        depth += 1
        pick[depth] = 0
    return False


def _tangents(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """An orthonormal tangent basis at each unit direction ``u (N, 3)``."""
    ref = np.where(np.abs(u[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    t1 = _cross(u, ref)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    return t1, _cross(u, t1)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross`` of ``(N, 3)`` rows, the same operations without its axis handling (which
    took a third of the NumPy search's time)."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def distinct_sizes(ranges: np.ndarray) -> np.ndarray:
    """Edges in the union of each node's ranges (equal ranges counted once)."""
    size = ranges[..., 1] - ranges[..., 0]  # (N, 4)
    repeat = np.zeros(size.shape, dtype=bool)
    repeat[:, 1:] = np.all(ranges[:, 1:] == ranges[:, :-1], axis=2)
    return np.where(repeat, 0, size).sum(axis=1)


def _node_edges(ranges: np.ndarray) -> np.ndarray:
    """``(N, M)`` the edges of each node's ranges (equal ranges once), padded with -1."""
    sizes = distinct_sizes(ranges)
    width = int(sizes.max()) if sizes.size else 0
    out = np.full((ranges.shape[0], width), -1, dtype=np.int64)
    size = ranges[..., 1] - ranges[..., 0]
    repeat = np.zeros(size.shape, dtype=bool)
    repeat[:, 1:] = np.all(ranges[:, 1:] == ranges[:, :-1], axis=2)
    size = np.where(repeat, 0, size)
    offset = np.cumsum(size, axis=1) - size
    col = np.arange(width)
    for slot in range(4):
        inside = (col[None, :] >= offset[:, slot : slot + 1]) & (
            col[None, :] < (offset + size)[:, slot : slot + 1]
        )
        out = np.where(inside, ranges[:, slot, :1] + col[None, :] - offset[:, slot : slot + 1], out)
    return out
