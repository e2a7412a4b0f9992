"""Edge-optimal grasp G_e on a given set of contact edges (Algorithm 2, extended).

Within one orientation class (sign of the signed volume V) the optimum is a point where some
torques are at an extreme of their real range, the others free, and a set of faces is at the
common minimal distance Q.  Algorithm 2 enumerates such structures through Propositions 1-3;
here every structure that the optimality conditions allow is solved:

1. all four torques at extremes (step 4b-i);
2. one free torque, two faces at equal distance (Proposition 1; closed form, eq. 32);
3. two free torques, three faces at equal distance (s = 2 with a torque fixed; closed form);
4. two free torques, two faces at equal distance and F = 0 (s = 1, eq. 28; 1-D search, step 6a);
5. three free torques (s = 2, 3; 1-D search over the closed forms, step 7a).

Why the list is complete: a face is never the only active face for a free torque (at a
stationary point of D_hij along tau_h the plane through w_i w_j is perpendicular to the
perpendicular from the origin to that line, so the neighbouring face through w_i w_j is at most
as far, and both tangent to the ball means a flat tetrahedron); so every free torque lies in at
least two active faces, which with a square Lagrange system leaves exactly the structures above,
and scaling all torques up never lowers Q, so four free torques are never needed.

Order of work: structures 1-3 are closed forms and are solved first; the best point is then
certified (``certificate``): the KKT conditions are sufficient because every D_l is
pseudo-concave inside a class.  When the certificate fails, Newton's method on the Lagrange
system (eq. 26-27, ``lagrange_newton``) is tried for the structure with one more free torque
(the bound whose multiplier has the wrong sign is among those tried); only when that is not
certified either are structures 4 and 5 searched exhaustively (1-D searches).  A result that is
still not certified is reported as such (``diagnostics.certified``), never hidden.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import combinations

import numpy as np

from formclosure import candidates as cand
from formclosure.certificate import Certificate, certify
from formclosure.closure_region import POSITIVE_TOL, class_margin
from formclosure.edge_table import EdgeTable
from formclosure.force_space import ForceSpace, force_space
from formclosure.generated.numpy import lagrange
from formclosure.lagrange_newton import solve_structure
from formclosure.wrench import ORIENTATIONS

STRUCTURES = (
    "all contacts at extremes",
    "one free torque, two equal faces",
    "two free torques, three equal faces",
    "two free torques, two equal faces (F = 0)",
    "three free torques",
    "deepest point of the closure region",
)


@dataclass(frozen=True)
class Diagnostics:
    """The path the solver took for one edge set."""

    case: int  # s of Proposition 2 from the force directions (0: no closure possible)
    orientation: int  # sign of V of the optimum (0 without closure)
    structure: str  # which optimality structure produced the optimum
    at_extremes: tuple[int, ...]  # contacts (positions in ``edges``) fixed at an extreme
    active_faces: tuple[int, ...]  # faces (by the contact they omit) at distance Q
    evaluation_function: float | None  # F of eq. (28) where the structure has one
    root_iterations: int  # 1-D search iterations (steps 6a, 7a)
    candidates: int  # candidate points evaluated
    certified: bool  # KKT certificate of global optimality in the class
    certificate_residual: float
    searched: tuple[str, ...] = field(default=())


@dataclass(frozen=True)
class EdgeOptimalResult:
    """Edge-optimal grasp: quality, torques (in the order of ``edges``) and how it was found."""

    quality: float
    torques: np.ndarray
    edges: tuple[int, ...]
    status: str
    upper_bound: float
    diagnostics: Diagnostics | None = None

    @property
    def form_closure(self) -> bool:
        return self.quality > 0.0


def _no_closure(edges, lo, hi, fs: ForceSpace, status: str, diag=None) -> EdgeOptimalResult:
    return EdgeOptimalResult(0.0, 0.5 * (lo + hi), edges, status, fs.upper_bound, diag)


def _evaluation_function(angles, torques, cert: Certificate) -> float | None:
    """F (eq. 28) for s = 1 when exactly two torques are free and two faces active."""
    free = [m for m in range(4) if m not in cert.at_lower + cert.at_upper]
    if len(free) != 2 or len(cert.active_faces) != 2:
        return None
    fixed = [m for m in range(4) if m not in free]
    order = free + fixed  # (h, i, j, k): unknowns h, i; faces {h, i, j}, {h, i, k}
    return float(lagrange.evaluation_function_s1(angles[order], torques[order]))


def closed_form_candidates(problem: cand.ClassProblem) -> list[tuple[np.ndarray, int]]:
    """Structures 1-3 (tagged): the same points serve both orientation classes."""
    out = [(cand.corners(problem)[1], 0)]
    jobs = [(m, problem.extremes(tuple(x for x in range(4) if x != m))) for m in range(4)]
    out.append((cand.one_free(problem, jobs)[1], 1))
    jobs = [
        (m, p, problem.extremes(tuple(x for x in range(4) if x not in (m, p))))
        for m, p in combinations(range(4), 2)
    ]
    out.append((cand.two_free_three_faces(problem, jobs)[1], 2))
    return out


def solve_class(angles, lo, hi, orientation: float, closed_forms):
    """Best point, its structure and certificate in one orientation class."""
    problem = cand.ClassProblem(angles, lo, hi, orientation)
    found: list[tuple[np.ndarray, int]] = []

    def add(pts: np.ndarray, structure: int) -> None:
        if pts.shape[0]:
            found.append((pts, structure))

    def best():
        pts = np.concatenate([p for p, _ in found])
        tags = np.concatenate([np.full(p.shape[0], s) for p, s in found])
        vals = np.nan_to_num(problem.quality(pts), nan=-np.inf)
        k = int(np.argmax(vals))
        return float(vals[k]), pts[k], int(tags[k]), pts.shape[0]

    for pts, tag in closed_forms:
        add(pts, tag)
    searched = [STRUCTURES[0], STRUCTURES[1], STRUCTURES[2]]
    value, point, tag, count = best()
    cert = certify(angles, lo, hi, orientation, point)
    if not cert.certified and value > 0:
        # Newton on the structure with one more free torque (a released bound), same faces
        fixed = cert.at_lower + cert.at_upper
        free_now = [m for m in range(4) if m not in fixed]
        for m in fixed:
            free = free_now + [m]
            tau = solve_structure(angles, lo, hi, orientation, point, free, cert.active_faces)
            if tau is not None:
                add(tau[None, :], 3 if len(free) == 2 else 4)
        searched.append("Newton on the structure with one bound released")
        value, point, tag, count = best()
        cert = certify(angles, lo, hi, orientation, point)
    if not cert.certified:
        add(cand.two_free_two_faces(problem)[1], 3)
        searched.append(STRUCTURES[3])
        value, point, tag, count = best()
        cert = certify(angles, lo, hi, orientation, point)
    if not cert.certified:
        add(cand.three_free(problem)[1], 4)
        searched.append(STRUCTURES[4])
        value, point, tag, count = best()
        cert = certify(angles, lo, hi, orientation, point)
    return value, point, tag, count, cert, problem.root_iterations, tuple(searched)


def edge_optimal(table: EdgeTable, edges: Sequence[int | str]) -> EdgeOptimalResult:
    """Edge-optimal grasp G_e: the torques on ``edges`` that maximise Q (Definition 1).

    Args:
        table: the part's edge table.
        edges: four edges (0-based indices or labels), repeats allowed (two contacts on one
            edge).

    Returns:
        The optimum; ``quality == 0`` with a status saying why when the edges allow no
        form-closure grasp.
    """
    idx, angles, lo, hi = table.contact_data(edges)
    return edge_optimal_contacts(angles, lo, hi, idx)


def edge_optimal_contacts(angles, lo, hi, edges=(0, 1, 2, 3)) -> EdgeOptimalResult:
    """:func:`edge_optimal` on raw contact data: four angles and real torque ranges."""
    angles = np.asarray(angles, dtype=float)
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    edges = tuple(int(e) for e in edges)
    fs = force_space(angles)
    if len(set(edges)) < 3:
        return _no_closure(edges, lo, hi, fs, "no form closure: fewer than three contact edges")
    if not fs.closure_possible:
        return _no_closure(
            edges, lo, hi, fs, "no form closure: the origin is not strictly inside P_f"
        )
    margins = {c: class_margin(angles, lo, hi, c) for c in ORIENTATIONS}
    classes = [c for c in ORIENTATIONS if margins[c][0] > POSITIVE_TOL]
    if not classes:
        return _no_closure(
            edges, lo, hi, fs, "no form closure: no contact positions on these edges"
        )
    shared = cand.ClassProblem(angles, lo, hi, classes[0], orientations=tuple(classes))
    closed_forms = closed_form_candidates(shared)
    # the deepest point of each class's closure region is a candidate too: Q > 0 there
    results = [
        solve_class(angles, lo, hi, c, closed_forms + [(margins[c][1][None, :], 5)])
        for c in classes
    ]
    k = int(np.argmax([r[0] for r in results]))
    value, point, tag, count, cert, iterations, searched = results[k]
    total = sum(r[3] for r in results)
    iterations = sum(r[5] for r in results)
    if value <= 0.0:
        diag = Diagnostics(
            fs.case, 0, "none", (), (), None, iterations, total, False, np.inf, searched
        )
        return _no_closure(
            edges, lo, hi, fs, "not certified: closure exists but no candidate has Q > 0", diag
        )
    diag = Diagnostics(
        case=fs.case,
        orientation=int(classes[k]),
        structure=STRUCTURES[tag],
        at_extremes=tuple(sorted(cert.at_lower + cert.at_upper)),
        active_faces=cert.active_faces,
        evaluation_function=_evaluation_function(angles, point, cert),
        root_iterations=iterations,
        candidates=total,
        certified=cert.certified,
        certificate_residual=cert.residual,
        searched=searched,
    )
    status = "optimal" if cert.certified else "not certified"
    return EdgeOptimalResult(value, point, edges, status, fs.upper_bound, diag)
