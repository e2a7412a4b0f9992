"""The stages of the batched solver, each against an independent reference."""

from __future__ import annotations

import numpy as np
import pytest

import formclosure as fc
from formclosure.edge.certificate import certify_many
from formclosure.edge.closure_region import class_margin, class_margins
from formclosure.generated.numpy import faces as faces_np
from formclosure.geometry.samples import random_edge_sets
from formclosure.model.face_affine import ClassFaces, face_planes
from formclosure.model.force_space import bounds_and_case, force_space, upper_bounds
from formclosure.model.wrench import FACES, face_distances, face_gradients

rng = np.random.default_rng(11)
SETS = random_edge_sets(600, seed=5)
ANGLES = np.array([s[1] for s in SETS])
LO = np.array([s[2] for s in SETS])
HI = np.array([s[3] for s in SETS])


def test_face_plane_affine_is_the_face_plane():
    a = rng.uniform(-4, 4, (500, 3))
    t = rng.uniform(-3, 3, (500, 3))
    offset, jac = faces_np.face_plane_affine(a)
    affine = offset + np.einsum("nrk,nk->nr", jac.reshape(-1, 4, 3), t)
    np.testing.assert_allclose(affine, faces_np.face_plane(a, t), atol=1e-12)


def test_class_faces_distances_gradients_and_hessians():
    a = rng.uniform(0, 7, (300, 4))
    t = rng.uniform(-2, 2, (300, 4))
    sign = rng.choice([-1.0, 1.0], 300)
    faces = ClassFaces.build(face_planes(a), sign)
    ref_d = np.stack([face_distances(a[k], t[k], sign[k]) for k in range(300)])
    ref_g = np.stack([face_gradients(a[k], t[k], sign[k]) for k in range(300)])
    der = faces.derivatives(t)
    np.testing.assert_allclose(faces.distances(t), ref_d, atol=1e-12)
    np.testing.assert_allclose(der.d, ref_d, atol=1e-12)
    np.testing.assert_allclose(der.grad, ref_g, atol=1e-10)
    # trial points (N, K, 4) give the same as one at a time
    trial = t[:, None, :] + rng.normal(0, 0.1, (300, 3, 4))
    np.testing.assert_allclose(
        faces.distances(trial)[:, 1], faces.distances(trial[:, 1]), atol=1e-14
    )
    # the weighted Hessian against central differences of the gradients
    w = rng.uniform(0, 1, (300, 4))
    h = 1e-6
    fd = np.zeros((300, 4, 4))
    for m in range(4):
        e = np.zeros(4)
        e[m] = h
        up = np.einsum("nf,nfi->ni", w, faces.derivatives(t + e).grad)
        down = np.einsum("nf,nfi->ni", w, faces.derivatives(t - e).grad)
        fd[:, :, m] = (up - down) / (2 * h)
    hess = der.weighted_hessian(w)
    scale = 1.0 + np.abs(hess).max(axis=(1, 2), keepdims=True)
    assert np.abs((hess - fd) / scale).max() < 1e-5
    assert np.abs(hess - np.swapaxes(hess, 1, 2)).max() < 1e-10 * scale.max()


def test_face_order_matches_wrench_module():
    assert FACES.tolist() == [[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]]


def test_class_margins_equal_the_vertex_enumeration():
    gap, _ = upper_bounds(ANGLES)
    ok = np.flatnonzero(gap < np.pi - 1e-12)
    margin, point = class_margins(ANGLES[ok], LO[ok], HI[ok])
    closure = 0
    for j, k in enumerate(ok):
        for ci, c in enumerate((1.0, -1.0)):
            ref, _ = class_margin(ANGLES[k], LO[k], HI[k], c)
            assert (margin[j, ci] > 1e-12) == (ref > 1e-12), (k, c)
            if ref > 1e-12:
                closure += 1
                assert margin[j, ci] == pytest.approx(ref, abs=1e-12)
                p = point[j, ci]
                assert np.all(p >= LO[k] - 1e-12) and np.all(p <= HI[k] + 1e-12)
                assert np.all(face_distances(ANGLES[k], p, c) > 0)
    assert closure > 200


def test_case_s_matches_force_space():
    gap, q_f, cases = bounds_and_case(ANGLES)
    assert np.array_equal((gap, q_f), upper_bounds(ANGLES))
    for k in range(0, 600, 7):
        fs = force_space(ANGLES[k])
        assert cases[k] == fs.case
        assert q_f[k] == pytest.approx(fs.upper_bound, abs=1e-15)


def test_certificate_rejects_points_that_are_not_optimal():
    """The certificate must be able to fail: optima certify, moved optima do not."""
    batch = fc.edge_optimal_many(
        fc.EdgeTable(np.ravel(ANGLES[:200]), np.ravel(LO[:200]), np.ravel(HI[:200])),
        np.arange(800).reshape(200, 4),
    )
    good = np.flatnonzero(batch.quality > 1e-3)
    faces = ClassFaces.build(face_planes(ANGLES[good]), batch.orientation[good].astype(float))
    lo, hi, tau = LO[good], HI[good], batch.torques[good]
    assert certify_many(faces, lo, hi, tau, None).certified.all()
    # move one free torque, or pull one torque off an extreme, by 1e-4 of its range
    moved = tau.copy()
    width = hi - lo
    inside = (tau > lo + 1e-6 * width) & (tau < hi - 1e-6 * width)
    m = np.argmax(inside | (tau <= lo + 1e-9 * width), axis=1)
    rows = np.arange(good.size)
    step = 1e-4 * width[rows, m]
    moved[rows, m] = np.where(
        tau[rows, m] - step >= lo[rows, m], tau[rows, m] - step, tau[rows, m] + step
    )
    cert = certify_many(faces, lo, hi, moved, None)
    q_moved = faces.distances(moved).min(axis=1)
    worse = q_moved < batch.quality[good] - 1e-9
    assert worse.sum() > 0.5 * good.size
    assert not cert.certified[worse].any()
