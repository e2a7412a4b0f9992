"""Faces of P_w as affine maps of the torques, for evaluation over many edge sets at once.

For face ``F_l`` (the face without contact ``l``) the determinant and the normal are affine in
the torques (eq. 5; the generated ``face_plane_affine`` gives their coefficients): inside an
orientation class ``c`` the inward determinant is ``a_l = g_l . tau`` with
``g_l = c (-1)^l d det_l / d tau`` and the normal is ``n_l = B_l tau + (0, 0, n_z)``.  So

    D_l = a_l / rho_l,  rho_l = |n_l|                                  (eq. 5)
    grad rho_l = B_l^T n_l / rho_l
    grad D_l = (g_l - D_l grad rho_l) / rho_l
    hess D_l = -(grad D_l grad rho_l^T + grad rho_l grad D_l^T + D_l hess rho_l) / rho_l,
    hess rho_l = (B_l^T B_l - grad rho_l grad rho_l^T) / rho_l

(the quotient and chain rules; ``tests/test_face_affine.py`` checks them against the generated
``face_distance_gradient`` and finite differences).  Arrays carry a leading problem axis ``N``:
one problem is one edge set in one orientation class.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from formclosure.generated.numpy import faces as faces_kernels
from formclosure.model.wrench import FACE_SIGN, FACES

_FACE_INDEX = np.arange(4)[:, None]  # with FACES: (face, vertex) pairs for scattering


@dataclass(frozen=True)
class FacePlanes:
    """Affine coefficients of the four faces of many edge sets.

    ``det_rows (..., 4 faces, 4 contacts)``: ``(-1)^l det_l = det_rows[l] . tau``;
    ``normal_rows (..., 4 faces, 2, 4)``: the x, y rows of ``n_l``; ``normal_z (..., 4)``.
    """

    det_rows: np.ndarray
    normal_rows: np.ndarray
    normal_z: np.ndarray

    def take(self, index: np.ndarray) -> FacePlanes:
        return FacePlanes(self.det_rows[index], self.normal_rows[index], self.normal_z[index])


def face_planes(angles: np.ndarray) -> FacePlanes:
    """Affine face coefficients for ``(..., 4)`` contact angles (generated kernel)."""
    angles = np.asarray(angles, dtype=float)
    offset, jac = faces_kernels.face_plane_affine(angles[..., FACES])  # (..., 4, 4), (..., 4, 12)
    jac = jac.reshape(jac.shape[:-1] + (4, 3))  # (..., face, row, face vertex)
    full = np.zeros(jac.shape[:-1] + (4,))
    # advanced indices split by a slice put their (face, vertex) axes first
    full[..., _FACE_INDEX, :, FACES] = np.moveaxis(jac, (-3, -1), (0, 1))
    det_rows = FACE_SIGN[:, None] * full[..., 0, :]
    return FacePlanes(det_rows, full[..., 1:3, :], offset[..., 3])


def normal_gram(b: np.ndarray) -> np.ndarray:
    """``B_l^T B_l`` of normal rows ``(..., 2, 4)``: ``(..., 4, 4)``, as the sum of the two
    products, without fused multiply-adds (bit for bit what the compiled kernels compute; a
    matrix product's rounding depends on the BLAS)."""
    x, y = b[..., 0, :], b[..., 1, :]
    return x[..., :, None] * x[..., None, :] + y[..., :, None] * y[..., None, :]


@dataclass(frozen=True)
class ClassFaces:
    """The faces of ``N`` problems (edge set and orientation class), ready to evaluate.

    ``rows (N, 12, 4)`` stacks, per problem, the inward determinant rows ``g_l`` (rows 0-3:
    ``a_l = g_l . tau``) and the x, y rows of the normals (rows ``4 + 2 l + c``), so that one
    matrix product evaluates every face.
    """

    rows: np.ndarray  # (N, 12, 4)
    nz: np.ndarray  # (N, 4) z component of the normals
    btb: np.ndarray  # (N, 4, 16) B_l^T B_l, flattened

    @staticmethod
    def build(planes: FacePlanes, orientation: np.ndarray) -> ClassFaces:
        g = np.asarray(orientation, dtype=float)[:, None, None] * planes.det_rows
        b = planes.normal_rows  # (N, 4, 2, 4)
        n = g.shape[0]
        rows = np.concatenate([g, b.reshape(n, 8, 4)], axis=1)
        return ClassFaces(rows, planes.normal_z, normal_gram(b).reshape(n, 4, 16))

    @property
    def g(self) -> np.ndarray:
        return self.rows[:, :4]

    def take(self, index: np.ndarray) -> ClassFaces:
        return ClassFaces(self.rows[index], self.nz[index], self.btb[index])

    def distances(self, tau: np.ndarray) -> np.ndarray:
        """``D_l`` at torques ``(N, 4)`` or at trial points ``(N, K, 4)``: ``(N, [K,] 4)``."""
        if tau.ndim == 2:
            vals = np.matmul(self.rows, tau[:, :, None])[..., 0]  # (N, 12)
            nz2 = self.nz**2
        else:
            vals = np.matmul(tau, np.swapaxes(self.rows, 1, 2))  # (N, K, 12)
            nz2 = (self.nz**2)[:, None, :]
        a = vals[..., :4]
        nxy = vals[..., 4:]
        rho2 = nxy[..., 0::2] ** 2 + nxy[..., 1::2] ** 2 + nz2
        return np.where(rho2 > 0.0, a / np.sqrt(np.where(rho2 > 0.0, rho2, 1.0)), -np.inf)

    def derivatives(self, tau: np.ndarray) -> FaceDerivatives:
        """D, grad D and the pieces of hess D at torques ``(N, 4)``."""
        n_prob = tau.shape[0]
        vals = np.matmul(self.rows, tau[:, :, None])[..., 0]
        a = vals[:, :4]
        n = vals[:, 4:].reshape(n_prob, 4, 2)
        rho = np.sqrt(n[..., 0] ** 2 + n[..., 1] ** 2 + self.nz**2)
        inv = np.where(rho > 0.0, 1.0 / np.where(rho > 0.0, rho, 1.0), 0.0)
        d = np.where(rho > 0.0, a * inv, -np.inf)
        b = self.rows[:, 4:].reshape(n_prob, 4, 2, 4)
        v = (b[:, :, 0] * n[..., 0:1] + b[:, :, 1] * n[..., 1:2]) * inv[..., None]  # grad rho
        grad = (self.rows[:, :4] - np.where(rho > 0.0, d, 0.0)[..., None] * v) * inv[..., None]
        return FaceDerivatives(d, grad, v, inv, self.btb)


@dataclass(frozen=True)
class FaceDerivatives:
    """``D (N, 4)``, ``grad D (N, 4, 4)`` and what the Hessians are made of."""

    d: np.ndarray
    grad: np.ndarray
    grad_rho: np.ndarray
    inv_rho: np.ndarray
    btb: np.ndarray  # (N, 4, 16)

    def take(self, index: np.ndarray) -> FaceDerivatives:
        return FaceDerivatives(
            self.d[index],
            self.grad[index],
            self.grad_rho[index],
            self.inv_rho[index],
            self.btb[index],
        )

    def weighted_hessian(self, weights: np.ndarray) -> np.ndarray:
        """``sum_l weights_l hess D_l``: ``(N, 4, 4)`` for weights ``(N, 4)``."""
        d = np.where(np.isfinite(self.d), self.d, 0.0)
        w1 = (weights * self.inv_rho)[:, :, None]
        w2 = weights * d * self.inv_rho**2
        cross = np.matmul(np.swapaxes(w1 * self.grad, 1, 2), self.grad_rho)
        curv = np.matmul(w2[:, None, :], self.btb).reshape(-1, 4, 4)
        curv -= np.matmul(np.swapaxes(w2[:, :, None] * self.grad_rho, 1, 2), self.grad_rho)
        return -(cross + np.swapaxes(cross, 1, 2) + curv)


@dataclass(frozen=True)
class ShiftedFaces:
    """``K`` face constraints per problem, each a face evaluated at shifted torques.

    Constraint ``k`` is face ``l_k`` at ``tau + delta_k``: ``a_k = g_k . tau + a0_k`` and the
    normal's x, y rows ``B_k tau + b0_k`` (its z component ``nz_k`` constant).  Used for the
    corners of a tolerance box (``robust``); ``K = 4`` with no shifts is :class:`ClassFaces`.
    Same interface as :class:`ClassFaces` for the interior-point method.
    """

    g: np.ndarray  # (N, K, 4)
    a0: np.ndarray  # (N, K)
    b: np.ndarray  # (N, K, 2, 4)
    b0: np.ndarray  # (N, K, 2)
    nz: np.ndarray  # (N, K)
    btb: np.ndarray  # (N, K, 16)

    @staticmethod
    def build(planes: FacePlanes, orientation, faces: np.ndarray, shifts: np.ndarray):
        """Constraints ``faces (K,)`` at shifts ``(N, K, 4)`` of problems with ``planes``."""
        sign = np.asarray(orientation, dtype=float)[:, None, None]
        g = sign * planes.det_rows[:, faces]  # (N, K, 4)
        b = planes.normal_rows[:, faces]  # (N, K, 2, 4)
        a0 = np.einsum("nkm,nkm->nk", g, shifts)
        b0 = np.einsum("nkcm,nkm->nkc", b, shifts)
        n, k = g.shape[:2]
        btb = np.matmul(np.swapaxes(b, 2, 3), b).reshape(n, k, 16)
        return ShiftedFaces(g, a0, b, b0, planes.normal_z[:, faces], btb)

    def take(self, index) -> ShiftedFaces:
        return ShiftedFaces(*(getattr(self, f)[index] for f in self.__dataclass_fields__))

    def distances(self, tau: np.ndarray) -> np.ndarray:
        if tau.ndim == 2:
            a = np.einsum("nkm,nm->nk", self.g, tau) + self.a0
            n = np.einsum("nkcm,nm->nkc", self.b, tau) + self.b0
            nz2 = self.nz**2
        else:
            a = np.einsum("nkm,ntm->ntk", self.g, tau) + self.a0[:, None]
            n = np.einsum("nkcm,ntm->ntkc", self.b, tau) + self.b0[:, None]
            nz2 = (self.nz**2)[:, None]
        rho2 = n[..., 0] ** 2 + n[..., 1] ** 2 + nz2
        return np.where(rho2 > 0.0, a / np.sqrt(np.where(rho2 > 0.0, rho2, 1.0)), -np.inf)

    def derivatives(self, tau: np.ndarray) -> FaceDerivatives:
        a = np.einsum("nkm,nm->nk", self.g, tau) + self.a0
        n = np.einsum("nkcm,nm->nkc", self.b, tau) + self.b0
        rho = np.sqrt(n[..., 0] ** 2 + n[..., 1] ** 2 + self.nz**2)
        inv = np.where(rho > 0.0, 1.0 / np.where(rho > 0.0, rho, 1.0), 0.0)
        d = np.where(rho > 0.0, a * inv, -np.inf)
        v = np.einsum("nkcm,nkc->nkm", self.b, n) * inv[..., None]
        grad = (self.g - np.where(rho > 0.0, d, 0.0)[..., None] * v) * inv[..., None]
        return FaceDerivatives(d, grad, v, inv, self.btb)

    def tangent_constants(self, der: FaceDerivatives, tau: np.ndarray) -> np.ndarray:
        """``rho_k(tau) - grad rho_k(tau) . tau`` (the tangent's constant, for dual bounds)."""
        rho = np.where(der.inv_rho > 0, 1.0 / np.where(der.inv_rho > 0, der.inv_rho, 1.0), 0.0)
        return rho - np.einsum("nkm,nm->nk", der.grad_rho, tau)
