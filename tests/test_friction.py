"""Frictional grasps (MATH.md "Friction"): two to four contacts with friction cones, the
certified optimum.  Checked against an independent quality (scipy's ConvexHull of the primitive
wrenches, built from the contacts' points), a brute force over placements, IPOPT from random
starts, and the frictionless solver at mu = 0."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.spatial import ConvexHull, QhullError

import formclosure as fc
from conftest import run
from formclosure.friction import certificate as friction_certificate
from formclosure.friction import cones as friction
from formclosure.friction import search as friction_search
from formclosure.friction.local import local_maximum
from formclosure.search.object_optimal import edge_sets as frictionless_sets

ROOT = Path(__file__).resolve().parent.parent
PAPER = np.array(json.loads((ROOT / "examples" / "paper_object.json").read_text())["vertices"])


def test_the_derived_cone_wrenches_are_the_forces_and_torques_at_the_contact_point():
    """``generated/numpy/cones.py`` against the contact's point: ``f = n +- mu t`` and its
    torque ``(p - c) x f`` about the centre, for points given by their torque and distance."""
    rng = np.random.default_rng(5)
    a = rng.uniform(-np.pi, np.pi, 200)
    p = rng.normal(size=(200, 2)) * 3.0  # contact points, the centre at the origin
    n = np.column_stack([np.cos(a), np.sin(a)])
    t = np.column_stack([-np.sin(a), np.cos(a)])
    tau = p[:, 0] * n[:, 1] - p[:, 1] * n[:, 0]  # (p - c) x n
    d = -(p * n).sum(axis=1)
    for mu in (0.0, 0.3, 2.0):
        w = friction.wrenches(a[:, None], d[:, None], tau[:, None], mu)  # (200, 2, 3)
        for k, sign in enumerate((1.0, -1.0)):
            f = n + sign * mu * t
            np.testing.assert_allclose(w[:, k, :2], f, atol=1e-14)
            torque = p[:, 0] * f[:, 1] - p[:, 1] * f[:, 0]
            np.testing.assert_allclose(w[:, k, 2], torque, atol=1e-12)
        np.testing.assert_allclose(friction.cone_forces(a, mu), w[:, :, :2], atol=0)


def hull_q(points: np.ndarray) -> float:
    """The ball radius of the hull of ``points (m, 3)`` by Qhull: 0 without the origin inside."""
    try:
        hull = ConvexHull(points)
    except QhullError:  # flat: no interior
        return 0.0
    offsets = -hull.equations[:, 3]  # unit outward normals: n . x + b <= 0 inside
    return float(max(offsets.min(), 0.0))


def contact_wrenches(part, result, mu: float) -> np.ndarray:
    """The 2k primitive wrenches rebuilt from each contact's point and normal alone."""
    lam = result.torque_scale
    rows = []
    for c in result.contacts:
        n = np.array([math.cos(c.angle), math.sin(c.angle)])
        t = np.array([-n[1], n[0]])
        r = np.asarray(c.point) - part.center
        for f in (n + mu * t, n - mu * t):
            rows.append([f[0], f[1], lam * (r[0] * f[1] - r[1] * f[0])])
    return np.array(rows)


def star(n: int, seed: int) -> fc.Polygon:
    rng = np.random.default_rng(seed)
    angles = np.sort(rng.uniform(0, 2 * np.pi, n))
    radii = rng.uniform(0.5, 1.5, n)
    return fc.Polygon(np.column_stack([radii * np.cos(angles), radii * np.sin(angles)]))


# --- the kernels ---------------------------------------------------------------------------


def test_the_ball_radius_is_qhulls_on_random_point_sets():
    rng = np.random.default_rng(3)
    for m in (4, 6, 8, 12):
        pts = rng.normal(size=(300, m, 3)) + rng.normal(scale=0.6, size=(300, 1, 3))
        got, _ = friction.ball_radius(pts)
        want = np.array([hull_q(p) for p in pts])
        assert np.abs(got - want).max() <= 1e-12, m
        assert (want == 0).any() and (want > 0).any()  # both cases occur
    flat = rng.normal(size=(1, 6, 3))
    flat[..., 2] = 0.0
    assert friction.ball_radius(flat)[0][0] == 0.0
    # repeated points (mu = 0 counts every wrench twice) change nothing
    pts = rng.normal(size=(50, 4, 3))
    twice = np.repeat(pts, 2, axis=1)
    assert np.allclose(friction.ball_radius(twice)[0], friction.ball_radius(pts)[0], atol=1e-13)


def test_the_compiled_ball_radius_is_the_numpy_reference():
    """``kernels._cones`` against ``cones._nearest_facet_numpy``: random hulls, flat ones,
    repeated points (mu = 0), and the boxes' own point sets; the same radius and facet."""
    from formclosure.friction.kernels import _cones

    rng = np.random.default_rng(8)
    for m in (4, 6, 8, 12, 16):
        pts = rng.normal(size=(500, m, 3)) + rng.normal(scale=0.6, size=(500, 1, 3))
        pts[:50, :, 2] = 0.0
        pts[50:100] = np.repeat(pts[50:100, : m // 2], 2, axis=1)[:, :m]
        got, facet = _cones.nearest_facet(pts, friction._triples(m), friction.SUPPORT_TOL)
        want, want_facet = friction._nearest_facet_numpy(pts)
        assert np.abs(np.where(np.isfinite(got), got, 0.0) - want).max() <= 1e-12, m
        assert np.mean(facet == want_facet) > 0.999, m


def _random_contacts(rng, n: int, k: int):
    """``n`` random sets of ``k`` contacts: angles, distances and torque boxes ``lo..hi``
    (widths random, or 0, 0.25, 0.5: equal widths tie; a tenth of the boxes are points)."""
    a = rng.uniform(0, 2 * np.pi, size=(n, k))
    d = rng.normal(scale=0.5, size=(n, k))
    lo = rng.normal(scale=0.5, size=(n, k))
    width = rng.choice([0.0, 0.25, 0.5], size=(n, k))
    width = np.where(rng.uniform(size=(n, k)) < 0.5, width, rng.uniform(0, 0.5, size=(n, k)))
    return a, d, lo, lo + width * (rng.uniform(size=(n, 1)) > 0.1)


def test_the_compiled_facets_and_split_are_the_numpy_reference():
    """``kernels._cones.grasp_facets`` (the facet structure a climb follows) against
    ``cones.supporting_planes``, and ``kernels._cones.box_bound``'s contact to split against
    ``cones._split_numpy``: random grasps and boxes of 2 to 4 contacts, mu 0 (repeated
    points) to 1e6, boxes with zero widths (points: -1) and equal widths (ties)."""
    from formclosure.friction.kernels import _cones

    rng = np.random.default_rng(32)
    for k in (2, 3, 4):
        for mu in (0.0, 0.3, 1.0, 1e6):
            n = 300
            a, d, lo, hi = _random_contacts(rng, n, k)
            same = 0
            for b in range(n):
                below, above = _cones.grasp_facets(
                    a[b], d[b], lo[b], mu, friction._triples(2 * k), friction.SUPPORT_TOL
                )
                _, _, _, want_below, want_above = friction.supporting_planes(
                    friction.wrenches(a[b], d[b], lo[b], mu)[None]
                )
                same += np.array_equal(below, want_below[0]) and np.array_equal(
                    above, want_above[0]
                )
            assert same >= 0.99 * n, (k, mu, same)
            bound, split = _cones.box_bound(
                a,
                d,
                lo,
                hi,
                mu,
                friction._triples(4 * k),
                friction.SUPPORT_TOL,
                friction.SPLIT_RATIO,
            )
            radius, facet = _cones.box_radius(
                a, d, lo, hi, mu, friction._triples(4 * k), friction.SUPPORT_TOL
            )
            assert np.array_equal(
                bound, np.maximum(np.where(np.isfinite(radius), radius, 0.0), 0.0)
            )
            want = friction._split_numpy(lo, hi, facet)
            assert np.array_equal(split, want), (k, mu)
            assert (split == -1).any() and (split >= 0).any()


def test_the_compiled_grasp_and_box_radii_are_the_numpy_reference():
    """``kernels._cones.grasp_radius`` / ``box_radius`` (the derivation's C wrenches, then the
    hull) against the NumPy wrenches and radius: random grasps and boxes of 2 to 4 contacts,
    mu from 0 (repeated points) to 1e6, degenerate boxes (zero width); the same radius and
    facet (the searches under both backends: ``test_backends.py``)."""
    from formclosure.friction.kernels import _cones

    rng = np.random.default_rng(31)
    for k in (2, 3, 4):
        for mu in (0.0, 0.3, 1.0, 1e6):
            n = 400
            a, d, lo, hi = _random_contacts(rng, n, k)
            got, facet = _cones.grasp_radius(
                a, d, lo, mu, friction._triples(2 * k), friction.SUPPORT_TOL
            )
            want, want_facet = friction._nearest_facet_numpy(friction.wrenches(a, d, lo, mu))
            got = np.where(np.isfinite(got), got, 0.0)
            assert np.abs(got - want).max() <= 1e-12 * max(1.0, mu), (k, mu)
            assert np.mean(facet == want_facet) > 0.99, (k, mu)
            got, facet = _cones.box_radius(
                a, d, lo, hi, mu, friction._triples(4 * k), friction.SUPPORT_TOL
            )
            box = friction.box_wrenches(a, d, lo, hi, mu)
            want, want_facet = friction._nearest_facet_numpy(box)
            got = np.where(np.isfinite(got), got, 0.0)
            assert np.abs(got - want).max() <= 1e-12 * max(1.0, mu), (k, mu)
            assert np.mean(facet == want_facet) > 0.99, (k, mu)


def _programme_value(a, c, half, valid, y):
    """The certificate programme's objective ``a . y + sum_r half_r |(c^T y)_r|``."""
    lin = np.where(y > 0.0, np.where(valid, a, 0.0) * y, 0.0).sum(axis=1)
    return lin + (np.abs(np.einsum("btk,bt->bk", c, y)) * half).sum(axis=1)


def test_the_compiled_certificate_programme_reaches_highs_optimum():
    """``kernels._programme`` (a revised simplex, box by box) against SciPy's HiGHS on the
    same programmes: random ones (some facets invalid, repeated facets: ties; scales from
    1e-6 to 1e6), boxes with one valid facet or none, and zero widths.  Its ``y`` is
    feasible (>= 0, sum 1, only valid facets) and its value HiGHS's optimum to 1e-9 of the
    programme's scale."""
    from formclosure.friction.kernels import _programme

    rng = np.random.default_rng(12)
    for k in (2, 3, 4):
        t = len(friction._triples(2 * k))
        for scale in (1e-6, 1.0, 1e6):
            b = 300
            c = rng.normal(size=(b, t, k)) * scale
            a = rng.normal(size=(b, t)) * scale + rng.uniform(0, 2, size=(b, 1)) * scale
            half = rng.uniform(0.0, 1.0, size=(b, k)) ** 3
            valid = rng.uniform(size=(b, t)) < rng.uniform(0.1, 1.0, size=(b, 1))
            c[:40, 1::2] = c[:40, ::2][:, : c[:40, 1::2].shape[1]]  # repeated facets
            a[:40, 1::2] = a[:40, ::2][:, : a[:40, 1::2].shape[1]]
            valid[40:60] = False
            valid[40:50, 3] = True  # one valid facet; 50..59: none
            half[60:70] = 0.0
            a = np.where(valid, a, np.inf)
            c = np.where(valid[..., None], c, 0.0)
            y, value, _ = _programme.multipliers(a, c, half, valid.astype(np.uint8))
            # HiGHS on the programme at unit scale (its tolerances are absolute; the optimum
            # scales with a and c), asked only boxes with a valid facet (as the certificate)
            some = valid.any(axis=1)
            want = np.zeros_like(y)
            want[some] = friction_certificate._multipliers(
                a[some] / scale, c[some] / scale, half[some], valid[some]
            )
            assert np.all(y >= 0.0) and np.all(y[~valid] == 0.0)
            np.testing.assert_allclose(y.sum(axis=1), np.where(some, 1.0, 0.0), atol=1e-12)

            size = np.abs(np.where(valid, a, 0.0)).max(axis=1) + 1e-300
            got = _programme_value(a, c, half, valid, y)[some]
            best = _programme_value(a, c, half, valid, want)[some]
            np.testing.assert_allclose(value[some], got, rtol=1e-12, atol=1e-15 * scale)
            gap = (got - best) / size[some]
            assert gap.max() <= 1e-9 and gap.min() >= -1e-9, (k, scale, gap.max(), gap.min())


def test_the_compiled_climb_is_the_numpy_reference():
    """``kernels._programme.climb`` against ``local._climb_numpy`` (each step's programme by
    HiGHS) from random starts on random sets: on distinct edges the same local maximum of
    the structure's least facet distance (to 1e-9) in most cases the same steps; with two
    contacts on one edge (degenerate facets on the way) neither ever ends below its start."""
    from formclosure.friction import local
    from formclosure.friction.kernels import _programme

    table = star(13, 3).edge_table()
    rng = np.random.default_rng(21)
    same_steps, distinct = 0, 0
    for _ in range(150):
        k = int(rng.integers(2, 5))
        s = rng.integers(0, len(table), k)
        a, d, lo, hi = table.angles[s], table.distances[s], table.tau_min[s], table.tau_max[s]
        start = lo + (hi - lo) * rng.uniform(size=k)
        tri, orient = local._structure(a, d, start, 0.5)
        if not len(tri):
            continue
        fun, w0 = local._distances(a, d, 0.5, tri, orient)
        tau_c, y_c, steps_c = _programme.climb(w0, tri, orient.astype(float), lo, hi, start)
        with np.errstate(all="ignore"):
            tau_n, y_n, steps_n = local._climb_numpy(fun, lo, hi, start)
        q_c, q_n, q_0 = (fun(t)[0].min() for t in (tau_c, tau_n, start))
        assert np.all((lo <= tau_c) & (tau_c <= hi))
        assert q_c >= q_0 - 1e-15 and q_n >= q_0 - 1e-15
        if np.all(y_c >= 0) and y_c.sum() > 0:
            assert y_c.sum() == pytest.approx(1.0)
        if len(set(s.tolist())) == k and q_0 > 0:
            distinct += 1
            assert q_c == pytest.approx(q_n, abs=1e-9), (s, q_c, q_n)
            same_steps += steps_c == steps_n
    assert distinct > 30 and same_steps >= 0.8 * distinct, (distinct, same_steps)


def test_the_wrenches_are_the_cone_edges_and_their_torques():
    part = fc.Polygon(PAPER)
    table = part.edge_table()
    e = 2
    tau = 0.5 * (table.tau_min[e] + table.tau_max[e])
    p = part.contact_point(table.labels[e], tau)
    mu = 0.7
    w = friction.wrenches(table.angles[[e]], table.distances[[e]], np.array([tau]), mu)
    lam = part.torque_scale("radius")
    n = np.array([math.cos(table.angles[e]), math.sin(table.angles[e])])
    t = np.array([-n[1], n[0]])
    r = p - part.center
    for row, f in zip(w, (n + mu * t, n - mu * t), strict=True):
        assert np.allclose(row[:2], f)
        assert row[2] == pytest.approx(lam * (r[0] * f[1] - r[1] * f[0]), abs=1e-12)


def test_a_box_bound_is_never_below_a_placement_in_the_box():
    table = star(9, 1).edge_table()
    rng = np.random.default_rng(0)
    for k in (2, 3, 4):
        sets = rng.integers(0, len(table), size=(40, k))
        lo, hi = table.tau_min[sets], table.tau_max[sets]
        u = rng.uniform(size=(2, *sets.shape))
        a_lo = lo + (hi - lo) * u.min(axis=0)
        a_hi = lo + (hi - lo) * u.max(axis=0)
        bound, _ = friction.box_bound(table.angles[sets], table.distances[sets], a_lo, a_hi, 0.4)
        for _ in range(20):
            tau = a_lo + (a_hi - a_lo) * rng.uniform(size=sets.shape)
            q = friction.quality(table.angles[sets], table.distances[sets], tau, 0.4)
            assert np.all(q <= bound + 1e-12)


def test_a_set_support_bound_is_never_below_a_placement_and_near_the_root_box_bound():
    from formclosure.model.wrench import sphere_directions

    table = star(9, 3).edge_table()
    rng = np.random.default_rng(2)
    mu = 0.4
    for k in (2, 3, 4):
        sets = rng.integers(0, len(table), size=(200, k))
        lo, hi = table.tau_min[sets], table.tau_max[sets]
        supports = friction.edge_supports(
            table.angles,
            table.distances,
            table.tau_min,
            table.tau_max,
            mu,
            sphere_directions(256),
        )
        bound = friction.set_bounds(supports, sets)
        root, _ = friction.box_bound(table.angles[sets], table.distances[sets], lo, hi, mu)
        assert np.all(bound >= root - 1e-12)  # (the box bound is the same over every direction)
        assert np.median(bound - root) <= 0.05 and (bound > 0).any()  # (the grid's looseness)
        for _ in range(50):
            tau = lo + (hi - lo) * rng.uniform(size=sets.shape)
            q = friction.quality(table.angles[sets], table.distances[sets], tau, mu)
            assert np.all(q <= bound + 1e-12)


def _climbed_sets(table, k: int, mu: float, count: int, seed: int):
    """Random ``k``-sets of the table, each with the local maximum climbed from its centre."""
    rng = np.random.default_rng(seed)
    sets = rng.integers(0, len(table), size=(count, k))
    a, d = table.angles[sets], table.distances[sets]
    lo, hi = table.tau_min[sets], table.tau_max[sets]
    out = []
    for s in range(count):
        q, tau = local_maximum(a[s], d[s], lo[s], hi[s], mu, 0.5 * (lo[s] + hi[s]))
        out.append((a[s], d[s], lo[s], hi[s], q, tau))
    return out


def test_the_structure_certificate_holds_and_can_fail():
    """Boxes the batched certificate proves below a level hold no placement reaching it
    (dense samples); a box around a set's local maximum is proven below a level just above
    that maximum and never below one under it."""
    table = star(9, 2).edge_table()
    rng = np.random.default_rng(5)
    for k in (2, 3, 4):
        mu = 0.4
        climbed = [c for c in _climbed_sets(table, k, mu, 200, k) if c[4] > 1e-3]
        a, d, t_lo, t_hi, q, tau = (np.array([c[i] for c in climbed]) for i in range(6))
        width = 1e-3 * (t_hi - t_lo)
        lo, hi = np.maximum(tau - width, t_lo), np.minimum(tau + width, t_hi)
        above = friction_certificate.structure_bounds_below(a, d, lo, hi, mu, q + 1e-6)
        below = friction_certificate.structure_bounds_below(a, d, lo, hi, mu, q - 1e-6)
        assert not below.any(), k  # the maximum itself reaches the lower level
        assert above.mean() > 0.5, (k, above.mean())  # and the certificate does its work
        # random boxes and levels: wherever it certifies, no sample reaches the level
        sets = rng.integers(0, len(table), size=(400, k))
        a, d = table.angles[sets], table.distances[sets]
        t_lo, t_hi = table.tau_min[sets], table.tau_max[sets]
        u = rng.uniform(size=(2, *sets.shape)) ** np.array([1.0, 8.0])[:, None, None]
        b_lo = t_lo + (t_hi - t_lo) * u[0]
        b_hi = b_lo + (t_hi - b_lo) * u[1]
        centre_q = friction.quality(a, d, 0.5 * (b_lo + b_hi), mu)
        level = centre_q + rng.uniform(0.0, 0.02, len(sets))
        done = friction_certificate.structure_bounds_below(a, d, b_lo, b_hi, mu, level)
        assert done.any(), k
        for _ in range(200):
            t = b_lo + (b_hi - b_lo) * rng.uniform(size=sets.shape)
            assert np.all(friction.quality(a[done], d[done], t[done], mu) < level[done]), k


def _climbed_boxes(table, k: int, rng, count: int):
    """Boxes around the local maxima of random ``k``-sets (up to 3e-2 of each interval, the
    maximum off their centres), the maximum's Q, the maximum (the anchor) and the climb's
    multipliers."""
    rows = []
    for s in rng.integers(0, len(table), size=(count, k)):
        a, d, lo, hi = table.angles[s], table.distances[s], table.tau_min[s], table.tau_max[s]
        q, tau, y = local_maximum(a, d, lo, hi, 0.4, 0.5 * (lo + hi), True)
        if q > 1e-3 and y.sum() > 0:
            w = rng.uniform(1e-3, 3e-2) * (hi - lo)
            f = rng.uniform(size=k)
            box = (np.maximum(tau - f * w, lo), np.minimum(tau + (1 - f) * w, hi))
            rows.append((a, d, *box, q, tau, y))
    return [np.array([r[i] for r in rows]) for i in range(7)]


def test_the_compiled_certificate_is_the_numpy_reference(monkeypatch):
    """``structure_bounds_below`` compiled (box by box, ``kernels._programme``) against its
    NumPy reference (every box at once, HiGHS): random boxes at levels around their centres'
    Q, with and without anchors, and boxes around local maxima with the climbs' anchors and
    multipliers, also with the programme switched off (the multipliers alone); the same
    boxes proven."""
    from formclosure.friction.kernels import _programme

    table = star(9, 2).edge_table()
    rng = np.random.default_rng(17)
    for k in (2, 3, 4):
        sets = rng.integers(0, len(table), size=(300, k))
        a, d = table.angles[sets], table.distances[sets]
        t_lo, t_hi = table.tau_min[sets], table.tau_max[sets]
        u = rng.uniform(size=(2, *sets.shape)) ** np.array([1.0, 6.0])[:, None, None]
        lo = t_lo + (t_hi - t_lo) * u[0]
        hi = lo + (t_hi - lo) * u[1]
        level = friction.quality(a, d, 0.5 * (lo + hi), 0.4) + rng.uniform(0, 0.003, len(sets))
        anchor = lo + (hi - lo) * rng.uniform(size=sets.shape)
        ca, cd, c_lo, c_hi, cq, ctau, cy = _climbed_boxes(table, k, rng, 120)
        cases = [
            (a, d, lo, hi, 0.4, level),
            (a, d, lo, hi, 0.4, level, anchor),
            (ca, cd, c_lo, c_hi, 0.4, cq + 1e-6, ctau, cy),
        ]
        got = {}
        for backend in ("numpy", "compiled"):
            monkeypatch.setenv("FORMCLOSURE_BACKEND", backend)
            got[backend] = [friction_certificate.structure_bounds_below(*c) for c in cases]
        # the multipliers alone: the reference with its programme's multipliers zero
        monkeypatch.setenv("FORMCLOSURE_BACKEND", "numpy")
        monkeypatch.setattr(
            friction_certificate, "_multipliers", lambda a_f, c_f, half, valid: np.zeros(a_f.shape)
        )
        got["numpy"].append(friction_certificate.structure_bounds_below(*cases[2]))
        got["compiled"].append(
            _programme.structure_bounds(
                ca,
                cd,
                c_lo,
                c_hi,
                0.4,
                cq + 1e-6,
                ctau,
                cy,
                friction._triples(2 * k),
                friction.SUPPORT_TOL,
                friction_certificate.RELATIVE,
                False,
            )
        )
        monkeypatch.undo()
        for ref, fast in zip(got["numpy"], got["compiled"], strict=True):
            assert 0 < ref.sum() < len(ref) or ref.all(), (k, ref.sum())
            assert np.mean(ref == fast) >= 0.99, (k, np.mean(ref == fast))
        assert not got["compiled"][3].all() or got["compiled"][2].all()


def test_a_local_maximums_multipliers_certify_the_boxes_around_it(monkeypatch):
    """The climb's multipliers alone (the linear programme switched off) prove a box around
    the maximum below a level just above it, and never below one under it."""
    monkeypatch.setenv("FORMCLOSURE_BACKEND", "numpy")  # (the compiled twin: test above)
    monkeypatch.setattr(
        friction_certificate, "_multipliers", lambda a_f, c_f, half, valid: np.zeros(a_f.shape)
    )
    table = star(9, 2).edge_table()
    rng = np.random.default_rng(6)
    for k in (2, 3):
        sets = rng.integers(0, len(table), size=(150, k))
        rows = []
        for s in sets:
            a, d, lo, hi = table.angles[s], table.distances[s], table.tau_min[s], table.tau_max[s]
            q, tau, y = local_maximum(a, d, lo, hi, 0.4, 0.5 * (lo + hi), True)
            if q > 1e-3 and y.sum() > 0:
                w = 1e-3 * (hi - lo)
                rows.append((a, d, np.maximum(tau - w, lo), np.minimum(tau + w, hi), q, tau, y))
        a, d, lo, hi, q, tau, y = (np.array([r[i] for r in rows]) for i in range(7))
        above = friction_certificate.structure_bounds_below(a, d, lo, hi, 0.4, q + 1e-6, tau, y)
        below = friction_certificate.structure_bounds_below(a, d, lo, hi, 0.4, q - 1e-6, tau, y)
        # (a measure of work, not of correctness: about 0.3 of the boxes close on the climbs'
        # multipliers alone, the rest by the programme; never one below the maximum)
        assert not below.any() and above.mean() > 0.25, (k, above.mean())


def test_the_local_climb_only_improves_and_reports_its_own_q():
    table = star(11, 4).edge_table()
    for k in (2, 3, 4):
        for a, d, lo, hi, q, tau in _climbed_sets(table, k, 0.3, 20, 10 + k):
            assert np.all(lo <= tau) and np.all(tau <= hi)
            assert q == friction.quality(a[None], d[None], tau[None], 0.3)[0]
            assert q >= friction.quality(a[None], d[None], (0.5 * (lo + hi))[None], 0.3)[0]


# --- the optimum -----------------------------------------------------------------------------


RECT = [(0, 0), (4, 0), (4, 1), (0, 1)]


@pytest.mark.parametrize("outline, k, mu", [("paper", 2, 0.6), ("star", 3, 0.6), ("star", 4, 0.6)])
def test_the_optimum_recomputed_by_qhull_from_the_contacts(outline, k, mu):
    part = {"paper": fc.Polygon(PAPER), "star": star(7, 4)}[outline]
    got = fc.optimal_grasp(part, friction=mu, contacts=k)
    assert got.status == "optimal" and got.gap <= 1e-8
    assert len(got.contacts) == k and got.friction == mu and got.contact_count == k
    assert hull_q(contact_wrenches(part, got, mu)) == pytest.approx(got.quality, abs=1e-9)
    for c in got.contacts:
        n = np.array([math.cos(c.angle), math.sin(c.angle)])
        assert np.allclose(np.sum(c.forces, axis=0) / 2, n)  # the cone around the normal
        f = np.asarray(c.forces[0])
        assert n[0] * f[1] - n[1] * f[0] == pytest.approx(mu)  # n + mu t, then n - mu t


def test_a_brute_force_over_two_finger_placements_never_beats_the_optimum():
    part = fc.Polygon(PAPER)
    table = part.edge_table()
    mu = 0.6
    got = fc.optimal_grasp(part, friction=mu, contacts=2)
    assert got.status == "optimal"
    best = 0.0
    grid = np.linspace(0.0, 1.0, 25)
    for i in range(len(table)):
        for j in range(i, len(table)):
            e = np.array([i, j])
            lo, hi = table.tau_min[e], table.tau_max[e]
            g = np.stack(np.meshgrid(grid, grid, indexing="ij"), axis=-1).reshape(-1, 2)
            tau = lo + (hi - lo) * g
            a = np.broadcast_to(table.angles[e], tau.shape)
            d = np.broadcast_to(table.distances[e], tau.shape)
            q = friction.quality(a, d, tau, mu)
            x0 = tau[int(np.argmax(q))]

            def minus_q(x, a=a[:1], d=d[:1], lo=lo, hi=hi):
                return -friction.quality(a, d, np.clip(x, lo, hi)[None], mu)[0]

            refined = minimize(minus_q, x0, method="Nelder-Mead", options={"xatol": 1e-10})
            best = max(best, float(q.max()), -float(refined.fun))
    assert best <= got.quality + 1e-9
    assert best >= got.quality - 1e-3  # (and the grid comes near it)


def test_ipopt_from_random_starts_never_beats_and_reaches_the_edge_optimum():
    pytest.importorskip("casadi")
    from formclosure.crosscheck import ipopt_friction_contacts

    part = star(7, 4)
    table = part.edge_table()
    mu = 0.6
    rng = np.random.default_rng(1)
    picked = [fc.optimal_grasp(table, friction=mu, contacts=k).table_edges for k in (2, 3)]
    for edges in (*picked, (0, 2, 4, 6), (1, 1, 4)):
        got = fc.edge_optimal(table, edges, friction=mu)
        assert got.status == "optimal" and got.quality > 0, (edges, got.status)
        e = np.array(edges)
        a, d, lo, hi = table.angles[e], table.distances[e], table.tau_min[e], table.tau_max[e]
        reached = 0.0
        for _ in range(16):  # one start at a time: each IPOPT answer checked on its own
            tau0 = lo + (hi - lo) * rng.uniform(size=len(e))
            q_ipopt, x = ipopt_friction_contacts(a, d, lo, hi, mu, tau0[None])
            if q_ipopt > 0.0:
                assert hull_q(friction.wrenches(a, d, x, mu)) == pytest.approx(q_ipopt, abs=1e-12)
            assert q_ipopt <= got.quality + 1e-9, edges
            reached = max(reached, q_ipopt)
        assert reached == pytest.approx(got.quality, abs=1e-6), edges


def test_without_friction_four_contacts_bracket_the_frictionless_optimum():
    """The frictional search itself at mu = 0 (each wrench twice) against Algorithm 2, set by
    set: its incumbent never beats the frictionless optimum and its proven bound never falls
    below it; where it finishes they agree.  (Frictionless optima often lie on ridges, which
    boxes prove only slowly, hence the time limit.)"""
    table = star(8, 1).edge_table()
    rng = np.random.default_rng(2)
    every = frictionless_sets(len(table))
    q = fc.edge_optimal_many(table, every).quality
    closure, none = np.flatnonzero(q > 0), np.flatnonzero(q == 0)
    sets = every[np.concatenate([rng.choice(closure, 16), rng.choice(none, 8)])]
    want = fc.edge_optimal_many(table, sets)
    got = friction_search.best_first(table, 0.0, sets, time_limit=3.0, shared=False)
    assert np.all(got.quality <= want.quality + 1e-9)
    assert np.all(got.upper_bound >= want.quality - 1e-9)
    close = got.upper_bound - got.quality <= 1e-8
    assert close.sum() >= 8  # (where it finished)
    assert np.allclose(got.quality[close], want.quality[close], atol=1e-8)
    # through the API mu = 0 with four contacts is the frictionless solver, exactly
    part = fc.Polygon(PAPER)
    a, b = fc.optimal_grasp(part), fc.optimal_grasp(part, friction=0.0, contacts=4)
    assert a.quality == b.quality and a.edges == b.edges and a.status == b.status


def test_q_never_decreases_as_friction_grows():
    rect = fc.Polygon(RECT)
    qs = [fc.optimal_grasp(rect, friction=mu, contacts=2).quality for mu in (0.2, 0.5, 1.0, 3.0)]
    assert all(b >= a - 1e-9 for a, b in zip(qs, qs[1:], strict=False)), qs
    low, high = (fc.optimal_grasp(star(8, 5), friction=mu, contacts=3) for mu in (0.3, 0.6))
    assert low.status == high.status == "optimal"
    assert qs[-1] > qs[0] and high.quality > low.quality


def test_invariant_under_rotation_translation_and_scale():
    want = fc.optimal_grasp(fc.Polygon(PAPER), friction=0.6, contacts=2)
    c, s = math.cos(0.7), math.sin(0.7)
    moved = (PAPER @ np.array([[c, s], [-s, c]]) + [30.0, -4.0]) * 17.0
    got = fc.optimal_grasp(fc.Polygon(moved), friction=0.6, contacts=2)
    assert got.quality == pytest.approx(want.quality, abs=1e-9)


def test_antipodal_parallel_edges_and_huge_friction():
    rect = fc.Polygon(RECT)
    two = fc.optimal_grasp(rect, friction=0.5, contacts=2)
    assert two.status == "optimal" and two.quality > 0
    assert {c.label for c in two.contacts} in ({"E1", "E3"}, {"E2", "E4"})
    big = fc.optimal_grasp(rect, friction=1e6, contacts=2)
    assert big.status == "optimal" and big.quality >= two.quality
    assert hull_q(contact_wrenches(rect, big, 1e6)) == pytest.approx(big.quality, rel=1e-9)


def test_fixed_contacts_and_keep_out_with_friction():
    part = fc.Polygon(PAPER)
    free = fc.optimal_grasp(part, 0.05, friction=0.6, contacts=2)  # (off the corners)
    p = free.contacts[0].point
    held = fc.optimal_grasp(part, 0.05, friction=0.6, contacts=2, fixed=[p])
    assert [c.fixed for c in held.contacts].count(True) == 1
    assert held.status == "optimal"
    assert held.quality == pytest.approx(free.quality, abs=1e-7)  # the optimum keeps it
    box = (p[0] - 0.3, p[1] - 0.3, p[0] + 0.3, p[1] + 0.3)
    moved = fc.optimal_grasp(part, 0.05, friction=0.6, contacts=2, keep_out=[box])
    assert moved.status == "optimal" and moved.quality <= free.quality + 1e-9
    for c in moved.contacts:  # never strictly inside the zone
        x, y = c.point
        assert not (box[0] < x < box[2] and box[1] < y < box[3])


def test_two_fingers_on_the_only_two_allowed_edges():
    """Two frictional fingers hold a part on two pieces, where four frictionless contacts
    need three: allowed edges (or a margin) that leave two usable edges are an answer."""
    rect = fc.Polygon(RECT)
    two = fc.optimal_grasp(rect, 0.05, friction=0.5, contacts=2, allowed_edges=["E1", "E3"])
    assert two.status == "optimal" and two.quality > 0
    assert {c.label for c in two.contacts} == {"E1", "E3"}
    assert hull_q(contact_wrenches(rect, two, 0.5)) == pytest.approx(two.quality, rel=1e-9)
    table = rect.edge_table(0.05, need=2)
    alone = fc.edge_optimal(table, ["E1", "E3"], friction=0.5)
    assert alone.quality == pytest.approx(two.quality, abs=1e-9)
    frictionless = fc.optimal_grasp(rect, 0.05, allowed_edges=["E1", "E3"])
    assert frictionless.quality == 0.0 and "at least three" in frictionless.status
    one = fc.optimal_grasp(rect, 0.05, friction=0.5, contacts=2, allowed_edges=["E1"])
    assert one.quality == 0.0 and "at least two, with friction" in one.status
    # a margin that leaves the two long edges: a table for two fingers, none for four
    assert len(rect.edge_table(1.9, need=2)) == 2
    with pytest.raises(fc.InvalidPolygon, match="only 2 edges are usable.*needs three"):
        rect.edge_table(1.9)
    wide = fc.optimal_grasp(rect, 1.9, friction=0.5, contacts=2)
    assert wide.status == "optimal" and wide.quality > 0


# --- what is refused, and how ----------------------------------------------------------------


def test_bad_friction_and_contact_counts_are_typed_errors():
    part = fc.Polygon(PAPER)
    for mu in (-0.1, float("nan"), float("inf"), "a"):
        with pytest.raises(fc.InvalidFriction, match="friction must be"):
            fc.optimal_grasp(part, friction=mu, contacts=3)
    for k in (1, 5, 2.5, True):
        with pytest.raises(fc.InvalidFriction, match="contacts must be 2, 3 or 4"):
            fc.optimal_grasp(part, friction=0.5, contacts=k)
    with pytest.raises(fc.InvalidFriction, match="search='paper'"):
        fc.optimal_grasp(part, friction=0.5, contacts=3, search="paper")
    with pytest.raises(fc.InvalidTolerance, match="friction"):
        fc.optimal_grasp(part, friction=0.5, contacts=3, tolerance=0.01)
    bare = fc.EdgeTable([0, 2, 4], [-1, -1, -1], [1, 1, 1])
    with pytest.raises(fc.InvalidEdgeTable, match="distances"):
        fc.optimal_grasp(bare, friction=0.5, contacts=3)


def test_fewer_than_four_frictionless_contacts_is_an_answer():
    got = fc.optimal_grasp(fc.Polygon(PAPER), friction=0.0, contacts=3)
    assert got.quality == 0.0 and not got.form_closure
    assert "four" in got.status and "friction" in got.status


def test_the_command_line(tmp_path):
    part = ROOT / "examples" / "paper_object.json"
    done = run("solve", part, "--friction", "0.6", "--contacts", "2", "--json")
    assert done.returncode == 0, done.stderr
    doc = json.loads(done.stdout)
    assert doc["friction"] == 0.6 and doc["contact_count"] == 2 and len(doc["contacts"]) == 2
    assert all(len(c["forces"]) == 2 for c in doc["contacts"])
    api = fc.optimal_grasp(fc.Polygon(PAPER), friction=0.6, contacts=2)
    assert doc["quality"] == pytest.approx(api.quality, abs=1e-12)
    text = run(
        "solve",
        part,
        "--friction",
        "0.6",
        "--contacts",
        "2",
        "--plot",
        tmp_path / "g.png",
        "--html",
        tmp_path / "g.html",
    )
    assert text.returncode == 0, text.stderr
    assert "friction 0.6" in text.stdout and (tmp_path / "g.png").stat().st_size > 1000
    assert "friction cones" in (tmp_path / "g.html").read_text()
    for args, words in (
        (("--friction", "-1"), "friction must be"),
        (("--contacts", "5"), "invalid choice"),
        (("--friction", "0.5", "--tolerance", "0.01"), "friction"),
        (("--friction", "0.5", "--regions", "0.9"), "frictionless"),
        (("--friction", "0.5", "--search", "paper"), "search='paper'"),
    ):
        bad = run("solve", part, *args)
        assert bad.returncode == 2 and "Traceback" not in bad.stderr, bad.stderr
        assert words in bad.stderr and len(bad.stderr.strip().splitlines()) == 1, bad.stderr


def test_the_command_line_on_given_edges():
    """``solve --edges`` with friction: the set's own proven optimum, its Q rebuilt by Qhull
    from the printed contacts, two contacts on one edge, and one-line errors for counts that
    do not match; without friction four edges stay Algorithm 2 and two are an answer
    (no closure), never a traceback."""
    part = ROOT / "examples" / "paper_object.json"
    polygon = fc.Polygon(PAPER)
    for edges, mu in (("E4,E8", 0.5), ("E4,E6,E8", 0.3), ("E4,E4,E8", 0.3)):
        done = run("solve", part, "--edges", edges, "--friction", str(mu), "--json")
        assert done.returncode == 0, done.stderr
        doc = json.loads(done.stdout)
        names = edges.split(",")
        assert doc["status"] == "optimal" and doc["gap"] <= 1e-8, doc["status"]
        assert doc["friction"] == mu and doc["contact_count"] == len(names)
        assert [c["edge"] for c in doc["contacts"]] == names
        assert all(len(c["forces"]) == 2 for c in doc["contacts"])
        api = fc.edge_optimal(polygon.edge_table(), names, friction=mu)
        assert doc["quality"] == pytest.approx(api.quality, abs=1e-12)
        result = fc.optimal_grasp(polygon, friction=mu, contacts=len(names))
        rows = []
        for c in doc["contacts"]:
            n = np.array(c["normal"])
            t = np.array([-n[1], n[0]])
            r = np.asarray(c["point"]) - polygon.center
            for f in (n + mu * t, n - mu * t):
                rows.append([f[0], f[1], doc["torque_scale"] * (r[0] * f[1] - r[1] * f[0])])
        assert hull_q(np.array(rows)) == pytest.approx(doc["quality"], abs=1e-9)
        assert doc["quality"] <= result.quality + 1e-9  # (no set beats the part's optimum)
    four = json.loads(run("solve", part, "--edges", "E1,E4,E6,E7", "--json").stdout)
    assert four["stats"]["search"] == "edges" and four["contact_count"] == 4
    none = run("solve", part, "--edges", "E4,E8")
    assert none.returncode == 2 and "2 frictionless contacts cannot hold" in none.stderr
    none = run("solve", part, "--edges", "E2,E2,E6", "--friction", "0.5")
    assert none.returncode == 2 and "no form closure with friction on these edges" in none.stderr
    for args, words in (
        (("--edges", "E4,E8", "--friction", "0.5", "--contacts", "3"), "--contacts is 3"),
        (("--edges", "E4", "--friction", "0.5"), "give two, three or four"),
        (("--edges", "E4,E9", "--friction", "0.5"), "E9"),
    ):
        bad = run("solve", part, *args)
        assert bad.returncode == 2 and "Traceback" not in bad.stderr, bad.stderr
        assert words in bad.stderr and len(bad.stderr.strip().splitlines()) == 1, bad.stderr


def test_a_json_edge_table_with_distances_takes_friction(tmp_path):
    """A table written by hand: two opposite faces 2 apart (the centre 1 from each) and a
    third; with the distances column it solves, without it the one line names the column."""
    edges = [
        {"angle": 0.0, "torque": [-0.5, 0.5], "distance": 1.0},
        {"angle": math.pi, "torque": [-0.5, 0.5], "distance": 1.0},
        {"angle": math.pi / 2, "torque": [-0.3, 0.3], "distance": 0.5},
    ]
    path = tmp_path / "table.json"
    path.write_text(json.dumps({"edges": edges}))
    done = run("solve", path, "--friction", "0.5", "--contacts", "2", "--json")
    assert done.returncode == 0, done.stderr
    doc = json.loads(done.stdout)
    table = fc.EdgeTable(
        [e["angle"] for e in edges],
        [e["torque"][0] for e in edges],
        [e["torque"][1] for e in edges],
        distances=[e["distance"] for e in edges],
    )
    rows = [int(e[1:]) - 1 for e in doc["edges"]]
    w = friction.wrenches(
        table.angles[rows], table.distances[rows], [c["torque"] for c in doc["contacts"]], 0.5
    )
    assert hull_q(w) == pytest.approx(doc["quality"], abs=1e-9) and doc["quality"] > 0
    for e in edges:
        del e["distance"]
    path.write_text(json.dumps({"edges": edges}))
    bare = run("solve", path, "--friction", "0.5", "--contacts", "2")
    assert bare.returncode == 2 and "distances" in bare.stderr
    assert len(bare.stderr.strip().splitlines()) == 1, bare.stderr


def test_too_many_listed_edge_sets_is_one_clear_limit():
    table = star(400, 9).edge_table()
    with pytest.raises(fc.LimitExceeded, match="the frictional search takes at most"):
        friction_search.edge_sets(len(table), 4)


def test_a_billion_edge_sets_end_at_the_time_limit_with_a_certified_gap():
    part = star(400, 9)
    r = fc.optimal_grasp(part, friction=0.5, contacts=4, time_limit=2.0)
    assert r.stats["edge_sets"] == math.comb(403, 4)
    assert r.stats["listed_sets"] < r.stats["edge_sets"] / 1000
    assert r.status in ("optimal", "time limit") and r.quality > 0.0
    assert r.upper_bound_global >= r.quality
    assert hull_q(contact_wrenches(part, r, 0.5)) == pytest.approx(r.quality, abs=1e-9)


def test_the_set_tree_partitions_the_sets_and_bounds_each_group():
    """Splitting the tree down to its leaves lists every multiset exactly once, and a node's
    bound is never below the support bound of a set in it."""
    from formclosure.friction.groups import SetTree, z_order
    from formclosure.model.wrench import sphere_directions

    table = star(11, 5).edge_table()
    sup = friction.edge_supports(
        table.angles, table.distances, table.tau_min, table.tau_max, 0.3, sphere_directions(64)
    )
    key = z_order(table.angles, table.tau_min, table.tau_max)
    for k, fixed, order in (
        (2, (), None),
        (3, (), key),
        (4, (), None),
        (3, (4,), key),
        (4, (1, 7), key),
    ):
        tree = SetTree(sup, table.angles, k, fixed, order)
        a, b = tree.root()
        found = []
        while len(a):
            bound = tree.bounds(a, b)
            for i in range(len(a)):
                sets = tree.sets(a[i : i + 1], b[i : i + 1])
                if len(sets):
                    assert bound[i] >= friction.set_bounds(sup, sets).max() - 1e-12
            leaf = tree.sizes(a, b) <= 1
            found.append(tree.sets(a[leaf], b[leaf]))
            a, b = tree.children(a[~leaf], b[~leaf])
        got = sorted(map(tuple, np.concatenate(found).tolist()))
        want = sorted(map(tuple, friction_search.edge_sets(len(table), k, fixed).tolist()))
        assert got == want and tree.count() == len(want), (k, fixed)


@pytest.mark.parametrize("k", [2, 3, 4])
def test_the_set_tree_finds_the_optimum_of_every_set_listed(k):
    """The search over the set tree (the whole-part default) against the same search over
    every set listed up front, on random parts, free and with a fixed contact."""
    rng = np.random.default_rng(40 + k)
    for trial in range(4):
        table = star(int(rng.integers(6, 14)), 100 * k + trial).edge_table()
        for fixed in ((), (int(rng.integers(len(table))),)):
            sets = friction_search.edge_sets(len(table), k, fixed)
            listed = friction_search.best_first(table, 0.4, sets)
            tree = friction_search.best_first(table, 0.4, None, k=k, fixed=fixed)
            assert tree.finished and listed.finished
            q_tree, q_listed = tree.quality.max(initial=0.0), listed.quality.max(initial=0.0)
            assert q_tree == pytest.approx(q_listed, abs=2e-9), (k, trial, fixed)
            assert tree.upper_bound_global <= q_tree + 2e-9
            assert all(set(fixed) <= set(s.tolist()) for s in tree.sets)
            assert tree.stats["edge_sets"] == len(sets)
