"""The primitive wrenches of a frictional point contact (MATH.md, "Friction").

A contact with inward unit normal ``n = (cos a, sin a)`` and tangent ``t = (-sin a, cos a)``
pushes with a unit normal force inside the cone spanned by ``f+ = n + mu t`` and
``f- = n - mu t``.  Its point ``p`` is given, as the frictionless wrench gives it, by its
torque ``tau = (p - c) x n`` and by ``d = -(p - c) . n``, the distance of its edge's line from
the centre of mass ``c`` (positive for an inward normal): ``p - c = -d n - tau t``.  The
primitive wrenches are ``w+- = (f+-, (p - c) x f+-)``: the torques ``tau -+ mu d``.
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


def kernels() -> list[Kernel]:
    (a, tau, d, mu), plus, minus = cone_wrenches()
    return [
        Kernel(
            name="cone_wrenches",
            doc="The primitive wrenches (f+, tau+) and (f-, tau-) of a contact whose force lies "
            "in the friction cone of n +- mu t (unit normal force).",
            source="friction cone edges, MATH.md 'Friction'",
            inputs=[("angle", [a]), ("torque", [tau]), ("distance", [d]), ("friction", [mu])],
            outputs=[("plus", plus), ("minus", minus)],
        ),
    ]
