"""The tree of edge sets for whole parts: a node is every set whose free contacts lie in
given index ranges of the rows in an order (``z_order``: along a Z curve over the normal's
angle and the torque interval; non-decreasing indices: each multiset once), bounded
without listing them by the range maxima of the rows' support table (``cones.edge_supports``):
no set of the node has Q above ``min_u max_i max_{e in range_i} support(e, u)``.  Nodes split
at the middle of their longest range; a node of at most ``LEAF_SETS`` index tuples lists its
sets.  The fixed contacts' rows are in every set, once.
"""

from __future__ import annotations

import math

import numpy as np

LEAF_SETS = 16  # a node whose ranges hold at most this many index tuples lists its sets


def _spread(x: np.ndarray) -> np.ndarray:
    """The 16 low bits of ``x`` moved to the even bit positions."""
    x = x.astype(np.uint64) & np.uint64(0xFFFF)
    for shift, mask in ((8, 0x00FF00FF), (4, 0x0F0F0F0F), (2, 0x33333333), (1, 0x55555555)):
        x = (x | (x << np.uint64(shift))) & np.uint64(mask)
    return x


def z_order(angles: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """A key that orders the rows along a Z curve over (normal angle, torque interval's
    middle): rows near in the order are near in both, so a range's wrenches stay close."""
    u = np.mod(angles, 2.0 * np.pi) / (2.0 * np.pi)
    mid = 0.5 * (lo + hi)
    span = float(mid.max() - mid.min()) if len(mid) else 0.0
    v = (mid - mid.min()) / span if span > 0.0 else np.zeros_like(mid)
    q = [np.clip((x * 65535.0).astype(np.int64), 0, 65535) for x in (u, v)]
    return _spread(q[0]) | (_spread(q[1]) << np.uint64(1))


class SetTree:
    """Bounds, children and sets of nodes ``(A, B)``: ``(N, r)`` half-open ranges of positions
    in ``rows`` (the free rows sorted by ``key``, default their angles), one range per free
    contact."""

    def __init__(self, supports: np.ndarray, angles: np.ndarray, k: int, fixed=(), key=None):
        fixed = tuple(int(f) for f in fixed)
        free = np.array([e for e in range(len(angles)) if e not in set(fixed)], dtype=np.int64)
        key = angles if key is None else key
        self.rows = free[np.argsort(key[free], kind="stable")]
        self.fixed = np.array(fixed, dtype=np.int64)
        self.rest = k - len(fixed)
        s = supports[self.rows]
        # range maxima, the levels one after another: table[start[l] + p] = the largest
        # support of rows p .. p + 2**l - 1 (level l has n - 2**l + 1 rows)
        n = len(s)
        sizes = [n - 2**lv + 1 for lv in range(max(n, 1).bit_length())]
        self.start = np.cumsum([0, *sizes])[:-1]
        self.table = np.empty((sum(sizes), s.shape[1]))
        self.table[:n] = s
        for lv in range(1, len(sizes)):
            prev = self.table[self.start[lv - 1] : self.start[lv - 1] + sizes[lv - 1]]
            h = 2 ** (lv - 1)
            np.maximum(
                prev[:-h], prev[h:], out=self.table[self.start[lv] : self.start[lv] + sizes[lv]]
            )
        directions = supports.shape[1]
        self.floor = (
            supports[self.fixed].max(axis=0) if len(fixed) else np.full(directions, -np.inf)
        )

    def count(self) -> int:
        """Sets in the whole tree."""
        n = len(self.rows)
        return math.comb(n + self.rest - 1, self.rest) if self.rest else 1

    def root(self) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros((1, self.rest), dtype=np.int64), np.full((1, self.rest), len(self.rows))

    def _range_max(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``(N, U)``: the largest support of rows ``a .. b - 1`` per direction."""
        level = np.floor(np.log2(b - a)).astype(np.int64)
        first = self.start[level] + a
        return np.maximum(self.table[first], self.table[first + (b - a) - (1 << level)])

    def bounds(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``(N,)``: no set of a node has Q above this."""
        top = np.broadcast_to(self.floor, (len(a), len(self.floor))).copy()
        for i in range(self.rest):
            np.maximum(top, self._range_max(a[:, i], b[:, i]), out=top)
        return np.maximum(top.min(axis=1), 0.0)

    def sizes(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Index tuples in each node's ranges (an upper bound on its sets)."""
        return np.prod((b - a).astype(float), axis=1)

    def children(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Both halves of each node's longest range, the ranges tightened to non-decreasing
        tuples (``a_i >= a_{i-1}``, ``b_i <= b_{i+1}``), the empty ones left out."""
        n = len(a)
        r = np.argmax(b - a, axis=1)
        mid = (a[np.arange(n), r] + b[np.arange(n), r]) // 2
        a2, b2 = np.concatenate([a, a]), np.concatenate([b, b])
        b2[np.arange(n), r] = mid
        a2[n + np.arange(n), r] = mid
        for i in range(1, self.rest):
            a2[:, i] = np.maximum(a2[:, i], a2[:, i - 1])
        for i in range(self.rest - 2, -1, -1):
            b2[:, i] = np.minimum(b2[:, i], b2[:, i + 1])
        keep = np.all(a2 < b2, axis=1)
        return a2[keep], b2[keep]

    def sets(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``(S, k)``: the sets of the nodes (rows, sorted within a set)."""
        length = b - a
        size = np.prod(length, axis=1)
        node = np.repeat(np.arange(len(a)), size)
        flat = np.arange(len(node)) - np.repeat(np.cumsum(size) - size, size)  # within node
        pos = np.empty((len(node), self.rest), dtype=np.int64)
        for i in range(self.rest - 1, -1, -1):  # (mixed radix: the last range fastest)
            pos[:, i] = a[node, i] + flat % length[node, i]
            flat //= length[node, i]
        if self.rest > 1:
            pos = pos[np.all(np.diff(pos, axis=1) >= 0, axis=1)]
        rows = self.rows[pos]
        rows = np.concatenate([np.broadcast_to(self.fixed, (len(rows), len(self.fixed))), rows], 1)
        return np.sort(rows, axis=1)
