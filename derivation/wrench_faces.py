"""Faces of the wrench tetrahedron P_w: determinant, normal, squared distance (eq. 4-5).

For the face {i, j, k}, ``det = det(w_i, w_j, w_k)`` is linear in the torques, the normal
``n = (w_j - w_i) x (w_k - w_i)`` has x, y components linear in the torques and a constant z
component, the face plane is ``n . w = det`` and its distance from the origin is ``|det| / |n|``.
"""

import sympy as sp

from derivation.codegen import Kernel
from derivation.symbols import angles, torques, wrench

A = angles("ijk")
T = torques("ijk")
W = [wrench(a, t) for a, t in zip(A, T, strict=True)]


def face_det() -> sp.Expr:
    """det(w_i, w_j, w_k) = tau_i sin(a_k - a_j) + tau_j sin(a_i - a_k) + tau_k sin(a_j - a_i)."""
    return sp.Matrix.hstack(*W).det()


def face_normal() -> sp.Matrix:
    """Normal of the plane through w_i, w_j, w_k (not normalised)."""
    return (W[1] - W[0]).cross(W[2] - W[0])


def face_distance_squared() -> sp.Expr:
    """D_ijk^2 = det^2 / |n|^2 (eq. 5), a ratio of two quadratics in the torques."""
    n = face_normal()
    return face_det() ** 2 / n.dot(n)


def face_distance() -> sp.Expr:
    """Signed distance det / |n| (positive on the side where the face sees the origin inward)."""
    n = face_normal()
    return face_det() / sp.sqrt(n.dot(n))


def face_plane_affine() -> tuple[list[sp.Expr], list[sp.Expr]]:
    """(det, n) = offset + jacobian . (tau_i, tau_j, tau_k): both are affine in the torques.

    Returns the offset (value at zero torques) and the row-major 4 x 3 Jacobian; the derivation
    checks that the second derivatives vanish, so the affine form is exact.
    """
    n = face_normal()
    rows = [face_det(), n[0], n[1], n[2]]
    zero = {t: 0 for t in T}
    for r in rows:
        for t1 in T:
            for t2 in T:
                if sp.simplify(sp.diff(r, t1, t2)) != 0:
                    raise AssertionError(f"{r} is not affine in the torques")
    offset = [sp.simplify(r.subs(zero)) for r in rows]
    jacobian = [sp.simplify(sp.diff(r, t)) for r in rows for t in T]
    return offset, jacobian


def contact_torque() -> tuple[list[sp.Symbol], list[sp.Symbol], sp.Symbol, sp.Expr]:
    """tau = (p - c) x f with f = (cos a, sin a): the torque of a unit contact force at p."""
    p = [sp.Symbol("p_x", real=True), sp.Symbol("p_y", real=True)]
    c = [sp.Symbol("c_x", real=True), sp.Symbol("c_y", real=True)]
    a = sp.Symbol("a", real=True)
    return p, c, a, (p[0] - c[0]) * sp.sin(a) - (p[1] - c[1]) * sp.cos(a)


def kernels() -> list[Kernel]:
    point, center, a, tau = contact_torque()
    n = face_normal()
    det = face_det()
    d2 = face_distance_squared()
    d = face_distance()
    offset, jacobian = face_plane_affine()
    return [
        Kernel(
            name="contact_torque",
            doc="Torque (p - c) x f about the centre of mass c of a unit force f = (cos a, sin a) "
            "applied at p.",
            source="contact torque, Section III-A",
            inputs=[("point", point), ("center", center), ("angle", [a])],
            outputs=[("torque", [tau])],
        ),
        Kernel(
            name="face_plane",
            doc="Determinant det(w_i, w_j, w_k) and normal n of the face {i, j, k}.",
            source="face determinant and normal, eq. (5)",
            inputs=[("angles", A), ("torques", T)],
            outputs=[("det_normal", [det, n[0], n[1], n[2]])],
        ),
        Kernel(
            name="face_plane_affine",
            doc="The face plane (det, n_x, n_y, n_z) of {i, j, k} as offset + jacobian . "
            "(tau_i, tau_j, tau_k); jacobian is row-major (det, n_x, n_y, n_z) x torques.",
            source="face determinant and normal, eq. (5), affine in the torques",
            inputs=[("angles", A)],
            outputs=[("offset", offset), ("jacobian", jacobian)],
        ),
        Kernel(
            name="face_distance_squared",
            doc="Squared distance D_ijk^2 from the origin to the face plane and its "
            "gradient with respect to (tau_i, tau_j, tau_k).",
            source="face distance, eq. (5)",
            inputs=[("angles", A), ("torques", T)],
            outputs=[("distance_squared", [d2]), ("gradient", [sp.diff(d2, t) for t in T])],
        ),
        Kernel(
            name="face_distance_gradient",
            doc="Signed distance det / |n| of the face {i, j, k} and its gradient with "
            "respect to (tau_i, tau_j, tau_k).",
            source="face distance, eq. (5)",
            inputs=[("angles", A), ("torques", T)],
            outputs=[("distance", [d]), ("gradient", [sp.diff(d, t) for t in T])],
        ),
    ]
