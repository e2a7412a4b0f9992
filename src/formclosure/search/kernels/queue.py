"""The best-first search's queue compiled with numba: nodes and sets on an array heap.

The same steps as ``search._Queue`` (which, with the NumPy bounds, stays the reference:
``tests/test_search.py`` runs both): a round pops the most promising entries, hands back the
sets among them for solving, and then splits the nodes it popped (halving the widest range),
bounds the large children as groups (``bounds_compiled.group_bounds``, then the cover test
``bounds_compiled.excluded``) and expands the small ones that pass the cover test into their
sets, bounded by r(H) and the level test (``hull_level_bounds``); entries
whose bound does not exceed the incumbent are not queued.  A dive follows the best child of
the top node down to its leaves.  The heap orders entries by (bound, insertion number), as
``heapq`` does the Python queue's tuples, so both take the same path.
"""

from __future__ import annotations

import numpy as np

from formclosure.base.kernel_cache import njit
from formclosure.search.kernels.bounds import (
    COVER_EDGES,
    cover_masks,
    excluded,
    expand,
    group_bounds,
    hull_level_bounds,
)

# counters (int64): heap size, next insertion number, nodes split, sets and nodes bounded,
# nodes popped and waiting to be split, payload slots ever used, free payload slots
SIZE, SEQ, NODES, BOUNDED, PENDING, USED, FREE = range(7)

# The heap holds (bound, insertion number, payload slot); the entries' payload (kind, ranges,
# direction: 105 bytes) stays in its slot, so that a sift moves 24 bytes an entry.  Freed slots
# are reused (a stack); popped nodes wait in ``pending`` (their slots) until they are split.


@njit
def _less(key, seq, i, j):
    return key[i] > key[j] or (key[i] == key[j] and seq[i] < seq[j])


@njit
def _swap(key, seq, slot, i, j):
    key[i], key[j] = key[j], key[i]
    seq[i], seq[j] = seq[j], seq[i]
    slot[i], slot[j] = slot[j], slot[i]


@njit
def _free(free, counters, s):
    free[counters[FREE]] = s
    counters[FREE] += 1


@njit
def _push(
    key, seq, slot, kind, item, dirs, free, pending, counters, bound, is_set, ranges, direction
):
    """Queue a node (``ranges (4, 2)``) or a set (``ranges[:, 0]``) under ``bound``."""
    if counters[FREE] > 0:
        counters[FREE] -= 1
        s = free[counters[FREE]]
    else:
        s = counters[USED]
        counters[USED] += 1
    kind[s] = is_set
    for a in range(4):
        for b in range(2):
            item[s, a, b] = ranges[a, b]
    for a in range(3):
        dirs[s, a] = direction[a]
    k = counters[SIZE]
    key[k] = bound
    seq[k] = counters[SEQ]
    slot[k] = s
    counters[SIZE] += 1
    counters[SEQ] += 1
    while k > 0:
        parent = (k - 1) // 2
        if not _less(key, seq, k, parent):
            break
        _swap(key, seq, slot, k, parent)
        k = parent


@njit
def _pop(key, seq, slot, counters):
    """Take the top entry off the heap and restore the heap; returns its payload slot."""
    top = slot[0]
    last = counters[SIZE] - 1
    _swap(key, seq, slot, 0, last)
    counters[SIZE] = last
    k = 0
    while True:
        left, right, best = 2 * k + 1, 2 * k + 2, k
        if left < last and _less(key, seq, left, best):
            best = left
        if right < last and _less(key, seq, right, best):
            best = right
        if best == k:
            break
        _swap(key, seq, slot, k, best)
        k = best
    return top


@njit
def cluster_order(features, order):
    """``search.cluster_order`` of the rows of ``features (E, 4)`` into ``order`` (which holds
    ``0 .. E-1``): each range of the halving sorted stably along its coordinate of largest
    spread (the first on ties), then split; the same order as the NumPy function."""
    n = features.shape[0]
    stack = np.empty((2 * n + 2, 2), dtype=np.int64)
    stack[0, 0], stack[0, 1] = 0, n
    top = 1
    key = np.empty(n)
    while top > 0:
        top -= 1
        start, stop = stack[top, 0], stack[top, 1]
        if stop - start <= 1:
            continue
        coord, widest = 0, -np.inf
        for c in range(4):
            low, high = np.inf, -np.inf
            for i in range(start, stop):
                x = features[order[i], c]
                low, high = min(low, x), max(high, x)
            if high - low > widest:
                coord, widest = c, high - low
        for i in range(start, stop):
            key[i - start] = features[order[i], coord]
        perm = np.argsort(key[: stop - start], kind="mergesort")
        moved = order[start:stop].copy()
        for i in range(stop - start):
            order[start + i] = moved[perm[i]]
        mid = start + (stop - start) // 2
        stack[top, 0], stack[top, 1] = start, mid
        stack[top + 1, 0], stack[top + 1, 1] = mid, stop
        top += 2


@njit
def _comb(n, r):
    out = 1
    for i in range(r):
        out = out * (n - i) // (i + 1)
    return out


@njit
def node_sets(ranges):
    """``search._node_sets``: multisets drawn from the node."""
    total, k = 1, 0
    while k < 4:
        r = 1
        while k + r < 4 and ranges[k + r, 0] == ranges[k, 0] and ranges[k + r, 1] == ranges[k, 1]:
            r += 1
        total *= _comb(ranges[k, 1] - ranges[k, 0] + r - 1, r)
        k += r
    return total


@njit
def split(ranges, children):
    """``search._split`` into ``children (5, 4, 2)``; returns how many."""
    widest, width = 0, -1
    for k in range(4):
        w = ranges[k, 1] - ranges[k, 0]
        if w > width:
            widest, width = k, w
    start, stop = ranges[widest, 0], ranges[widest, 1]
    mid = (start + stop) // 2
    slots = 0
    for k in range(4):
        if ranges[k, 0] == start and ranges[k, 1] == stop:
            slots += 1
    count = 0
    for n_left in range(slots, -1, -1):
        j = 0
        for k in range(4):
            children[count, k, 0], children[count, k, 1] = ranges[k, 0], ranges[k, 1]
            if ranges[k, 0] == start and ranges[k, 1] == stop:
                if j < n_left:
                    children[count, k, 1] = mid
                else:
                    children[count, k, 0] = mid
                j += 1
        count += 1
    return count


@njit
def _masks_at(bounds, level):
    """The edges' cover masks at ``level`` (``bounds_compiled.cover_masks``), recomputed
    only when the level changed."""
    table, masks, mask_level = bounds[0], bounds[7], bounds[8]
    if mask_level[0] != level:
        cover_masks(table, level, masks)
        mask_level[0] = level
    return masks


@njit
def _distinct_edges(ranges):
    """Edges in the union of a node's ranges (equal ranges once)."""
    size = 0
    for k in range(4):
        if k == 0 or ranges[k, 0] != ranges[k - 1, 0] or ranges[k, 1] != ranges[k - 1, 1]:
            size += ranges[k, 1] - ranges[k, 0]
    return size


@njit
def _children(heap, counters, bounds, node, direction, prune, leaf_sets, follow):
    """Split ``node``: queue its small children's sets and its large children above ``prune``.

    With ``follow`` the best large child is not queued but returned (index into the returned
    children, -1 if none or if there are small children), for a dive.
    """
    table, lengths, directions, points, angles, lo, hi, masks, mask_level, full = bounds
    counters[NODES] += 1
    children = np.empty((5, 4, 2), dtype=np.int64)
    count = split(node, children)
    large = np.zeros(5, dtype=np.bool_)
    n_small = 0
    for c in range(count):
        large[c] = node_sets(children[c]) > leaf_sets
        n_small += not large[c]
    out_dir = np.empty((5, 3))
    ub = np.full(5, -np.inf)
    big = np.flatnonzero(large)
    if big.size:
        parent = np.empty((big.size, 3))
        for r in range(big.size):
            parent[r] = direction
        b_ub, b_dir = np.empty(big.size), np.empty((big.size, 3))
        group_bounds(table, lengths, directions, points, children[big], parent, b_ub, b_dir, prune)
        counters[BOUNDED] += big.size
        above = np.flatnonzero(b_ub > prune)
        if above.size:  # the cover test, where the hull's bound does not exclude them
            cut = np.empty(above.size, dtype=np.bool_)
            excluded(_masks_at(bounds, prune), full, children[big[above]], cut)
            for r in range(above.size):
                if cut[r]:
                    b_ub[above[r]] = prune
        for r in range(big.size):
            ub[big[r]], out_dir[big[r]] = b_ub[r], b_dir[r]
    chosen = -1
    if follow and n_small == 0:
        best = -np.inf
        for c in range(count):
            if large[c] and ub[c] > best:
                best, chosen = ub[c], c
        if not best > prune:
            chosen = -1
    for c in range(count):
        if large[c] and ub[c] > prune and c != chosen:
            _push(*heap, counters, ub[c], 0, children[c], out_dir[c])
    return children, count, large, chosen, out_dir


@njit
def _leaf_sets(counters, bounds, children, count, large, direction, prune, leaf_sets):
    """The sets of the small children whose bound exceeds ``prune``, with their bounds."""
    table, lengths, directions, points, angles, lo, hi, masks, mask_level, full = bounds
    small = np.flatnonzero(~large[:count])
    if small.size:  # the cover test
        cut = np.empty(small.size, dtype=np.bool_)
        excluded(_masks_at(bounds, prune), full, children[small], cut)
        for r in range(small.size):
            counters[BOUNDED] += _distinct_edges(children[small[r]]) <= COVER_EDGES
        small = small[~cut]
    if small.size == 0:
        return np.empty((0, 4), dtype=np.int64), np.empty(0)
    parent = np.empty((small.size, 3))
    for r in range(small.size):
        parent[r] = direction
    cand = np.empty((small.size * leaf_sets, 4), dtype=np.int64)
    n = expand(children[small], cand, points, parent, prune)
    ub = np.empty(n)
    hull_level_bounds(angles, points, cand[:n], prune, ub)
    counters[BOUNDED] += n
    return cand[:n], ub


@njit
def _queue_sets(heap, counters, sets, ub, prune):
    ranges = np.zeros((4, 2), dtype=np.int64)
    none = np.zeros(3)
    for s in range(sets.shape[0]):
        if ub[s] > prune:
            ranges[:, 0] = sets[s]
            _push(*heap, counters, ub[s], 1, ranges, none)


@njit
def pop_round(heap, counters, prune, max_nodes, max_sets, out_sets, out_bounds):
    """Pop up to ``max_nodes`` nodes (kept in ``pending``, for :func:`split_pending`) and
    ``max_sets`` sets (into the outputs; returns how many); an entry at most ``prune`` ends
    the search (the heap is emptied)."""
    key, seq, slot, kind, item, dirs, free, pending = heap
    n_sets = 0
    counters[PENDING] = 0
    while counters[SIZE] > 0 and counters[PENDING] < max_nodes and n_sets < max_sets:
        if not key[0] > prune:
            counters[SIZE] = 0
            break
        bound = key[0]
        s = _pop(key, seq, slot, counters)
        if kind[s] == 1:
            out_sets[n_sets] = item[s, :, 0]
            out_bounds[n_sets] = bound
            n_sets += 1
            _free(free, counters, s)
        else:  # the node's slot waits until it is split
            pending[counters[PENDING]] = s
            counters[PENDING] += 1
    return n_sets


@njit
def split_pending(heap, counters, bounds, prune, leaf_sets):
    """Split the nodes :func:`pop_round` popped, in the order popped, and queue what beats
    ``prune``."""
    item, dirs, free, pending = heap[4], heap[5], heap[6], heap[7]
    for r in range(counters[PENDING]):
        s = pending[r]
        node, direction = item[s].copy(), dirs[s].copy()
        _free(free, counters, s)
        children, count, large, _, _ = _children(
            heap, counters, bounds, node, direction, prune, leaf_sets, False
        )
        sets, ub = _leaf_sets(counters, bounds, children, count, large, direction, prune, leaf_sets)
        _queue_sets(heap, counters, sets, ub, prune)
    counters[PENDING] = 0


@njit
def dive(heap, counters, bounds, prune, leaf_sets, dive_sets, out_sets, out_bounds):
    """``search._Queue.dive``: follow the best child of the top node (which must be a node)
    down to its leaves; queue every sibling and every set beyond the best ``dive_sets``,
    which go into the outputs (returns how many)."""
    key, seq, slot, kind, item, dirs, free, pending = heap
    s = _pop(key, seq, slot, counters)
    node, direction = item[s].copy(), dirs[s].copy()
    _free(free, counters, s)
    while True:
        children, count, large, chosen, out_dir = _children(
            heap, counters, bounds, node, direction, prune, leaf_sets, True
        )
        if chosen < 0:
            break
        node, direction = children[chosen].copy(), out_dir[chosen].copy()
    sets, ub = _leaf_sets(counters, bounds, children, count, large, direction, prune, leaf_sets)
    rank = np.argsort(-ub, kind="mergesort")
    n_out = 0
    ranges = np.zeros((4, 2), dtype=np.int64)
    none = np.zeros(3)
    for r in rank:
        if not ub[r] > prune:
            break
        if n_out < dive_sets:
            out_sets[n_out] = sets[r]
            out_bounds[n_out] = ub[r]
            n_out += 1
        else:
            ranges[:, 0] = sets[r]
            _push(*heap, counters, ub[r], 1, ranges, none)
    return n_out
