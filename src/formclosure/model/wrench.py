"""Wrenches, faces of P_w and the quality Q (eq. 4-5), evaluated with the generated kernels.

Contacts are 0..3.  Face ``F_l`` is the face of the tetrahedron without contact ``l``; its
vertices are the other three contacts in increasing order.  For an orientation class
``c = sign(V)`` (V the signed volume), the distance of the origin to ``F_l`` on the inward side is
``D_l = c (-1)^l det_l / |n_l|``; all four are positive exactly when the origin is strictly
inside P_w with that orientation, so ``Q = max(0, max_c min_l D_l)``.
"""

from __future__ import annotations

import numpy as np

from formclosure.generated.numpy import faces as faces_kernels

FACES = np.array([(1, 2, 3), (0, 2, 3), (0, 1, 3), (0, 1, 2)])
FACE_SIGN = np.array([1.0, -1.0, 1.0, -1.0])
ORIENTATIONS = (1.0, -1.0)


def face_planes(angles: np.ndarray, torques: np.ndarray) -> np.ndarray:
    """det and normal of the four faces: ``(..., 4 faces, 4)`` from ``(..., 4)`` inputs."""
    angles = np.asarray(angles, dtype=float)
    torques = np.asarray(torques, dtype=float)
    return faces_kernels.face_plane(angles[..., FACES], torques[..., FACES])


def face_distances(angles: np.ndarray, torques: np.ndarray, orientation: float) -> np.ndarray:
    """Inward distances ``D_l`` (``(..., 4)``) of the four faces for one orientation class."""
    planes = face_planes(angles, torques)
    norm = np.sqrt(np.sum(planes[..., 1:] ** 2, axis=-1))
    signed = orientation * FACE_SIGN * planes[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        d = np.where(norm > 0.0, signed / np.where(norm > 0.0, norm, 1.0), -np.inf)
    return d


def class_quality(angles: np.ndarray, torques: np.ndarray, orientation: float) -> np.ndarray:
    """``min_l D_l`` in one orientation class (negative when not form closure there)."""
    return np.min(face_distances(angles, torques, orientation), axis=-1)


def face_gradients(angles: np.ndarray, torques: np.ndarray, orientation: float) -> np.ndarray:
    """``dD_l / dtau_m`` as ``(..., 4 faces, 4 torques)`` for one orientation class."""
    angles = np.asarray(angles, dtype=float)
    torques = np.asarray(torques, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        _, grad = faces_kernels.face_distance_gradient(angles[..., FACES], torques[..., FACES])
    out = np.zeros(grad.shape[:-1] + (4,))
    for l_face, verts in enumerate(FACES):
        out[..., l_face, verts] = orientation * FACE_SIGN[l_face] * grad[..., l_face, :]
    return out


def quality(angles, torques) -> float | np.ndarray:
    """Quality Q of four contacts (eq. 5): the largest ball about the origin inside P_w.

    Args:
        angles: ``(..., 4)`` inward normal angles of the four contact forces.
        torques: ``(..., 4)`` their torques about the centre of mass (times lambda).

    Returns:
        Q, 0 where the contacts are not form closure.

    Examples:
        >>> import formclosure as fc
        >>> import numpy as np
        >>> angles = np.array([0.0, np.pi / 2, np.pi, 3 * np.pi / 2])
        >>> round(fc.quality(angles, np.array([0.5, -0.5, 0.5, -0.5])), 7)
        0.3535534
    """
    angles = np.asarray(angles, dtype=float)
    torques = np.asarray(torques, dtype=float)
    if angles.shape[-1:] != (4,) or torques.shape[-1:] != (4,):
        raise ValueError("quality() needs four angles and four torques")
    q = np.maximum(class_quality(angles, torques, 1.0), class_quality(angles, torques, -1.0))
    q = np.maximum(q, 0.0)
    return float(q) if q.ndim == 0 else q


def sphere_directions(count: int) -> np.ndarray:
    """``(K, 3)`` unit directions: a Fibonacci lattice, the poles and an equatorial ring."""
    k = np.arange(count) + 0.5
    z = 1.0 - 2.0 * k / count
    phi = np.pi * (1.0 + 5.0**0.5) * k
    r = np.sqrt(1.0 - z**2)
    lattice = np.column_stack([r * np.cos(phi), r * np.sin(phi), z])
    ring = np.linspace(0.0, 2.0 * np.pi, count // 4, endpoint=False)
    equator = np.column_stack([np.cos(ring), np.sin(ring), np.zeros_like(ring)])
    poles = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
    return np.concatenate([lattice, equator, poles])
