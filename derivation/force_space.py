"""Force-space quantities that depend on the normal directions only (Section V-A, Def. 5).

- upper bound ``Q_f = cos(g / 2)`` with ``g`` the largest angular gap (eq. 6);
- internal bound ``C = |cos(delta / 2)|``, the distance from the origin to the chord between
  two unit forces ``delta`` apart (Def. 5);
- ``beta`` coefficients (eq. 10) and the finite extreme of a directional range (eq. 9).
"""

import sympy as sp

from derivation.codegen import Kernel
from derivation.symbols import angles, torques

A = angles("ijk")
T = torques("ijk")


def upper_bound() -> tuple[sp.Symbol, sp.Expr]:
    """Q_f = cos(g / 2): the distance from the origin to the chord spanning the largest gap."""
    g = sp.Symbol("g", real=True)
    return g, sp.cos(g / 2)


def chord_distance() -> tuple[list[sp.Symbol], sp.Expr]:
    """Distance from the origin to the segment f_i f_k between two unit forces (Def. 5)."""
    a_i, a_k = A[0], A[2]
    return [a_i, a_k], sp.Abs(sp.cos((a_k - a_i) / 2))


def beta() -> tuple[sp.Expr, sp.Expr]:
    """beta_{i,jk}, beta_{i,kj} (eq. 10): f_i = beta_{i,jk} f_j + beta_{i,kj} f_k (eq. 7-8)."""
    a_i, a_j, a_k = A
    b_jk = sp.sin(a_i - a_k) / sp.sin(a_j - a_k)
    b_kj = sp.sin(a_j - a_i) / sp.sin(a_j - a_k)
    return b_jk, b_kj


def directional_extreme() -> sp.Expr:
    """tau_i at which the origin lies on the plane of w_i, w_j, w_k (eq. 9)."""
    b_jk, b_kj = beta()
    return b_jk * T[1] + b_kj * T[2]


def check_beta() -> None:
    """eq. (7)-(8): the beta coefficients reproduce f_i from f_j and f_k."""
    b_jk, b_kj = beta()
    a_i, a_j, a_k = A
    for f in (sp.cos, sp.sin):
        residual = b_jk * f(a_j) + b_kj * f(a_k) - f(a_i)
        assert sp.simplify(sp.expand_trig(residual)) == 0, "beta does not satisfy eq. (7)-(8)"


def check_directional_extreme() -> None:
    """At tau_i from eq. (9), det(w_i, w_j, w_k) = 0: the face plane passes through 0."""
    from derivation.wrench_faces import face_det

    det = face_det().subs(sp.Symbol("tau_i", real=True), directional_extreme())
    assert sp.simplify(sp.expand_trig(det)) == 0, "eq. (9) does not zero the face determinant"


def kernels() -> list[Kernel]:
    check_beta()
    check_directional_extreme()
    g, q_f = upper_bound()
    pair, chord = chord_distance()
    b_jk, b_kj = beta()
    return [
        Kernel(
            name="upper_bound",
            doc="Upper bound Q_f = cos(g / 2) from the largest angular gap g between the "
            "sorted force directions (origin inside P_f iff g < pi).",
            source="upper bound, eq. (6)",
            inputs=[("gap", [g])],
            outputs=[("upper_bound", [q_f])],
        ),
        Kernel(
            name="internal_bound",
            doc="Distance from the origin to the chord f_i f_k of two unit forces; with "
            "non-consecutive vertices of P_f this is C_13 or C_24.",
            source="internal bounds, Def. 5",
            inputs=[("angles", pair)],
            outputs=[("internal_bound", [chord])],
        ),
        Kernel(
            name="beta_coefficients",
            doc="beta_{i,jk} and beta_{i,kj} with f_i = beta_{i,jk} f_j + beta_{i,kj} f_k.",
            source="beta coefficients, eq. (10)",
            inputs=[("angles", A)],
            outputs=[("beta", [b_jk, b_kj])],
        ),
        Kernel(
            name="directional_extreme",
            doc="Finite extreme tau_i of the directional range R_d_i given tau_j and tau_k "
            "(the plane of w_i, w_j, w_k passes through the origin).",
            source="directional range extreme, eq. (9)",
            inputs=[("angles", A), ("torques", T[1:])],
            outputs=[("extreme", [directional_extreme()])],
        ),
    ]
