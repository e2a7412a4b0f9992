"""The primitive wrenches of a frictional point contact (MATH.md, "Friction").

A contact with inward unit normal ``n = (cos a, sin a)`` and tangent ``t = (-sin a, cos a)``
pushes with a unit normal force inside the cone spanned by ``f+ = n + mu t`` and
``f- = n - mu t``.  Its point ``p`` is given, as the frictionless wrench gives it, by its
torque ``tau = (p - c) x n`` and by ``d = -(p - c) . n``, the distance of its edge's line from
the centre of mass ``c`` (positive for an inward normal): ``p - c = -d n - tau t``.  The
primitive wrenches are ``w+- = (f+-, (p - c) x f+-)``: the torques ``tau -+ mu d``.

Moving a contact along its edge moves both its wrenches along the torque axis, so a facet of
their hull (the plane through three wrenches ``w_i, w_j, w_l``) has the signed distance
``n . w_i / |n|`` from the origin, ``n = (w_j - w_i) x (w_l - w_i)``, whose derivatives along
the three points' torque coordinates give the climb its gradients (``facet_distance``).
"""

import sympy as sp

from derivation.codegen import Kernel


def contact_frame() -> tuple[sp.Symbol, sp.Symbol, sp.Symbol, sp.Matrix, sp.Matrix, sp.Matrix]:
    """``a, tau, d``, the normal ``n``, the tangent ``t`` and ``p - c`` from them (checked)."""
    a, tau, d = (sp.Symbol(s, real=True) for s in ("a", "tau", "d"))
    n = sp.Matrix([sp.cos(a), sp.sin(a)])
    t = sp.Matrix([-sp.sin(a), sp.cos(a)])
    r = -d * n - tau * t
    if sp.simplify(_cross(r, n) - tau) != 0 or sp.simplify(-r.dot(n) - d) != 0:
        raise AssertionError("p - c does not give the torque tau and the distance d")
    return a, tau, d, n, t, r


def _cross(u: sp.Matrix, v: sp.Matrix) -> sp.Expr:
    """The planar cross product ``u x v = u_x v_y - u_y v_x``."""
    return u[0] * v[1] - u[1] * v[0]


def cone_wrenches() -> tuple[list[sp.Symbol], list[sp.Expr], list[sp.Expr]]:
    """``(a, tau, d, mu)`` and the wrenches ``w+`` and ``w-`` of the cone's two edges."""
    a, tau, d, n, t, r = contact_frame()
    mu = sp.Symbol("mu", nonnegative=True)
    out = []
    for sign in (1, -1):
        f = n + sign * mu * t
        out.append([f[0], f[1], sp.expand(sp.simplify(_cross(r, f)))])
    return [a, tau, d, mu], out[0], out[1]


def facet_distance() -> tuple[list[sp.Symbol], sp.Expr, list[sp.Expr], sp.Expr]:
    """The points ``w_i, w_j, w_l`` (nine coordinates), the signed distance ``n . w_i / |n|``
    of their plane from the origin, its derivatives along ``z_i, z_j, z_l`` (the torque
    coordinates a contact moves) and ``|n|`` (zero: three points on one line)."""
    points = [sp.Symbol(f"{c}_{p}", real=True) for p in "ijl" for c in "xyz"]
    w_i, w_j, w_l = (sp.Matrix(points[3 * q : 3 * q + 3]) for q in range(3))
    n = (w_j - w_i).cross(w_l - w_i)
    norm = sp.sqrt(n.dot(n))
    distance = n.dot(w_i) / norm
    gradient = [sp.diff(distance, z) for z in points[2::3]]
    return points, distance, gradient, norm


def kernels() -> list[Kernel]:
    (a, tau, d, mu), plus, minus = cone_wrenches()
    points, distance, gradient, norm = facet_distance()
    return [
        Kernel(
            name="facet_distance",
            doc="The signed distance n . w_i / |n| from the origin to the plane through w_i, "
            "w_j, w_l (n = (w_j - w_i) x (w_l - w_i)), its gradient along z_i, z_j, z_l, "
            "and |n|.",
            source="facet distances of the wrench hull, MATH.md 'Friction'",
            inputs=[("points", points)],
            outputs=[("distance", [distance]), ("gradient", gradient), ("normal_norm", [norm])],
        ),
        Kernel(
            name="cone_wrenches",
            doc="The primitive wrenches (f+, tau+) and (f-, tau-) of a contact whose force lies "
            "in the friction cone of n +- mu t (unit normal force).",
            source="friction cone edges, MATH.md 'Friction'",
            inputs=[("angle", [a]), ("torque", [tau]), ("distance", [d]), ("friction", [mu])],
            outputs=[("plus", plus), ("minus", minus)],
        ),
    ]
