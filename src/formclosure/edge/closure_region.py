"""Does an orientation class hold any form-closure grasp on the edges? (exact, closed form)

Inside class ``c`` the origin is strictly inside P_w exactly when ``c (-1)^l det_l(tau) > 0`` for
the four faces, and each ``det_l`` is linear in the torques (eq. 5).  So the class holds a
form-closure grasp iff the linear programme ``max t  s.t.  t <= g_l . tau,  tau in the box``
(``g_l`` the normalised face determinants) has a positive optimum.  Its optimum is at a vertex:
five active constraints among the four ``g_l`` and the torque bounds.  All vertices are
enumerated and solved as small linear systems; no iterative solver is involved.

:func:`class_margins` does the same for many edge sets at once, in closed form.  The vectors
``lambda_l(tau) = (-1)^l det_l(tau)`` are the cofactors of the wrench matrix, so they lie in the
two-dimensional null space of the force directions: every ``det_l`` is a combination of two of
them, and on the positive side the normalised ``min_l`` is attained by the pair that bounds the
cone (the triangle inequality makes the others at least as large).  Hence the margin is the least
over the six pairs ``(a, b)`` of ``max over the box of min(g_a . tau, g_b . tau)``, and that
two-function linear programme has its optimum at a box vertex or where ``g_a . tau = g_b . tau``
on a box edge: 16 + 32 points per pair.  ``tests/test_closure_region.py`` compares the two.
"""

from __future__ import annotations

from functools import cache
from itertools import combinations, product

import numpy as np

from formclosure.model.wrench import FACE_SIGN, ORIENTATIONS, face_planes

POSITIVE_TOL = 1e-12
PAIRS = tuple(combinations(range(4), 2))
_PAIR_ROLES = np.array([(a, b, *sorted({0, 1, 2, 3} - {a, b})) for a, b in PAIRS])
_PAIR_FACES = _PAIR_ROLES[:, :2]


def determinant_rows(angles: np.ndarray) -> np.ndarray:
    """``(4, 4)``: det_l(tau) = rows[l] . tau for the four faces."""
    eye = np.eye(4)
    return np.stack([face_planes(angles, eye[m])[:, 0] for m in range(4)], axis=-1)


@cache
def _vertex_systems() -> list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """Candidate vertices grouped by the number k of active faces.

    Per group: active faces ``(S, k)``, fixed contacts ``(S, 5 - k)``, free contacts
    ``(S, k - 1)`` and the extremes of the fixed contacts ``(2^(5-k), 5 - k)`` (1 = upper).
    """
    out = []
    for k in range(1, 5):
        rows = [
            (faces, fixed, tuple(m for m in range(4) if m not in fixed))
            for faces in combinations(range(4), k)
            for fixed in combinations(range(4), 5 - k)
        ]
        faces, fixed, free = (np.array([r[i] for r in rows], dtype=int) for i in range(3))
        sides = np.array(list(product((0, 1), repeat=5 - k)), dtype=bool)
        out.append((faces, fixed, free.reshape(len(rows), k - 1), sides))
    return out


def class_margin(angles, lo, hi, orientation: float) -> tuple[float, np.ndarray]:
    """max over the box of min_l of the normalised signed determinants, and a maximiser.

    A positive margin means form closure in this class; the maximiser is a point deep inside
    the closure region, found from the linear structure alone.
    """
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    rows = orientation * FACE_SIGN[:, None] * determinant_rows(np.asarray(angles, dtype=float))
    norms = np.linalg.norm(rows, axis=1)
    if np.any(norms == 0.0):
        return 0.0, 0.5 * (lo + hi)
    g = rows / norms[:, None]
    taus = []
    for faces, fixed, free, sides in _vertex_systems():
        n_sys, n_sides = fixed.shape[0], sides.shape[0]
        tau = np.zeros((n_sys, n_sides, 4))
        vals = np.where(sides[None], hi[fixed][:, None, :], lo[fixed][:, None, :])
        np.put_along_axis(tau, np.repeat(fixed[:, None, :], n_sides, axis=1), vals, axis=2)
        if free.shape[1]:
            gf = g[faces]  # (S, k, 4)
            # g_f . tau - t = 0 on the active faces: unknowns tau_free and t
            mat = np.concatenate(
                [
                    np.take_along_axis(gf, free[:, None, :].repeat(gf.shape[1], 1), axis=2),
                    -np.ones(gf.shape[:2] + (1,)),
                ],
                axis=2,
            )
            g_fixed = np.take_along_axis(gf, fixed[:, None, :].repeat(gf.shape[1], 1), axis=2)
            rhs = -np.einsum("skf,snf->skn", g_fixed, vals)
            ok = np.abs(np.linalg.det(mat)) > 1e-14
            sol = np.full((n_sys, mat.shape[1], n_sides), np.nan)
            if ok.any():
                sol[ok] = np.linalg.solve(mat[ok], rhs[ok])
            free_vals = np.transpose(sol[:, :-1, :], (0, 2, 1))
            np.put_along_axis(tau, np.repeat(free[:, None, :], n_sides, axis=1), free_vals, axis=2)
        taus.append(tau.reshape(-1, 4))
    tau = np.concatenate(taus)
    inside = np.all((tau >= lo - 1e-12) & (tau <= hi + 1e-12), axis=1)
    tau = np.clip(tau[inside], lo, hi)
    values = np.min(tau @ g.T, axis=1)
    k = int(np.argmax(values))
    return float(values[k]), tau[k]


@cache
def _box_points() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Box vertices ``(16, 4)`` (1 = upper); per free contact m, the 8 vertices with m at its
    lower end, as indices into the vertices ``(32,)`` with ``free (32,)`` = m."""
    vertices = np.array(list(product((0, 1), repeat=4)), dtype=bool)
    free = np.repeat(np.arange(4), 8)
    base = np.concatenate([np.flatnonzero(~vertices[:, m]) for m in range(4)])
    return vertices, free, base


def bounding_pair(g: np.ndarray) -> np.ndarray:
    """The pair of faces whose rows bound the cone of all four (``(S, 2)`` face indices).

    ``g (S, 4, 4)`` are unit rows spanning two dimensions; the pair ``(a, b)`` bounds the cone
    when both other rows are non-negative combinations ``alpha g_a + beta g_b``.
    """
    gram = np.einsum("slm,skm->slk", g, g)
    a, b, c1, c2 = _PAIR_ROLES.T  # per pair: its faces and the two others
    gamma = gram[:, a, b]
    det = np.maximum(1.0 - gamma**2, 1e-300)
    worst = np.full(gamma.shape, np.inf)
    for c in (c1, c2):
        p, q = gram[:, c, a], gram[:, c, b]
        worst = np.minimum(worst, np.minimum(p - gamma * q, q - gamma * p) / det)
    return _PAIR_FACES[np.argmax(worst, axis=1)]


def class_margins(
    angles: np.ndarray, lo: np.ndarray, hi: np.ndarray, planes=None
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`class_margin` for ``(S, 4)`` edge sets and both classes at once.

    The candidates are the 16 box vertices and the 32 points on box edges where the two faces
    of the bounding pair are equal; the best of them under ``min_l`` is the optimum (module
    docstring).  Returns ``margin (S, 2)`` and a maximiser ``(S, 2, 4)`` per class, in the order
    of ``ORIENTATIONS``; a positive margin means the class holds a form-closure grasp.  Valid
    where the origin is strictly inside P_f (the two-dimensional null space).  ``planes``: the
    sets' ``face_affine.FacePlanes`` when already computed.
    """
    angles = np.asarray(angles, dtype=float)
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    n_sets = lo.shape[0]
    if planes is None:
        from formclosure.model.face_affine import face_planes as face_affine_planes

        planes = face_affine_planes(angles)
    rows = planes.det_rows  # (S, 4, 4): (-1)^l det_l = rows[l] . tau
    norms = np.sqrt(np.einsum("slm,slm->sl", rows, rows))
    g = rows / np.where(norms > 0.0, norms, 1.0)[..., None]
    vertices, free, base = _box_points()
    corner = np.where(vertices[None], hi[:, None, :], lo[:, None, :])  # (S, 16, 4)
    h_corner = np.einsum("svm,slm->svl", corner, g)  # (S, 16, 4 faces)
    sets = np.arange(n_sets)
    pair = bounding_pair(g)
    h_base = h_corner[:, base]  # (S, 32, 4)
    g_free = g[:, :, free].transpose(0, 2, 1)  # (S, 32, 4 faces): g_l at the free contact
    # move the free contact up from its lower end by x until the pair's faces are equal
    gap = h_base[sets, :, pair[:, 0]] - h_base[sets, :, pair[:, 1]]  # (S, 32)
    slope = g_free[sets, :, pair[:, 0]] - g_free[sets, :, pair[:, 1]]
    with np.errstate(divide="ignore", invalid="ignore"):
        x = -gap / slope
    ok = (np.abs(slope) > 1e-14) & (x >= 0.0) & (x <= (hi - lo)[:, free])
    x = np.where(ok, x, 0.0)
    h_all = np.concatenate([h_corner, h_base + g_free * x[..., None]], axis=1)  # (S, 48, 4)
    low = np.minimum(
        np.minimum(h_all[..., 0], h_all[..., 1]), np.minimum(h_all[..., 2], h_all[..., 3])
    )
    high = np.maximum(
        np.maximum(h_all[..., 0], h_all[..., 1]), np.maximum(h_all[..., 2], h_all[..., 3])
    )
    valid = np.concatenate([np.ones((n_sets, 16), bool), ok], axis=1)
    per_class = np.where(valid[:, None, :], np.stack([low, -high], axis=1), -np.inf)
    best = np.argmax(per_class, axis=2)  # (S, 2)
    margin = per_class.max(axis=2)
    # the maximiser: a corner, or a base vertex with the free contact moved up by x
    e = np.maximum(best - 16, 0)
    point = corner[sets[:, None], np.where(best >= 16, base[e], best)]  # (S, 2, 4)
    shift = np.where(best >= 16, x[sets[:, None], e], 0.0)
    point[sets[:, None], np.arange(2)[None, :], free[e]] += shift
    margin = np.where(np.all(norms > 0.0, axis=1)[:, None], margin, 0.0)
    assert len(ORIENTATIONS) == 2 and ORIENTATIONS[0] > 0
    return margin, point
