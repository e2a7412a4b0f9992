"""Object-optimal grasp G_o over the whole part (Algorithm 1).

All sets of four edges and of three edges with two contacts on one of them are formed; those
whose force directions hold the origin strictly inside P_f are ordered by the upper bound Q_f
(eq. 6) and evaluated with the edge-optimal solver until the best quality reaches the next bound.
Ties in Q_f are broken by the edge indices (lexicographic), and a set replaces the incumbent
only when it is strictly better, so the result is deterministic.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import combinations

import numpy as np

from formclosure.crosscheck import ipopt_contacts
from formclosure.edge_optimal import EdgeOptimalResult, edge_optimal_contacts
from formclosure.edge_table import EdgeTable
from formclosure.errors import InvalidEdgeTable, LimitExceeded
from formclosure.force_space import GAP_LIMIT, upper_bounds
from formclosure.polygon import Polygon

METHODS = ("analytic", "ipopt")
MAX_EDGES = 80  # C(80, 4) + 3 C(80, 3) = 1.8 million edge sets: about 200 MB to rank


@dataclass(frozen=True)
class Contact:
    """One contact of the grasp."""

    edge: int  # index into the edge table
    label: str
    angle: float  # inward normal angle
    torque: float
    point: tuple[float, float] | None  # in part coordinates when the part is a polygon


@dataclass(frozen=True)
class ObjectOptimalResult:
    quality: float
    edges: tuple[int, ...]
    torques: np.ndarray
    upper_bound: float
    contacts: tuple[Contact, ...]
    stats: dict[str, int]
    status: str
    table: EdgeTable = field(repr=False)
    edge_result: EdgeOptimalResult | None = field(default=None, repr=False)

    @property
    def form_closure(self) -> bool:
        return self.quality > 0.0


def grasp_contacts(part, table: EdgeTable, edges, torques, margin, torque_scale):
    """The four contacts of a grasp, with their points on the outline when ``part`` has one."""
    contacts = []
    for e, t in zip(edges, torques, strict=True):
        point = None
        if isinstance(part, Polygon):
            p = part.contact_point(table.labels[e], float(t), margin, torque_scale)
            point = (float(p[0]), float(p[1]))
        contacts.append(Contact(int(e), table.labels[e], float(table.angles[e]), float(t), point))
    return tuple(contacts)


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
    return EdgeTable(table.angles, lam * lo, lam * hi, table.labels)


def optimal_grasp(
    part: Polygon | EdgeTable,
    margin: float = 0.0,
    torque_scale: float | str = 1.0,
    method: str = "analytic",
    progress=None,
) -> ObjectOptimalResult:
    """Object-optimal grasp G_o (Definition 2) of a polygon or an edge table (Algorithm 1).

    Args:
        part: the part outline, or its edge table.
        margin: security distance excluded at both ends of every edge.
        torque_scale: the metric constant lambda, or ``"radius"`` for a polygon.
        method: ``"analytic"`` (Algorithm 2) or ``"ipopt"`` (the cross-check) in step 5.1.
        progress: optional callable ``progress(done, total)`` called after each evaluation.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if isinstance(part, Polygon):
        table = part.edge_table(margin, torque_scale)
    elif isinstance(part, EdgeTable):
        table = _scaled_table(part, float(margin), torque_scale)
    else:
        raise TypeError(f"part must be a Polygon or an EdgeTable, not {type(part).__name__}")
    if len(table) > MAX_EDGES:
        raise LimitExceeded(
            f"the part has {len(table)} usable edges; the whole-part search takes at most "
            f"{MAX_EDGES} (simplify the outline, coarsen the chord tolerance, or solve chosen "
            "edges with edge_optimal)"
        )
    sets = edge_sets(len(table))
    gaps, q_f = upper_bounds(table.angles[sets])  # steps 2-3
    keep = gaps < GAP_LIMIT
    sets, q_f = sets[keep], q_f[keep]
    rank = np.lexsort([sets[:, 3], sets[:, 2], sets[:, 1], sets[:, 0], -q_f])
    bounded = [(-float(q_f[k]), tuple(int(e) for e in sets[k])) for k in rank]  # step 4
    best_q, best, best_set, evaluated = 0.0, None, None, 0
    for k, (neg_qf, s) in enumerate(bounded):
        if best_q > 0.0 and best_q >= -neg_qf:
            break  # step 5.3: no later set can do better
        sel = list(s)
        if method == "analytic":
            r = edge_optimal_contacts(table.angles[sel], table.tau_min[sel], table.tau_max[sel], s)
        else:
            q, tau, status = ipopt_contacts(
                table.angles[sel], table.tau_min[sel], table.tau_max[sel]
            )
            r = EdgeOptimalResult(q, tau, s, status, -neg_qf)
        evaluated += 1
        if r.quality > best_q:
            best_q, best, best_set = r.quality, r, s
        if progress is not None:
            progress(k + 1, len(bounded))
    stats = {"edge_sets": int(keep.size), "closure_sets": len(bounded), "evaluated": evaluated}
    if best is None:
        return ObjectOptimalResult(
            0.0,
            (),
            np.zeros(0),
            0.0,
            (),
            stats,
            "no form-closure grasp with four frictionless contacts exists on this part",
            table,
        )
    contacts = grasp_contacts(part, table, best_set, best.torques, margin, torque_scale)
    return ObjectOptimalResult(
        best_q,
        tuple(int(e) for e in best_set),
        best.torques,
        best.upper_bound,
        contacts,
        stats,
        "optimal" if method == "analytic" and best.status == "optimal" else best.status,
        table,
        best,
    )
