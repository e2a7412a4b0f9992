"""Closed triangle meshes: the checks and repairs a solid part needs before its faces are found.

``clean_mesh`` merges repeated vertices, drops triangles with a repeated vertex and repeated
triangles, refuses a mesh that is not closed, not manifold, not orientable or of no volume
(one line naming the first place), orients every triangle outward, and keeps the largest body
when the mesh holds several.  Every repair is one note.  All of it is vectorised (sorted edge
keys, sparse connected components), so a mesh of a million triangles is checked in seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from formclosure.base.errors import InvalidPolyhedron, LimitExceeded

MAX_TRIANGLES = 20_000_000  # a mesh beyond this is refused before it is looked at
MERGE_TOLERANCE = 1e-12  # vertices this close (relative to the mesh's size) are one


@dataclass(frozen=True)
class CleanMesh:
    """A closed, manifold, outward-oriented triangle mesh of one body."""

    vertices: np.ndarray  # (V, 3)
    triangles: np.ndarray  # (T, 3) vertex indices, counter-clockwise seen from outside
    source_triangles: np.ndarray  # (T,) each triangle's index in the input
    volume: float
    center: np.ndarray  # the volume centroid (uniform density)
    notes: tuple[str, ...]


def _at(point: np.ndarray) -> str:
    return "(" + ", ".join(f"{x:.6g}" for x in point) + ")"


def _checked_arrays(vertices, triangles) -> tuple[np.ndarray, np.ndarray]:
    try:
        v = np.asarray(vertices, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidPolyhedron(f"vertices must be triples of numbers: {exc}") from None
    try:
        t = np.asarray(triangles)
    except (TypeError, ValueError) as exc:
        raise InvalidPolyhedron(f"triangles must be triples of vertex indices: {exc}") from None
    if v.ndim != 2 or v.shape[1] != 3:
        raise InvalidPolyhedron(f"vertices must have shape (n, 3), got {v.shape}")
    if t.ndim != 2 or t.shape[1] != 3:
        raise InvalidPolyhedron(f"triangles must have shape (m, 3), got {t.shape}")
    if len(t) > MAX_TRIANGLES:
        raise LimitExceeded(
            f"the mesh has {len(t):,} triangles; the limit is {MAX_TRIANGLES:,} (decimate it)"
        )
    if len(t) < 4:
        raise InvalidPolyhedron(f"the mesh has {len(t)} triangles; a closed solid needs four")
    if t.dtype.kind not in "iu":
        if t.dtype.kind != "f" or not np.all(np.isfinite(t)) or np.any(t != np.round(t)):
            raise InvalidPolyhedron("triangles must hold integer vertex indices")
        t = t.astype(np.int64)
    t = t.astype(np.int64, copy=False)
    if t.min() < 0 or t.max() >= len(v):
        k = int(np.argmax((t < 0).any(axis=1) | (t >= len(v)).any(axis=1)))
        raise InvalidPolyhedron(
            f"triangle {k + 1} refers to vertex {t[k].tolist()}; there are {len(v)} vertices"
        )
    bad = np.flatnonzero(~np.isfinite(v).all(axis=1))
    used = np.zeros(len(v), dtype=bool)
    used[t.ravel()] = True
    bad = bad[used[bad]]
    if bad.size:
        k = int(bad[0])
        raise InvalidPolyhedron(f"vertex {k + 1} is {v[k].tolist()}: coordinates must be finite")
    return v, t


def _used(t: np.ndarray, count: int) -> np.ndarray:
    """The vertices the triangles use, in order (a mask: O(n), no sort)."""
    mask = np.zeros(count, dtype=bool)
    mask[t.ravel()] = True
    return np.flatnonzero(mask)


def _groups(keys: np.ndarray):
    """Rows of equal ``keys (n, k)`` (integers): the order that sorts them, where each group
    starts in that order, and each row's group (faster than ``np.unique(axis=0)``)."""
    order = np.lexsort(keys.T[::-1])
    sorted_keys = keys[order]
    new = np.r_[True, np.any(sorted_keys[1:] != sorted_keys[:-1], axis=1)]
    group = np.empty(len(keys), dtype=np.int64)
    group[order] = np.cumsum(new) - 1
    return order, np.flatnonzero(new), group


def _merge_vertices(v: np.ndarray, t: np.ndarray, size: float, notes: list[str]):
    """Vertices closer than ``MERGE_TOLERANCE * size`` become one (a grid of that spacing,
    rounded: exact repeats, as STL writes them, always merge), numbered by first use."""
    used = _used(t, len(v))
    step = MERGE_TOLERANCE * size if size > 0 else 1.0
    keys = np.round((v[used] - v[used].min(axis=0)) / step).astype(np.int64)
    order, starts, group = _groups(keys)
    first = np.full(len(starts), len(used), dtype=np.int64)  # each group's first member
    np.minimum.at(first, group, np.arange(len(used)))
    rank = np.empty(len(starts), dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(starts))
    remap = np.zeros(len(v), dtype=np.int64)
    remap[used] = rank[group]
    merged = len(used) - len(starts)
    if merged:
        notes.append(f"merged {merged:,} repeated vertices")
    return v[used][np.sort(first)], remap[t]


def _drop_degenerate(t: np.ndarray, source: np.ndarray, notes: list[str]):
    """Triangles with a repeated vertex, and repeated triangles (the same three vertices)."""
    repeated = (t[:, 0] == t[:, 1]) | (t[:, 1] == t[:, 2]) | (t[:, 0] == t[:, 2])
    if repeated.any():
        notes.append(f"dropped {int(repeated.sum()):,} degenerate triangles (a repeated vertex)")
        t, source = t[~repeated], source[~repeated]
    order, starts, _ = _groups(np.sort(t, axis=1))
    if len(starts) < len(t):
        notes.append(f"dropped {len(t) - len(starts):,} repeated triangles")
        first = np.sort(order[starts])  # (lexsort is stable: the first in the file)
        t, source = t[first], source[first]
    return t, source


def _edges(t: np.ndarray):
    """Per directed edge (3 per triangle): its undirected key, and which way it runs."""
    a = t[:, [0, 1, 2]].ravel()
    b = t[:, [1, 2, 0]].ravel()
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    return lo, hi, a < b


def _check_closed(v: np.ndarray, t: np.ndarray):
    """Every edge in exactly two triangles: the pairs of triangles that share an edge, and
    whether the two run it the same way (inconsistent winding)."""
    lo, hi, forward = _edges(t)
    key = lo * len(v) + hi
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    starts = np.flatnonzero(np.r_[True, sorted_key[1:] != sorted_key[:-1]])
    counts = np.diff(np.r_[starts, len(key)])
    if np.any(counts == 1):
        open_edges = starts[counts == 1]
        e = order[open_edges[0]]
        raise InvalidPolyhedron(
            f"the mesh is not closed: {len(open_edges):,} open edges, the first at "
            f"{_at(0.5 * (v[lo[e]] + v[hi[e]]))} (fill its holes, or export it as a solid)"
        )
    if np.any(counts > 2):
        shared = starts[counts > 2]
        e = order[shared[0]]
        raise InvalidPolyhedron(
            f"the mesh is not manifold: {len(shared):,} edges are shared by more than two "
            f"triangles, the first at {_at(0.5 * (v[lo[e]] + v[hi[e]]))}"
        )
    first, second = order[starts], order[starts + 1]
    same_way = forward[first] == forward[second]
    return first // 3, second // 3, same_way


def _orient(t: np.ndarray, pair_a, pair_b, same_way, v: np.ndarray):
    """Flip triangles so that every shared edge is run both ways; per body (edge-connected
    set of triangles), the labels and how many were flipped.  A body that cannot be oriented
    (a Moebius strip, a Klein bottle) is refused."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n = len(t)
    # the doubled graph: node k is triangle k as given, node k + n the triangle flipped; two
    # triangles that run their shared edge the same way need opposite states
    rows = np.r_[pair_a, pair_a + n]
    cols = np.r_[np.where(same_way, pair_b + n, pair_b), np.where(same_way, pair_b, pair_b + n)]
    graph = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(2 * n, 2 * n))
    _, label = connected_components(graph, directed=False)
    if np.any(label[:n] == label[n:]):
        k = int(np.argmax(label[:n] == label[n:]))
        raise InvalidPolyhedron(
            f"the mesh is not orientable: triangle {k + 1} at {_at(v[t[k]].mean(axis=0))} "
            "cannot face one way"
        )
    body_key = np.minimum(label[:n], label[n:])
    flip = label[:n] != body_key  # each body takes the orientation of its lower label
    t = np.where(flip[:, None], t[:, ::-1], t)
    _, body = np.unique(body_key, return_inverse=True)
    return t, body.ravel(), flip


def _volumes(v: np.ndarray, t: np.ndarray, body: np.ndarray, bodies: int):
    """Per body: signed volume and first moments about the mesh's reference point."""
    ref = v.mean(axis=0)
    a, b, c = v[t[:, 0]] - ref, v[t[:, 1]] - ref, v[t[:, 2]] - ref
    six = np.einsum("ij,ij->i", a, np.cross(b, c))  # 6 x the tetrahedron's signed volume
    vol = np.bincount(body, six, bodies) / 6.0
    moment = np.stack(
        [np.bincount(body, six * (a + b + c)[:, k], bodies) / 24.0 for k in range(3)], axis=1
    )
    return vol, moment, ref


def closed_mesh(vertices, triangles) -> tuple[np.ndarray, np.ndarray]:
    """The checks of ``clean_mesh`` a closed surface needs (a keep-out zone's): repeated
    vertices merged, degenerate and repeated triangles dropped, closed and manifold; any
    number of bodies, either winding.  ``(vertices, triangles)``."""
    v, t = _checked_arrays(vertices, triangles)
    used = v[_used(t, len(v))]
    with np.errstate(over="ignore", invalid="ignore"):
        size = float(np.max(used.max(axis=0) - used.min(axis=0)))
    if not 0.0 < size < np.inf:
        raise InvalidPolyhedron("the mesh spans no volume a float holds")
    v, t = _merge_vertices(v, t, size, [])
    t, _ = _drop_degenerate(t, np.arange(len(t)), [])
    _check_closed(v, t)
    return v, t


def clean_mesh(vertices, triangles) -> CleanMesh:
    """The checked, repaired, outward-oriented mesh of the largest body (see the module)."""
    v, t = _checked_arrays(vertices, triangles)
    notes: list[str] = []
    used = v[_used(t, len(v))]
    lo, hi = used.min(axis=0), used.max(axis=0)
    with np.errstate(over="ignore", invalid="ignore"):
        size = float(np.max(hi - lo))
    if not np.isfinite(size):
        raise InvalidPolyhedron(
            f"the mesh spans {lo.tolist()} to {hi.tolist()}: more than a float holds; scale it"
        )
    if size <= 0.0:
        raise InvalidPolyhedron("the mesh has zero volume: all its vertices are one point")
    spread = np.linalg.svd((used - used.mean(axis=0)) / size, compute_uv=False)
    if spread[-1] <= 1e-9 * np.sqrt(len(used)):
        raise InvalidPolyhedron(
            "the mesh has zero volume: its vertices lie in one plane (a solid part is needed)"
        )
    v, t = _merge_vertices(v, t, size, notes)
    source = np.arange(len(t))
    t, source = _drop_degenerate(t, source, notes)
    if len(t) < 4:
        raise InvalidPolyhedron(f"the mesh has {len(t)} distinct triangles; a solid needs four")
    pair_a, pair_b, same_way = _check_closed(v, t)
    t, body, flip = _orient(t, pair_a, pair_b, same_way, v)
    from formclosure.geometry.intersect import first_crossing

    crossing = first_crossing(v, t)
    if crossing is not None:
        i, j = crossing
        raise InvalidPolyhedron(
            f"the mesh intersects itself: triangles at {_at(v[t[i]].mean(axis=0))} and "
            f"{_at(v[t[j]].mean(axis=0))} cross (repair it in the CAD program)"
        )
    bodies = int(body.max()) + 1
    vol, moment, ref = _volumes(v, t, body, bodies)
    # each body outward: a negative volume turns the whole body over
    outward = vol < 0
    if outward.any():
        t = np.where(outward[body][:, None], t[:, ::-1], t)
        flip = flip ^ outward[body]
        vol = np.abs(vol)
        moment = np.where(outward[:, None], -moment, moment)
    turned = int(min(flip.sum(), (~flip).sum()))
    if turned:
        notes.append(f"turned {turned:,} triangles of inconsistent winding")
    keep = int(np.argmax(vol))
    if vol[keep] <= 1e-12 * size**3:
        raise InvalidPolyhedron(
            "the mesh has zero volume (a flat or collapsed shape); a solid part is needed"
        )
    if bodies > 1:
        others = np.delete(vol, keep)
        notes.append(
            f"the mesh holds {bodies} bodies; the largest by volume is used, the other "
            f"{bodies - 1} (volumes up to {others.max():.4g}) are ignored"
        )
        inside = body == keep
        t, source = t[inside], source[inside]
        used_v = _used(t, len(v))
        remap = np.full(len(v), -1, dtype=np.int64)
        remap[used_v] = np.arange(len(used_v))
        v, t = v[used_v], remap[t]
    center = ref + moment[keep] / vol[keep]
    v.setflags(write=False)
    t.setflags(write=False)
    return CleanMesh(v, t, source, float(vol[keep]), center, tuple(notes))
