"""Wrenches of a solid's face and the facets of seven wrenches in R^6 (MATH.md, "Solids").

A face with inward unit normal ``n``, a point ``p0`` of its plane and an orthonormal frame
``e1, e2`` of that plane holds the contacts ``p = p0 + s e1 + t e2``.  The wrench of a unit
frictionless force there is ``w = (n, lambda (p - c) x n)``: its moment is affine in ``(s, t)``
and ``u -> u x n`` turns the plane by -90 degrees about ``n``, so the moments of a face form a
congruent copy of the face, turned and moved, in the plane ``m . n = 0`` (both checked below).

With friction (MATH.md, "Friction in 3-D") the force is an edge of the ``m``-edge pyramid,
``f = n + mu (cos phi t1 + sin phi t2)`` (unit normal force), and the primitive wrench
``(f, lambda (p - c) x f)`` is again affine in ``(s, t)`` (checked below): the hull bounds over
a region's corners hold for every edge of the pyramid.

Seven wrenches in general position span a 6-simplex; its facet opposite ``w_l`` is the
hyperplane through the other six.  Its normal is the generalised cross product of the five
differences ``d_k = w_k - w_1`` (the cofactors of the 6 x 5 matrix ``[d_2 .. d_6]``), its
offset ``N . w_1 = det[w_1 .. w_6]``, and the signed distance of the origin
``N . w_1 / |N|`` (the analogue of the paper's face distance, eq. 5).
"""

import random

import sympy as sp

from derivation.codegen import Kernel

AXES = "xyz"
WRENCH = ("f_x", "f_y", "f_z", "m_x", "m_y", "m_z")


def _vector(name: str, parts: str = AXES) -> sp.Matrix:
    return sp.Matrix([sp.Symbol(f"{name}_{c}", real=True) for c in parts])


def face_wrench() -> tuple[list[sp.Symbol], list[sp.Expr], list[sp.Expr]]:
    """The inputs (normal, origin ``p0 - c``, frame ``e1, e2``, ``lambda``, ``s, t``), the
    wrench ``(n, lambda (p - c) x n)`` and its row-major 6 x 2 Jacobian in ``(s, t)``."""
    n, r, e1, e2 = _vector("n"), _vector("r"), _vector("e1"), _vector("e2")
    lam = sp.Symbol("lam", positive=True)
    s, t = sp.Symbol("s", real=True), sp.Symbol("t", real=True)
    moment = lam * (r + s * e1 + t * e2).cross(n)
    wrench = list(n) + list(moment)
    jacobian = [sp.diff(w, v) for w in wrench for v in (s, t)]
    _check_moment_map(n, e1, e2, lam, moment, (s, t))
    inputs = [*n, *r, *e1, *e2, lam, s, t]
    return inputs, wrench, jacobian


def pyramid_wrench() -> tuple[list[sp.Symbol], list[sp.Expr], list[sp.Expr]]:
    """The inputs (normal, tangent frame ``t1, t2``, origin ``p0 - c``, frame ``e1, e2``,
    ``lambda``, ``mu``, the edge's angle ``phi``, ``s, t``), the primitive wrench
    ``(f, lambda (p - c) x f)`` of the pyramid's edge ``f = n + mu (cos phi t1 + sin phi t2)``
    and its row-major 6 x 2 Jacobian in ``(s, t)``."""
    n, t1, t2, r = _vector("n"), _vector("t1"), _vector("t2"), _vector("r")
    e1, e2 = _vector("e1"), _vector("e2")
    lam, mu = sp.Symbol("lam", positive=True), sp.Symbol("mu", nonnegative=True)
    phi, s, t = (sp.Symbol(x, real=True) for x in ("phi", "s", "t"))
    force = n + mu * (sp.cos(phi) * t1 + sp.sin(phi) * t2)
    moment = lam * (r + s * e1 + t * e2).cross(force)
    wrench = list(force) + list(moment)
    jacobian = [sp.diff(w, v) for w in wrench for v in (s, t)]
    for w in wrench:  # affine in the position: the hull of a region's corners holds it
        if any(sp.diff(w, a, b) != 0 for a in (s, t) for b in (s, t)):
            raise AssertionError("a primitive wrench is not affine in the contact's position")
    frictionless = (n.tolist(), lam * (r + s * e1 + t * e2).cross(n))
    if [sp.simplify(w.subs(mu, 0)) for w in wrench] != [
        *[c[0] for c in frictionless[0]],
        *[sp.simplify(c) for c in frictionless[1]],
    ]:
        raise AssertionError("with mu = 0 the pyramid's wrench is not the frictionless one")
    inputs = [*n, *t1, *t2, *r, *e1, *e2, lam, mu, phi, s, t]
    return inputs, wrench, jacobian


def _check_moment_map(n, e1, e2, lam, moment, position) -> None:
    """The moments of a face lie in the plane ``m . n = 0`` and are the face turned by -90
    degrees about ``n`` (scaled by ``lambda``), for an orthonormal frame with ``e1 x e2 = n``."""
    frame = {}
    a, b = sp.Symbol("alpha", real=True), sp.Symbol("beta", real=True)
    # an orthonormal right-handed frame (e1, e2, n) from two angles
    unit_n = sp.Matrix([sp.sin(a) * sp.cos(b), sp.sin(a) * sp.sin(b), sp.cos(a)])
    unit_e1 = sp.Matrix([sp.cos(a) * sp.cos(b), sp.cos(a) * sp.sin(b), -sp.sin(a)])
    unit_e2 = unit_n.cross(unit_e1)
    for sym, val in zip([*n, *e1, *e2], [*unit_n, *unit_e1, *unit_e2], strict=True):
        frame[sym] = val
    m = moment.subs(frame)
    if sp.simplify(m.dot(unit_n)) != 0:
        raise AssertionError("a face's moments leave the plane m . n = 0")
    s, t = position
    for v, turned in ((s, -unit_e2), (t, unit_e1)):  # e1 x n = -e2, e2 x n = e1
        if sp.simplify(sp.diff(m, v) - lam * turned) != sp.zeros(3, 1):
            raise AssertionError("a face's moment map is not the turn by -90 degrees about n")


def facet_plane() -> tuple[list[sp.Symbol], list[sp.Expr], sp.Expr]:
    """The six points (36 coordinates), the normal ``N`` of the hyperplane through them (the
    generalised cross product of ``w_k - w_1``, k = 2..6) and its offset ``N . w_1``."""
    points = [sp.Symbol(f"{c}_{p}", real=True) for p in range(1, 7) for c in WRENCH]
    w = [sp.Matrix(points[6 * p : 6 * p + 6]) for p in range(6)]
    d = sp.Matrix.hstack(*[w[k] - w[0] for k in range(1, 6)])  # 6 x 5
    normal = []
    for row in range(6):
        minor = d.copy()
        minor.row_del(row)
        normal.append((-1) ** row * minor.det(method="laplace"))
    offset = sum(normal[c] * w[0][c] for c in range(6))
    _check_facet(points, w, normal, offset)
    return points, normal, offset


def _check_facet(points, w, normal, offset) -> None:
    """On random integer points: ``N`` is orthogonal to every difference and ``N . w_1`` is
    ``det[w_1 .. w_6]`` (exact rational arithmetic)."""
    rng = random.Random(6)
    for _ in range(3):
        values = {s: rng.randint(-9, 9) for s in points}
        n = sp.Matrix([sp.expand(c.subs(values)) for c in normal])
        pts = [p.subs(values) for p in w]
        for k in range(1, 6):
            if n.dot(pts[k] - pts[0]) != 0:
                raise AssertionError("the facet normal is not orthogonal to the facet")
        if sp.expand(offset.subs(values)) != sp.Matrix.hstack(*pts).det():
            raise AssertionError("N . w_1 is not det[w_1 .. w_6]")


def kernels() -> list[Kernel]:
    inputs, wrench, jacobian = face_wrench()
    points, normal, offset = facet_plane()
    p_inputs, p_wrench, p_jacobian = pyramid_wrench()
    distance = offset / sp.sqrt(sum(c**2 for c in normal))
    return [
        Kernel(
            name="face_wrench",
            doc="The wrench (n, lam (p - c) x n) of a unit frictionless force at p = p0 + s e1 "
            "+ t e2 on a face with inward normal n (r = p0 - c), and its 6 x 2 Jacobian in "
            "(s, t), row-major.",
            source="the moment map of a face, MATH.md 'Solids'",
            inputs=[
                ("normal", inputs[0:3]),
                ("origin", inputs[3:6]),
                ("axes", inputs[6:12]),
                ("scale", [inputs[12]]),
                ("position", inputs[13:15]),
            ],
            outputs=[("wrench", wrench), ("jacobian", jacobian)],
        ),
        Kernel(
            name="pyramid_wrench",
            doc="The primitive wrench (f, lam (p - c) x f) of the friction pyramid's edge "
            "f = n + mu (cos phi t1 + sin phi t2) (unit normal force) at p = p0 + s e1 + t e2 "
            "(r = p0 - c), and its 6 x 2 Jacobian in (s, t), row-major.",
            source="the friction pyramid of a face, MATH.md 'Friction in 3-D'",
            inputs=[
                ("normal", p_inputs[0:3]),
                ("tangents", p_inputs[3:9]),
                ("origin", p_inputs[9:12]),
                ("axes", p_inputs[12:18]),
                ("scale", [p_inputs[18]]),
                ("friction", [p_inputs[19]]),
                ("angle", [p_inputs[20]]),
                ("position", p_inputs[21:23]),
            ],
            outputs=[("wrench", p_wrench), ("jacobian", p_jacobian)],
        ),
        Kernel(
            name="facet_plane",
            doc="The hyperplane through six wrenches w_1..w_6 in R^6: its normal N (the "
            "generalised cross product of w_k - w_1), its offset N . w_1 = det[w_1..w_6] and "
            "the signed distance N . w_1 / |N| of the origin.",
            source="facets of the wrench simplex, MATH.md 'Solids'",
            inputs=[("points", points)],
            outputs=[("normal", normal), ("offset", [offset]), ("distance", [distance])],
        ),
    ]
