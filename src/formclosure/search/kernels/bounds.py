"""The search's bounds compiled with numba: ``bounds.hull_bound``, ``GroupBound.bound``, the
cover test ``GroupBound.excluded`` and the expansion of small nodes into their edge sets, one
item at a time.

Same quantities, tolerances and pattern search as the NumPy functions, which stay the reference
(``tests/test_search.py`` compares them).  The face planes are those of ``face_plane`` (the
plane through three wrench points: normal (w_j - w_i) x (w_k - w_i), offset n . w_i).
"""

from __future__ import annotations

import numpy as np

from formclosure.base.kernel_cache import njit
from formclosure.edge.kernels.front import _face_planes, _q_f, sorted_angles
from formclosure.model.face_affine import FACES
from formclosure.search.constants import (
    COVER_EDGES,
    COVER_STEPS,
    NEIGHBOURS,
    REFINE_EDGES,
    REFINE_REPEATS,
    REFINE_STEPS,
    SIDE_TOL,
)
from formclosure.search.level_test import PAIRS, ROUND_TOL, TIGHTEN_GAP, TIGHTEN_STEPS

_STEPS = np.array(REFINE_STEPS)


@njit
def _upper_bound(a4):
    """Q_f (eq. 6) of four angles: cos(g / 2) for the largest gap g, 0 unless g < pi."""
    g = sorted_angles(a4)[4]
    return _q_f(g) if g < np.pi else 0.0


@njit
def _hull_side(cx, cy, tz, upper, faces, side_tol, level):
    """Least distance from the origin to the upper (lower) hull facets of four points, or a
    distance at most ``level`` as soon as a facet shows that the least one is."""
    best = np.inf
    biggest = 0.0
    for m in range(4):
        biggest = max(biggest, abs(cx[m]), abs(cy[m]), abs(tz[m]))
    for f in range(4):
        i, j, k = faces[f, 0], faces[f, 1], faces[f, 2]
        ux, uy, uz = cx[j] - cx[i], cy[j] - cy[i], tz[j] - tz[i]
        vx, vy, vz = cx[k] - cx[i], cy[k] - cy[i], tz[k] - tz[i]
        nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
        det = nx * cx[i] + ny * cy[i] + nz * tz[i]
        side = nx * cx[f] + ny * cy[f] + nz * tz[f] - det
        size = (abs(nx) + abs(ny) + abs(nz)) * (1.0 + biggest)
        if abs(nz) <= side_tol * size:
            continue
        up = 1.0 if nz > 0 else -1.0
        if upper:
            if not up * side <= side_tol * size:
                continue
            dist = up * det
        else:
            if not up * side >= -side_tol * size:
                continue
            dist = -up * det
        norm = np.sqrt(nx * nx + ny * ny + nz * nz)
        best = min(best, dist / norm if norm > 0 else dist)
        if best <= level:
            break
    return best


@njit
def hull_bounds(angles, points, sets, out):
    """``bounds.hull_bound`` of ``sets (M, 4)`` (edge indices) into ``out``; ``points (E, 2, 3)``
    are both ends ``(cos a, sin a, tau)`` of every edge's wrench segment (``GroupBound``)."""
    hull_bounds_above(angles, points, sets, -np.inf, out)


@njit
def hull_bounds_above(angles, points, sets, level, out):
    """``hull_bounds`` where r(H) exceeds ``level``; elsewhere only some bound at most
    ``level`` (Q_f, then the top facets, then the bottom ones, each skipped once the least so
    far is at most ``level``: most sets of a search end there)."""
    cx = np.empty(4)
    cy = np.empty(4)
    a4 = np.empty(4)
    t_lo = np.empty(4)
    t_hi = np.empty(4)
    faces = FACES_ARRAY
    for s in range(sets.shape[0]):
        for m in range(4):
            e = sets[s, m]
            a4[m] = angles[e]
            cx[m] = points[e, 0, 0]
            cy[m] = points[e, 0, 1]
            t_lo[m] = points[e, 0, 2]
            t_hi[m] = points[e, 1, 2]
        q = _upper_bound(a4)
        if q > level:
            q = min(q, _hull_side(cx, cy, t_hi, True, faces, SIDE_TOL, level))
            if q > level:
                q = min(q, _hull_side(cx, cy, t_lo, False, faces, SIDE_TOL, level))
        out[s] = max(q, 0.0)


FACES_ARRAY = np.ascontiguousarray(FACES)
PAIRS_ARRAY = np.ascontiguousarray(PAIRS)


@njit
def _level_value(c, d, mu, lo, hi):
    """``max over the box of sum_l mu_l f_l`` and its rounding margin (``level_test``)."""
    top = 0.0
    size = 0.0
    scale = 0.0
    for m in range(4):
        coef = 0.0
        for f in range(4):
            coef += mu[f] * c[f, m]
        top += max(coef * lo[m], coef * hi[m])
        size += abs(coef)
        scale = max(scale, abs(lo[m]), abs(hi[m]))
    offset = 0.0
    for f in range(4):
        offset += mu[f] * d[f]
    value = top + offset
    return value, ROUND_TOL * (1.0 + size * scale + abs(offset))


@njit
def _below_level(a4, lo, hi, level, det_rows, normal_rows, normal_z, c, d, mu):
    """``level_test.below_level`` of one set (work arrays passed in)."""
    _face_planes(a4, det_rows, normal_rows, normal_z, 0)
    for sign in (1.0, -1.0):
        for f in range(4):
            n0 = 0.0
            n1 = 0.0
            for m in range(4):
                centre = 0.5 * (lo[m] + hi[m])
                n0 += normal_rows[0, f, 0, m] * centre
                n1 += normal_rows[0, f, 1, m] * centre
            nz = normal_z[0, f]
            norm = np.sqrt(n0 * n0 + n1 * n1 + nz * nz)
            inv = 1.0 / norm if norm > 0.0 else 0.0
            for m in range(4):
                c[f, m] = sign * det_rows[0, f, m] - level * inv * (
                    n0 * normal_rows[0, f, 0, m] + n1 * normal_rows[0, f, 1, m]
                )
            d[f] = -level * inv * nz * nz
        proven = False
        for f in range(4):  # one face alone
            for g in range(4):
                mu[g] = 1.0 if g == f else 0.0
            value, tol = _level_value(c, d, mu, lo, hi)
            if value < -tol:
                proven = True
                break
        for p in range(6):  # the breaks on each pair of faces
            if proven:
                break
            fa, fb = PAIRS_ARRAY[p, 0], PAIRS_ARRAY[p, 1]
            for m in range(4):
                den = c[fa, m] - c[fb, m]
                if den == 0.0:
                    continue
                lam = -c[fb, m] / den
                if not (lam > 0.0 and lam < 1.0):
                    continue
                for g in range(4):
                    mu[g] = 0.0
                mu[fa] = lam
                mu[fb] = 1.0 - lam
                value, tol = _level_value(c, d, mu, lo, hi)
                if value < -tol:
                    proven = True
                    break
        if not proven:
            return False
    return True


@njit
def below_level_all(angles, lo, hi, level, out):
    """``level_test.below_level`` of ``(S, 4)`` sets at levels ``(S,)`` into ``out``."""
    det_rows, normal_rows = np.empty((1, 4, 4)), np.empty((1, 4, 2, 4))
    normal_z, c, d, mu = np.empty((1, 4)), np.empty((4, 4)), np.empty(4), np.empty(4)
    for s in range(angles.shape[0]):
        out[s] = _below_level(
            angles[s], lo[s], hi[s], level[s], det_rows, normal_rows, normal_z, c, d, mu
        )


@njit
def hull_level_bounds(angles, points, sets, level, out):
    """``hull_bounds``, and ``level`` where r(H) exceeds it but the set is proven below it;
    a set above ``level`` with a loose r(H) gets the least level the test proves
    (``level_test.tightened``); a set whose r(H) is at most ``level`` gets some bound at most
    ``level`` (``hull_bounds_above``)."""
    hull_bounds_above(angles, points, sets, level, out)
    det_rows, normal_rows = np.empty((1, 4, 4)), np.empty((1, 4, 2, 4))
    normal_z, c, d, mu = np.empty((1, 4)), np.empty((4, 4)), np.empty(4), np.empty(4)
    a4, t_lo, t_hi = np.empty(4), np.empty(4), np.empty(4)
    for s in range(sets.shape[0]):
        if not out[s] > level:
            continue
        for m in range(4):
            e = sets[s, m]
            a4[m], t_lo[m], t_hi[m] = angles[e], points[e, 0, 2], points[e, 1, 2]
        if _below_level(a4, t_lo, t_hi, level, det_rows, normal_rows, normal_z, c, d, mu):
            out[s] = level
            continue
        bound = out[s]
        for _ in range(TIGHTEN_STEPS):  # halve the gap to the level while the test proves it
            if not bound - level > TIGHTEN_GAP * bound:
                break
            mid = 0.5 * (bound + level)
            if not _below_level(a4, t_lo, t_hi, mid, det_rows, normal_rows, normal_z, c, d, mu):
                break
            bound = mid
        out[s] = bound


@njit
def support_table(cos_a, sin_a, lo, hi, u, table):
    """``GroupBound``'s sparse table of range maxima (``table (L, E, K)``, zeros beyond each
    level's valid starts) in place: the same operations in the same order, one pass a level."""
    n, k_dir = cos_a.shape[0], u.shape[0]
    for e in range(n):
        for k in range(k_dir):
            top, bottom = hi[e] * u[k, 2], lo[e] * u[k, 2]
            x = cos_a[e] * u[k, 0]
            x += sin_a[e] * u[k, 1]
            x += top if top > bottom or top != top else bottom
            table[0, e, k] = x
    width = 1
    for level in range(1, table.shape[0]):
        for e in range(n - 2 * width + 1):
            a, b = table[level - 1, e], table[level - 1, e + width]
            for k in range(k_dir):
                table[level, e, k] = a[k] if a[k] > b[k] or a[k] != a[k] else b[k]
        width *= 2


@njit
def _segment_support(segments, q, u0, u1, u2):
    """Support in ``u`` of segment ``q`` (a row ``(cos a, sin a, tau_min, tau_max)``): its end
    at tau_max when u2 >= 0, else the one at tau_min."""
    return u0 * segments[q, 0] + u1 * segments[q, 1] + u2 * segments[q, 3 if u2 >= 0.0 else 2]


@njit
def _node_support(segments, kept, count, u0, u1, u2):
    """Support in ``u`` of the node's segments ``segments[kept[:count]]``."""
    h = -np.inf
    for i in range(count):
        h = max(h, _segment_support(segments, kept[i], u0, u1, u2))
    return h


@njit
def _keep_near(segments, count, kept, u0, u1, u2, radius):
    """The segments whose support in ``u`` is within ``radius`` of the largest (into
    ``kept``; returns how many)."""
    h = _node_support(segments, ALL_ROWS, count, u0, u1, u2)
    n = 0
    for q in range(count):
        if _segment_support(segments, q, u0, u1, u2) >= h - radius:
            kept[n] = q
            n += 1
    return n


@njit
def group_bounds(table, lengths, directions, points, ranges, parent, out, out_dir, prune):
    """``GroupBound.bound`` of nodes ``ranges (N, 4, 2)`` into ``out`` (and the direction that
    gave it into ``out_dir``).

    ``table (L, E, K)`` is the sparse table of range maxima (level l valid for the first
    ``lengths[l]`` starts), ``points (E, 2, 3)`` both ends of every wrench segment, ``parent
    (N, 3)`` the direction of each node's parent bound.  A node whose bound is already at most
    ``prune`` (at the parent's direction, or on the grid) is not refined further.

    The pattern search of a step size only looks at the segments that can give the support
    anywhere it goes in that step (``_keep_near``): the same value, in fewer products.
    """
    n_dir = directions.shape[0]
    segments = np.empty((REFINE_EDGES, 4))  # the node's edges, when it has few
    kept = np.empty(REFINE_EDGES, dtype=np.int64)
    support = np.empty(n_dir)
    steps = STEPS_ARRAY
    neighbours = NEIGHBOURS_ARRAY
    for p in range(ranges.shape[0]):
        # the node's edges (equal ranges once)
        count = 0
        t2 = 0.0
        for slot in range(4):
            if _same_range(ranges, p, slot):
                continue
            for e in range(ranges[p, slot, 0], ranges[p, slot, 1]):
                if count < REFINE_EDGES:
                    segments[count, 0] = points[e, 0, 0]
                    segments[count, 1] = points[e, 0, 1]
                    segments[count, 2] = points[e, 0, 2]
                    segments[count, 3] = points[e, 1, 2]
                    t2 = max(t2, points[e, 0, 2] ** 2, points[e, 1, 2] ** 2)
                count += 1
        small = count <= REFINE_EDGES
        h0 = np.inf
        if small:
            h0 = _node_support(segments, ALL_ROWS, count, parent[p, 0], parent[p, 1], parent[p, 2])
            if h0 <= prune:
                out[p] = max(h0, 0.0)
                out_dir[p] = parent[p]
                continue
        # the grid: support in every direction, a maximum of two table rows per range
        for k in range(n_dir):
            support[k] = -np.inf
        for slot in range(4):
            if _same_range(ranges, p, slot):
                continue
            length = ranges[p, slot, 1] - ranges[p, slot, 0]
            lv = 0
            while (2 << lv) <= length:
                lv += 1
            row_a = table[lv, ranges[p, slot, 0]]
            row_b = table[lv, ranges[p, slot, 1] - (1 << lv)]
            for k in range(n_dir):
                x = row_a[k] if row_a[k] > row_b[k] else row_b[k]
                support[k] = x if x > support[k] else support[k]
        best = np.inf
        arg = 0
        for k in range(n_dir):
            if support[k] < best:
                best = support[k]
                arg = k
                if best <= prune:  # the node is excluded: its exact bound does not matter
                    break
        u0, u1, u2 = directions[arg, 0], directions[arg, 1], directions[arg, 2]
        if small:
            if h0 < best:
                best = h0
                u0, u1, u2 = parent[p, 0], parent[p, 1], parent[p, 2]
        if small and best > prune:
            size = np.sqrt(1.0 + t2)  # the largest |w| of the node's wrench points
            for step in steps:
                # the directions tried at this step size are within REACH * step of u (each
                # move is at most sqrt(2) step): a segment whose support at u is more than
                # twice that (times |w|) below the largest is not the largest at any of them
                radius = (2.0 * REACH * step + KEEP_TOL) * size
                n_kept = _keep_near(segments, count, kept, u0, u1, u2, radius)
                for _ in range(REFINE_REPEATS):
                    # a tangent basis (t1, t2) at u: t1 = u x r / |u x r|, t2 = u x t1
                    if abs(u0) < 0.9:
                        r0, r1, r2 = 1.0, 0.0, 0.0
                    else:
                        r0, r1, r2 = 0.0, 1.0, 0.0
                    a0, a1, a2 = u1 * r2 - u2 * r1, u2 * r0 - u0 * r2, u0 * r1 - u1 * r0
                    inv = 1.0 / np.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
                    a0, a1, a2 = a0 * inv, a1 * inv, a2 * inv
                    b0, b1, b2 = u1 * a2 - u2 * a1, u2 * a0 - u0 * a2, u0 * a1 - u1 * a0
                    h_best = np.inf
                    w0, w1, w2 = u0, u1, u2
                    for k in range(8):
                        c1, c2 = step * neighbours[k, 0], step * neighbours[k, 1]
                        v0, v1, v2 = (
                            u0 + c1 * a0 + c2 * b0,
                            u1 + c1 * a1 + c2 * b1,
                            u2 + c1 * a2 + c2 * b2,
                        )
                        inv = 1.0 / np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
                        v0, v1, v2 = v0 * inv, v1 * inv, v2 * inv
                        h = _node_support(segments, kept, n_kept, v0, v1, v2)
                        if h < h_best:
                            h_best = h
                            w0, w1, w2 = v0, v1, v2
                    if h_best < best:
                        best = h_best
                        u0, u1, u2 = w0, w1, w2
                    if best <= prune:
                        break
                if best <= prune:
                    break
        out[p] = max(best, 0.0)
        out_dir[p, 0], out_dir[p, 1], out_dir[p, 2] = u0, u1, u2


@njit
def _same_range(ranges, p, slot):
    """Slot ``slot`` of node ``p`` repeats the previous slot's range."""
    return (
        slot > 0
        and ranges[p, slot, 0] == ranges[p, slot - 1, 0]
        and ranges[p, slot, 1] == ranges[p, slot - 1, 1]
    )


STEPS_ARRAY = _STEPS
NEIGHBOURS_ARRAY = np.ascontiguousarray(NEIGHBOURS)
ALL_ROWS = np.arange(REFINE_EDGES)
REACH = REFINE_REPEATS * np.sqrt(2.0)  # how far (a chord, per unit step) one step size moves
KEEP_TOL = 1e-9  # relative slack of that cut for rounding


@njit
def _set_support(points, i0, i1, i2, i3, u):
    h = -np.inf
    for e in (i0, i1, i2, i3):
        for end in range(2):
            h = max(
                h, u[0] * points[e, end, 0] + u[1] * points[e, end, 1] + u[2] * points[e, end, 2]
            )
    return h


@njit
def expand(ranges, out, points, parent, prune):
    """The valid sets (at least three distinct edges) of nodes ``ranges (N, 4, 2)`` whose
    support in their node's direction ``parent (N, 3)`` exceeds ``prune`` (the others are
    bounded below it already).

    Writes rows of ``out (capacity, 4)`` and returns how many; indices non-decreasing within
    equal ranges, as ``search._expand``.
    """
    n = 0
    for p in range(ranges.shape[0]):
        u = parent[p]
        r = ranges[p]
        same1 = r[1, 0] == r[0, 0] and r[1, 1] == r[0, 1]
        same2 = r[2, 0] == r[1, 0] and r[2, 1] == r[1, 1]
        same3 = r[3, 0] == r[2, 0] and r[3, 1] == r[2, 1]
        for i0 in range(r[0, 0], r[0, 1]):
            for i1 in range(i0 if same1 else r[1, 0], r[1, 1]):
                for i2 in range(i1 if same2 else r[2, 0], r[2, 1]):
                    for i3 in range(i2 if same3 else r[3, 0], r[3, 1]):
                        distinct = 1 + (i1 != i0) + (i2 != i1) + (i3 != i2)
                        if distinct >= 3 and _set_support(points, i0, i1, i2, i3, u) > prune:
                            out[n, 0], out[n, 1], out[n, 2], out[n, 3] = i0, i1, i2, i3
                            n += 1
    return n


@njit
def cover_masks(table, level, masks):
    """``GroupBound.cover_masks`` into ``masks (E, W)`` (uint64 words): bit k of edge e is set
    where its support in grid direction k (``table[0, e, k]``) exceeds ``level``."""
    for e in range(masks.shape[0]):
        for w in range(masks.shape[1]):
            masks[e, w] = 0
        row = table[0, e]
        for k in range(row.shape[0]):
            if row[k] > level:
                masks[e, k >> 6] |= np.uint64(1) << np.uint64(k & 63)


@njit
def full_mask(directions, words):
    """Every grid direction's bit set (``words`` uint64 words)."""
    full = np.zeros(words, dtype=np.uint64)
    for k in range(directions):
        full[k >> 6] |= np.uint64(1) << np.uint64(k & 63)
    return full


@njit
def _slot_masks(masks, start, stop, buf, s):
    """``bounds._undominated`` of the masks of edges ``start .. stop - 1`` into ``buf[s]``
    (the same masks in the same order); returns how many."""
    words = masks.shape[1]
    count = 0
    for e in range(start, stop):
        contained = False
        for j in range(count):
            contained = True
            for w in range(words):
                if masks[e, w] & ~buf[s, j, w] != 0:
                    contained = False
                    break
            if contained:
                break
        if contained:
            continue
        kept = 0  # drop the kept masks contained in this one, in order
        for j in range(count):
            inside = True
            for w in range(words):
                if buf[s, j, w] & ~masks[e, w] != 0:
                    inside = False
                    break
            if not inside:
                if kept != j:
                    for w in range(words):
                        buf[s, kept, w] = buf[s, j, w]
                kept += 1
        for w in range(words):
            buf[s, kept, w] = masks[e, w]
        count = kept + 1
    return count


@njit
def _advance(need, depth, buf, row, j, rest):
    """``need[depth + 1] = need[depth] & ~buf[row, j]``: 0 if nothing is left to cover, 1 if
    the slots after this one together cannot cover what is left (``rest[depth + 1]``), 2
    otherwise."""
    left = False
    cut = False
    for w in range(need.shape[1]):
        x = need[depth, w] & ~buf[row, j, w]
        need[depth + 1, w] = x
        if x != 0:
            left = True
            if x & ~rest[depth + 1, w] != 0:
                cut = True
    if not left:
        return 0
    return 1 if cut else 2


@njit
def _excluded(masks, full, r, buf, rest, need, scratch):
    """``GroupBound.excluded`` of one node ``r (4, 2)`` (the same steps as ``bounds._covers``)."""
    size = 0
    for slot in range(4):
        if slot == 0 or r[slot, 0] != r[slot - 1, 0] or r[slot, 1] != r[slot - 1, 1]:
            size += r[slot, 1] - r[slot, 0]
    if size > COVER_EDGES:
        return False
    counts, source, o, c = scratch[0], scratch[1], scratch[2], scratch[3]
    for slot in range(4):
        if slot > 0 and r[slot, 0] == r[slot - 1, 0] and r[slot, 1] == r[slot - 1, 1]:
            source[slot], counts[slot] = source[slot - 1], counts[slot - 1]
        else:
            source[slot] = slot
            counts[slot] = _slot_masks(masks, r[slot, 0], r[slot, 1], buf, slot)
    # the slots by count (a stable insertion sort): o[i] the buffer row of the i-th, c[i] its count
    for i in range(4):
        j = i
        while j > 0 and c[j - 1] > counts[i]:
            o[j], c[j] = o[j - 1], c[j - 1]
            j -= 1
        o[j], c[j] = source[i], counts[i]
    words = full.shape[0]
    for w in range(words):
        rest[4, w] = 0
    for i in range(3, -1, -1):
        for w in range(words):
            x = rest[i + 1, w]
            for j in range(c[i]):
                x |= buf[o[i], j, w]
            rest[i, w] = x
    for w in range(words):
        need[0, w] = full[w]
        if full[w] & ~rest[0, w] != 0:
            return True  # a grid direction no edge of the node covers
    # the four depths written out: one loop over a depth index (``bounds._covers``) took the
    # whole search 5-11 % longer at 32-128 edges
    steps = 0
    for a in range(c[0]):
        steps += 1
        state = _advance(need, 0, buf, o[0], a, rest)
        if state == 0:
            return False
        if state == 1:
            continue
        for b in range(c[1]):
            steps += 1
            state = _advance(need, 1, buf, o[1], b, rest)
            if state == 0:
                return False
            if state == 1:
                continue
            for k in range(c[2]):
                steps += 1
                state = _advance(need, 2, buf, o[2], k, rest)
                if state == 0:
                    return False
                if state == 1:
                    continue
                if steps > COVER_STEPS:
                    return False  # given up: not excluded
                for d in range(c[3]):
                    steps += 1
                    if _advance(need, 3, buf, o[3], d, rest) == 0:
                        return False
    return True


@njit
def excluded(masks, full, ranges, out):
    """``GroupBound.excluded`` of nodes ``ranges (N, 4, 2)`` into ``out`` (``masks`` from
    ``cover_masks`` at the level)."""
    words = full.shape[0]
    buf = np.empty((4, COVER_EDGES, words), dtype=np.uint64)
    rest = np.empty((5, words), dtype=np.uint64)
    need = np.empty((5, words), dtype=np.uint64)
    scratch = np.empty((4, 4), dtype=np.int64)
    for p in range(ranges.shape[0]):
        out[p] = _excluded(masks, full, ranges[p], buf, rest, need, scratch)


@njit
def _emit(chosen, c, allowed, na, need, double, out, total):
    """``bands._completions``: the sets of edges ``chosen[:c]`` and every ``need`` of
    ``allowed[:na]`` (with ``double``, each of the three edges doubled in turn), sorted rows
    into ``out`` while it has room; returns the new count."""
    if need > na:
        return total
    idx = np.empty(3, dtype=np.int64)
    row, t = np.empty(4, dtype=np.int64), np.empty(4, dtype=np.int64)
    for i in range(need):
        idx[i] = i
    while True:
        for i in range(c):
            t[i] = chosen[i]
        for i in range(need):
            t[c + i] = allowed[idx[i]]
        for m in range(3 if double else 1):
            size = c + need
            for i in range(size):
                row[i] = t[i]
            if double:
                row[3] = t[m]
            for i in range(1, 4):  # insertion sort of the row
                x, j = row[i], i
                while j > 0 and row[j - 1] > x:
                    row[j] = row[j - 1]
                    j -= 1
                row[j] = x
            if total < out.shape[0]:
                out[total] = row
            total += 1
        i = need - 1  # the next combination
        while i >= 0 and idx[i] == na - need + i:
            i -= 1
        if i < 0:
            return total
        idx[i] += 1
        for j in range(i + 1, need):
            idx[j] = idx[j - 1] + 1


@njit
def covering_sets(support, level, limit, out, counters):
    """``bands.covering_sets`` from the edges' supports ``support (E, K)`` (E <= 64): the
    sets written to ``out`` (sorted rows, as many as fit, in the reference's order);
    ``counters`` gets how many there are (stopping once more than ``limit``) and the nodes
    the depth-first search visited."""
    n, k_dir = support.shape
    words = (k_dir + 63) >> 6
    one = np.uint64(1)
    masks = np.zeros((n, words), dtype=np.uint64)
    by_dir = np.zeros(k_dir, dtype=np.uint64)  # bit e: edge e covers the direction
    count = np.zeros(k_dir, dtype=np.int64)
    for e in range(n):
        bit, row = one << np.uint64(e), support[e]
        for k in range(k_dir):
            if row[k] > level:
                masks[e, k >> 6] |= one << np.uint64(k & 63)
                by_dir[k] |= bit
                count[k] += 1
    start = np.zeros(n + 2, dtype=np.int64)  # the rarest directions first (a stable counting sort)
    for k in range(k_dir):
        start[count[k] + 1] += 1
    for c in range(1, n + 2):
        start[c] += start[c - 1]
    order = np.empty(k_dir, dtype=np.int64)
    for k in range(k_dir):
        order[start[count[k]]] = k
        start[count[k]] += 1
    full = full_mask(k_dir, words)
    covered = np.zeros((5, words), dtype=np.uint64)
    chosen, excl = np.zeros(5, dtype=np.uint64), np.zeros(5, dtype=np.uint64)
    tried, cand = np.zeros(5, dtype=np.uint64), np.zeros(5, dtype=np.uint64)
    picks = np.empty(4, dtype=np.int64)
    pos = np.zeros(5, dtype=np.int64)
    allowed = np.empty(n, dtype=np.int64)
    total, nodes, depth, enter = 0, 0, 0, True
    while depth >= 0:
        if enter:
            if total > limit:
                break
            enter = False
            nodes += 1
            cand[depth], tried[depth], pos[depth] = 0, 0, 0
            done = True
            for w in range(words):
                if covered[depth, w] != full[w]:
                    done = False
                    break
            if done:
                na = 0
                for e in range(n):
                    if not ((excl[depth] | chosen[depth]) >> np.uint64(e)) & one:
                        allowed[na] = e
                        na += 1
                total = _emit(picks, depth, allowed, na, 4 - depth, False, out, total)
                total = _emit(picks, depth, allowed, na, 3 - depth, True, out, total)
            else:
                for t in range(k_dir):
                    k = order[t]
                    if not (covered[depth, k >> 6] >> np.uint64(k & 63)) & one:
                        cand[depth] = by_dir[k] & ~excl[depth] & ~chosen[depth]
                        break
                if depth == 3:  # the last pick: the candidates that finish the cover
                    for e in range(n):
                        if not (cand[depth] >> np.uint64(e)) & one:
                            continue
                        finished = True
                        for w in range(words):
                            if covered[depth, w] | masks[e, w] != full[w]:
                                finished = False
                                break
                        if finished:
                            picks[3] = e
                            total = _emit(picks, 4, allowed, 0, 0, False, out, total)
                    cand[depth] = 0
        while pos[depth] < n and not (cand[depth] >> np.uint64(pos[depth])) & one:
            pos[depth] += 1
        if pos[depth] == n:
            depth -= 1
            continue
        e = pos[depth]
        pos[depth] += 1
        bit = one << np.uint64(e)
        picks[depth] = e
        chosen[depth + 1] = chosen[depth] | bit
        excl[depth + 1] = excl[depth] | tried[depth]  # the candidates tried before it
        tried[depth] |= bit
        for w in range(words):
            covered[depth + 1, w] = covered[depth, w] | masks[e, w]
        depth += 1
        enter = True
    counters[0], counters[1] = total, nodes


@njit
def band_sets(support, angles, points, level, limit, out, ub, counters):
    """``covering_sets`` at ``level`` and their bounds (``hull_level_bounds``): the sets
    bounded above ``level`` first in ``out`` and ``ub`` (in listing order); ``counters``: how
    many sets the band has, the nodes visited, how many are above ``level``."""
    covering_sets(support, level, limit, out, counters)
    total = counters[0]
    counters[2] = 0
    if total > limit or total > out.shape[0]:
        return
    hull_level_bounds(angles, points, out[:total], level, ub)
    kept = 0
    for i in range(total):
        if ub[i] > level:
            out[kept] = out[i]
            ub[kept] = ub[i]
            kept += 1
    counters[2] = kept
