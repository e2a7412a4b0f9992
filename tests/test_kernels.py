"""Every generated NumPy kernel against hand-written NumPy; every CasADi and scalar kernel against
NumPy."""

from __future__ import annotations

import inspect

import casadi as ca
import numpy as np
import pytest

from formclosure.generated.casadi import bisector as bis_ca
from formclosure.generated.casadi import faces as faces_ca
from formclosure.generated.casadi import force_space as fs_ca
from formclosure.generated.casadi import lagrange as lag_ca
from formclosure.generated.numpy import bisector as bis_np
from formclosure.generated.numpy import faces as faces_np
from formclosure.generated.numpy import force_space as fs_np
from formclosure.generated.numpy import lagrange as lag_np

N = 10_000
rng = np.random.default_rng(2024)


def wrenches(a, t):
    return np.stack([np.cos(a), np.sin(a), t], axis=-1)


def ref_plane(a, t):
    w = wrenches(a, t)
    det = np.linalg.det(w)  # rows w_i, w_j, w_k
    n = np.cross(w[..., 1, :] - w[..., 0, :], w[..., 2, :] - w[..., 0, :])
    return det, n


def ref_distance(a, t):
    det, n = ref_plane(a, t)
    return det / np.linalg.norm(n, axis=-1)


def fd_gradient(f, a, t, h=1e-6):
    cols = []
    for m in range(t.shape[-1]):
        e = np.zeros(t.shape[-1])
        e[m] = h
        cols.append((f(a, t + e) - f(a, t - e)) / (2 * h))
    return np.stack(cols, axis=-1)


def test_contact_torque_is_the_cross_product():
    p = rng.uniform(-5, 5, (N, 2))
    c = rng.uniform(-5, 5, (N, 2))
    a = rng.uniform(-4, 4, N)
    f = np.stack([np.cos(a), np.sin(a)], axis=-1)
    ref = np.cross(np.pad(p - c, ((0, 0), (0, 1))), np.pad(f, ((0, 0), (0, 1))))[:, 2]
    np.testing.assert_allclose(faces_np.contact_torque(p, c, a), ref, atol=1e-12)


def test_face_plane_matches_cross_products():
    a = rng.uniform(-4, 4, (N, 3))
    t = rng.uniform(-3, 3, (N, 3))
    out = faces_np.face_plane(a, t)
    det, n = ref_plane(a, t)
    np.testing.assert_allclose(out[:, 0], det, atol=1e-12)
    np.testing.assert_allclose(out[:, 1:], n, atol=1e-12)


def test_face_distance_squared_and_gradient():
    a = rng.uniform(-4, 4, (N, 3))
    t = rng.uniform(-3, 3, (N, 3))
    d2, grad = faces_np.face_distance_squared(a, t)
    np.testing.assert_allclose(d2, ref_distance(a, t) ** 2, rtol=1e-10, atol=1e-12)
    ref = fd_gradient(lambda a, t: ref_distance(a, t) ** 2, a, t)
    np.testing.assert_allclose(grad, ref, rtol=1e-5, atol=1e-6)


def test_face_distance_gradient():
    a = rng.uniform(-4, 4, (N, 3))
    t = rng.uniform(-3, 3, (N, 3))
    d, grad = faces_np.face_distance_gradient(a, t)
    np.testing.assert_allclose(d, ref_distance(a, t), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(grad, fd_gradient(ref_distance, a, t), rtol=1e-5, atol=1e-6)


def test_batch_dimensions_broadcast():
    a = rng.uniform(-4, 4, (3, 5, 3))
    t = rng.uniform(-3, 3, (3, 5, 3))
    out = faces_np.face_plane(a, t)
    assert out.shape == (3, 5, 4)
    np.testing.assert_allclose(out[2, 4], faces_np.face_plane(a[2, 4], t[2, 4]))
    assert fs_np.upper_bound(np.zeros((2, 7))).shape == (2, 7)


def eq32_reference(a, t):
    """eq. (32) written out with cross products: faces {h, i, j} and {h, i, k}."""
    w = wrenches(a, t)
    wh, wi, wj, wk = (w[..., m, :] for m in range(4))
    n_hij = np.cross(wi - wh, wj - wh)
    n_hik = np.cross(wi - wh, wk - wh)
    d_hij = -np.sum(n_hij * wh, axis=-1)
    d_hik = -np.sum(n_hik * wh, axis=-1)
    n_hi0 = np.cross(wh, wi)
    return d_hik * np.sum(n_hij * n_hi0, axis=-1) + d_hij * np.sum(n_hik * n_hi0, axis=-1)


def eval_monomials(coeffs, t):
    exps = np.array(bis_np.BISECTOR_MONOMIALS)
    return np.sum(coeffs * np.prod(t[:, None, :] ** exps[None], axis=-1), axis=-1)


def test_bisector_polynomial_matches_eq32():
    a = rng.uniform(-4, 4, (N, 4))
    t = rng.uniform(-3, 3, (N, 4))
    coeffs = bis_np.bisector_coefficients(a)
    np.testing.assert_allclose(eval_monomials(coeffs, t), eq32_reference(a, t), atol=1e-9)


def test_bisector_root_gives_equal_face_distances():
    """The root of eq. (32) in tau_j (linear) puts the origin at equal distance from both faces."""
    a = rng.uniform(-4, 4, (N, 4))
    t = rng.uniform(-2, 2, (N, 4))
    coeffs = bis_np.bisector_coefficients(a)
    t0, t1 = t.copy(), t.copy()
    t0[:, 2], t1[:, 2] = 0.0, 1.0
    c0 = eval_monomials(coeffs, t0)
    c1 = eval_monomials(coeffs, t1) - c0
    keep = np.abs(c1) > 1e-3
    t[:, 2] = -c0 / np.where(keep, c1, 1.0)
    keep &= np.abs(t[:, 2]) < 50
    d_hij = np.abs(ref_distance(a[:, [0, 1, 2]], t[:, [0, 1, 2]]))
    d_hik = np.abs(ref_distance(a[:, [0, 1, 3]], t[:, [0, 1, 3]]))
    assert keep.sum() > N // 2
    np.testing.assert_allclose(d_hij[keep], d_hik[keep], rtol=1e-7, atol=1e-9)


def test_force_space_kernels():
    g = rng.uniform(0, np.pi, N)
    np.testing.assert_allclose(fs_np.upper_bound(g), np.cos(g / 2), atol=1e-15)
    a = rng.uniform(-4, 4, (N, 3))
    f = np.stack([np.cos(a), np.sin(a)], axis=-1)
    # distance from the origin to the chord f_i f_k, from the midpoint of the chord
    mid = 0.5 * (f[:, 0] + f[:, 2])
    np.testing.assert_allclose(
        fs_np.internal_bound(a[:, [0, 2]]), np.linalg.norm(mid, axis=1), atol=1e-12
    )
    beta = fs_np.beta_coefficients(a)
    ok = np.abs(np.sin(a[:, 1] - a[:, 2])) > 1e-2
    recon = beta[:, :1] * f[:, 1] + beta[:, 1:] * f[:, 2]
    np.testing.assert_allclose(recon[ok], f[ok, 0], atol=1e-9)
    t = rng.uniform(-3, 3, (N, 2))
    tau_i = fs_np.directional_extreme(a, t)
    det, _ = ref_plane(a, np.column_stack([tau_i, t]))
    np.testing.assert_allclose(det[ok], 0.0, atol=1e-8)


CASES = {  # unknowns, faces (objective first); the roles of derivation/lagrange.py
    1: ((0, 1), [(0, 1, 2), (0, 1, 3)]),
    2: ((0, 1, 2), [(0, 1, 2), (0, 1, 3), (0, 2, 3)]),
    3: ((0, 1, 2, 3), [(0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)]),
}


@pytest.mark.parametrize("s", [1, 2, 3])
def test_evaluation_function_is_gradient_determinant(s):
    """F (eq. 26-28) = det [grad D_obj, grad (D_obj - D_c) ...] over the unknown torques."""
    unknowns, faces = CASES[s]
    local = np.random.default_rng(28 + s)
    a = local.uniform(-4, 4, (N, 4))
    t = local.uniform(-2, 2, (N, 4))

    def dist(face):
        return lambda a, t: ref_distance(a[:, list(face)], t[:, list(face)])

    def reference(h):
        grads = [fd_gradient(dist(f), a, t, h=h)[:, unknowns] for f in faces]
        cols = [grads[0]] + [grads[0] - g for g in grads[1:]]
        scale = np.prod([np.linalg.norm(c, axis=-1) for c in cols], axis=0) + 1e-12
        return np.linalg.det(np.stack(cols, axis=-1)), scale

    ref, scale = reference(1e-5)
    ref2, _ = reference(2e-5)
    # finite differences are only a reference where they are stable (not near flat faces)
    good = (scale < 1e3) & (np.abs(ref - ref2) < 1e-7 * scale)
    assert good.sum() > N // 2
    f = getattr(lag_np, f"evaluation_function_s{s}")(a, t)
    np.testing.assert_allclose((f - ref)[good] / scale[good], 0.0, atol=1e-6)


CASADI_TWINS = [
    (faces_np.contact_torque, faces_ca.contact_torque, [(2,), (2,), ()]),
    (faces_np.face_plane, faces_ca.face_plane, [(3,), (3,)]),
    (faces_np.face_distance_squared, faces_ca.face_distance_squared, [(3,), (3,)]),
    (faces_np.face_distance_gradient, faces_ca.face_distance_gradient, [(3,), (3,)]),
    (bis_np.bisector_coefficients, bis_ca.bisector_coefficients, [(4,)]),
    (fs_np.upper_bound, fs_ca.upper_bound, [()]),
    (fs_np.internal_bound, fs_ca.internal_bound, [(2,)]),
    (fs_np.beta_coefficients, fs_ca.beta_coefficients, [(3,)]),
    (fs_np.directional_extreme, fs_ca.directional_extreme, [(3,), (2,)]),
    (lag_np.evaluation_function_s1, lag_ca.evaluation_function_s1, [(4,), (4,)]),
    (lag_np.evaluation_function_s2, lag_ca.evaluation_function_s2, [(4,), (4,)]),
    (lag_np.evaluation_function_s3, lag_ca.evaluation_function_s3, [(4,), (4,)]),
]


@pytest.mark.parametrize(
    "np_fn, ca_fn, shapes", CASADI_TWINS, ids=lambda x: getattr(x, "__name__", "")
)
def test_casadi_matches_numpy_twin(np_fn, ca_fn, shapes):
    assert isinstance(ca_fn, ca.Function)
    # named inputs, the same names as the NumPy twin's arguments
    assert ca_fn.name_in() == list(inspect.signature(np_fn).parameters)
    assert ca_fn.name() == np_fn.__name__
    m = 300
    args = [rng.uniform(-2, 2, (m,) + sh) for sh in shapes]
    want = np_fn(*args)
    want = want if isinstance(want, tuple) else (want,)
    mapped = ca_fn.map(m)
    got = mapped(*[np.atleast_2d(x.reshape(m, -1).T) for x in args])
    got = got if isinstance(got, tuple) else (got,)
    for w, g in zip(want, got, strict=True):
        g = np.array(g).T.reshape(w.shape)
        np.testing.assert_allclose(g, w, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize(
    "np_fn, shapes", [(t[0], t[2]) for t in CASADI_TWINS], ids=lambda x: getattr(x, "__name__", "")
)
def test_scalar_matches_numpy_twin(np_fn, shapes):
    """The scalar kernels (the C backend's expressions in plain Python, one point at a time)
    against the NumPy kernel of the same name."""
    from formclosure.generated import scalar

    topic = np_fn.__module__.rsplit(".", 1)[-1]
    fn = getattr(getattr(scalar, topic), np_fn.__name__)
    assert list(inspect.signature(fn).parameters) == list(inspect.signature(np_fn).parameters)
    m = 50
    args = [rng.uniform(-2, 2, (m,) + sh) for sh in shapes]
    want = np_fn(*args)
    want = want if isinstance(want, tuple) else (want,)
    for k in range(m):
        point = [x[k] if x.ndim == 1 else tuple(x[k]) for x in args]
        got = fn(*point)
        got = got if len(want) > 1 else (got,)
        for w, g in zip(want, got, strict=True):
            np.testing.assert_allclose(np.asarray(g, dtype=float), w[k], rtol=1e-12, atol=1e-12)
