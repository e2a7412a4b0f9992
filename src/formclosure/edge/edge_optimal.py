"""Edge-optimal grasps G_e on many sets of contact edges at once (Algorithm 2, batched).

Every stage works on a leading set axis; only the sets still undecided after a stage go on:

1. force space (Section V-A): Q_f (eq. 6) and the case s (Prop. 2); a set with fewer than three
   distinct edges or with the origin not strictly inside P_f has no form closure;
2. closure classes (``closure_region.class_margins``): which orientation classes (sign of V)
   hold any closure grasp, exactly; a set with none has no form closure;
3. per (set, class): the optimum by structure identification, Newton on the structure's
   Lagrange system and the KKT certificate (``class_optimum``);
4. a class is settled when its KKT certificate holds or its proven upper bound is within
   ``GAP_TOL`` of its value, and a class whose bound is below the set's best value cannot
   matter; any other class is solved by the enumeration of every structure (``enumeration``:
   the closed forms and the 1-D searches of steps 6a and 7a);
5. the edge optimum is the better class; it is certified when every class is settled or
   bounded below it, and ``Diagnostics.gap`` is the proven distance to the true optimum.

``edge_optimal`` is the batch of one.  ``method="enumeration"`` runs step 4 for every class
(the paper's route, kept for reproduction and comparison).  With the compiled backend every
stage of a set runs in one compiled call (``kernels/_edge_optimal.pyx``); a set with a class
that Newton's multipliers do not certify is deferred to the staged steps (stages 1-2 by
``kernels/_front.pyx``, 3 by ``kernels/_class_optimum.pyx``, then the NumPy finish and the
enumeration), and the NumPy functions are the reference.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cache

import numpy as np

from formclosure.base.backend import backend_in_use
from formclosure.base.errors import InvalidEdgeSet
from formclosure.edge.certificate import Certificate, Certificates, certify_many
from formclosure.edge.closure_region import POSITIVE_TOL, class_margins
from formclosure.edge.constants import kernel_constants
from formclosure.edge.result import Diagnostics, EdgeOptimalResult
from formclosure.edge.structures import STRUCTURES
from formclosure.friction import cones
from formclosure.generated.numpy import lagrange
from formclosure.geometry.edge_table import EdgeTable
from formclosure.model.force_space import GAP_LIMIT, bounds_and_case
from formclosure.model.wrench import ORIENTATIONS

METHODS = ("batched", "enumeration")
CERT_FIELDS = tuple(Certificates.__dataclass_fields__)
BATCH_ARRAYS = (
    "quality",
    "torques",
    "certified",
    "case",
    "orientation",
    "iterations",
    "candidates",
    "gap",
)
GAP_TOL = 1e-10  # a class whose proven bound is this close to its value is solved
STATUS = {
    "optimal": "optimal",
    "not certified": "not certified",
    "edges": "no form closure: fewer than three contact edges",
    "gap": "no form closure: the origin is not strictly inside P_f",
    "box": "no form closure: no contact positions on these edges",
    "none": "not certified: closure exists but no candidate has Q > 0",
    "below": "below the cutoff: proven not to reach it (not solved further)",
}
_CODES = ("",) + tuple(STATUS)  # status keys by code; 0: not decided yet
_CODE = {key: c for c, key in enumerate(_CODES)}
_WORDS = ("",) + tuple(STATUS.values())
STAGES = (
    "interior point",
    "Newton on the identified structure's Lagrange system",
    "Newton on nearby structures",
)


def structure_name(n_free: int, n_active: int) -> str:
    """The optimality structure of Algorithm 2 with these counts (``structures.STRUCTURES``)."""
    names = {
        (0, None): STRUCTURES[0],
        (1, 2): STRUCTURES[1],
        (2, 3): STRUCTURES[2],
        (2, 2): STRUCTURES[3],
        (3, None): STRUCTURES[4],
    }
    key = (n_free, None) if n_free in (0, 3) else (n_free, n_active)
    return names.get(key, f"{n_free} free torques, {n_active} equal faces")


def _evaluation_function(angles, torques, cert: Certificate) -> float | None:
    """F (eq. 28) for s = 1 when exactly two torques are free and two faces active."""
    free = [m for m in range(4) if m not in cert.at_lower + cert.at_upper]
    if len(free) != 2 or len(cert.active_faces) != 2:
        return None
    fixed = [m for m in range(4) if m not in free]
    order = free + fixed  # (h, i, j, k): unknowns h, i; faces {h, i, j}, {h, i, k}
    return float(lagrange.evaluation_function_s1(angles[order], torques[order]))


@dataclass(frozen=True)
class EdgeOptimalBatch:
    """Edge optima of ``S`` edge sets: arrays along the set axis, ``result(k)`` for one set.

    Attributes:
        quality: ``(S,)`` Q of each set's optimum.
        torques: ``(S, 4)`` the optimal torques.
        certified: ``(S,)`` True where the optimum is proven.
        upper_bound: ``(S,)`` each set's Q_f.
        status: each set's status.
        edges: ``(S, 4)`` the sets' edges (table rows).
        angles: ``(S, 4)`` the contacts' normal angles.
        tau_min: ``(S, 4)`` the lower ends of the torque intervals.
        tau_max: ``(S, 4)`` the upper ends.
        case: ``(S,)`` the winning case of the paper (eq. 26-28).
        orientation: ``(S,)`` the winning orientation class.
        iterations: ``(S,)`` Newton iterations taken.
        candidates: ``(S,)`` candidate points evaluated.
        gap: ``(S,)`` the proven bound minus quality (inf: none).
        certificates: the winning class's certificates, one row per set.
        problem_sets: ``(P,)`` the set of each (set, class) problem solved.
        problem_paths: what each problem ran.

    Examples:
        >>> import formclosure as fc
        >>> part = fc.Polygon([(0, 0), (0, 1), (1.2, 1.3), (1.7, 2.6), (2.2, 1.8),
        ...                    (1.7, 0.5), (3.6, -0.8), (0.8, -0.8)])
        >>> b = fc.edge_optimal_many(part.edge_table(torque_scale=1.0), [('E2', 'E8', 'E5', 'E6')])
        >>> len(b.quality), list(b.status)
        (1, ['optimal'])
    """

    quality: np.ndarray  # (S,)
    torques: np.ndarray  # (S, 4)
    certified: np.ndarray  # (S,) bool
    upper_bound: np.ndarray  # (S,) Q_f
    status: tuple[str, ...]
    edges: np.ndarray  # (S, 4)
    angles: np.ndarray = field(repr=False)
    tau_min: np.ndarray = field(repr=False)
    tau_max: np.ndarray = field(repr=False)
    case: np.ndarray = field(repr=False)
    orientation: np.ndarray = field(repr=False)
    iterations: np.ndarray = field(repr=False)
    candidates: np.ndarray = field(repr=False)
    gap: np.ndarray = field(repr=False)  # (S,) proven bound minus quality (inf: none)
    certificates: Certificates = field(repr=False)  # (S rows) of the winning class
    problem_sets: np.ndarray = field(repr=False)  # (P,) the set of each (set, class) problem
    problem_paths: tuple[tuple[str, ...], ...] = field(repr=False)  # what each problem ran

    def _repr_html_(self) -> str:
        """In Jupyter: a table of the first sets."""
        from formclosure.display.picture import rows_html

        rows = [
            {
                "set": k,
                "edges": " ".join(map(str, self.edges[k])),
                "Q": float(self.quality[k]),
                "status": self.status[k],
                "certified": bool(self.certified[k]),
            }
            for k in range(min(len(self), 10))
        ]
        head = f"<p>{len(self)} edge sets, {int(np.sum(self.quality > 0))} with closure</p>"
        return head + rows_html(rows, ["set", "edges", "Q", "status", "certified"])

    def searched(self, k: int) -> tuple[str, ...]:
        """The stages run for set ``k`` (over its classes, in order)."""
        out: list[str] = []
        for p in np.flatnonzero(self.problem_sets == k).tolist():
            out += [x for x in self.problem_paths[p] if x not in out]
        return tuple(out)

    def __len__(self) -> int:
        return int(self.quality.size)

    def result(self, k: int) -> EdgeOptimalResult:
        """The usual :class:`EdgeOptimalResult` of set ``k``, with its diagnostics."""
        edges = tuple(self.edges[k].tolist())
        status, q, tau = self.status[k], float(self.quality[k]), self.torques[k].copy()
        a = self.angles[k]
        if self.orientation[k] == 0:
            diag = None
            if status == STATUS["none"]:
                diag = Diagnostics(
                    int(self.case[k]),
                    0,
                    "none",
                    (),
                    (),
                    None,
                    int(self.iterations[k]),
                    int(self.candidates[k]),
                    False,
                    np.inf,
                    self.searched(k),
                )
            return EdgeOptimalResult(
                q, tau, edges, status, float(self.upper_bound[k]), diag, a.copy()
            )
        cert = self.certificates.row(k)
        fixed = cert.at_lower + cert.at_upper
        diag = Diagnostics(
            case=int(self.case[k]),
            orientation=int(self.orientation[k]),
            structure=structure_name(4 - len(set(fixed)), len(cert.active_faces)),
            at_extremes=tuple(sorted(set(fixed))),
            active_faces=cert.active_faces,
            evaluation_function=_evaluation_function(a, tau, cert),
            root_iterations=int(self.iterations[k]),
            candidates=int(self.candidates[k]),
            certified=bool(self.certified[k]),
            certificate_residual=cert.residual,
            searched=self.searched(k),
            gap=float(self.gap[k]),
        )
        return EdgeOptimalResult(q, tau, edges, status, float(self.upper_bound[k]), diag, a.copy())


def _enumerate(angles, lo, hi, orientation: float, deepest: np.ndarray):
    """One class by the enumeration of every structure: (quality, torques, certified, info)."""
    from formclosure.edge import enumeration  # the fallback: imported when first needed

    shared = enumeration.cand.ClassProblem(angles, lo, hi, orientation)
    closed = enumeration.closed_form_candidates(shared) + [(deepest[None, :], 5)]
    value, point, _, count, cert, iterations, searched = enumeration.solve_class(
        angles, lo, hi, orientation, closed
    )
    return value, point, cert.certified, iterations, count, searched


def edge_optimal_contacts_many(
    angles,
    lo,
    hi,
    edges=None,
    method: str = "batched",
    backend: str | None = None,
    cutoff=None,
) -> EdgeOptimalBatch:
    """Edge optima of ``S`` sets of four contacts given as raw data (``(S, 4)`` each).

    ``edges (S, 4)`` names the contact edges (repeats: two contacts on one edge); by default
    every contact is on its own edge.  ``backend``: ``"numpy"``, ``"compiled"`` or ``None``
    (``FORMCLOSURE_BACKEND``, default: compiled, which every install is).  ``cutoff``
    (scalar or ``(S,)``): a set proven unable to reach it is not solved further; its status
    says so, its quality is only a lower bound and ``gap`` reaches up to the cutoff (the
    whole-part search passes its incumbent).
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    angles = np.ascontiguousarray(angles, dtype=float).reshape(-1, 4)
    lo = np.ascontiguousarray(lo, dtype=float).reshape(-1, 4)
    hi = np.ascontiguousarray(hi, dtype=float).reshape(-1, 4)
    n = angles.shape[0]
    edges = np.tile(np.arange(4), (n, 1)) if edges is None else np.asarray(edges).reshape(-1, 4)
    if cutoff is None:
        cut = None
    elif np.ndim(cutoff) == 0:
        cut = np.full(n, float(cutoff))
    else:
        cut = np.broadcast_to(np.asarray(cutoff, dtype=float), (n,))
    compiled = backend_in_use(backend) == "compiled"
    if compiled and method == "batched":
        return _compiled_edge_optima(angles, lo, hi, edges, cut, backend)
    return _staged_edge_optima(angles, lo, hi, edges, method, backend, cut)


@cache
def compiled_constants() -> tuple:
    """The constants ``kernels/_edge_optimal.pyx`` reads, in its order (the module's
    constants: read once)."""
    fixed_width, mu_start, params, steps, tols = kernel_constants()
    return (float(GAP_LIMIT), POSITIVE_TOL, GAP_TOL, fixed_width, mu_start, steps) + params + tols


def _compiled_edge_optima(angles, lo, hi, edges, cut, backend) -> EdgeOptimalBatch:
    """Every set by the one compiled call; the sets it defers (a class its multipliers do not
    certify, values that are not numbers) by the staged steps, merged in."""
    from formclosure.edge.kernels import _edge_optimal as kernel

    n = angles.shape[0]
    edges = np.ascontiguousarray(edges, dtype=np.int64)
    limit = np.full(n, -np.inf) if cut is None else np.ascontiguousarray(cut, dtype=float)
    out = kernel.edge_optima(angles, lo, hi, edges, limit, compiled_constants())
    words = [_WORDS[c] for c in out["status"].tolist()]
    problem_sets = np.repeat(np.arange(n), out["problems"])
    paths = [STAGES[:2]] * problem_sets.size
    cert = Certificates(*[out["cert_" + name] for name in CERT_FIELDS])
    if out["deferred"].any():
        deferred = np.flatnonzero(out["deferred"])
        sub = _staged_edge_optima(
            angles[deferred],
            lo[deferred],
            hi[deferred],
            edges[deferred],
            "batched",
            backend,
            None if cut is None else cut[deferred],
        )
        for name in BATCH_ARRAYS:
            out[name][deferred] = getattr(sub, name)
        for name in CERT_FIELDS:
            getattr(cert, name)[deferred] = getattr(sub.certificates, name)
        for j, k in enumerate(deferred.tolist()):
            words[k] = sub.status[j]
        keep = np.flatnonzero(~out["deferred"][problem_sets])
        paths = [paths[p] for p in keep.tolist()] + list(sub.problem_paths)
        problem_sets = np.concatenate([problem_sets[keep], deferred[sub.problem_sets]])
    return EdgeOptimalBatch(
        out["quality"],
        out["torques"],
        out["certified"],
        out["upper_bound"],
        tuple(words),
        edges,
        angles,
        lo,
        hi,
        out["case"],
        out["orientation"],
        out["iterations"],
        out["candidates"],
        out["gap"],
        cert,
        problem_sets,
        tuple(paths),
    )


def _staged_edge_optima(angles, lo, hi, edges, method, backend, cut) -> EdgeOptimalBatch:
    """The stages of the module docstring, each over every set still open (the reference; with
    the compiled backend stages 1-3 call the compiled kernels)."""
    # (imported here: a compiled solve whose sets Newton's multipliers certify never needs them)
    from formclosure.edge.class_optimum import class_optima
    from formclosure.model.face_affine import ClassFaces, face_planes

    n = angles.shape[0]
    compiled = backend_in_use(backend) == "compiled"
    if compiled:  # stages 1-2 compiled ahead of time (the NumPy functions stay the reference)
        from formclosure.edge.kernels import _front as front
    # 1. force space
    gap, q_f, case = front.bounds_and_case(angles) if compiled else bounds_and_case(angles)
    ordered = np.sort(edges, axis=1)
    distinct = 1 + (np.diff(ordered, axis=1) != 0).sum(axis=1)
    status = np.where(distinct < 3, _CODE["edges"], np.where(gap < GAP_LIMIT, 0, _CODE["gap"]))
    quality = np.zeros(n)
    torques = 0.5 * (lo + hi)
    certified = np.zeros(n, dtype=bool)
    orientation = np.zeros(n, dtype=int)
    iterations = np.zeros(n, dtype=int)
    candidates = np.zeros(n, dtype=int)
    # 2. closure classes
    open_sets = np.flatnonzero(status == 0)
    if compiled:
        planes, margin, deepest = front.planes_and_margins(
            angles[open_sets], lo[open_sets], hi[open_sets]
        )
    else:
        planes = face_planes(angles[open_sets])
        margin, deepest = class_margins(angles[open_sets], lo[open_sets], hi[open_sets], planes)
    has = margin > POSITIVE_TOL  # (S', 2)
    status[open_sets[~has.any(axis=1)]] = _CODE["box"]
    rows, cls = np.nonzero(has)
    sets = open_sets[rows]
    signs = np.array(ORIENTATIONS)[cls]
    points = deepest[rows, cls]
    # 3. per (set, class): structure identification, Newton, certificate, bound
    q_p = np.full(sets.size, -np.inf)
    tau_p = np.zeros((sets.size, 4))
    cert_p = np.zeros(sets.size, dtype=bool)
    bound_p = np.full(sets.size, np.inf)
    mu_p = np.full((sets.size, 4), 0.25)
    fresh = np.zeros(sets.size, dtype=bool)  # the class certificate below is the final one
    iter_p = np.zeros(sets.size, dtype=int)
    cand_p = np.zeros(sets.size, dtype=int)
    path_p: list[tuple[str, ...]] = [()] * sets.size
    planes_p = planes.take(rows)
    pruned_p = np.zeros(sets.size, dtype=bool)
    if method == "batched" and sets.size:
        opt = class_optima(
            angles[sets],
            lo[sets],
            hi[sets],
            signs,
            points,
            planes_p,
            backend,
            None if cut is None else cut[sets],
        )
        pruned_p = opt.below_cutoff
        q_p, tau_p, bound_p = opt.quality, opt.torques, opt.upper_bound
        mu_p = opt.certificates.multipliers.copy()
        fresh[:] = True
        cert_p = opt.certificates.certified | (bound_p <= q_p + GAP_TOL)
        iter_p, cand_p = opt.iterations, opt.iterations + 1
        path_p = [STAGES if r else STAGES[:2] for r in opt.retried]
    # 4. the enumeration for classes neither settled nor bounded below the set's best
    best_q = np.zeros(n)
    np.maximum.at(best_q, sets, np.where(cert_p, q_p, 0.0))
    for p in np.flatnonzero(~cert_p & ~pruned_p & (bound_p > best_q[sets])):
        s = sets[p]
        value, point, ok, its, count, path = _enumerate(
            angles[s], lo[s], hi[s], float(signs[p]), points[p]
        )
        if ok or value > q_p[p]:
            q_p[p], tau_p[p], cert_p[p] = value, point, ok
            bound_p[p] = value if ok else np.inf
            fresh[p] = False
        iter_p[p] += its
        cand_p[p] += count
        path_p[p] = path_p[p] + tuple(path)
    # 5. the better class per set (the last of each set in (set, quality) order)
    np.add.at(iterations, sets, iter_p)
    np.add.at(candidates, sets, cand_p)
    best = np.full(n, -1)
    order = np.lexsort((q_p, sets))
    last = np.append(sets[order][1:] != sets[order][:-1], True) if order.size else order
    best[sets[order][last]] = order[last]
    win = np.flatnonzero(best >= 0)
    bp = best[win]
    top = np.full(n, -np.inf)
    top[win] = q_p[bp]
    # every class is settled, or proven unable to beat the best one
    settled = cert_p | (bound_p <= top[sets] + GAP_TOL)
    all_certified = np.ones(n, dtype=bool)
    np.logical_and.at(all_certified, sets, settled)
    worst = np.full(n, -np.inf)
    np.maximum.at(worst, sets, np.maximum(bound_p, q_p))
    gap = np.zeros(n)
    gap[win] = np.maximum(worst[win] - q_p[bp], 0.0)
    good = q_p[bp] > 0.0
    quality[win[good]] = q_p[bp[good]]
    torques[win[good]] = tau_p[bp[good]]
    orientation[win[good]] = signs[bp[good]].astype(int)
    certified[win[good]] = all_certified[win[good]]
    status[win[good]] = np.where(all_certified[win[good]], _CODE["optimal"], _CODE["not certified"])
    if pruned_p.any():  # a class stopped below the cutoff and nothing reached it
        reached = np.zeros(n, dtype=bool)
        np.logical_or.at(reached, sets, cert_p & (q_p >= cut[sets]))
        stopped = np.zeros(n, dtype=bool)
        np.logical_or.at(stopped, sets, pruned_p)
        below = stopped & ~reached
        status[below] = _CODE["below"]
        certified[below] = False
        gap[below] = np.maximum(cut[below] - quality[below], 0.0)
    # the winning classes' certificates, for the diagnostics (computed anew where the
    # enumeration replaced the point)
    wp = bp[good]
    certificates = Certificates(
        np.zeros(n, bool),
        np.full(n, np.inf),
        np.zeros(n),
        np.zeros((n, 4), bool),
        np.zeros((n, 4), bool),
        np.zeros((n, 4), bool),
        np.zeros((n, 4)),
    )
    if wp.size:
        if fresh[wp].all():
            cert_w = Certificates(*(getattr(opt.certificates, f)[wp] for f in CERT_FIELDS))
        else:
            faces_w = ClassFaces.build(planes_p.take(wp), signs[wp])
            cert_w = certify_many(faces_w, lo[win[good]], hi[win[good]], tau_p[wp], mu_p[wp])
        for name in CERT_FIELDS:
            getattr(certificates, name)[win[good]] = getattr(cert_w, name)
    status[win[~good]] = _CODE["none"]
    return EdgeOptimalBatch(
        quality,
        torques,
        certified,
        q_f,
        tuple(_WORDS[c] for c in status.tolist()),
        edges,
        angles,
        lo,
        hi,
        np.where(status == _CODE["gap"], 0, case),
        orientation,
        iterations,
        candidates,
        gap,
        certificates,
        sets,
        tuple(path_p),
    )


def _edge_indices(table: EdgeTable, sets) -> np.ndarray:
    """``(S, 4)`` 0-based edge indices from an index array or a list of label tuples."""
    if isinstance(sets, np.ndarray) and np.issubdtype(sets.dtype, np.integer):
        idx = sets.reshape(-1, 4) if sets.size % 4 == 0 and sets.ndim <= 2 else None
        if idx is None or (sets.ndim == 2 and sets.shape[1] != 4):
            raise InvalidEdgeSet(f"edge sets must have shape (S, 4), got {sets.shape}")
        bad = (idx < 0) | (idx >= len(table))
        if bad.any():
            k = np.argwhere(bad)[0]
            raise InvalidEdgeSet(
                f"set {k[0]}: edge index {idx[k[0], k[1]]} is outside 0..{len(table) - 1}"
            )
        return idx.astype(np.int64)
    return np.array([table.contact_data(s)[0] for s in sets], dtype=np.int64).reshape(-1, 4)


def edge_optimal_many(
    table: EdgeTable, sets, method: str = "batched", *, friction: float | None = None
) -> EdgeOptimalBatch | FrictionalEdgeBatch:
    """Edge-optimal grasps on many sets of four edges of ``table`` at once.

    Args:
        table: the part's edge table.
        sets: ``(S, 4)`` 0-based edge indices, or a sequence of four-edge tuples (indices or
            labels); repeats allowed (two contacts on one edge).
        method: ``"batched"`` (default) or ``"enumeration"`` (every structure, set by set).
        friction: with a coefficient mu, sets of two to four frictional contacts, each
            proven on its own (a :class:`FrictionalEdgeBatch`).

    Raises:
        InvalidEdgeSet: a set with edges the table does not have, or not four.

    Examples:
        >>> import formclosure as fc
        >>> part = fc.Polygon([(0, 0), (0, 1), (1.2, 1.3), (1.7, 2.6), (2.2, 1.8),
        ...                    (1.7, 0.5), (3.6, -0.8), (0.8, -0.8)])
        >>> table = part.edge_table(margin=0.05, torque_scale=1.0)
        >>> b = fc.edge_optimal_many(table, [('E2', 'E8', 'E5', 'E6'), ('E6', 'E1', 'E7', 'E4')])
        >>> [round(float(q), 7) for q in b.quality]
        [0.3999208, 0.4040015]
        >>> round(b.result(0).quality, 7)
        0.3999208
    """
    if friction is not None:
        from formclosure.friction import search as friction_search

        friction_search.table_columns(table)
        rows = [
            [table.index(e) for e in s]
            for s in (sets.tolist() if isinstance(sets, np.ndarray) else sets)
        ]
        if len({len(r) for r in rows}) > 1:
            raise InvalidEdgeSet("give sets of one size (two, three or four contact edges)")
        return frictional_edge_optima(table, rows, friction)
    idx = _edge_indices(table, sets)
    return edge_optimal_contacts_many(
        table.angles[idx], table.tau_min[idx], table.tau_max[idx], idx, method
    )


@dataclass(frozen=True)
class FrictionalEdgeBatch:
    """Frictional edge optima of ``S`` sets of ``k`` contacts, each proven on its own."""

    quality: np.ndarray  # (S,)
    torques: np.ndarray  # (S, k)
    upper_bound: np.ndarray  # (S,) no placement on the set has Q above this
    status: tuple[str, ...]
    edges: np.ndarray  # (S, k)
    angles: np.ndarray = field(repr=False)
    friction: float = 0.0

    def __len__(self) -> int:
        return int(self.quality.size)

    def result(self, k: int) -> EdgeOptimalResult:
        return EdgeOptimalResult(
            float(self.quality[k]),
            self.torques[k].copy(),
            tuple(int(e) for e in self.edges[k]),
            self.status[k],
            float(self.upper_bound[k]),
            None,
            self.angles[k].copy(),
        )


def frictional_edge_optima(
    table: EdgeTable, sets, friction: float, time_limit: float | None = None
) -> FrictionalEdgeBatch:
    """Every set's own frictional optimum (``friction.best_first``, one incumbent per set);
    after ``time_limit`` seconds (default ``friction.DEFAULT_TIME_LIMIT``) the sets not yet
    proven say "time limit" and keep their certified bounds."""
    mu = cones.check_friction(friction)
    idx = np.asarray(sets, dtype=np.int64)
    if idx.ndim != 2 or idx.shape[1] not in cones.CONTACTS:
        raise InvalidEdgeSet(f"give sets of two, three or four contact edges, got {sets!r}")
    k = idx.shape[1]
    from formclosure.friction import search as friction_search

    if mu == 0.0:
        status = f"no form closure: {k} frictionless contacts cannot hold a planar part"
        q, tau = np.zeros(len(idx)), 0.5 * (table.tau_min[idx] + table.tau_max[idx])
        up, statuses = np.zeros(len(idx)), (status,) * len(idx)
    else:
        limit = friction_search.DEFAULT_TIME_LIMIT if time_limit is None else time_limit
        out = friction_search.best_first(table, mu, idx, limit, shared=False)
        q, tau, up = out.quality, out.torques, out.upper_bound
        gap = max(friction_search.GAP, 1e-12)
        statuses = tuple(
            "no form closure with friction on these edges"
            if u <= 0.0
            else ("optimal" if u <= v + gap else out.stopped or "not certified")
            for v, u in zip(q.tolist(), up.tolist(), strict=True)
        )
    return FrictionalEdgeBatch(q, tau, up, statuses, idx, table.angles[idx], mu)


def edge_optimal(
    table: EdgeTable,
    edges: Sequence[int | str],
    method: str = "batched",
    *,
    friction: float | None = None,
) -> EdgeOptimalResult:
    """Edge-optimal grasp G_e: the torques on ``edges`` that maximise Q (Definition 1).

    Args:
        table: the part's edge table.
        edges: four edges (0-based indices or labels), repeats allowed (two contacts on one
            edge).
        method: ``"batched"`` (default) or ``"enumeration"``.
        friction: with a coefficient mu, two to four frictional contacts (MATH.md,
            "Friction"), proven by the frictional branch and bound; 0 with four edges is
            the frictionless optimum.

    Returns:
        The optimum; ``quality == 0`` with a status saying why when the edges allow no
        form-closure grasp.

    Raises:
        InvalidEdgeSet: edges the table does not have, or not four of them.

    Examples:
        >>> import formclosure as fc
        >>> part = fc.Polygon([(0, 0), (0, 1), (1.2, 1.3), (1.7, 2.6), (2.2, 1.8),
        ...                    (1.7, 0.5), (3.6, -0.8), (0.8, -0.8)])
        >>> table = part.edge_table(margin=0.05, torque_scale=1.0)
        >>> r = fc.edge_optimal(table, ['E2', 'E8', 'E5', 'E6'])
        >>> round(r.quality, 7), r.diagnostics.structure
        (0.3999208, 'three free torques')
    """
    if friction is not None and not (
        cones.check_friction(friction) == 0.0 and not isinstance(edges, str) and len(edges) == 4
    ):
        from formclosure.friction import search as friction_search

        friction_search.table_columns(table)  # (the distances column, or a clear error)
        return frictional_edge_optima(
            table, friction_search.edge_sets_of(table, edges), friction
        ).result(0)
    idx, angles, lo, hi = table.contact_data(edges)
    return edge_optimal_contacts(angles, lo, hi, idx, method)


def edge_optimal_contacts(
    angles, lo, hi, edges=(0, 1, 2, 3), method: str = "batched"
) -> EdgeOptimalResult:
    """:func:`edge_optimal` on raw contact data: four angles and real torque ranges."""
    batch = edge_optimal_contacts_many(
        np.asarray(angles, dtype=float)[None],
        np.asarray(lo, dtype=float)[None],
        np.asarray(hi, dtype=float)[None],
        np.asarray(edges, dtype=np.int64)[None],
        method,
    )
    return batch.result(0)
