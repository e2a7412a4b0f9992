"""The structure certificate of a box of one set (MATH.md, "Friction"): for a fixed facet
structure the facet constraints ``det >= q |N|`` are second-order cones, so facets that stay
supporting over the box, and a linear programme's dual multipliers over them, prove that no
placement in the box reaches a level.
"""

from __future__ import annotations

import numpy as np

from formclosure.friction.cones import SUPPORT_TOL, _triples, wrenches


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
