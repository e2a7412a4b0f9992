"""Evaluation function F: the Lagrange conditions (eq. 26-27) with the multipliers eliminated.

For ``max D_obj`` subject to ``s`` equal-distance constraints ``C_s = 0`` in ``s + 1`` unknown
torques, eq. (26) says the gradients of D_obj and of the constraints are linearly dependent, so
``F = det [grad D_obj, grad C_1, ..., grad C_s] = 0`` (eq. 28 for s = 1).  Contacts are named
h, i, j, k = 0, 1, 2, 3; the cases are those of Proposition 2 with the torques that go to an
extreme fixed:

- s = 1: unknowns tau_h, tau_i; max D_hij s.t. D_hij = D_hik (eq. 18-19);
- s = 2: unknowns tau_h, tau_i, tau_j; max D_hij s.t. D_hij = D_hik = D_hjk (eq. 20-21);
- s = 3: all four unknown; max D_hij s.t. D_hij = D_hik = D_hjk = D_ijk (eq. 22-23).
"""

import sympy as sp

from derivation.codegen import Kernel
from derivation.symbols import angles, torques, wrench

A = angles("hijk")
T = torques("hijk")
W = [wrench(a, t) for a, t in zip(A, T, strict=True)]


def distance(i: int, j: int, k: int) -> sp.Expr:
    """Signed distance det(w_i, w_j, w_k) / |n| of the face {i, j, k}."""
    n = (W[j] - W[i]).cross(W[k] - W[i])
    return sp.Matrix.hstack(W[i], W[j], W[k]).det() / sp.sqrt(n.dot(n))


CASES = {
    1: ((0, 1), [(0, 1, 2), (0, 1, 3)]),
    2: ((0, 1, 2), [(0, 1, 2), (0, 1, 3), (0, 2, 3)]),
    3: ((0, 1, 2, 3), [(0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)]),
}


def evaluation_function(s: int) -> sp.Expr:
    """F for the case with ``s`` constraints (eq. 26-28)."""
    unknowns, faces = CASES[s]
    d = [distance(*f) for f in faces]
    columns = [d[0]] + [d[0] - other for other in d[1:]]  # D_obj, C_1..C_s
    n = len(unknowns)
    # Determinant of placeholders first, then the gradients: no expansion of the entries.
    g = sp.Matrix(n, n, lambda r, c: sp.Symbol(f"g_{r}{c}"))
    entries = {g[r, c]: sp.diff(columns[c], T[unknowns[r]]) for r in range(n) for c in range(n)}
    return g.det(method="bareiss").xreplace(entries)


def kernels() -> list[Kernel]:
    out = []
    for s in (1, 2, 3):
        unknowns, faces = CASES[s]
        names = ", ".join("D_" + "".join("hijk"[x] for x in f) for f in faces)
        out.append(
            Kernel(
                name=f"evaluation_function_s{s}",
                doc=f"F for s = {s}: unknowns "
                + ", ".join("tau_" + "hijk"[u] for u in unknowns)
                + f"; objective and constraints from {names}.",
                source=f"evaluation function, eq. (26)-(28), s = {s}",
                inputs=[("angles", A), ("torques", T)],
                outputs=[("F", [evaluation_function(s)])],
            )
        )
    return out
