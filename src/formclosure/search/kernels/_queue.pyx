# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True
# cython: initializedcheck=False
"""The best-first search's queue compiled ahead of time (Cython): nodes and sets on an array
heap.

The same steps as ``branch_and_bound._HeapQueue`` (which, with the NumPy bounds, stays the
reference: ``tests/test_search.py`` runs both): a round pops the most promising entries,
hands back the sets among them for solving, and then splits the nodes it popped (halving the
widest range), bounds the large children as groups (``_bounds.group_bound_one``, then the
cover test) and expands the small ones that pass the cover test into their sets, bounded by
r(H) and the level test; entries whose bound does not exceed the incumbent are not queued.  A
dive follows the best child of the top node down to its leaves.  The heap orders entries by
(bound, insertion number), as ``heapq`` does the Python queue's tuples, so both take the same
path.  The arrays live in Python (``branch_and_bound._ArrayQueue``), which makes room before
each call.
"""

from libc.math cimport INFINITY
from libc.stdint cimport int8_t, int64_t, uint64_t
from libc.stdlib cimport free as c_free, malloc

from cython.parallel cimport prange, threadid

import os

import numpy as np

from formclosure.search.constants import COVER_EDGES as _COVER_EDGES

from formclosure.search.kernels._bounds cimport (
    _cover_masks,
    _hull_level_bounds,
    excluded_one,
    expand_one,
    group_bound_one,
)

# counters (int64): heap size, next insertion number, nodes split, sets and nodes bounded,
# nodes popped and waiting to be split, payload slots ever used, free payload slots
SIZE, SEQ, NODES, BOUNDED, PENDING, USED, FREE = range(7)
cdef enum:
    C_SIZE, C_SEQ, C_NODES, C_BOUNDED, C_PENDING, C_USED, C_FREE
cdef int COVER_EDGES = _COVER_EDGES

cdef extern from *:
    """
    #ifdef _OPENMP
    #define FC_OPENMP 1
    #else
    #define FC_OPENMP 0
    #endif
    """
    int FC_OPENMP

OPENMP = bool(FC_OPENMP)  # built with OpenMP: ``threads > 1`` bounds a round's nodes side by side

# GNU OpenMP's threads do not survive fork(): a child that starts a parallel region after its
# parent ran one waits forever.  A forked child (multiprocessing's default on Linux) bounds on
# one thread, which takes the same steps.
cdef bint FORKED = False


def _forked() -> None:
    global FORKED
    FORKED = True


os.register_at_fork(after_in_child=_forked)


def parallel() -> bool:
    """Whether ``threads > 1`` runs threads here: built with OpenMP, not a forked child."""
    return FC_OPENMP and not FORKED


cdef struct Heap:
    double *key
    int64_t *seq
    int64_t *slot
    int8_t *kind
    int64_t *item  # (cap, 4, 2)
    double *dirs  # (cap, 3)
    int64_t *free
    int64_t *pending
    int64_t *counters


cdef Heap _heap(heap, counters) except *:
    cdef double[::1] key = heap[0]
    cdef int64_t[::1] seq = heap[1]
    cdef int64_t[::1] slot = heap[2]
    cdef int8_t[::1] kind = heap[3]
    cdef int64_t[:, :, ::1] item = heap[4]
    cdef double[:, ::1] dirs = heap[5]
    cdef int64_t[::1] free = heap[6]
    cdef int64_t[::1] pending = heap[7]
    cdef int64_t[::1] c = counters
    cdef Heap h
    h.key, h.seq, h.slot, h.kind = &key[0], &seq[0], &slot[0], &kind[0]
    h.item, h.dirs, h.free, h.pending = &item[0, 0, 0], &dirs[0, 0], &free[0], &pending[0]
    h.counters = &c[0]
    return h


cdef inline bint _less(Heap *h, int64_t i, int64_t j) noexcept nogil:
    return h.key[i] > h.key[j] or (h.key[i] == h.key[j] and h.seq[i] < h.seq[j])


cdef inline void _swap(Heap *h, int64_t i, int64_t j) noexcept nogil:
    cdef double k = h.key[i]
    cdef int64_t s = h.seq[i], t = h.slot[i]
    h.key[i], h.seq[i], h.slot[i] = h.key[j], h.seq[j], h.slot[j]
    h.key[j], h.seq[j], h.slot[j] = k, s, t


cdef inline void _free(Heap *h, int64_t s) noexcept nogil:
    h.free[h.counters[C_FREE]] = s
    h.counters[C_FREE] += 1


cdef void push(Heap *h, double bound, int is_set, const int64_t *ranges, const double *direction) noexcept nogil:
    """Queue a node (``ranges (4, 2)``) or a set (``ranges[:, 0]``) under ``bound``."""
    cdef int64_t s, k, parent
    cdef int a
    if h.counters[C_FREE] > 0:
        h.counters[C_FREE] -= 1
        s = h.free[h.counters[C_FREE]]
    else:
        s = h.counters[C_USED]
        h.counters[C_USED] += 1
    h.kind[s] = is_set
    for a in range(8):
        h.item[8 * s + a] = ranges[a]
    for a in range(3):
        h.dirs[3 * s + a] = direction[a]
    k = h.counters[C_SIZE]
    h.key[k] = bound
    h.seq[k] = h.counters[C_SEQ]
    h.slot[k] = s
    h.counters[C_SIZE] += 1
    h.counters[C_SEQ] += 1
    while k > 0:
        parent = (k - 1) // 2
        if not _less(h, k, parent):
            break
        _swap(h, k, parent)
        k = parent


cdef int64_t _pop(Heap *h) noexcept nogil:
    """Take the top entry off the heap and restore the heap; returns its payload slot."""
    cdef int64_t top = h.slot[0], last = h.counters[C_SIZE] - 1, k = 0, left, right, best
    _swap(h, 0, last)
    h.counters[C_SIZE] = last
    while True:
        left, right, best = 2 * k + 1, 2 * k + 2, k
        if left < last and _less(h, left, best):
            best = left
        if right < last and _less(h, right, best):
            best = right
        if best == k:
            break
        _swap(h, k, best)
        k = best
    return top


def _push(key, seq, slot, kind, item, dirs, free, pending, counters, double bound, int is_set, ranges, direction):
    """Queue a node (``ranges (4, 2)``) or a set under ``bound`` (from Python: the root)."""
    cdef Heap h = _heap((key, seq, slot, kind, item, dirs, free, pending), counters)
    cdef const int64_t[:, ::1] r = np.ascontiguousarray(ranges, dtype=np.int64)
    cdef const double[::1] d = np.ascontiguousarray(direction, dtype=float)
    push(&h, bound, is_set, &r[0, 0], &d[0])


cdef void _merge_argsort(const double *key, int64_t *idx, int64_t *tmp, Py_ssize_t n) noexcept nogil:
    """``idx`` (0 .. n-1) sorted stably by ``key`` (a bottom-up merge sort)."""
    cdef Py_ssize_t width = 1, lo, mid, hi, i, j, k
    cdef int64_t *src = idx
    cdef int64_t *dst = tmp
    cdef int64_t *t
    while width < n:
        lo = 0
        while lo < n:
            mid = min(lo + width, n)
            hi = min(lo + 2 * width, n)
            i, j, k = lo, mid, lo
            while i < mid and j < hi:
                if key[src[j]] < key[src[i]]:
                    dst[k] = src[j]
                    j += 1
                else:
                    dst[k] = src[i]
                    i += 1
                k += 1
            while i < mid:
                dst[k] = src[i]
                i += 1
                k += 1
            while j < hi:
                dst[k] = src[j]
                j += 1
                k += 1
            lo += 2 * width
        t = src
        src = dst
        dst = t
        width *= 2
    if src != idx:
        for i in range(n):
            idx[i] = src[i]


def cluster_order(features, order):
    """``branch_and_bound.cluster_order`` of the rows of ``features (E, 4)`` into ``order``
    (which holds ``0 .. E-1``): each range of the halving sorted stably along its coordinate
    of largest spread (the first on ties), then split; the same order as the NumPy function."""
    cdef const double[:, ::1] f = np.ascontiguousarray(features, dtype=float)
    cdef int64_t[::1] o = order
    cdef Py_ssize_t n = f.shape[0], top = 1, start, stop, i, c, coord
    cdef double widest, low, high, x
    if n == 0:
        return
    cdef int64_t *stack = <int64_t *>malloc((4 * n + 4) * sizeof(int64_t))
    cdef double *key = <double *>malloc(n * sizeof(double))
    cdef int64_t *perm = <int64_t *>malloc(n * sizeof(int64_t))
    cdef int64_t *tmp = <int64_t *>malloc(n * sizeof(int64_t))
    cdef int64_t *moved = <int64_t *>malloc(n * sizeof(int64_t))
    with nogil:
        stack[0], stack[1] = 0, n
        while top > 0:
            top -= 1
            start, stop = stack[2 * top], stack[2 * top + 1]
            if stop - start <= 1:
                continue
            coord, widest = 0, -INFINITY
            for c in range(4):
                low, high = INFINITY, -INFINITY
                for i in range(start, stop):
                    x = f[o[i], c]
                    low, high = min(low, x), max(high, x)
                if high - low > widest:
                    coord, widest = c, high - low
            for i in range(start, stop):
                key[i - start] = f[o[i], coord]
                perm[i - start] = i - start
                moved[i - start] = o[i]
            _merge_argsort(key, perm, tmp, stop - start)
            for i in range(stop - start):
                o[start + i] = moved[perm[i]]
            stack[2 * top], stack[2 * top + 1] = start, start + (stop - start) // 2
            stack[2 * top + 2], stack[2 * top + 3] = start + (stop - start) // 2, stop
            top += 2
    c_free(stack)
    c_free(key)
    c_free(perm)
    c_free(tmp)
    c_free(moved)


cdef inline int64_t _comb(int64_t n, int64_t r) noexcept nogil:
    cdef int64_t out = 1, i
    for i in range(r):
        out = out * (n - i) // (i + 1)
    return out


cdef int64_t node_sets(const int64_t *r) noexcept nogil:
    """``branch_and_bound._node_sets``: multisets drawn from the node."""
    cdef int64_t total = 1
    cdef int k = 0, m
    while k < 4:
        m = 1
        while k + m < 4 and r[2 * (k + m)] == r[2 * k] and r[2 * (k + m) + 1] == r[2 * k + 1]:
            m += 1
        total *= _comb(r[2 * k + 1] - r[2 * k] + m - 1, m)
        k += m
    return total


cdef int split(const int64_t *r, int64_t *children) noexcept nogil:
    """``branch_and_bound._split`` into ``children (5, 4, 2)``; returns how many."""
    cdef int widest = 0, k, slots = 0, count = 0, n_left, j
    cdef int64_t width = -1, w, start, stop, mid
    for k in range(4):
        w = r[2 * k + 1] - r[2 * k]
        if w > width:
            widest, width = k, w
    start, stop = r[2 * widest], r[2 * widest + 1]
    mid = (start + stop) // 2
    for k in range(4):
        if r[2 * k] == start and r[2 * k + 1] == stop:
            slots += 1
    for n_left in range(slots, -1, -1):
        j = 0
        for k in range(4):
            children[8 * count + 2 * k] = r[2 * k]
            children[8 * count + 2 * k + 1] = r[2 * k + 1]
            if r[2 * k] == start and r[2 * k + 1] == stop:
                if j < n_left:
                    children[8 * count + 2 * k + 1] = mid
                else:
                    children[8 * count + 2 * k] = mid
                j += 1
        count += 1
    return count


cdef inline int64_t _distinct_edges(const int64_t *r) noexcept nogil:
    """Edges in the union of a node's ranges (equal ranges once)."""
    cdef int64_t size = 0
    cdef int k
    for k in range(4):
        if k == 0 or r[2 * k] != r[2 * k - 2] or r[2 * k + 1] != r[2 * k - 1]:
            size += r[2 * k + 1] - r[2 * k]
    return size


cdef class Work:
    """The bounds' arrays and the work space of the queue's calls (the cover test's, one per
    thread), made once per search."""
    cdef const double[:, :, ::1] table
    cdef const double[:, ::1] directions
    cdef const double[:, :, ::1] points
    cdef const double[::1] angles
    cdef uint64_t[:, ::1] masks
    cdef double[::1] mask_level
    cdef const uint64_t[::1] full
    cdef int64_t[:, ::1] cand
    cdef double[::1] cand_ub
    cdef Py_ssize_t words
    cdef readonly int threads
    cdef uint64_t *buf
    cdef uint64_t *rest
    cdef uint64_t *need

    def __init__(self, bounds, int64_t leaf_sets, int threads=1):
        table, lengths, directions, points, angles, lo, hi, masks, mask_level, full = bounds
        self.table, self.directions, self.points, self.angles = table, directions, points, angles
        self.masks, self.mask_level, self.full = masks, mask_level, full
        self.cand = np.empty((5 * leaf_sets, 4), dtype=np.int64)
        self.cand_ub = np.empty(5 * leaf_sets)
        self.words = self.full.shape[0]
        self.threads = threads
        self.buf = <uint64_t *>malloc(threads * 4 * COVER_EDGES * self.words * sizeof(uint64_t))
        self.rest = <uint64_t *>malloc(threads * 5 * self.words * sizeof(uint64_t))
        self.need = <uint64_t *>malloc(threads * 5 * self.words * sizeof(uint64_t))
        if self.buf == NULL or self.rest == NULL or self.need == NULL:
            raise MemoryError()

    def __dealloc__(self):
        c_free(self.buf)
        c_free(self.rest)
        c_free(self.need)


cdef class Split:
    """What the nodes of one round give when they are bounded side by side (``threads > 1``):
    per node its children, their bounds and directions, its small children's sets."""
    cdef int64_t[:, ::1] node
    cdef double[:, ::1] direction
    cdef int64_t[:, ::1] children
    cdef double[:, ::1] ub
    cdef double[:, ::1] out_dir
    cdef int64_t[:, ::1] cand
    cdef double[::1] cand_ub
    cdef int64_t[::1] bounded
    cdef Py_ssize_t[::1] n_sets
    cdef int[::1] count
    cdef int[::1] chosen
    cdef bint *large
    cdef Py_ssize_t nodes, per_node

    def __init__(self, int64_t max_nodes, int64_t leaf_sets):
        self.nodes, self.per_node = max_nodes, 5 * leaf_sets
        self.node = np.empty((max_nodes, 8), dtype=np.int64)
        self.direction = np.empty((max_nodes, 3))
        self.children = np.empty((max_nodes, 40), dtype=np.int64)
        self.ub = np.empty((max_nodes, 5))
        self.out_dir = np.empty((max_nodes, 15))
        self.cand = np.empty((max_nodes * self.per_node, 4), dtype=np.int64)
        self.cand_ub = np.empty(max_nodes * self.per_node)
        self.bounded = np.empty(max_nodes, dtype=np.int64)
        self.n_sets = np.empty(max_nodes, dtype=np.intp)
        self.count = np.empty(max_nodes, dtype=np.intc)
        self.chosen = np.empty(max_nodes, dtype=np.intc)
        self.large = <bint *>malloc(5 * max_nodes * sizeof(bint))
        if self.large == NULL:
            raise MemoryError()

    def __dealloc__(self):
        c_free(self.large)


cdef inline void _masks_at(Work w, double level) noexcept nogil:
    """The edges' cover masks at ``level``, recomputed only when the level changed."""
    if w.mask_level[0] != level:
        _cover_masks(w.table, level, w.masks)
        w.mask_level[0] = level


cdef int _bound_children(
    Work w, const int64_t *node, const double *direction, double prune, int64_t leaf_sets,
    bint follow, int64_t *children, bint *large, double *ub, double *out_dir, int *chosen_out,
    int64_t *bounded, uint64_t *buf, uint64_t *rest, uint64_t *need,
) noexcept nogil:
    """Split ``node`` and bound its large children (``children (5, 4, 2)``, ``large``, their
    bounds ``ub`` and directions); returns how many children.  With ``follow`` the best large
    child above ``prune`` is named in ``chosen_out`` (-1 if none or if there are small
    children), for a dive.  Nothing is queued: it touches only its outputs (and the cover
    masks when their level changed), so nodes can be bounded side by side."""
    cdef int count, c, n_small = 0, chosen = -1
    cdef double best
    count = split(node, children)
    for c in range(count):
        large[c] = node_sets(children + 8 * c) > leaf_sets
        n_small += not large[c]
        ub[c] = -INFINITY
    for c in range(count):
        if not large[c]:
            continue
        group_bound_one(w.table, w.directions, w.points, children + 8 * c, direction, prune,
                        &ub[c], out_dir + 3 * c)
        bounded[0] += 1
    for c in range(count):  # the cover test, where the hull's bound does not exclude them
        if large[c] and ub[c] > prune:
            _masks_at(w, prune)
            if excluded_one(w.masks, w.full, children + 8 * c, buf, rest, need):
                ub[c] = prune
    if follow and n_small == 0:
        best = -INFINITY
        for c in range(count):
            if large[c] and ub[c] > best:
                best, chosen = ub[c], c
        if not best > prune:
            chosen = -1
    chosen_out[0] = chosen
    return count


cdef void _push_children(
    Heap *h, int count, const int64_t *children, const bint *large, const double *ub,
    const double *out_dir, double prune, int chosen,
) noexcept nogil:
    """Queue the large children above ``prune`` but ``chosen``."""
    cdef int c
    for c in range(count):
        if large[c] and ub[c] > prune and c != chosen:
            push(h, ub[c], 0, children + 8 * c, out_dir + 3 * c)


cdef int _children(
    Heap *h, Work w, const int64_t *node, const double *direction, double prune,
    int64_t leaf_sets, bint follow, int64_t *children, bint *large, double *out_dir,
    int *chosen_out,
) noexcept nogil:
    """Split ``node`` and queue its large children above ``prune`` (``_bound_children``);
    with ``follow`` the chosen child is not queued."""
    cdef double ub[5]
    cdef int count
    h.counters[C_NODES] += 1
    count = _bound_children(w, node, direction, prune, leaf_sets, follow, children, large, ub,
                            out_dir, chosen_out, &h.counters[C_BOUNDED], w.buf, w.rest, w.need)
    _push_children(h, count, children, large, ub, out_dir, prune, chosen_out[0])
    return count


cdef Py_ssize_t _small_sets(
    Work w, const int64_t *children, int count, const bint *large, const double *direction,
    double prune, int64_t[:, ::1] cand, double[::1] cand_ub, int64_t *bounded, uint64_t *buf,
    uint64_t *rest, uint64_t *need,
) noexcept nogil:
    """The sets of the small children that pass the cover test into ``cand``, their bounds
    (r(H) and the level test) into ``cand_ub``; returns how many."""
    cdef int c
    cdef Py_ssize_t n = 0
    cdef bint any_small = False
    cdef bint keep[5]
    for c in range(count):
        keep[c] = False
        if large[c]:
            continue
        any_small = True
    if any_small:
        _masks_at(w, prune)
    for c in range(count):  # the cover test
        if large[c]:
            continue
        keep[c] = not excluded_one(w.masks, w.full, children + 8 * c, buf, rest, need)
        bounded[0] += _distinct_edges(children + 8 * c) <= COVER_EDGES
    for c in range(count):
        if keep[c]:
            n = expand_one(children + 8 * c, cand, n, w.points, direction, prune)
    if n == 0:
        return 0
    _hull_level_bounds(w.angles, w.points, cand[:n], prune, cand_ub[:n])
    bounded[0] += n
    return n


cdef Py_ssize_t _leaf_sets(
    Heap *h, Work w, const int64_t *children, int count, const bint *large,
    const double *direction, double prune,
) noexcept nogil:
    """``_small_sets`` into ``w.cand`` and ``w.cand_ub``."""
    return _small_sets(w, children, count, large, direction, prune, w.cand, w.cand_ub,
                       &h.counters[C_BOUNDED], w.buf, w.rest, w.need)


cdef void _queue_sets(
    Heap *h, Py_ssize_t n, const int64_t[:, ::1] cand, const double[::1] cand_ub, double prune
) noexcept nogil:
    cdef int64_t ranges[8]
    cdef double none[3]
    cdef Py_ssize_t s
    cdef int a
    for a in range(8):
        ranges[a] = 0
    none[0] = none[1] = none[2] = 0.0
    for s in range(n):
        if cand_ub[s] > prune:
            for a in range(4):
                ranges[2 * a] = cand[s, a]
            push(h, cand_ub[s], 1, ranges, none)


def pop_round(heap, counters, double prune, int64_t max_nodes, int64_t max_sets, out_sets, out_bounds):
    """Pop up to ``max_nodes`` nodes (kept in ``pending``, for :func:`split_pending`) and
    ``max_sets`` sets (into the outputs; returns how many); an entry at most ``prune`` ends
    the search (the heap is emptied)."""
    cdef Heap h = _heap(heap, counters)
    cdef int64_t[:, ::1] os = out_sets
    cdef double[::1] ob = out_bounds
    cdef int64_t n_sets = 0, s
    cdef double bound
    cdef int a
    with nogil:
        h.counters[C_PENDING] = 0
        while h.counters[C_SIZE] > 0 and h.counters[C_PENDING] < max_nodes and n_sets < max_sets:
            if not h.key[0] > prune:
                h.counters[C_SIZE] = 0
                break
            bound = h.key[0]
            s = _pop(&h)
            if h.kind[s] == 1:
                for a in range(4):
                    os[n_sets, a] = h.item[8 * s + 2 * a]
                ob[n_sets] = bound
                n_sets += 1
                _free(&h, s)
            else:  # the node's slot waits until it is split
                h.pending[h.counters[C_PENDING]] = s
                h.counters[C_PENDING] += 1
    return n_sets


def split_pending(heap, counters, Work w, double prune, int64_t leaf_sets, int threads=1,
                  Split split=None):
    """Split the nodes :func:`pop_round` popped, in the order popped, and queue what beats
    ``prune``.  With ``threads > 1`` (and ``split``, room for the round) the nodes are split
    and bounded side by side (``_split_parallel``), then queued in the same order: the same
    queue as one thread makes."""
    cdef Heap h = _heap(heap, counters)
    cdef int64_t node[8]
    cdef double direction[3]
    cdef int64_t children[40]
    cdef bint large[5]
    cdef double out_dir[15]
    cdef int count, chosen, a
    cdef int64_t r, s, pending = h.counters[C_PENDING]
    cdef Py_ssize_t n
    if threads > 1 and pending > 1 and FC_OPENMP and not FORKED and split is not None:
        if pending > split.nodes or min(threads, pending) > w.threads:
            raise ValueError(f"{pending} nodes on {threads} threads: room for {split.nodes} "
                             f"on {w.threads}")
        _split_parallel(&h, w, split, prune, leaf_sets, min(threads, pending))
        return
    with nogil:
        for r in range(pending):
            s = h.pending[r]
            for a in range(8):
                node[a] = h.item[8 * s + a]
            for a in range(3):
                direction[a] = h.dirs[3 * s + a]
            _free(&h, s)
            count = _children(&h, w, node, direction, prune, leaf_sets, False, children, large,
                              out_dir, &chosen)
            n = _leaf_sets(&h, w, children, count, large, direction, prune)
            _queue_sets(&h, n, w.cand, w.cand_ub, prune)
        h.counters[C_PENDING] = 0


cdef void _split_parallel(
    Heap *h, Work w, Split sp, double prune, int64_t leaf_sets, int threads
) noexcept:
    """``split_pending`` on ``threads`` threads: each node popped is split and bounded on its
    own (``_bound_children``, ``_small_sets``: they write only the node's row of ``sp``),
    then, in the order popped, its slot is freed and what beats ``prune`` is queued, as the
    single-threaded loop does node by node."""
    cdef Py_ssize_t pending = h.counters[C_PENDING], k = sp.per_node, r, t
    cdef Py_ssize_t cover = 4 * COVER_EDGES * w.words, words = 5 * w.words
    cdef int64_t s
    cdef int a
    with nogil:
        for r in range(pending):
            s = h.pending[r]
            for a in range(8):
                sp.node[r, a] = h.item[8 * s + a]
            for a in range(3):
                sp.direction[r, a] = h.dirs[3 * s + a]
        _masks_at(w, prune)  # (once, before the threads; each node would make the same)
        for r in prange(pending, num_threads=threads, schedule="dynamic", chunksize=1):
            t = threadid()
            sp.bounded[r] = 0
            sp.count[r] = _bound_children(
                w, &sp.node[r, 0], &sp.direction[r, 0], prune, leaf_sets, False,
                &sp.children[r, 0], sp.large + 5 * r, &sp.ub[r, 0], &sp.out_dir[r, 0],
                &sp.chosen[r], &sp.bounded[r], w.buf + t * cover, w.rest + t * words,
                w.need + t * words,
            )
            sp.n_sets[r] = _small_sets(
                w, &sp.children[r, 0], sp.count[r], sp.large + 5 * r, &sp.direction[r, 0],
                prune, sp.cand[r * k:(r + 1) * k], sp.cand_ub[r * k:(r + 1) * k],
                &sp.bounded[r], w.buf + t * cover, w.rest + t * words, w.need + t * words,
            )
        for r in range(pending):
            _free(h, h.pending[r])
            h.counters[C_NODES] += 1
            h.counters[C_BOUNDED] += sp.bounded[r]
            _push_children(h, sp.count[r], &sp.children[r, 0], sp.large + 5 * r, &sp.ub[r, 0],
                           &sp.out_dir[r, 0], prune, -1)
            _queue_sets(h, sp.n_sets[r], sp.cand[r * k:(r + 1) * k],
                        sp.cand_ub[r * k:(r + 1) * k], prune)
        h.counters[C_PENDING] = 0


def dive(heap, counters, Work w, double prune, int64_t leaf_sets, int64_t dive_sets, out_sets, out_bounds):
    """``branch_and_bound._HeapQueue.dive``: follow the best child of the top node (which
    must be a node) down to its leaves; queue every sibling and every set beyond the best
    ``dive_sets``, which go into the outputs (returns how many)."""
    cdef Heap h = _heap(heap, counters)
    cdef int64_t[:, ::1] os = out_sets
    cdef double[::1] ob = out_bounds
    cdef int64_t node[8]
    cdef double direction[3]
    cdef int64_t children[40]
    cdef bint large[5]
    cdef double out_dir[15]
    cdef int64_t ranges[8]
    cdef double none[3]
    cdef int count, chosen, a
    cdef int64_t s, n_out = 0, x
    cdef Py_ssize_t n, i, j
    cdef double key_x
    cdef int64_t *rank
    with nogil:
        s = _pop(&h)
        for a in range(8):
            node[a] = h.item[8 * s + a]
        for a in range(3):
            direction[a] = h.dirs[3 * s + a]
        _free(&h, s)
        while True:
            count = _children(&h, w, node, direction, prune, leaf_sets, True, children, large,
                              out_dir, &chosen)
            if chosen < 0:
                break
            for a in range(8):
                node[a] = children[8 * chosen + a]
            for a in range(3):
                direction[a] = out_dir[3 * chosen + a]
        n = _leaf_sets(&h, w, children, count, large, direction, prune)
        # the sets by bound, highest first (stable: argsort(-ub, kind="mergesort"))
        rank = <int64_t *>malloc((n + 1) * sizeof(int64_t))
        for i in range(n):
            rank[i] = i
        for i in range(1, n):
            x = rank[i]
            key_x = -w.cand_ub[x]
            j = i
            while j > 0 and -w.cand_ub[rank[j - 1]] > key_x:
                rank[j] = rank[j - 1]
                j -= 1
            rank[j] = x
        for a in range(8):
            ranges[a] = 0
        none[0] = none[1] = none[2] = 0.0
        for i in range(n):
            x = rank[i]
            if not w.cand_ub[x] > prune:
                break
            if n_out < dive_sets:
                for a in range(4):
                    os[n_out, a] = w.cand[x, a]
                ob[n_out] = w.cand_ub[x]
                n_out += 1
            else:
                for a in range(4):
                    ranges[2 * a] = w.cand[x, a]
                push(&h, w.cand_ub[x], 1, ranges, none)
        c_free(rank)
    return n_out
