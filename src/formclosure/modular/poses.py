"""Every pose of a part on a lattice of holes at which three pins touch three edges
(Brost & Goldberg 1996): the part is fixed and the lattice moves.

Pin ``k`` stands on hole ``h_k`` (integers) and touches edge ``e_k``: its centre
``P_k = T + d R(phi) h_k`` lies on the edge's line grown outward by the pin radius,
``m_k . P_k = g_k`` (``m_k`` the outward unit normal, ``g_k = m_k . v_k + r``).  With ``h_1 = 0``
(a lattice translation is the same fixture), ``b = h_2`` and ``c = h_3``, the three equations
are linear in the translation ``T``; the left null vector ``alpha`` of ``[m_1; m_2; m_3]``
eliminates it and leaves one equation in the lattice angle (B&G's "A cos + B sin + C"),

    A cos(phi) + B sin(phi) = C,   A = d (a_2 m_2.b + a_3 m_3.c),
                                    B = d (a_2 m_2 x b + a_3 m_3 x c),   C = alpha . g,

so at most two poses per (edges, b, c).  Parallel locator edges need no special case (alpha is
the triple of cross products, one of them then zero); three parallel edges (alpha = 0) hold
no closure with a single clamp and are skipped.
"""

from __future__ import annotations

import numpy as np

from formclosure.generated.numpy import modular as modular_kernels

ROOT_SLACK = 1e-12  # |C| / hypot(A, B) at most 1 + this still has a (double) root


def lattice_vectors(reach: float, pitch: float) -> np.ndarray:
    """``(N, 2)`` integer vectors ``v != 0`` with ``pitch |v| <= reach``, shortest first."""
    n = int(np.floor(reach / pitch)) + 1
    i, j = np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1), indexing="ij")
    v = np.column_stack([i.ravel(), j.ravel()])
    length = pitch * np.hypot(v[:, 0], v[:, 1])
    keep = (length > 0) & (length <= reach)
    v, length = v[keep], length[keep]
    return v[np.lexsort((v[:, 1], v[:, 0], length))]


def first_quadrant(v: np.ndarray) -> np.ndarray:
    """Mask of the vectors with ``i > 0, j >= 0``: one of every four a quarter turn maps
    into each other (the lattice's symmetry)."""
    return (v[:, 0] > 0) & (v[:, 1] >= 0)


def segment_gaps(p0: np.ndarray, p1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least and greatest distance between points of segments ``i`` and ``j``: two ``(U, U)``
    arrays, from the segments' ends ``p0, p1`` ``(U, 2)``."""
    ends = np.stack([p0, p1], axis=1)  # (U, 2 ends, 2)
    far = np.linalg.norm(ends[:, None, :, None] - ends[None, :, None, :], axis=-1)
    greatest = far.reshape(len(p0), len(p0), 4).max(axis=-1)
    to = _point_segment(ends, p0, p1)  # ends of i to segment j
    least = np.minimum(to, to.T)
    return least, greatest


def _point_segment(ends: np.ndarray, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """``(U, U)``: the least distance from the ends of segment ``i`` to segment ``j``."""
    d = p1 - p0
    dd = np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
    rel = ends[:, None, :, :] - p0[None, :, None, :]  # (i, j, end, 2)
    t = np.clip(np.einsum("ijek,jk->ije", rel, d) / dd[None, :, None], 0.0, 1.0)
    gap = rel - t[..., None] * d[None, :, None, :]
    return np.linalg.norm(gap, axis=-1).min(axis=-1)


def poses(m: np.ndarray, g: np.ndarray, b: np.ndarray, c: np.ndarray, pitch: float):
    """The lattice angles and translations at which the pins touch their edges.

    Args:
        m: ``(N, 3, 2)`` outward unit normals of the three locator edges.
        g: ``(N, 3)`` offsets of their grown lines (``m_k . P = g_k``).
        b, c: ``(N, 2)`` the second and third holes (the first at the origin).
        pitch: the lattice's pitch d.

    Returns:
        ``(row, phi, centres)``: for each pose the candidate it solves ``(K,)``, the lattice
        angle ``(K,)`` and the three pin centres in the part's coordinates ``(K, 3, 2)``.
    """
    coefficients, alpha = modular_kernels.pose_equation(m.reshape(-1, 6), g, b, c, pitch)
    ok = np.abs(alpha).max(axis=-1) > 1e-12  # (three parallel edges: no closure with one clamp)
    rows = np.flatnonzero(ok)
    m, g, b, c = m[rows], g[rows], b[rows], c[rows]
    big_a, big_b, big_c = coefficients[rows].T  # A cos + B sin = C
    radius = np.hypot(big_a, big_b)
    ratio = np.divide(big_c, radius, out=np.full_like(big_c, np.inf), where=radius > 0)
    real = np.abs(ratio) <= 1.0 + ROOT_SLACK
    base = np.arctan2(big_b, big_a)
    spread = np.arccos(np.clip(ratio, -1.0, 1.0))
    double = real & (spread > 0.0)  # a tangent (spread 0) gives one pose
    row = np.concatenate([np.flatnonzero(real), np.flatnonzero(double)])
    phi = np.concatenate([base[real] + spread[real], base[double] - spread[double]])
    phi = np.mod(phi, 2.0 * np.pi)
    cos, sin = np.cos(phi), np.sin(phi)

    def turned(v):  # d R(phi) v
        v = v[row]
        return pitch * np.column_stack(
            [cos * v[:, 0] - sin * v[:, 1], sin * v[:, 0] + cos * v[:, 1]]
        )

    holes = np.stack([np.zeros((len(row), 2)), turned(b), turned(c)], axis=1)
    mr = m[row]
    rhs = g[row] - np.einsum("kij,kij->ki", mr, holes)  # m_k . T = g_k - m_k . d R h_k
    # the consistent 3 x 2 system, by its normal equations (rank 2 where alpha != 0)
    mtm = np.einsum("kia,kib->kab", mr, mr)
    mtr = np.einsum("kia,ki->ka", mr, rhs)
    det = mtm[:, 0, 0] * mtm[:, 1, 1] - mtm[:, 0, 1] * mtm[:, 1, 0]
    t = (
        np.column_stack(
            [
                mtm[:, 1, 1] * mtr[:, 0] - mtm[:, 0, 1] * mtr[:, 1],
                mtm[:, 0, 0] * mtr[:, 1] - mtm[:, 1, 0] * mtr[:, 0],
            ]
        )
        / det[:, None]
    )
    return rows[row], phi, t[:, None, :] + holes
