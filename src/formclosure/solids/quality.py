"""Q of contacts on a solid: the largest origin-centred ball in the hull of their wrenches in
R^6 (MATH.md, "Solids").

Seven wrenches span a 6-simplex.  With ``M = [1 ... 1; w_1 ... w_7]`` (7 x 7), row ``l`` of
``M^-1`` gives the barycentric coordinate ``beta_l(y) = M^-1[l, 0] + G_l . y`` of a point
``y``; facet ``l`` (the six wrenches other than ``w_l``) is ``beta_l = 0``, the origin's
signed distance to it ``D_l = M^-1[l, 0] / |G_l|`` and its outward unit normal
``u_l = -G_l / |G_l|``.  The origin is strictly inside when every ``D_l > 0``; then
``Q = min_l D_l`` (the analogue of eq. 5).  Moving a vertex ``w_i`` of facet ``l`` by ``dw``
moves the facet by ``b_il u_l . dw``, ``b_il`` the barycentric coordinate of the facet's foot
point ``D_l u_l`` at ``w_i``: the gradients the local climb follows.
"""

from __future__ import annotations

import numpy as np

SIMPLEX = 7  # wrenches of a simplex in R^6
SINGULAR = 1e-13  # |det M| / prod |columns| below this: the wrenches do not span R^6


def simplex_facets(w: np.ndarray):
    """For wrenches ``w (..., 7, 6)``: the facets' signed distances ``D (..., 7)``, outward unit
    normals ``U (..., 7, 6)`` and ``ok (...)`` (the wrenches span R^6; elsewhere D is -inf)."""
    w = np.asarray(w, dtype=float)
    shape = w.shape[:-2]
    m = np.concatenate([np.ones(shape + (1, SIMPLEX)), np.swapaxes(w, -1, -2)], axis=-2)
    scale = np.prod(np.linalg.norm(m, axis=-2), axis=-1)
    det = np.linalg.det(m)
    ok = np.abs(det) > SINGULAR * scale
    inverse = np.linalg.inv(np.where(ok[..., None, None], m, np.eye(SIMPLEX)))
    g = inverse[..., :, 1:]
    norm = np.linalg.norm(g, axis=-1)
    norm = np.where(ok[..., None], norm, 1.0)
    d = np.where(ok[..., None], inverse[..., :, 0] / norm, -np.inf)
    u = -g / norm[..., None]
    return d, u, ok, inverse


def simplex_quality(w: np.ndarray) -> np.ndarray:
    """``Q (...)`` of seven wrenches ``w (..., 7, 6)``: ``min_l D_l``, 0 without closure."""
    d, _, ok, _ = simplex_facets(w)
    q = np.min(d, axis=-1)
    return np.where(ok & (q > 0.0), q, 0.0)


def facet_gradients(w: np.ndarray):
    """``D (7,)`` and ``dD_l / dw_i`` as ``(7 facets, 7 wrenches, 6)`` for one simplex (one
    7 x 7 inverse; the local climb's inner loop)."""
    m = np.empty((SIMPLEX, SIMPLEX))
    m[0] = 1.0
    m[1:] = w.T
    scale = np.prod(np.sqrt(np.einsum("ij,ij->j", m, m)))
    det = np.linalg.det(m)
    if not abs(det) > SINGULAR * scale:
        return np.full(SIMPLEX, -np.inf), np.zeros((SIMPLEX, SIMPLEX, 6))
    inverse = np.linalg.inv(m)
    g = inverse[:, 1:]
    norm = np.sqrt(np.einsum("ij,ij->i", g, g))
    d = inverse[:, 0] / norm
    u = -g / norm[:, None]
    foot = d[:, None] * u  # (facets, 6)
    bary = inverse[:, :1] + g @ foot.T  # (wrench i, facet l): coordinates of the feet
    np.fill_diagonal(bary, 0.0)
    return d, bary.T[:, :, None] * u[:, None, :]


def hull_quality(w: np.ndarray) -> float:
    """Q of any number of wrenches ``w (k, 6)`` (k >= 7) from their convex hull (Qhull): the
    least distance of a facet from the origin, 0 when the origin is not strictly inside."""
    from scipy.spatial import ConvexHull, QhullError

    w = np.asarray(w, dtype=float)
    try:
        hull = ConvexHull(w)
    except (QhullError, ValueError):
        return 0.0  # the wrenches do not span R^6
    offsets = hull.equations[:, -1]  # n . x + offset <= 0 inside, |n| = 1
    return max(0.0, float(-offsets.max()))


def quality(w: np.ndarray) -> float:
    """Q of the wrenches ``w (k, 6)``: the simplex formula for seven, Qhull for more, 0 for
    fewer (seven is the least number that can give frictionless closure of a solid)."""
    w = np.asarray(w, dtype=float)
    if len(w) < SIMPLEX:
        return 0.0
    if len(w) == SIMPLEX:
        return float(simplex_quality(w))
    return hull_quality(w)
