"""Does a closed triangle mesh cross itself?  Vectorised: candidate pairs of triangles from a
uniform grid of their bounding boxes, then the interval test of Moeller (1997) on each pair.

Pairs that share a vertex are neighbours on the surface and are not tested (a mesh folded
through itself at a shared vertex is not detected); coplanar pairs are not tested either
(the planar faces are merged from coplanar triangles, and two of them overlapping inside one
plane would need a second surface there, which the closedness check already refuses).
"""

from __future__ import annotations

import numpy as np

from formclosure.base.backend import backend_in_use

MAX_PAIRS = 40_000_000  # candidate pairs tested at once (about 2 GB of work arrays at most)
CELL_SCALE = 1.0  # grid cells are this many median bounding-box extents wide


def first_crossing(vertices: np.ndarray, triangles: np.ndarray, backend=None):
    """A pair ``(i, j)`` of triangles that cross each other (the first found), or None.
    Compiled (``geometry/kernels/_intersect``) unless the backend is ``numpy``."""
    p = np.ascontiguousarray(vertices[triangles])  # (T, 3, 3)
    lo, hi = p.min(axis=1), p.max(axis=1)
    extent = (hi - lo).max(axis=1)
    size = float((vertices.max(axis=0) - vertices.min(axis=0)).max())
    h = CELL_SCALE * max(float(np.median(extent)), 1e-9 * size)
    grid = _grid(lo, hi, h)
    if grid is None:
        return None
    c0, cell, owner, starts, sizes = grid
    if backend_in_use(backend) == "compiled":
        from formclosure.geometry.kernels import _intersect

        i, j = _intersect.first_crossing(
            p.reshape(-1, 9),
            np.ascontiguousarray(triangles, dtype=np.int64),
            lo,
            hi,
            c0,
            cell,
            owner,
            starts,
            sizes,
            1e-12 * size,
        )
        return None if i < 0 else (int(i), int(j))
    pairs = _pairs(c0, cell, owner, starts, sizes)
    i, j = pairs[:, 0], pairs[:, 1]
    # boxes must overlap; neighbours (a shared vertex) are not tested
    overlap = np.all((lo[i] <= hi[j]) & (lo[j] <= hi[i]), axis=1)
    i, j = i[overlap], j[overlap]
    ti, tj = triangles[i], triangles[j]
    shared = np.zeros(len(i), dtype=bool)
    for a in range(3):
        shared |= (ti[:, a : a + 1] == tj).any(axis=1)
    i, j = i[~shared], j[~shared]
    step = MAX_PAIRS // 8
    for start in range(0, len(i), step):
        a, b = i[start : start + step], j[start : start + step]
        hit = _cross(p[a], p[b], size)
        if hit.any():
            k = int(np.argmax(hit))
            return int(min(a[k], b[k])), int(max(a[k], b[k]))
    return None


def _grid(lo: np.ndarray, hi: np.ndarray, h: float):
    """Every triangle's box entered in every grid cell (of width ``h``) it meets, sorted by
    cell: the boxes' lowest cells ``c0``, and per entry its cell and triangle, with the
    groups of one cell holding two or more (``starts``, ``sizes``); None when the entries
    or pairs would exceed the limits (a pathological mesh: the check is skipped)."""
    origin = lo.min(axis=0)
    c0 = np.floor((lo - origin) / h).astype(np.int64)
    c1 = np.floor((hi - origin) / h).astype(np.int64)
    span = c1 - c0 + 1
    count = np.prod(span, axis=1)
    total = int(count.sum())
    if total > 4 * MAX_PAIRS:
        return None
    owner = np.repeat(np.arange(len(lo)), count)
    offset = np.arange(total) - np.repeat(np.cumsum(count) - count, count)
    sy, sz = np.repeat(span[:, 1], count), np.repeat(span[:, 2], count)
    cell = np.repeat(c0, count, axis=0) + np.stack(
        [offset // (sy * sz), (offset // sz) % sy, offset % sz], axis=1
    )
    dims = cell.max(axis=0) + 1
    key = (cell[:, 0] * dims[1] + cell[:, 1]) * dims[2] + cell[:, 2]
    order = np.argsort(key, kind="stable")
    key, owner, cell = key[order], owner[order], np.ascontiguousarray(cell[order])
    starts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    sizes = np.diff(np.r_[starts, len(key)])
    many = sizes > 1
    starts, sizes = starts[many], sizes[many]
    if int((sizes * (sizes - 1) // 2).sum()) > MAX_PAIRS:
        return None
    return c0, cell, owner, starts.astype(np.int64), sizes.astype(np.int64)


def _pairs(c0, cell, owner, starts, sizes) -> np.ndarray:
    """The pairs ``(i, j)`` of triangles entered in one cell, each once: in the lowest cell
    both boxes meet."""
    out = []
    for s in np.unique(sizes).tolist():  # groups of one size together: pairs by broadcasting
        first = starts[sizes == s]
        a, b = np.triu_indices(s, 1)
        i = owner[first[:, None] + a[None, :]].ravel()
        j = owner[first[:, None] + b[None, :]].ravel()
        here = np.repeat(cell[first], len(a), axis=0)
        keep = np.all(np.maximum(c0[i], c0[j]) == here, axis=1)
        out.append(np.stack([i[keep], j[keep]], axis=1))
    return np.concatenate(out) if out else np.zeros((0, 2), dtype=np.int64)


def _cross(t1: np.ndarray, t2: np.ndarray, size: float) -> np.ndarray:
    """``(N,)``: the triangles ``t1[k]`` and ``t2[k]`` (``(N, 3, 3)``) cross (Moeller's
    interval test; touching within ``1e-12 * size`` does not count, nor coplanar pairs)."""
    eps = 1e-12 * size
    n1 = np.cross(t1[:, 1] - t1[:, 0], t1[:, 2] - t1[:, 0])
    n2 = np.cross(t2[:, 1] - t2[:, 0], t2[:, 2] - t2[:, 0])
    n1 /= np.maximum(np.linalg.norm(n1, axis=1), 1e-300)[:, None]
    n2 /= np.maximum(np.linalg.norm(n2, axis=1), 1e-300)[:, None]
    d2 = np.einsum("nj,nkj->nk", n1, t2 - t1[:, :1])  # t2's corners from t1's plane
    d1 = np.einsum("nj,nkj->nk", n2, t1 - t2[:, :1])
    d2 = np.where(np.abs(d2) <= eps, 0.0, d2)
    d1 = np.where(np.abs(d1) <= eps, 0.0, d1)
    apart = (np.all(d2 > 0, 1) | np.all(d2 < 0, 1)) | (np.all(d1 > 0, 1) | np.all(d1 < 0, 1))
    coplanar = np.all(d1 == 0, axis=1) | np.all(d2 == 0, axis=1)
    live = ~apart & ~coplanar
    out = np.zeros(len(t1), dtype=bool)
    if not live.any():
        return out
    k = np.flatnonzero(live)
    line = np.cross(n1[k], n2[k])
    a1, b1 = _interval(t1[k], d1[k], line)
    a2, b2 = _interval(t2[k], d2[k], line)
    out[k] = (np.minimum(b1, b2) - np.maximum(a1, a2)) > eps
    return out


def _interval(t: np.ndarray, d: np.ndarray, line: np.ndarray):
    """Where the intersection line of the two planes crosses triangle ``t`` (corners at signed
    distances ``d`` from the other plane): the interval of its projections on ``line``."""
    proj = np.einsum("nkj,nj->nk", t, line)
    lo = np.full(len(t), np.inf)
    hi = np.full(len(t), -np.inf)
    for a, b in ((0, 1), (1, 2), (2, 0)):
        da, db = d[:, a], d[:, b]
        cross = (da * db < 0) | (da == 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            f = np.where(da * db < 0, da / (da - db), 0.0)
        x = proj[:, a] + f * (proj[:, b] - proj[:, a])
        lo = np.where(cross, np.minimum(lo, x), lo)
        hi = np.where(cross, np.maximum(hi, x), hi)
    return lo, hi
