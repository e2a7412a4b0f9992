"""Candidate optima of one orientation class, by the structure of the optimality conditions.

At an edge-optimal grasp some torques sit at an extreme of their real range and the others are
free; the faces at distance Q from the origin are "active".  Each generator below solves the
equations of one such structure (Propositions 1-3 and Algorithm 2 with its extension, see
``edge_optimal``).  Every generator takes base points ``(N, 4)`` whose known torques are set and
returns ``(rows, points)``: the base row each candidate came from and the candidate torques.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import combinations, product

import numpy as np

from formclosure.edge import constraints, polynomials
from formclosure.generated.numpy import lagrange
from formclosure.model.wrench import class_quality, face_distances, face_gradients

GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0


@dataclass
class ClassProblem:
    """Four contacts on their edges, restricted to one orientation class ``c = sign(V)``."""

    angles: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    orientation: float
    orientations: tuple[float, ...] = ()  # classes served by shared candidates (see polish)
    pair_coefficients: dict[tuple[int, int], np.ndarray] = field(init=False)
    root_iterations: int = 0

    def __post_init__(self) -> None:
        self.pair_coefficients = {
            pair: constraints.coefficients(self.angles, *pair) for pair in constraints.FACE_PAIRS
        }

    def quality(self, torques: np.ndarray) -> np.ndarray:
        return class_quality(self.angles, torques, self.orientation)

    def best_quality(self, torques: np.ndarray) -> np.ndarray:
        """Quality in the best of the served classes (the equations do not depend on c)."""
        classes = self.orientations or (self.orientation,)
        return np.max([class_quality(self.angles, torques, c) for c in classes], axis=0)

    def extremes(self, contacts: tuple[int, ...]) -> np.ndarray:
        """Base points ``(2^n, 4)`` with ``contacts`` at every combination of extremes."""
        out = []
        for choice in product((0, 1), repeat=len(contacts)):
            t = 0.5 * (self.lo + self.hi)
            for m, side in zip(contacts, choice, strict=True):
                t[m] = self.hi[m] if side else self.lo[m]
            out.append(t)
        return np.array(out)


def corners(problem: ClassProblem) -> tuple[np.ndarray, np.ndarray]:
    """All four contacts at extremes of their edges (Algorithm 2, step 4b-i)."""
    pts = problem.extremes((0, 1, 2, 3))
    return np.arange(len(pts)), pts


def one_free(
    problem: ClassProblem, jobs: list[tuple[int, np.ndarray]]
) -> tuple[np.ndarray, np.ndarray]:
    """One unknown torque, the others known: the roots of D_a = D_b in it (Proposition 1).

    A maximum of min_l D_l along one torque lies where two faces are at equal distance (a face
    alone is never stationary there, see ``edge_optimal``), so the candidates are the roots of
    the six constraints eq. (32) in [tau_min, tau_max] plus, from the corners, the extremes.

    Args:
        jobs: ``(m, base)`` pairs: the unknown contact and ``(N, 4)`` base points.

    Returns:
        ``(rows, points)`` with rows numbering the base points of all jobs in order.
    """
    polys, scales, bases, unknown, offset = [], [], [], [], 0
    for m, base in jobs:
        n = base.shape[0]
        for (a, b), coeffs in problem.pair_coefficients.items():
            poly, scale = constraints.univariate(coeffs, a, b, m, base)
            polys.append(poly)
            scales.append(scale)
            bases.append(np.arange(offset, offset + n))
            unknown.append(np.full(n, m))
        offset += n
    rows_of = np.concatenate(bases)
    m_of = np.concatenate(unknown)
    r, x = polynomials.real_roots(
        np.concatenate(polys), problem.lo[m_of], problem.hi[m_of], np.concatenate(scales)
    )
    rows = rows_of[r]
    pts = np.concatenate([base for _, base in jobs])[rows].copy()
    pts[np.arange(rows.size), m_of[r]] = x
    return rows, pts


def _elimination_plan(faces: tuple[int, int, int], m: int, p: int):
    """Two constraints of ``faces`` and the unknown that is linear in both (eq. 32)."""
    pairs = list(combinations(faces, 2))
    for e1, e2 in combinations(pairs, 2):
        for x, y in ((m, p), (p, m)):
            if constraints.degree(*e1, x) <= 1 and constraints.degree(*e2, x) <= 1:
                return e1, e2, x, y
    raise AssertionError(f"no linear unknown for faces {faces}")


def two_free_three_faces(
    problem: ClassProblem, jobs: list[tuple[int, int, np.ndarray]], polish: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Two unknown torques and three faces at equal distance: two constraints, two unknowns.

    Both constraints are linear in one unknown x (eq. 32), ``A_1(y) + B_1(y) x = 0`` and
    ``A_2(y) + B_2(y) x = 0``; eliminating x leaves ``A_1 B_2 - A_2 B_1 = 0``, a polynomial of
    degree <= 6 in y, solved in closed form; x follows from the better conditioned constraint.
    The candidates that can be the best are polished by Newton steps on the distances.

    Args:
        jobs: ``(m, p, base)``: the two unknown contacts and ``(N, 4)`` base points.
    """
    res, scale, coef, rows_of, x_of, y_of, faces_of, offset = [], [], [], [], [], [], [], 0
    for m, p, base in jobs:
        n = base.shape[0]
        for faces in combinations(range(4), 3):
            e1, e2, x, y = _elimination_plan(faces, m, p)
            b1, s1 = constraints.bivariate(problem.pair_coefficients[e1], *e1, x, y, base)
            b2, s2 = constraints.bivariate(problem.pair_coefficients[e2], *e2, x, y, base)
            a1, c1, a2, c2 = b1[:, 0], b1[:, 1], b2[:, 0], b2[:, 1]
            res.append(polynomials.polymul(a1, c2) - polynomials.polymul(a2, c1))
            scale.append(
                polynomials.polymul(s1[:, 0], s2[:, 1]) + polynomials.polymul(s2[:, 0], s1[:, 1])
            )
            coef.append(np.stack([a1, c1, a2, c2], axis=1))
            rows_of.append(np.arange(offset, offset + n))
            x_of.append(np.full(n, x))
            y_of.append(np.full(n, y))
            faces_of.append(np.tile(faces, (n, 1)))
        offset += n
    base = np.concatenate([b for _, _, b in jobs])
    rows_of, x_of, y_of = np.concatenate(rows_of), np.concatenate(x_of), np.concatenate(y_of)
    coef, faces_of = np.concatenate(coef), np.concatenate(faces_of)
    r, yv = polynomials.real_roots(
        np.concatenate(res), problem.lo[y_of], problem.hi[y_of], np.concatenate(scale)
    )
    if r.size == 0:
        return np.zeros(0, dtype=int), np.zeros((0, 4))
    num1, den1 = polynomials.polyval(coef[r, 0], yv), polynomials.polyval(coef[r, 1], yv)
    num2, den2 = polynomials.polyval(coef[r, 2], yv), polynomials.polyval(coef[r, 3], yv)
    use1 = np.abs(den1) >= np.abs(den2)
    num, den = np.where(use1, num1, num2), np.where(use1, den1, den2)
    ok = np.abs(den) > 1e-14 * (np.abs(num) + 1e-300)
    r, yv, xv = r[ok], yv[ok], -num[ok] / den[ok]
    xi, yi = x_of[r], y_of[r]
    lo_x, hi_x = problem.lo[xi], problem.hi[xi]
    slack = 1e-9 * (1 + hi_x - lo_x)
    inside = (xv >= lo_x - slack) & (xv <= hi_x + slack)
    r, xv, yv, xi, yi = r[inside], xv[inside], yv[inside], xi[inside], yi[inside]
    pts = base[rows_of[r]].copy()
    k = np.arange(r.size)
    pts[k, xi] = np.clip(xv, problem.lo[xi], problem.hi[xi])
    pts[k, yi] = yv
    if polish and r.size:
        q = np.nan_to_num(problem.best_quality(pts), nan=-np.inf, neginf=-np.inf)
        top = float(np.max(q))
        near = q >= top - 1e-6 * (1.0 + abs(top)) if np.isfinite(top) else np.zeros(q.size, bool)
        cols = np.stack([xi, yi], axis=1)
        pts[near] = polish_equal_faces(problem, pts[near], cols[near], faces_of[r][near])
    return rows_of[r], pts


def polish_equal_faces(
    problem: ClassProblem, pts: np.ndarray, free: np.ndarray, faces: np.ndarray, steps: int = 3
) -> np.ndarray:
    """Newton steps on D_f0 - D_fj = 0 (all listed faces equal) in the free torques.

    ``free``: ``(N, s)`` unknown contacts per point; ``faces``: ``(N, s + 1)`` the faces that are
    to be at equal distance: a square system.  A step is kept only where it lowers the residual.
    """
    if pts.shape[0] == 0:
        return pts
    k = np.arange(pts.shape[0])[:, None]

    def residual(t):
        d = np.take_along_axis(face_distances(problem.angles, t, problem.orientation), faces, 1)
        with np.errstate(invalid="ignore"):
            return d[:, :1] - d[:, 1:]

    r = residual(pts)
    for _ in range(steps):
        g = face_gradients(problem.angles, pts, problem.orientation)  # (N, face, torque)
        g = np.take_along_axis(g, faces[:, :, None], axis=1)
        g = np.take_along_axis(g, free[:, None, :], axis=2)  # (N, s + 1 faces, s unknowns)
        jac = g[:, :1] - g[:, 1:]
        with np.errstate(invalid="ignore"):
            good = np.abs(np.linalg.det(jac)) > 1e-12
        step = np.zeros(r.shape)
        if good.any():
            step[good] = np.linalg.solve(jac[good], r[good][:, :, None])[:, :, 0]
        trial = pts.copy()
        trial[k, free] -= step
        trial = np.clip(trial, problem.lo, problem.hi)
        rt = residual(trial)
        better = np.nan_to_num(np.abs(rt).max(axis=1), nan=np.inf) < np.abs(r).max(axis=1)
        pts = np.where(better[:, None], trial, pts)
        r = np.where(better[:, None], rt, r)
    return pts


def golden_search(
    problem: ClassProblem, h, lo: np.ndarray, hi: np.ndarray, grid: int = 9, tol: float = 1e-12
):
    """Maximise quasi-concave functions ``h`` on intervals ``[lo, hi]`` (one per row).

    ``h(x) -> (values, points)``.  A grid locates a point of positive value, then golden-section
    steps shrink the bracket around it; on the positive part a quasi-concave function is
    unimodal, so the bracket keeps the maximiser.  Returns the best value and point per row.
    """
    n = lo.size
    xs = lo[:, None] + (hi - lo)[:, None] * np.linspace(0.0, 1.0, grid)[None, :]
    vals = np.empty((n, grid))
    pts = np.empty((n, grid, 4))
    for g in range(grid):
        vals[:, g], pts[:, g] = h(xs[:, g])
    k = np.argmax(vals, axis=1)
    best_val = vals[np.arange(n), k]
    best_pt = pts[np.arange(n), k]
    a = xs[np.arange(n), np.maximum(k - 1, 0)]
    b = xs[np.arange(n), np.minimum(k + 1, grid - 1)]
    x1 = b - GOLDEN * (b - a)
    x2 = a + GOLDEN * (b - a)
    f1, p1 = h(x1)
    f2, p2 = h(x2)
    for _ in range(80):
        problem.root_iterations += 1
        if np.all(b - a <= tol * (1.0 + np.abs(a))):
            break
        left = f1 >= f2  # keep [a, x2]
        for val, pt in ((f1, p1), (f2, p2)):
            up = val > best_val
            best_val = np.where(up, val, best_val)
            best_pt = np.where(up[:, None], pt, best_pt)
        b = np.where(left, x2, b)
        a = np.where(left, a, x1)
        new_x = np.where(left, b - GOLDEN * (b - a), a + GOLDEN * (b - a))
        fn, pn = h(new_x)
        x2n = np.where(left, x1, new_x)
        f2n = np.where(left, f1, fn)
        p2n = np.where(left[:, None], p1, pn)
        x1 = np.where(left, new_x, x2)
        f1 = np.where(left, fn, f2)
        p1 = np.where(left[:, None], pn, p2)
        x2, f2, p2 = x2n, f2n, p2n
    for val, pt in ((f1, p1), (f2, p2)):
        up = val > best_val
        best_val = np.where(up, val, best_val)
        best_pt = np.where(up[:, None], pt, best_pt)
    return best_val, best_pt


def _best_of_rows(rows: np.ndarray, vals: np.ndarray, pts: np.ndarray, best_pt: np.ndarray):
    """Largest value (and its point) per row; -inf and ``best_pt`` where a row has none."""
    vals = np.nan_to_num(vals, nan=-np.inf)
    best = np.full(best_pt.shape[0], -np.inf)
    best_pt = best_pt.copy()
    if rows.size:
        order = np.lexsort((-vals, rows))
        first = np.ones(order.size, dtype=bool)
        first[1:] = rows[order][1:] != rows[order][:-1]
        sel = order[first]
        best[rows[sel]] = vals[sel]
        best_pt[rows[sel]] = pts[sel]
    return best, best_pt


def best_per_row(problem: ClassProblem, rows: np.ndarray, pts: np.ndarray, n: int):
    """Best candidate (value, point) of each base row; -inf where a row has none."""
    vals = problem.quality(pts) if pts.shape[0] else np.zeros(0)
    return _best_of_rows(rows, vals, pts, np.zeros((n, 4)))


def two_free_two_faces(problem: ClassProblem) -> tuple[np.ndarray, np.ndarray]:
    """Two unknown torques, the two faces through both at equal distance (s = 1, eq. 18-19).

    For unknowns tau_m, tau_p and the other two contacts q, r at extremes, the optimum lies on
    the constraint curve D_q = D_r where the evaluation function F of eq. (28) vanishes.  Along
    tau_m the best point of the curve, h(tau_m) = max over tau_p of min(D_q, D_r), is found in
    closed form (the cubic eq. 32 in tau_p) and h is maximised by a golden-section search: the
    1-D iteration of Algorithm 2, step 6a.  All six pairs and their extremes are searched at once.
    """
    groups, bases, begin = [], [], 0
    for m, p in combinations(range(4), 2):
        q, r = sorted({0, 1, 2, 3} - {m, p})
        base = problem.extremes((q, r))
        groups.append((m, p, q, r, begin, len(base)))
        bases.append(base)
        begin += len(base)
    base = np.concatenate(bases)
    n = base.shape[0]
    m_idx = np.concatenate([np.full(size, m) for m, _, _, _, _, size in groups])
    p_idx = np.concatenate([np.full(size, p) for _, p, _, _, _, size in groups])
    faces = np.concatenate([np.tile((q, r), (size, 1)) for _, _, q, r, _, size in groups])
    lo_p, hi_p = problem.lo[p_idx], problem.hi[p_idx]
    rows_n = np.arange(n)

    def h(x):
        t = base.copy()
        t[rows_n, m_idx] = x
        polys, scales = [], []
        for _, p, q, r, begin, size in groups:
            poly, scale = constraints.univariate(
                problem.pair_coefficients[(q, r)], q, r, p, t[begin : begin + size]
            )
            polys.append(poly)
            scales.append(scale)
        rows, y = polynomials.real_roots(np.concatenate(polys), lo_p, hi_p, np.concatenate(scales))
        cand_rows = np.concatenate([rows_n, rows_n, rows])
        cand = t[cand_rows].copy()
        cand[np.arange(cand_rows.size), p_idx[cand_rows]] = np.concatenate([lo_p, hi_p, y])
        d = face_distances(problem.angles, cand, problem.orientation)
        d = np.take_along_axis(d, faces[cand_rows], axis=1).min(axis=1)
        return _best_of_rows(cand_rows, d, cand, t)

    _, pts = golden_search(problem, h, problem.lo[m_idx], problem.hi[m_idx], tol=1e-7)
    order = np.column_stack([m_idx, p_idx, faces[:, 1], faces[:, 0]])  # (h, i, j, k) of eq. 28
    return rows_n, polish_lagrange(problem, pts, order)


def polish_lagrange(problem: ClassProblem, pts: np.ndarray, order: np.ndarray) -> np.ndarray:
    """Newton steps on D_hij = D_hik and F = 0 (eq. 28) in the unknowns tau_h, tau_i.

    ``order``: ``(N, 4)`` contacts in the roles (h, i, j, k) of the s = 1 evaluation function.
    A step is kept only where it raises the quality, so a point whose optimum has another
    structure keeps its search result.
    """
    k = np.arange(pts.shape[0])
    h_idx, i_idx, j_idx, k_idx = order.T

    def residual(t):
        d = face_distances(problem.angles, t, problem.orientation)
        # faces {h, i, j} and {h, i, k} are those without k and without j
        gap = d[k, k_idx] - d[k, j_idx]
        with np.errstate(divide="ignore", invalid="ignore"):
            f = lagrange.evaluation_function_s1(
                problem.angles[order], np.take_along_axis(t, order, axis=1)
            )
        return np.stack([gap, f], axis=1)

    quality = np.nan_to_num(problem.quality(pts), nan=-np.inf)
    for _ in range(4):
        r = residual(pts)
        jac = np.empty((pts.shape[0], 2, 2))
        for col, idx in enumerate((h_idx, i_idx)):
            step = 1e-6 * (1.0 + np.abs(pts[k, idx]))
            up, down = pts.copy(), pts.copy()
            up[k, idx] += step
            down[k, idx] -= step
            with np.errstate(invalid="ignore", over="ignore"):
                jac[:, :, col] = (residual(up) - residual(down)) / (2 * step[:, None])
        det = jac[:, 0, 0] * jac[:, 1, 1] - jac[:, 0, 1] * jac[:, 1, 0]
        good = np.isfinite(det) & (np.abs(det) > 1e-300) & np.all(np.isfinite(r), axis=1)
        safe = np.where(good, det, 1.0)
        with np.errstate(invalid="ignore", over="ignore"):
            s0 = (jac[:, 1, 1] * r[:, 0] - jac[:, 0, 1] * r[:, 1]) / safe
            s1 = (-jac[:, 1, 0] * r[:, 0] + jac[:, 0, 0] * r[:, 1]) / safe
        trial = pts.copy()
        trial[k, h_idx] -= np.where(good, s0, 0.0)
        trial[k, i_idx] -= np.where(good, s1, 0.0)
        trial = np.clip(np.nan_to_num(trial), problem.lo, problem.hi)
        q_trial = np.nan_to_num(problem.quality(trial), nan=-np.inf)
        better = q_trial > quality
        pts = np.where(better[:, None], trial, pts)
        quality = np.where(better, q_trial, quality)
    return pts


def closed_form_two_free(
    problem: ClassProblem, base: np.ndarray, p: int, q: int
) -> tuple[np.ndarray, np.ndarray]:
    """Every closed-form candidate with tau_p, tau_q unknown and the rest of ``base`` known."""
    n = base.shape[0]
    rows, pts = [], []
    for sides in product((0, 1), repeat=2):
        t = base.copy()
        t[:, p] = problem.hi[p] if sides[0] else problem.lo[p]
        t[:, q] = problem.hi[q] if sides[1] else problem.lo[q]
        rows.append(np.arange(n))
        pts.append(t)
    jobs = []
    for free, fixed in ((p, q), (q, p)):
        for side in (problem.lo[fixed], problem.hi[fixed]):
            t = base.copy()
            t[:, fixed] = side
            jobs.append((free, t))
    r, c = one_free(problem, jobs)
    rows.append(r % n)
    pts.append(c)
    r, c = two_free_three_faces(problem, [(p, q, base)], polish=False)
    rows.append(r)
    pts.append(c)
    return np.concatenate(rows), np.concatenate(pts)


def three_free(problem: ClassProblem) -> tuple[np.ndarray, np.ndarray]:
    """One torque tau_r at an extreme, the other three unknown (s = 2 or 3 with one fixed).

    With the first unknown tau_m set, the remaining two-unknown problem is solved by the closed
    forms above; its optimum as a function of tau_m is maximised by golden-section search
    (Algorithm 2, step 7a).  All four choices of r and both extremes are searched at once.
    """
    groups, bases, start = [], [], 0
    for r in range(4):
        m, p, q = sorted({0, 1, 2, 3} - {r})
        base = problem.extremes((r,))
        groups.append((m, p, q, start, len(base)))
        bases.append(base)
        start += len(base)
    base = np.concatenate(bases)
    n = base.shape[0]
    m_idx = np.concatenate([np.full(size, m) for m, _, _, _, size in groups])
    rows_n = np.arange(n)

    def h(x):
        t = base.copy()
        t[rows_n, m_idx] = x
        rows, pts = [], []
        for _, p, q, begin, size in groups:
            r, c = closed_form_two_free(problem, t[begin : begin + size], p, q)
            rows.append(r + begin)
            pts.append(c)
        return best_per_row(problem, np.concatenate(rows), np.concatenate(pts), n)

    _, pts = golden_search(problem, h, problem.lo[m_idx], problem.hi[m_idx], grid=5, tol=1e-7)
    return rows_n, np.array([polish_vertex(problem, p) for p in pts])


def polish_vertex(problem: ClassProblem, pt: np.ndarray) -> np.ndarray:
    """Newton steps on "every active face at the same distance" in the free torques.

    Applies where the active faces and free torques form a square system (k faces, k - 1 free
    torques: three free torques and four equal faces, say); kept only if the quality rises.
    """
    d = face_distances(problem.angles, pt, problem.orientation)
    q = float(np.min(d))
    if not q > 0:
        return pt
    active = np.flatnonzero(d <= q + 1e-6 * (1.0 + abs(q)))
    width = problem.hi - problem.lo
    free = np.flatnonzero(
        (pt - problem.lo > 1e-9 * (1 + width)) & (problem.hi - pt > 1e-9 * (1 + width))
    )
    if free.size == 0 or active.size - 1 != free.size:
        return pt
    polished = polish_equal_faces(problem, pt[None, :], free[None, :], active[None, :], steps=5)[0]
    return polished if problem.quality(polished) > problem.quality(pt) else pt
