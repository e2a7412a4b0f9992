"""Algorithm 2 by enumeration: every optimality structure solved, the best point certified.

Within one orientation class the optimum is a point where some torques are at an extreme of
their real range, the others free, and a set of faces is at the common minimal distance Q.
Algorithm 2 enumerates such structures through Propositions 1-3; here every structure that the
optimality conditions allow is solved:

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
certified (``certificate``).  When the certificate fails, Newton's method on the Lagrange
system (eq. 26-27, ``lagrange_newton``) is tried for the structure with one more free torque;
only when that is not certified either are structures 4 and 5 searched exhaustively (1-D
searches).  This is ``edge_optimal(..., method="enumeration")`` and the fallback of the
batched solver for the sets its certificate rejects.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np

from formclosure.edge import candidates as cand
from formclosure.edge.certificate import certify
from formclosure.edge.lagrange_newton import solve_structure
from formclosure.edge.structures import STRUCTURES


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
