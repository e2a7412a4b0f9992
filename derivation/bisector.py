"""Bisector-plane form of an equal-distance constraint (Appendix, eq. 29-32).

For the faces {h, i, j} and {h, i, k}, which share the edge w_h w_i, the constraint
``D_hij = D_hik`` holds exactly when the plane Pi_hi0 through w_h, w_i and the origin bisects
the two face planes (eq. 29-31).  With the planes written ``n . w + d = 0`` this reads (eq. 32)

    d_hik (n_hij . n_hi0) + d_hij (n_hik . n_hi0) = 0,

a polynomial that is cubic in tau_h, tau_i and linear in each of tau_j, tau_k.  It is emitted as
the coefficients of a fixed list of monomials ``tau_h^e_h tau_i^e_i tau_j^e_j tau_k^e_k`` whose
exponents the generated module exports as ``BISECTOR_MONOMIALS``.
"""

import random

import mpmath
import sympy as sp

from derivation.codegen import Kernel
from derivation.symbols import angles, torques, wrench

A = angles("hijk")
T = torques("hijk")


def bisector_polynomial() -> sp.Expr:
    """Left-hand side of eq. (32) for the faces {h, i, j} and {h, i, k}."""
    w_h, w_i, w_j, w_k = (wrench(a, t) for a, t in zip(A, T, strict=True))
    n_hij = (w_i - w_h).cross(w_j - w_h)
    n_hik = (w_i - w_h).cross(w_k - w_h)
    d_hij = -n_hij.dot(w_h)  # eq. (29)
    d_hik = -n_hik.dot(w_h)  # eq. (30)
    n_hi0 = w_h.cross(w_i)  # eq. (31)
    return sp.expand(d_hik * n_hij.dot(n_hi0) + d_hij * n_hik.dot(n_hi0))  # eq. (32)


def monomials(expr: sp.Expr) -> list[tuple[tuple[int, ...], sp.Expr]]:
    """(exponents, coefficient) pairs of ``expr`` as a polynomial in the torques, sorted."""
    poly = sp.Poly(expr, *T)
    return sorted(poly.terms())


def check_degrees(expr: sp.Expr) -> None:
    """The paper's claim: cubic in tau_h and tau_i, linear in tau_j and tau_k."""
    degrees = [sp.degree(expr, t) for t in T]
    assert degrees == [3, 3, 1, 1], f"unexpected degrees of eq. (32): {degrees}"


def check_equivalence(expr: sp.Expr, samples: int = 12, digits: int = 40) -> None:
    """eq. (32) <=> D_hij = D_hik, checked at ``digits`` digits on random data.

    For fixed tau_h, tau_i, tau_k, eq. (32) is linear in tau_j with one root, and
    ``D_hij^2 = D_hik^2`` is quadratic in tau_j: one of its roots is that of eq. (32), the other
    makes w_j coplanar with w_h, w_i, w_k (a flat tetrahedron, never form closure).
    """
    rng = random.Random(32)
    mpmath.mp.dps = digits
    tau_j = T[2]
    lin = sp.Poly(expr, tau_j)
    w_h, w_i, w_j, w_k = (wrench(a, t) for a, t in zip(A, T, strict=True))

    def dist2(p, q, r):
        n = (q - p).cross(r - p)
        return (n.dot(p)) ** 2 / n.dot(n)

    quad = sp.numer(sp.together(dist2(w_h, w_i, w_j) - dist2(w_h, w_i, w_k)))
    volume = sp.Matrix.hstack(w_i - w_h, w_j - w_h, w_k - w_h).det()
    for _ in range(samples):
        values = {s: mpmath.mpf(rng.uniform(-3.0, 3.0)) for s in A}
        values.update({t: mpmath.mpf(rng.uniform(-2.0, 2.0)) for t in (T[0], T[1], T[3])})
        c1, c0 = (sp.N(c.subs(values), digits) for c in lin.all_coeffs())
        root = -c0 / c1
        values[tau_j] = root
        d_hij = sp.N(dist2(w_h, w_i, w_j).subs(values), digits)
        d_hik = sp.N(dist2(w_h, w_i, w_k).subs(values), digits)
        assert abs(d_hij - d_hik) < 10 ** (5 - digits) * (1 + abs(d_hij)), "eq. (32) root"
        values.pop(tau_j)
        q = sp.Poly(quad.subs(values), tau_j)
        for r in sp.Poly(q, tau_j).nroots(n=digits):
            if abs(r - root) > 10 ** (10 - digits) * (1 + abs(root)):
                vol = sp.N(volume.subs({**values, tau_j: r}), digits)
                assert abs(vol) < 10 ** (10 - digits), "second root is not a flat tetrahedron"


def kernels() -> list[Kernel]:
    expr = bisector_polynomial()
    check_degrees(expr)
    check_equivalence(expr)
    terms = monomials(expr)
    return [
        Kernel(
            name="bisector_coefficients",
            doc="Coefficients of eq. (32) for faces {h, i, j} and {h, i, k}, one per monomial "
            "of BISECTOR_MONOMIALS (exponents of tau_h, tau_i, tau_j, tau_k).",
            source="bisector-plane substitution, eq. (29)-(32)",
            inputs=[("angles", A)],
            outputs=[("coefficients", [c for _, c in terms])],
            constants={"BISECTOR_MONOMIALS": tuple(m for m, _ in terms)},
        )
    ]
