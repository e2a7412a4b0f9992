"""Frictional grasps (MATH.md "Friction"): two to four contacts, each pushing within its friction
cone, and the certified optimum of the largest origin-centred ball in the hull of their
primitive wrenches.

A contact on a table row with inward normal ``n`` (angle ``a``), tangent ``t`` (``n`` turned by
+90 degrees), scaled torque ``tau`` and friction coefficient ``mu`` has the two primitive
wrenches ``w± = (n ± mu t, tau ∓ mu delta)`` (unit normal force, the L1 metric), ``delta`` the
scaled signed distance from the centre to the edge's line (``EdgeTable.distances``).  Moving the
contact moves both along the torque axis: one parameter per contact, as without friction.

The bound of a box of placements (each contact's torque in an interval) is the ball of the hull
of every wrench at both ends of its interval: each wrench of a placement in the box is a convex
combination of those two, so no placement in the box has a larger ball.  The search is a
best-first branch and bound over (edge set, box) nodes keyed by that bound; the incumbent is the
best box centre evaluated; the proof is complete when no open node's bound exceeds it by more
than ``GAP``.
"""

from __future__ import annotations

import heapq
import itertools
import math
import time
from dataclasses import dataclass, field
from functools import cache

import numpy as np

from formclosure.edge_table import MAX_TORQUE, EdgeTable
from formclosure.errors import (
    InvalidEdgeSet,
    InvalidEdgeTable,
    InvalidFriction,
    InvalidTolerance,
    LimitExceeded,
)

CONTACTS = (2, 3, 4)
GAP = 1e-9  # a node whose bound exceeds the incumbent by at most this is proven
SUPPORT_TOL = 1e-11  # a point this far (relative) beyond a plane still lies on it
BATCH = 64  # nodes split per vectorised step
CHUNK = 2048  # sets or boxes bounded per kernel call (memory: CHUNK x triples x points)
CERTIFY_DEPTH = 3  # a node split this many times per contact tries the structure certificate
DEFAULT_TIME_LIMIT = 60.0  # seconds, when optimal_grasp is given none (ridges prove slowly)
MAX_OPEN = 2_000_000  # open nodes (about 0.5 GiB): beyond, the search stops with its gap
MAX_SETS = 2_000_000  # edge sets bounded at the start (about 0.2 GiB of boxes)


def check_friction(mu) -> float:
    """The friction coefficient as a float, or a typed error saying what is wrong."""
    try:
        value = float(mu)
    except (TypeError, ValueError):
        raise InvalidFriction(f"friction must be a number >= 0, got {mu!r}") from None
    if not np.isfinite(value) or value < 0.0:
        raise InvalidFriction(f"friction must be a finite number >= 0, got {mu!r}")
    return value


def check_contacts(k) -> int:
    if isinstance(k, bool) or not isinstance(k, int | np.integer) or int(k) not in CONTACTS:
        raise InvalidFriction(f"contacts must be 2, 3 or 4, got {k!r}")
    return int(k)


def check_options(search: str, method: str, tolerance) -> None:
    """What the frictional search does not do says so."""
    if search == "paper":
        raise InvalidFriction(
            "search='paper' is the paper's Algorithm 1, for four frictionless contacts; "
            "friction and other contact counts use search='best-first'"
        )
    if method != "analytic":
        raise InvalidFriction(
            f"method={method!r} solves frictionless edge sets; the frictional search bounds "
            "its boxes itself (use method='analytic')"
        )
    if tolerance is not None:
        raise InvalidTolerance(
            "a locator tolerance needs four frictionless contacts: with friction a box's "
            "least Q need not be at its corners (MATH.md, 'Friction'), so no proven worst "
            "case is built for it yet; solve without a tolerance"
        )


def cone_forces(angles: np.ndarray, mu: float) -> np.ndarray:
    """``(..., 2, 2)``: the unit-normal-force cone edges ``n + mu t`` and ``n - mu t``."""
    c, s = np.cos(angles), np.sin(angles)
    plus = np.stack([c - mu * s, s + mu * c], axis=-1)
    minus = np.stack([c + mu * s, s - mu * c], axis=-1)
    return np.stack([plus, minus], axis=-2)


def wrenches(angles, distances, torques, mu: float) -> np.ndarray:
    """``(..., 2k, 3)``: the primitive wrenches of contacts ``(..., k)``, ``w+`` then ``w-`` of
    each contact in turn."""
    f = cone_forces(np.asarray(angles, dtype=float), mu)  # (..., k, 2, 2)
    tau = np.asarray(torques, dtype=float)[..., None] + mu * np.stack(
        [-distances, distances], axis=-1
    )  # (..., k, 2)
    w = np.concatenate([f, tau[..., None]], axis=-1)  # (..., k, 2, 3)
    return w.reshape(*w.shape[:-3], -1, 3)


def box_wrenches(angles, distances, lo, hi, mu: float) -> np.ndarray:
    """``(..., 4k, 3)``: every contact's two wrenches at both ends of its torque interval."""
    both = np.stack([wrenches(angles, distances, lo, mu), wrenches(angles, distances, hi, mu)])
    return np.moveaxis(both, 0, -2).reshape(*both.shape[1:-2], -1, 3)


@cache
def _triples(m: int) -> np.ndarray:
    return np.array(list(itertools.combinations(range(m), 3)), dtype=np.int64)


def ball_radius(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The radius of the largest origin-centred ball in the hull of ``points (B, m, 3)``, and
    the index (into ``_triples(m)``) of a facet at that distance.

    Every plane through three of the points that has all of them on one side is a facet's
    plane, and the hull is the intersection of those half-spaces: the radius is the least
    signed distance from the origin to them (negative: the origin is outside; 0 for a flat
    hull, whose plane supports it from both sides).  Returned clamped at 0.
    """
    radius, facet = _nearest_facet(points)
    return np.maximum(radius, 0.0), facet


def _nearest_facet(points):
    b, m, _ = points.shape
    tri = _triples(m)
    a = points[:, tri[:, 0]]
    normal = np.cross(points[:, tri[:, 1]] - a, points[:, tri[:, 2]] - a)  # (B, T, 3)
    norm = np.sqrt((normal * normal).sum(axis=2))
    offset = (normal * a).sum(axis=2)
    side = np.matmul(normal, points.transpose(0, 2, 1)) - offset[..., None]  # (B, T, m)
    scale = np.abs(points).max(axis=(1, 2))[:, None]
    eps = SUPPORT_TOL * norm * scale
    plane = norm > 1e-13 * scale * scale  # three points not on one line
    with np.errstate(divide="ignore", invalid="ignore"):
        signed = offset / norm
    below = plane & (side.max(axis=2) <= eps)
    above = plane & (side.min(axis=2) >= -eps)
    dist = np.minimum(np.where(below, signed, np.inf), np.where(above, -signed, np.inf))
    facet = np.argmin(dist, axis=1)
    radius = dist[np.arange(b), facet]
    return np.where(np.isfinite(radius), radius, 0.0), facet


def _chunked(fn, *arrays):
    n = len(arrays[0])
    outs = [fn(*(x[i : i + CHUNK] for x in arrays)) for i in range(0, max(n, 1), CHUNK)]
    return tuple(np.concatenate(parts) for parts in zip(*outs, strict=True))


def quality(angles, distances, torques, mu: float) -> np.ndarray:
    """Q of the grasps ``(S, k)``: the ball radius of their ``2k`` primitive wrenches."""
    w = wrenches(angles, distances, torques, mu)
    return _chunked(lambda x: ball_radius(x), w)[0]


def box_bound(angles, distances, lo, hi, mu: float) -> tuple[np.ndarray, np.ndarray]:
    """An upper bound on Q over each box ``lo <= tau <= hi`` (rows of ``(S, k)``), and per box
    the contact whose interval the nearest facet of the bounding hull comes from (the one to
    split, -1 when that facet is exact)."""
    w = box_wrenches(angles, distances, lo, hi, mu)
    bound, facet = _chunked(ball_radius, w)
    k = angles.shape[-1]
    contacts = _triples(4 * k)[facet] // 4  # (S, 3): the facet's points' contacts
    width = np.take_along_axis(hi - lo, contacts, axis=1)
    pick = np.take_along_axis(contacts, np.argmax(width, axis=1)[:, None], axis=1)[:, 0]
    widest = np.argmax(hi - lo, axis=1)
    top = (hi - lo).max(axis=1)
    # a facet whose contacts are (nearly) placed already: split the widest interval instead
    pick = np.where(width.max(axis=1) >= 1e-3 * top, pick, widest)
    return bound, np.where(top > 0.0, pick, -1)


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
    certify: bool = True  # try the structure certificate on every node popped
    certificates: int = 0  # tried
    certified: int = 0  # nodes it closed
    _count: itertools.count = field(default_factory=itertools.count)

    def __post_init__(self):
        self.angles, self.distances, lo, hi = table_columns(self.table)
        self.lo, self.hi = lo[self.sets], hi[self.sets]
        self.a, self.d = self.angles[self.sets], self.distances[self.sets]
        n = len(self.sets)
        self.best_q = np.zeros(n)  # per set: the best centre's Q
        self.best_torques = 0.5 * (self.lo + self.hi)
        self.pruned = np.zeros(n)  # per set: the largest bound of a node dropped
        self._add(np.arange(n), self.lo, self.hi)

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

    def _certified(self, node) -> bool:
        """The node's box proven below the level by its facet structure (then dropped)."""
        s, lo, hi = node[2], node[3], node[4]
        level = float(self.level([s])[0]) + self.gap
        self.certificates += 1
        combine = node[6] % len(lo) == 0  # (the linear programme on every k-th level)
        if structure_bound_below(self.a[s], self.d[s], lo, hi, self.mu, level, combine):
            self.pruned[s] = max(self.pruned[s], level)
            self.certified += 1
            return True
        return False

    def upper_bound(self) -> np.ndarray:
        """Per set: no placement has Q above this (the largest bound open or dropped)."""
        out = np.maximum(self.best_q, self.pruned)
        for bound, _, s, *_ in self.queue:
            out[s] = max(out[s], -bound)
        return out

    def step(self) -> bool:
        """Split up to ``BATCH`` of the best open nodes at the middle of the chosen interval and
        bound the halves; False when the proof is complete."""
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
            if self.certify and node[6] >= CERTIFY_DEPTH * len(node[3]) and self._certified(node):
                continue
            popped.append(node)
        if not popped:
            return False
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
        "certified": state.certified,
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


def edge_sets_of(table: EdgeTable, edges, k: int | None = None) -> np.ndarray:
    """``(1, k)``: the rows of the given contact edges (labels or indices, repeats allowed)."""
    if isinstance(edges, str) or len(edges) not in CONTACTS:
        raise InvalidEdgeSet(f"give two, three or four contact edges, got {edges!r}")
    return np.array([[table.index(e) for e in edges]], dtype=np.int64)


def _facets_at(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The supporting planes through three of ``points (m, 3)``: triples ``(F, 3)`` and the
    orientation ``(F,)`` (+1: the hull on the side ``N . x <= N . w_i``)."""
    tri = _triples(len(points))
    a = points[tri[:, 0]]
    normal = np.cross(points[tri[:, 1]] - a, points[tri[:, 2]] - a)
    norm = np.sqrt((normal * normal).sum(axis=1))
    side = normal @ points.T - (normal * a).sum(axis=1)[:, None]
    scale = np.abs(points).max()
    eps = SUPPORT_TOL * norm * scale
    plane = norm > 1e-13 * scale * scale
    below = plane & (side.max(axis=1) <= eps[:, None].ravel())
    above = plane & (side.min(axis=1) >= -eps)
    keep = below | above
    return tri[keep], np.where(below[keep], 1.0, -1.0)


def structure_bound_below(
    angles, distances, lo, hi, mu: float, level: float, combine: bool = True
) -> bool:
    """True when no placement in the box ``lo <= tau <= hi`` of one set has Q above ``level``,
    proven from the facet structure at the box's centre (MATH.md, "Friction": for a fixed
    structure the facet constraints ``det >= q |N|`` are second-order cones).

    The facets at the centre that stay supporting planes over the whole box bound Q there
    (``Q <= dist_f``; each ``N . (w_m - w_i)`` is affine in the torques, so its largest value
    on the box is exact).  ``dist_f >= level`` asks ``g_f - level |N_f| >= 0`` with ``g_f``
    and ``N_f`` affine; replacing ``|N_f|`` by ``u_f . N_f`` (``u_f`` the unit normal at the
    centre) only raises the left side, so multipliers ``y >= 0`` (sum 1) whose combination
    of these affine functions is negative all over the box (a linear programme) prove that
    some facet is nearer than ``level`` at every placement: a dual certificate.  One facet
    alone is tried first; ``combine=False`` stops there.
    """
    from scipy.optimize import linprog

    k = len(angles)
    centre = 0.5 * (lo + hi)
    w = wrenches(angles, distances, centre, mu)  # (m, 3)
    contact = np.repeat(np.arange(k), 2)  # each point's contact
    tri, orient = _facets_at(w)
    if not len(tri):
        return False
    dz = (contact[:, None] == np.arange(k)[None, :]).astype(float)  # d torque_p / d tau_r
    i, j, l_ = tri.T
    a, b = w[j] - w[i], w[l_] - w[i]
    da, db = dz[j] - dz[i], dz[l_] - dz[i]  # (F, k): the z-derivatives of a and b
    normal = orient[:, None] * np.cross(a, b)  # (F, 3)
    # dN / dtau_r = da_r e_z x b + a x db_r e_z = (-da_r b_y + db_r a_y, da_r b_x - db_r a_x, 0)
    dn = orient[:, None, None] * np.stack(
        [-da * b[:, 1:2] + db * a[:, 1:2], da * b[:, 0:1] - db * a[:, 0:1], np.zeros_like(da)],
        axis=2,
    )  # (F, k, 3)
    # every other point stays behind the plane on the whole box: D = N . (w_m - w_i) <= 0
    v = w[None, :, :] - w[i][:, None, :]  # (F, m, 3)
    dv = dz[None, :, :] - dz[i][:, None, :]  # (F, m, k): z-derivative of w_m - w_i
    d0 = np.einsum("fc,fmc->fm", normal, v)
    grad = np.einsum("fkc,fmc->fmk", dn, v) + normal[:, None, None, 2] * dv
    half = 0.5 * (hi - lo)
    reach = d0 + np.abs(grad) @ half
    scale = float(np.abs(w).max()) ** 3
    valid = np.all(reach <= 1e-12 * scale, axis=1)
    if not valid.any():
        return False
    normal, dn, tri = normal[valid], dn[valid], tri[valid]
    wi, dzi = w[tri[:, 0]], dz[tri[:, 0]]
    norm = np.sqrt((normal * normal).sum(axis=1))
    u = normal / norm[:, None]
    g0 = (normal * wi).sum(axis=1)  # N . w_i (oriented: the distance times |N|)
    dg = np.einsum("fkc,fc->fk", dn, wi) + normal[:, 2:3] * dzi
    a_f = g0 - level * norm  # L_f(centre)
    c_f = dg - level * np.einsum("fkc,fc->fk", dn, u)  # (F, k): the gradient of L_f
    if np.any(a_f + np.abs(c_f) @ half < -1e-12 * scale):  # one facet is nearer everywhere
        return True
    if not combine:
        return False
    # minimise sum_f y_f a_f + sum_r s_r,  s_r >= (c^T y)_r (lo_r - c_r), (c^T y)_r (hi_r - c_r)
    n_f = len(a_f)
    cost = np.concatenate([a_f, np.ones(k)])
    rows = []
    for r in range(k):
        for end in (-half[r], half[r]):
            row = np.zeros(n_f + k)
            row[:n_f] = c_f[:, r] * end
            row[n_f + r] = -1.0
            rows.append(row)
    eq = np.concatenate([np.ones(n_f), np.zeros(k)])[None, :]
    bounds = [(0, None)] * n_f + [(None, None)] * k
    res = linprog(
        cost,
        A_ub=np.array(rows),
        b_ub=np.zeros(2 * k),
        A_eq=eq,
        b_eq=[1.0],
        bounds=bounds,
        method="highs",
    )
    if res.status != 0:
        return False
    y = np.maximum(res.x[:n_f], 0.0)
    y /= y.sum()
    # re-evaluate the certificate in plain arithmetic: the largest value on the box
    combo = c_f.T @ y
    value = float(a_f @ y + np.abs(combo) @ half)
    return value < -1e-12 * scale
