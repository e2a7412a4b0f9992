"""Object-optimal grasp G_o over the whole part.

Two searches over the same candidate sets (four edges, or three with two contacts on one):

- ``search="best-first"`` (default): the band search on parts of at most 64 edges
  (``bands``), branch and bound over groups of edges with hull bounds beyond or where a band
  is too large (``search``, ``bounds``); it never lists all sets and ends with a proof, the
  largest bound of anything not solved (``upper_bound_global``).
- ``search="paper"``: Algorithm 1 as published, kept for reproduction.

Algorithm 1: all sets of four edges and of three edges with two contacts on one of them are
formed; those whose force directions hold the origin strictly inside P_f are ordered by the
upper bound Q_f (eq. 6) and evaluated with the edge-optimal solver until the best quality
reaches the next bound. Ties in Q_f are broken by the edge indices (lexicographic), and a set
replaces the incumbent only when it is strictly better, so the result is deterministic.

The sets are solved in blocks (16, 32, 64, ... at a time, with the batched solver); after each
block the paper's rule is replayed set by set, so the grasp and the statistics (``evaluated``)
are those of the sequential algorithm.  Sets of the last block beyond the stopping point cannot
change the result: their Q is at most their Q_f, which is at most the incumbent.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from itertools import combinations
from typing import TYPE_CHECKING

import numpy as np

from formclosure.base.backend import check_threads
from formclosure.base.errors import (
    InvalidConstraint,
    InvalidEdgeTable,
    InvalidFriction,
    InvalidTolerance,
    LimitExceeded,
)
from formclosure.edge.edge_optimal import EdgeOptimalResult, edge_optimal_contacts_many
from formclosure.friction import cones
from formclosure.geometry import is_solid
from formclosure.geometry.edge_table import EdgeTable
from formclosure.geometry.polygon import Polygon
from formclosure.model.force_space import GAP_LIMIT, upper_bounds
from formclosure.search import branch_and_bound as search
from formclosure.tolerance.options import BOXES, check_length

if TYPE_CHECKING:
    from formclosure.geometry.fixture import Constraints

METHODS = ("analytic", "ipopt")
SEARCHES = ("best-first", "paper")
MAX_EDGES = 80  # search="paper": C(80, 4) + 3 C(80, 3) = 1.8 million edge sets, ~200 MB to rank
OPTIMAL_GAP = 1e-9  # the search's proven bound is this close to Q: optimal
FIRST_BLOCK = 16


@dataclass(frozen=True)
class Contact:
    """One contact of the grasp.

    Attributes:
        edge: the part's edge number, 0-based (label ``E<edge + 1>``); the table row for an
            edge table.
        label: the edge's label, ``"E3"`` or ``"E3+E4"`` for merged edges.
        angle: the inward normal's angle (radians).
        torque: the contact's torque ``lambda (p - c) x n``.
        point: ``(x, y)`` in the part's coordinates (None for an edge table).
        source: where in the file the edge came from (``"LWPOLYLINE 1, arc 2 of 4, 37 %"``).
        outline_position: distance along the outline from its first vertex.
        fixed: placed by the designer (``optimal_grasp(..., fixed=...)``).
        forces: with friction, the cone's edge forces ``n + mu t`` and ``n - mu t``.

    Examples:
        >>> import formclosure as fc
        >>> part = fc.Polygon([(0, 0), (0, 1), (1.2, 1.3), (1.7, 2.6), (2.2, 1.8),
        ...                    (1.7, 0.5), (3.6, -0.8), (0.8, -0.8)])
        >>> c = fc.optimal_grasp(part, margin=0.05).contacts[0]
        >>> c.label, c.edge, c.point
        ('E1', 0, (0.0, 0.05))
        >>> round(c.angle, 6), c.fixed
        (0.0, False)
    """

    edge: int  # the part's edge number, 0-based (label E<edge + 1>); the table row for tables
    label: str
    angle: float  # inward normal angle
    torque: float
    point: tuple[float, float] | None  # in part coordinates when the part is a polygon
    source: str | None = None  # where in the file ("LWPOLYLINE 1, arc 2 of 4, 37 %")
    outline_position: float | None = None  # distance along the outline from its first vertex
    fixed: bool = False  # placed by the designer (optimal_grasp(..., fixed=...))
    forces: tuple | None = None  # with friction: the cone's edges n + mu t and n - mu t


@dataclass(frozen=True)
class ObjectOptimalResult:
    """The object-optimal grasp.  ``edges`` are the part's own edge numbers (0-based: label
    ``E<k + 1>``, a merged ``E3+E4`` is 2), the same for every margin and torque scale;
    ``table_edges`` index ``table`` (the usable edges).

    Attributes:
        quality: Q of the grasp, the radius of the largest ball in its wrench hull (0 without
            form closure).
        edges: the contacts' edges, the part's own 0-based numbers.
        torques: ``(k,)`` the contacts' torques, in the order of ``edges``.
        upper_bound: the force-space bound Q_f of the winning edge set.
        contacts: one :class:`Contact` per contact (edge, point, normal, torque, source).
        stats: counts of the search (sets solved, bounded, nodes, ...).
        status: ``"optimal"`` when proven, else why it stopped (``"time limit"``, ...).
        table: the :class:`EdgeTable` searched (the usable edges).
        edge_result: the winning set's :class:`EdgeOptimalResult`, when there is one.
        upper_bound_global: no grasp on the part has Q above this (the proof).
        table_edges: the contacts' rows of ``table``.
        margin: the margin the grasp was solved with.
        torque_scale: the lambda used.
        worst_case_quality: with ``tolerance=r``, the least Q over every placement within
            +-r of each contact (else None).
        tolerance: the locator tolerance r (0 without).
        boxes: with a tolerance, ``"clipped"`` or ``"inside"``.
        constraints: the keep-out zones, allowed edges and fixed contacts, when any.
        part: the outline solved on (None for an edge table).
        friction: the friction coefficient mu of every contact.
        contact_count: the number of contacts asked for.

    Examples:
        >>> import formclosure as fc
        >>> part = fc.Polygon([(0, 0), (0, 1), (1.2, 1.3), (1.7, 2.6), (2.2, 1.8),
        ...                    (1.7, 0.5), (3.6, -0.8), (0.8, -0.8)])
        >>> grasp = fc.optimal_grasp(part, margin=0.05)
        >>> round(grasp.quality, 7), grasp.status, grasp.edges
        (0.3141075, 'optimal', (0, 3, 5, 6))
        >>> grasp.gap <= 1e-9, grasp.form_closure
        (True, True)
    """

    quality: float
    edges: tuple[int, ...]
    torques: np.ndarray
    upper_bound: float
    contacts: tuple[Contact, ...]
    stats: dict[str, int]
    status: str
    table: EdgeTable = field(repr=False)
    edge_result: EdgeOptimalResult | None = field(default=None, repr=False)
    upper_bound_global: float = 0.0  # no grasp on the part has Q above this (the proof)
    table_edges: tuple[int, ...] = ()
    margin: float = 0.0  # what the grasp was solved with
    torque_scale: float = 1.0  # the lambda used
    worst_case_quality: float | None = None  # with optimal_grasp(..., tolerance=r)
    tolerance: float = 0.0
    boxes: str | None = None  # with tolerance: "clipped" or "inside" (optimal_grasp)
    constraints: Constraints | None = field(default=None, repr=False)  # keep-out, fixed, ...
    part: Polygon | None = field(default=None, repr=False)  # the outline it was solved on
    friction: float = 0.0  # the friction coefficient mu of every contact
    contact_count: int = 4  # contacts asked for (optimal_grasp(..., contacts=k))

    @property
    def form_closure(self) -> bool:
        return self.quality > 0.0

    def cone_wrenches(self) -> np.ndarray:
        """With friction, ``(2k, 3)``: each contact's primitive wrenches ``w+`` then ``w-``
        (``friction.cones.wrenches``), for the pictures."""
        rows = list(self.table_edges)
        angles = np.array([c.angle for c in self.contacts])
        return cones.wrenches(angles, self.table.distances[rows], self.torques, self.friction)

    def _repr_html_(self) -> str:
        """The grasp in Jupyter: the part with its contacts, force and wrench space, the
        contact table, Q, status and gap."""
        from formclosure.display.picture import result_html

        return result_html(self, self.part)

    @property
    def gap(self) -> float:
        """Certified distance to the optimum: ``upper_bound_global - quality`` (>= 0), of the
        worst case for a robust grasp."""
        value = self.quality if self.worst_case_quality is None else self.worst_case_quality
        return max(self.upper_bound_global - value, 0.0)


def grasp_contacts(part, table: EdgeTable, edges, torques, margin, torque_scale):
    """The four contacts of a grasp (``edges`` index ``table``), with their points, sources and
    outline positions when ``part`` has an outline (the part's own edge labels, also where a
    table row is a piece of an edge)."""
    labels = [table.edges[e] for e in edges]
    if isinstance(part, Polygon):
        spans = None if table.spans is None else [table.spans[e] for e in edges]
        points = part.contact_points(labels, torques, margin, torque_scale, spans)
    contacts = []
    for m, (e, t) in enumerate(zip(edges, np.asarray(torques).tolist(), strict=True)):
        point, number, source, position = None, int(e), None, None
        if isinstance(part, Polygon):
            point = tuple(points[m].tolist())
            number = part.number(labels[m])
            source, position = part.locate(labels[m], point)
        contacts.append(
            Contact(
                number,
                labels[m],
                float(table.angles[e]),
                float(t),
                point,
                source,
                position,
                int(e) in table.fixed,
            )
        )
    return tuple(contacts)


def with_cones(contacts: tuple, mu: float) -> tuple:
    """The contacts with their friction cones' edges ``n + mu t``, ``n - mu t`` (``forces``)."""
    forces = cones.cone_forces(np.array([c.angle for c in contacts]), mu)
    return tuple(
        replace(c, forces=tuple(tuple(float(x) for x in f) for f in cone))
        for c, cone in zip(contacts, forces, strict=True)
    )


def default_torque_scale(part, torque_scale):
    """``"radius"`` for a part with an outline, 1 for an edge table, unless one is given."""
    if torque_scale is not None:
        return torque_scale
    return "radius" if isinstance(part, Polygon) else 1.0


def edge_sets(n: int) -> np.ndarray:
    """``(S, 4)`` edge indices: all sets of four edges, then all sets of three edges with one
    of them holding two contacts (each row sorted)."""
    four = np.array(list(combinations(range(n), 4)), dtype=np.int64).reshape(-1, 4)
    tri = np.array(list(combinations(range(n), 3)), dtype=np.int64).reshape(-1, 3)
    doubled = [np.sort(np.column_stack([tri, tri[:, k]]), axis=1) for k in range(3)]
    three = np.stack(doubled, axis=1).reshape(-1, 4) if len(tri) else np.zeros((0, 4), int)
    return np.concatenate([four, three])


def _scaled_table(table: EdgeTable, margin: float, torque_scale) -> EdgeTable:
    if isinstance(torque_scale, str):
        raise InvalidEdgeTable(
            "torque_scale='radius' needs the part outline; give a Polygon or a number"
        )
    lam = float(torque_scale)
    if margin == 0.0 and lam == 1.0:
        return table
    lo, hi = table.tau_min + margin, table.tau_max - margin
    if np.any(lo > hi):
        k = int(np.argmax(lo > hi))
        raise InvalidEdgeTable(f"margin {margin} leaves no range on edge {table.labels[k]}")
    distances = None if table.distances is None else lam * table.distances
    return EdgeTable(table.angles, lam * lo, lam * hi, table.labels, distances=distances)


class _LazyResult:
    """One set of a batch; the full result (with diagnostics) is built only when needed."""

    def __init__(self, batch, k: int, quality: float, gap: float) -> None:
        self.batch, self.k = batch, k
        self.quality = quality
        self.gap = gap  # proven distance to the set's optimum

    def resolve(self) -> EdgeOptimalResult:
        return self.batch.result(self.k)


def _solver(table: EdgeTable, method: str):
    """``solve(sets) -> (quality, results)`` for the searches (step 5.1 of Algorithm 1)."""

    def solve(sets: np.ndarray, cutoff: float | None = None):
        if method == "analytic":
            batch = edge_optimal_contacts_many(
                table.angles[sets], table.tau_min[sets], table.tau_max[sets], sets, cutoff=cutoff
            )
            gap = batch.gap.tolist()
            lazy = [_LazyResult(batch, k, q, gap[k]) for k, q in enumerate(batch.quality.tolist())]
            return batch.quality, lazy
        from formclosure.crosscheck import ipopt_contacts  # CasADi: only for this method

        out = []
        for s in sets:
            q, tau, status = ipopt_contacts(table.angles[s], table.tau_min[s], table.tau_max[s])
            bound = float(upper_bounds(table.angles[s])[1])
            out.append(EdgeOptimalResult(q, tau, tuple(int(e) for e in s), status, bound))
        return np.array([r.quality for r in out]), out

    return solve


@dataclass(frozen=True)
class _RobustResult:
    """One set's robust optimum in the shape the search reads (``quality``, ``gap``)."""

    quality: float
    gap: float
    torques: np.ndarray
    status: str
    upper_bound: float


def _robust_solver(table: EdgeTable, shift: float, boxes: str):
    """``solve(sets)`` for the search: robust optima of the sets."""
    from formclosure.tolerance.robust import robust_edge_optimal_many

    def solve(sets: np.ndarray, cutoff: float | None = None):
        boxed = np.where(np.isin(sets, table.fixed), 0.0, shift)  # fixed contacts get no box
        r = robust_edge_optimal_many(
            table.angles[sets], table.tau_min[sets], table.tau_max[sets], boxed, boxes
        )
        _, q_f = upper_bounds(table.angles[sets])
        out = [
            _RobustResult(float(q), float(g), t, st, float(f))
            for q, g, t, st, f in zip(r.quality, r.gap, r.torques, r.status, q_f, strict=True)
        ]
        return r.quality, out

    return solve


def _paper_search(table: EdgeTable, solve, time_limit, progress, threads=1):
    """Algorithm 1: every set, ordered by Q_f, evaluated until the best reaches the next Q_f
    (on one thread, as the paper runs it, whatever ``threads`` says)."""
    if len(table) > MAX_EDGES:
        raise LimitExceeded(
            f"the part has {len(table)} usable edges; search='paper' lists every edge set and "
            f"takes at most {MAX_EDGES} (use search='best-first', coarsen the chord tolerance, "
            "or solve chosen edges with edge_optimal)"
        )
    start = time.perf_counter()
    sets = edge_sets(len(table))
    for f in table.fixed:  # fixed contacts: the sets that hold each once
        sets = sets[(sets == f).sum(axis=1) == 1]
    gaps, q_f = upper_bounds(table.angles[sets])  # steps 2-3
    keep = gaps < GAP_LIMIT
    n_all = int(keep.size)
    sets, q_f = sets[keep], q_f[keep]
    rank = np.lexsort([sets[:, 3], sets[:, 2], sets[:, 1], sets[:, 0], -q_f])
    sets, q_f = sets[rank], q_f[rank]  # step 4
    best_q, best, best_set, evaluated, solved, pos, block = 0.0, None, None, 0, 0, 0, FIRST_BLOCK
    unproven = 0.0
    finished = True
    while pos < len(sets):
        if best_q > 0.0 and best_q >= q_f[pos]:
            break  # step 5.3: no later set can do better
        if time_limit is not None and time.perf_counter() - start > time_limit:
            finished = False
            break
        chunk = sets[pos : pos + block]
        quality, results = solve(chunk)  # step 5.1
        solved += len(chunk)
        # replay the sequential rule: the incumbent before each set, the first set it stops at
        before = np.maximum.accumulate(np.concatenate([[best_q], quality]))[:-1]
        stop = (before > 0.0) & (before >= q_f[pos : pos + block])
        n_eval = int(np.argmax(stop)) if stop.any() else len(chunk)
        if n_eval and quality[:n_eval].max() > best_q:
            j = int(np.argmax(quality[:n_eval]))
            best_q, best, best_set = float(quality[j]), results[j], tuple(int(e) for e in chunk[j])
        for k in range(n_eval):
            unproven = max(unproven, min(q_f[pos + k], quality[k] + _gap(results[k])))
        evaluated += n_eval
        pos += n_eval
        block *= 2
        if progress is not None:
            progress({"done": pos, "total": len(sets), "quality": best_q, "solved": solved})
        if n_eval < len(chunk):
            break
    rest = q_f[pos] if pos < len(sets) else 0.0
    stats = {
        "search": "paper",
        "edge_sets": n_all,
        "closure_sets": len(sets),
        "evaluated": evaluated,
        "solved": solved,
        "bounded": n_all,
    }
    return best_q, best, best_set, max(best_q, unproven, rest), finished, stats


def _gap(result) -> float:
    return float(getattr(result, "gap", 0.0))


def _best_first_search(table: EdgeTable, solve, time_limit, progress, threads=1):
    if search.search_directions(len(table)) is None:
        gib = search.TABLE_BYTES / 2**30
        raise LimitExceeded(
            f"the part has {len(table)} usable edges; the best-first search's group-bound "
            f"tables would not fit in {gib:g} GiB even on its coarsest grid of directions "
            f"(up to {search.max_search_edges():,} edges fit; coarsen the chord tolerance or "
            "simplify the outline)"
        )
    r = search.best_first(table, solve, time_limit, progress, threads=threads)
    stats = {
        "search": "best-first",
        "edge_sets": search.set_count(len(table), len(table.fixed)),
        "bounded": r.stats.bounded,
        "solved": r.stats.solved,
        "nodes": r.stats.nodes,
    }
    if not r.finished:
        stats["stopped"] = r.stopped
    return r.quality, r.best, r.best_set, r.upper_bound_global, r.finished, stats


def optimal_grasp(
    part: Polygon | EdgeTable,
    margin: float = 0.0,
    torque_scale: float | str | None = None,
    method: str = "analytic",
    progress=None,
    search: str = "best-first",
    time_limit: float | None = None,
    tolerance: float | None = None,
    boxes: str = "clipped",
    *,
    keep_out=None,
    allowed_edges=None,
    fixed=None,
    friction: float = 0.0,
    contacts: int | None = None,
    threads: int | None = None,
    cone_edges: int | None = None,
) -> ObjectOptimalResult:
    """Object-optimal grasp G_o (Definition 2) of a polygon or an edge table; for a solid
    (a :class:`Polyhedron`), its seven-locator fixture or, with friction, its grasp by two to
    four fingers (``solids.optimal.optimal_grasp``: margin, torque_scale, time_limit,
    progress, friction, contacts, cone_edges, keep_out as 3-D boxes, allowed_edges as faces,
    fixed as points on the surface).

    Args:
        part: the part outline, or its edge table.
        margin: security distance excluded at both ends of every edge, at the corners of
            the outline (not at the chord breaks of a curve a reader flattened).
        torque_scale: the metric constant lambda of the wrench space.  The default for a part
            with an outline is ``"radius"`` (1 / the largest distance from the centre of mass
            to the outline): Q and the optimal contacts then do not depend on the drawing's
            unit or size.  ``1.0`` is the paper's lambda (and the default for an edge table).
        method: ``"analytic"`` (Algorithm 2, batched) or ``"ipopt"`` (the cross-check) for the
            edge sets the search solves.
        progress: optional callable ``progress(info)`` called as the search goes (``info``:
            ``quality``, ``solved`` and ``upper_bound`` or ``done`` / ``total``).
        search: ``"best-first"`` (branch and bound over bounds of groups of edges, with a
            proof) or ``"paper"`` (Algorithm 1 exactly: Q_f order, for reproduction).
        time_limit: seconds; the best grasp found by then is returned with its certified gap
            and status ``"time limit"``.
        tolerance: a locator tolerance r (length): the robust-optimal grasp, maximising the
            worst-case Q over every placement within +-r of each contact; the result's
            ``worst_case_quality`` is that worst case, ``quality`` the placement's nominal Q,
            ``gap`` the certified gap of the worst case.
        boxes: with ``tolerance``, where a box of placements meets the end of the usable part
            of its edge: ``"clipped"`` (default; clipped there, as ``worst_case_quality``
            measures, so the answer is never worse than the nominal optimum's worst case) or
            ``"inside"`` (every box whole inside the usable part: a placement never comes
            nearer an edge's end than the margin, which then holds as a hard limit).
        keep_out: zones no contact may lie strictly inside (their boundary is allowed, and
            is a hard limit like an edge's end): boxes ``(xmin, ymin, xmax, ymax)`` and
            shapely geometries (``fixture.zone_geometry``).
        allowed_edges: the part's edges contacts may use (labels such as ``"E4"``, or the
            0-based numbers of the result's ``edges``).
        fixed: contacts already placed, points ``(x, y)`` on the outline (at most four); the
            search places the others, and with four it evaluates them.
        friction: the friction coefficient mu of every contact (MATH.md, "Friction"): each
            pushes within the cone of ``n +- mu t``, unit normal force.  0 (the default) with
            four contacts is the paper's problem.
        contacts: how many contacts, 2, 3 or 4 (default 4; fewer than four need friction);
            a solid (a :class:`Polyhedron`) has seven, its default.  A grasp
            with friction, or with fewer contacts, is found by a best-first branch and bound
            over boxes of placements (``friction.best_first``), proven to ``friction.GAP``.
        threads: the best-first search bounds each round's nodes on this many threads
            (default: every core of the process); any count takes the same steps to the same
            result (``threads=1`` is the single-threaded search).  Algorithm 1
            (``search="paper"``), the NumPy reference backend and the frictional search run
            on one thread, as does a process forked from one that ran threads (GNU OpenMP's
            threads do not survive ``fork``).
        cone_edges: a solid's friction pyramid: its edges m (default 8); a planar contact's
            cone has its two edges, so this applies to solids only.

    Returns:
        An :class:`ObjectOptimalResult`: ``quality``, ``contacts`` (edge, point, normal,
        where in the drawing), ``status`` (``"optimal"`` when proven), ``upper_bound_global``
        and ``gap`` (the proof's bound on every grasp of the part), ``stats``.  Without form
        closure, ``quality`` is 0 and ``status`` says why.

    Raises:
        InvalidEdgeTable: a margin that leaves an edge no range.
        InvalidConstraint: a keep-out zone, allowed edge or fixed contact that cannot be used.
        InvalidFriction: a friction coefficient or contact count out of range.
        InvalidTolerance: a locator tolerance out of range (or on a solid).
        LimitExceeded: a part beyond the search's documented size.

    Examples:
        >>> import formclosure as fc
        >>> part = fc.Polygon([(0, 0), (0, 1), (1.2, 1.3), (1.7, 2.6), (2.2, 1.8),
        ...                    (1.7, 0.5), (3.6, -0.8), (0.8, -0.8)])
        >>> grasp = fc.optimal_grasp(part, margin=0.05)
        >>> round(grasp.quality, 7), [c.label for c in grasp.contacts]
        (0.3141075, ['E1', 'E4', 'E6', 'E7'])
        >>> g = fc.optimal_grasp(part, friction=0.5, contacts=3)
        >>> round(g.quality, 7), g.status
        (0.4762763, 'optimal')
    """
    if is_solid(part):
        return _solid_grasp(
            part,
            margin,
            torque_scale,
            time_limit,
            progress,
            contacts,
            friction,
            tolerance,
            keep_out,
            allowed_edges,
            fixed,
            cone_edges,
        )
    if cone_edges is not None:
        raise InvalidFriction(
            "cone_edges sets a solid's friction pyramid; a planar contact's cone has its two "
            "edges n + mu t and n - mu t (drop cone_edges)"
        )
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if search not in SEARCHES:
        raise ValueError(f"search must be one of {SEARCHES}, got {search!r}")
    if time_limit is not None and not time_limit > 0:
        raise ValueError(f"time_limit must be a positive number of seconds, got {time_limit!r}")
    threads = check_threads(threads)
    mu = cones.check_friction(friction)
    k = cones.check_contacts(4 if contacts is None else contacts)
    frictional = mu > 0.0 or k != 4
    if frictional:
        cones.check_options(search, method, tolerance)
    torque_scale = default_torque_scale(part, torque_scale)
    limits = None
    if keep_out is not None or allowed_edges is not None or fixed:
        if not isinstance(part, Polygon):
            raise InvalidConstraint(
                "keep-out zones, allowed edges and fixed contacts need the part's outline "
                "(a Polygon), not an edge table"
            )
        from formclosure.geometry import fixture  # (a part without constraints: not)

        limits = fixture.constraints(part, keep_out, allowed_edges, fixed)
    if limits is not None:
        lam = part.torque_scale(torque_scale)
        table = fixture.piece_table(part, float(margin), torque_scale, limits)
        need = 2 if frictional else 3  # distinct edges: two frictional fingers can hold a part
        if table is None or len(table) < need:
            rows = 0 if table is None else len(table)
            status = (
                f"{'no' if rows == 0 else f'only {rows}'} usable piece{'s' * (rows != 1)} of "
                f"edges under {limits.describe()} (a grasp needs at least "
                f"{'two, with friction' if frictional else 'three'})"
            )
            stats = dict.fromkeys(("edge_sets", "bounded", "solved", "nodes"), 0)
            if search == "paper":
                stats = dict.fromkeys(("edge_sets", "closure_sets", "evaluated", "solved"), 0)
            stats = {"search": search, **stats}
            no = _no_grasp(table, stats, status, 0.0, margin, lam)
            return replace(no, constraints=limits)
    elif isinstance(part, Polygon):
        table = part.edge_table(margin, torque_scale, need=2 if frictional else 3)
        lam = part.torque_scale(torque_scale)
    elif isinstance(part, EdgeTable):
        table = _scaled_table(part, float(margin), torque_scale)
        lam = float(torque_scale)
    else:
        raise TypeError(f"part must be a Polygon or an EdgeTable, not {type(part).__name__}")
    if frictional:
        result = _frictional_grasp(
            part, table, margin, torque_scale, lam, mu, k, time_limit, progress
        )
    elif tolerance is not None:
        result = _robust_grasp(
            part,
            table,
            float(margin),
            torque_scale,
            lam,
            tolerance,
            search,
            method,
            time_limit,
            progress,
            boxes,
            threads,
        )
    else:
        result = _nominal_grasp(
            part, table, margin, torque_scale, lam, method, search, time_limit, progress, threads
        )
    if isinstance(part, Polygon) and result.part is not part:
        result = replace(result, part=part)
    if limits is None:
        return result
    if not result.form_closure and result.status.startswith("no form-closure grasp"):
        status = result.status.removesuffix(" on this part")
        result = replace(result, status=f"{status} under {limits.describe()}")
    return replace(result, constraints=limits)


def _solid_grasp(
    part,
    margin,
    torque_scale,
    time_limit,
    progress,
    contacts,
    friction,
    tolerance,
    keep_out,
    allowed,
    fixed,
    cone_edges,
):
    """A solid part: the seven-locator fixture, or the frictional grasp (``solids.optimal``)."""
    if tolerance is not None:
        raise InvalidTolerance("a locator tolerance applies to planar parts only")
    from formclosure.solids.optimal import optimal_grasp as solid_optimal_grasp

    return solid_optimal_grasp(
        part,
        margin,
        torque_scale,
        time_limit,
        progress,
        contacts=contacts,
        allowed_faces=allowed,
        fixed=fixed,
        keep_out=keep_out,
        friction=friction,
        cone_edges=cone_edges,
    )


def _nominal_grasp(
    part, table, margin, torque_scale, lam, method, search, time_limit, progress, threads=1
) -> ObjectOptimalResult:
    """The object-optimal grasp on the table (its rows edges or pieces of them)."""
    run = _paper_search if search == "paper" else _best_first_search
    best_q, best, best_set, upper, finished, stats = run(
        table, _solver(table, method), time_limit, progress, threads
    )
    stopped = stats.get("stopped", "time limit")
    if best is None:
        status = (
            "no form-closure grasp with four frictionless contacts exists on this part"
            if finished
            else f"{stopped}: no form-closure grasp found yet"
        )
        return _no_grasp(table, stats, status, upper, margin, lam)
    if isinstance(best, _LazyResult):
        best = best.resolve()
    contacts = grasp_contacts(part, table, best_set, best.torques, margin, torque_scale)
    if not finished:
        status = stopped
    elif method == "analytic" and best.status == "optimal" and upper <= best_q + OPTIMAL_GAP:
        status = "optimal"
    else:
        status = best.status if best.status != "optimal" else "not certified"
    return ObjectOptimalResult(
        best_q,
        tuple(c.edge for c in contacts),
        best.torques,
        best.upper_bound,
        contacts,
        stats,
        status,
        table,
        best,
        float(upper),
        tuple(int(e) for e in best_set),
        float(margin),
        lam,
        part=part if isinstance(part, Polygon) else None,
    )


def _frictional_grasp(
    part, table, margin, torque_scale, lam, mu, k, time_limit, progress
) -> ObjectOptimalResult:
    """The optimal grasp with ``k`` frictional contacts (``friction.best_first``)."""
    stats = {"search": "best-first, friction", "edge_sets": 0, "bounded": 0, "nodes": 0}
    extra = {"friction": mu, "contact_count": k}
    if mu == 0.0:
        status = (
            f"no form-closure grasp: {k} frictionless contacts cannot hold a planar part "
            "(four are needed); give friction > 0"
        )
        return replace(_no_grasp(table, stats, status, 0.0, margin, lam), **extra)
    if len(table.fixed) > k:
        raise InvalidConstraint(f"{len(table.fixed)} fixed contacts for a {k}-contact grasp")
    from formclosure.friction import search as friction_search  # (a frictionless solve: not)

    limit = friction_search.DEFAULT_TIME_LIMIT if time_limit is None else time_limit
    out = friction_search.best_first(
        table, mu, None, limit, progress, k=k, fixed=tuple(table.fixed)
    )
    sets = out.sets
    if time_limit is None and out.stopped == "time limit":
        out = replace(out, stopped=f"time limit (the frictional search's default {limit:g} s)")
    stats.update(out.stats)
    if not out.finished:
        stats["stopped"] = out.stopped
    upper = out.upper_bound_global
    b = out.best
    if b < 0 or out.quality[b] <= 0.0:
        status = (
            f"no form-closure grasp with {k} contacts and friction {mu:g} exists on this part"
            if out.finished
            else f"{out.stopped}: no form-closure grasp found yet"
        )
        return replace(_no_grasp(table, stats, status, upper, margin, lam), **extra)
    best_set, torques, q = (
        tuple(int(e) for e in sets[b]),
        out.torques[b].copy(),
        float(out.quality[b]),
    )
    contacts = with_cones(grasp_contacts(part, table, best_set, torques, margin, torque_scale), mu)
    if not out.finished:
        status = out.stopped
    else:
        status = (
            "optimal" if upper <= q + max(OPTIMAL_GAP, friction_search.GAP) else "not certified"
        )
    angles = table.angles[list(best_set)]
    edge = EdgeOptimalResult(q, torques, best_set, status, float(out.upper_bound[b]), None, angles)
    return ObjectOptimalResult(
        q,
        tuple(c.edge for c in contacts),
        torques,
        float(out.upper_bound[b]),
        contacts,
        stats,
        status,
        table,
        edge,
        upper,
        best_set,
        float(margin),
        lam,
        **extra,
    )


def _no_grasp(table, stats, status, upper, margin, lam, **robust) -> ObjectOptimalResult:
    """The result without a grasp: Q = 0, the status says why, the proof's bound stays."""
    return ObjectOptimalResult(
        0.0,
        (),
        np.zeros(0),
        0.0,
        (),
        stats,
        status,
        table,
        upper_bound_global=float(upper),
        margin=float(margin),
        torque_scale=lam,
        **robust,
    )


def _robust_grasp(
    part,
    table,
    margin,
    torque_scale,
    lam,
    tolerance,
    search,
    method,
    time_limit,
    progress,
    boxes,
    threads=1,
) -> ObjectOptimalResult:
    """The robust-optimal grasp (``optimal_grasp(..., tolerance=r)``)."""
    from formclosure.model.wrench import quality as nominal_quality

    r = check_length(tolerance)
    if search != "best-first" or method != "analytic":
        raise InvalidTolerance(
            "the robust-optimal grasp is found by the best-first search (analytic)"
        )

    if boxes not in BOXES:
        raise InvalidTolerance(f"boxes must be one of {BOXES}, got {boxes!r}")
    # the search runs on the usable table and prunes with its nominal bounds
    # (worst case <= nominal Q <= every bound)
    best_q, best, best_set, upper, finished, stats = _best_first_search(
        table, _robust_solver(table, lam * r, boxes), time_limit, progress, threads
    )
    stats["search"] = f"best-first, robust ({boxes} boxes)"
    if best is None:
        status = (
            f"no form-closure grasp keeps closure for every placement within {r:g}"
            if finished
            else f"{stats.get('stopped', 'time limit')}: no robust grasp found yet"
        )
        return _no_grasp(
            table,
            stats,
            status,
            upper,
            margin,
            lam,
            worst_case_quality=0.0,
            tolerance=r,
            boxes=boxes,
        )
    table_edges = tuple(int(e) for e in best_set)
    contacts = grasp_contacts(part, table, table_edges, best.torques, margin, torque_scale)
    nominal = float(nominal_quality(table.angles[list(table_edges)], best.torques))
    if not finished:
        status = stats.get("stopped", "time limit")
    elif best.status == "optimal" and upper <= best_q + OPTIMAL_GAP:
        status = "optimal"
    else:
        status = "not certified"
    return ObjectOptimalResult(
        nominal,
        tuple(c.edge for c in contacts),
        best.torques,
        best.upper_bound,
        contacts,
        stats,
        status,
        table,
        None,
        float(upper),
        table_edges,
        margin,
        lam,
        best_q,
        r,
        boxes,
    )
