"""The poses of a part on a lattice of holes at which three pins touch three edges (Brost &
Goldberg 1996), for the modular fixtures (``formclosure.modular.poses``).

Pin ``k`` on hole ``h_k`` (``h_1 = 0``, ``h_2 = b``, ``h_3 = c``) has its centre at
``P_k = T + d R(phi) h_k`` and touches edge ``k`` when ``m_k . P_k = g_k`` (``m_k`` the edge's
outward unit normal, ``g_k`` its grown line's offset).  The left null vector
``alpha = (m_2 x m_3, m_3 x m_1, m_1 x m_2)`` of the three normals eliminates the translation
``T``:

    sum_k alpha_k (m_k . P_k - g_k) = A cos(phi) + B sin(phi) - C,

with ``A, B, C`` free of ``T`` and ``phi`` (checked below), so at most two poses per edges and
pair of holes.
"""

import sympy as sp

from derivation.codegen import Kernel

M = [sp.symbols(f"m_{k}x m_{k}y", real=True) for k in (1, 2, 3)]
G = sp.symbols("g_1 g_2 g_3", real=True)
B = sp.symbols("b_x b_y", real=True)
C = sp.symbols("c_x c_y", real=True)
D = sp.Symbol("d", positive=True)


def _cross(u, v) -> sp.Expr:
    return u[0] * v[1] - u[1] * v[0]


def null_vector() -> list[sp.Expr]:
    """``alpha`` with ``sum_k alpha_k m_k = 0``."""
    m1, m2, m3 = M
    return [_cross(m2, m3), _cross(m3, m1), _cross(m1, m2)]


def pose_coefficients() -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """``A, B, C`` of ``A cos(phi) + B sin(phi) = C``."""
    alpha = null_vector()
    m2, m3 = sp.Matrix(M[1]), sp.Matrix(M[2])
    b, c = sp.Matrix(B), sp.Matrix(C)
    big_a = D * (alpha[1] * m2.dot(b) + alpha[2] * m3.dot(c))
    big_b = D * (alpha[1] * _cross(b, m2) + alpha[2] * _cross(c, m3))
    big_c = sum(a * g for a, g in zip(alpha, G, strict=True))
    return big_a, big_b, big_c


def check_elimination() -> None:
    """The weighted sum of the three contact equations is ``A cos + B sin - C`` for every
    translation ``T`` and angle ``phi``."""
    phi = sp.Symbol("phi", real=True)
    t = sp.Matrix(sp.symbols("t_x t_y", real=True))
    turn = sp.Matrix([[sp.cos(phi), -sp.sin(phi)], [sp.sin(phi), sp.cos(phi)]])
    holes = [sp.zeros(2, 1), sp.Matrix(B), sp.Matrix(C)]
    total = sum(
        a * (sp.Matrix(m).dot(t + D * turn * h) - g)
        for a, m, h, g in zip(null_vector(), M, holes, G, strict=True)
    )
    big_a, big_b, big_c = pose_coefficients()
    residual = sp.expand(total - (big_a * sp.cos(phi) + big_b * sp.sin(phi) - big_c))
    assert residual == 0, "the null vector does not eliminate the translation"


def kernels() -> list[Kernel]:
    check_elimination()
    big_a, big_b, big_c = pose_coefficients()
    return [
        Kernel(
            name="pose_equation",
            doc="A, B, C of A cos(phi) + B sin(phi) = C: the lattice angles at which pins on "
            "holes 0, b and c (pitch d) touch three edges' grown lines m_k . P = g_k; and "
            "alpha, the null vector of the normals that eliminated the translation (zero: "
            "three parallel edges).",
            source="Brost & Goldberg's pose equation, the translation eliminated",
            inputs=[
                ("normals", [s for m in M for s in m]),
                ("offsets", list(G)),
                ("b", list(B)),
                ("c", list(C)),
                ("pitch", [D]),
            ],
            outputs=[("coefficients", [big_a, big_b, big_c]), ("null_vector", null_vector())],
        )
    ]
