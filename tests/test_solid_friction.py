"""Frictional grasps of solids (MATH.md, "Friction in 3-D"): the pyramid's wrenches against
numpy, Q against Qhull from the printed contacts and forces, the hull bound against sampled
placements, IPOPT from random starts, two fingers, monotonicity in mu, motion and turning."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import ConvexHull

import formclosure as fc
from formclosure import GeometryWarning, InvalidFriction, Polyhedron
from formclosure.crosscheck import ipopt_solid_friction
from formclosure.solids.friction import climb, primitive_wrenches, quality
from formclosure.solids.friction_search import FrictionSolidSearch
from solid_parts import box, l_bracket, rotated

MU = 0.5
ROOT = Path(__file__).resolve().parent.parent


def part(mesh) -> Polyhedron:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GeometryWarning)
        return Polyhedron(*mesh)


def pyramid(normal, mu: float, m: int) -> np.ndarray:
    """``(m, 3)``: MATH.md's pyramid, written out here: t1 from the axis of least |e . n|."""
    n = np.asarray(normal, dtype=float)
    e = np.eye(3)[int(np.argmin(np.abs(n)))]
    t1 = e - (e @ n) * n
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    phi = 2 * np.pi * np.arange(m) / m
    return n + mu * (np.cos(phi)[:, None] * t1 + np.sin(phi)[:, None] * t2)


def hull_q(points, normals, center, lam, mu, m) -> float:
    """Q of contacts at ``points`` with inward ``normals``: Qhull of their pyramids' wrenches,
    from nothing of the solver's."""
    w = []
    for p, n in zip(points, normals, strict=True):
        for f in pyramid(n, mu, m):
            w.append(np.r_[f, lam * np.cross(np.asarray(p) - center, f)])
    return max(0.0, float(-ConvexHull(np.array(w)).equations[:, -1].max()))


@pytest.fixture(scope="module")
def box_grasp():
    p = part(box())
    return p, fc.optimal_grasp(p, friction=MU, contacts=3, time_limit=3)


def test_pyramid_wrenches_against_numpy():
    p = part(l_bracket())
    lam = p.torque_scale()
    pa, pb = p.pyramid_maps(lam, MU, 8)
    rng = np.random.default_rng(1)
    for k in range(len(p.labels)):
        st = rng.normal(size=2)
        point = p.point(k, st)
        forces = pyramid(p.face_normals[k], MU, 8)
        want = np.hstack([forces, lam * np.cross(point - p.center, forces)])
        assert np.allclose(pa[k] + pb[k] @ st, want, atol=1e-12)
        assert np.allclose(forces @ p.face_normals[k], 1.0)  # unit normal force


def test_box_three_fingers_against_qhull_and_ipopt(box_grasp):
    p, r = box_grasp
    assert r.form_closure and len(r.contacts) == 3 and r.contact_count == 3
    assert r.friction == MU and r.cone_edges == 8
    for c in r.contacts:
        forces = np.asarray(c.forces)
        assert forces.shape == (8, 3)
        assert np.allclose(forces @ c.normal, 1.0)
        assert np.allclose(np.linalg.norm(forces - c.normal, axis=1), MU)
    points = [c.point for c in r.contacts]
    normals = [c.normal for c in r.contacts]
    q = hull_q(points, normals, p.center, r.torque_scale, MU, 8)
    assert q == pytest.approx(r.quality, abs=1e-9)
    assert r.quality <= r.upper_bound_global
    q_ipopt, _ = ipopt_solid_friction(p, list(r.faces), r.torque_scale, MU, starts=8)
    assert 0.0 < q_ipopt <= r.upper_bound_global
    assert q_ipopt <= r.quality + 1e-6  # on this part, the search's best is IPOPT's or better


def test_face_sets_against_ipopt():
    p = part(box())
    lam = p.torque_scale()
    for faces in (["F1", "F2", "F3"], ["F5", "F5", "F6"]):
        ours = fc.face_optimal(p, faces, friction=MU, time_limit=2)
        numbers = [int(f[1:]) - 1 for f in faces]
        q, placed = ipopt_solid_friction(p, numbers, lam, MU, starts=6, seed=2)
        assert placed and q <= ours.upper_bound_global + 1e-12
        assert ours.quality >= q - 1e-6


def test_a_mesh_another_program_wrote_against_ipopt():
    """pybullet's jenga block (tests/data/solids, zlib): the search's Q at least IPOPT's on the
    same faces, and Qhull's from the printed contacts."""
    p, _ = fc.read_part(ROOT / "tests" / "data" / "solids" / "jenga.obj")
    r = fc.optimal_grasp(p, friction=MU, contacts=3, time_limit=3)
    q, _ = ipopt_solid_friction(p, list(r.faces), r.torque_scale, MU, starts=8, seed=1)
    assert 0.0 < q <= r.quality + 1e-6 and r.quality <= r.upper_bound_global
    points, normals = [c.point for c in r.contacts], [c.normal for c in r.contacts]
    assert hull_q(points, normals, p.center, r.torque_scale, MU, 8) == pytest.approx(r.quality)


def test_hull_and_game_bounds_are_above_every_sampled_placement():
    p = part(box())
    search = FrictionSolidSearch(p, p.torque_scale(), 0.05, 3, MU, 8)
    tree = search.tree
    rng = np.random.default_rng(4)
    search.sample(512, climbs=0)
    faces = search.best[0]
    checked = 0
    for _ in range(30):
        node = []
        for f in faces:
            cell = tree.face_roots[f]
            for _ in range(int(rng.integers(0, 4))):
                cell = tree.split(cell)[int(rng.integers(2))] if tree.splittable(cell) else cell
            node.append(cell)
        node = tuple(sorted(node))
        bound = search.bound(node, np.inf)
        game = search.game_bound(node, search.directions)  # (on its own, every node)
        for _ in range(40):
            st = []
            for c in node:
                if tree.corners[c] is None:  # a group of pieces: its representative point
                    st.append(tree.rep[c])
                    continue
                r = rng.random(2)
                if r.sum() > 1:
                    r = 1 - r
                t = tree.corners[c]
                st.append(t[0] + r[0] * (t[1] - t[0]) + r[1] * (t[2] - t[0]))
            fs = [tree.face[c] if tree.face[c] >= 0 else tree.rep_face[c] for c in node]
            q = quality(primitive_wrenches(search.pa, search.pb, fs, np.array(st)))
            assert q <= max(bound, 0.0) + 1e-12 and q <= max(game, 0.0) + 1e-12
            checked += int(q > 0)
    assert checked > 20 and search.stats.game_bounds >= 30


def test_the_climb_never_loses_and_stays_in_its_regions():
    p = part(box())
    search = FrictionSolidSearch(p, p.torque_scale(), 0.1, 3, MU, 8)
    tree = search.tree
    rng = np.random.default_rng(5)
    cells = [c for c in search.piece_cells.tolist()]
    for _ in range(6):
        pick = [cells[int(i)] for i in rng.integers(len(cells), size=3)]
        regions = [tree.region_of[c] for c in pick]
        start = np.array([tree.rep[c] for c in pick])
        faces = [tree.face[c] for c in pick]
        q0 = quality(primitive_wrenches(search.pa, search.pb, faces, start))
        q, x = climb(search.pa, search.pb, regions, start)
        assert q >= q0 - 1e-15
        assert q == pytest.approx(quality(primitive_wrenches(search.pa, search.pb, faces, x)))
        for r, y in zip(regions, x, strict=True):
            assert np.all(r.a @ y <= r.b + 1e-9)


def test_two_fingers_never_hold_a_solid():
    p = part(l_bracket())
    r = fc.optimal_grasp(p, friction=1.0, contacts=2)
    assert not r.form_closure and r.upper_bound_global == 0.0 and "turning" in r.status
    # the reason, checked: random pairs of rough contacts, Q = 0 by Qhull
    lam = p.torque_scale()
    pa, pb = p.pyramid_maps(lam, 1.0, 8)
    rng = np.random.default_rng(6)
    worst = 0.0
    for _ in range(50):
        faces = rng.integers(len(p.labels), size=2)
        st = rng.normal(size=(2, 2))
        worst = max(worst, quality(primitive_wrenches(pa, pb, faces, st)))
    assert worst < 1e-12


def test_no_friction_needs_seven_contacts():
    p = part(box())
    r = fc.optimal_grasp(p, contacts=3)
    assert not r.form_closure and "seven" in r.status
    with pytest.raises(InvalidFriction, match="2, 3 or 4 fingers"):
        fc.optimal_grasp(p, friction=0.5, contacts=7)
    with pytest.raises(InvalidFriction, match="cone_edges"):
        fc.optimal_grasp(p, friction=0.5, cone_edges=2)
    square = fc.Polygon([(0, 0), (1, 0), (1, 1), (0, 1)])
    with pytest.raises(InvalidFriction, match="planar contact"):
        fc.optimal_grasp(square, friction=0.5, cone_edges=8)


def test_q_never_decreases_as_mu_grows(box_grasp):
    p, r = box_grasp
    points = [c.point for c in r.contacts]
    normals = [c.normal for c in r.contacts]
    qs = [hull_q(points, normals, p.center, r.torque_scale, mu, 8) for mu in (0.1, 0.25, 0.5, 1)]
    assert qs == sorted(qs) and qs[2] == pytest.approx(r.quality, abs=1e-9)
    rougher = fc.optimal_grasp(p, friction=1.0, contacts=3, time_limit=2)
    assert rougher.upper_bound_global >= r.quality  # the proof at mu = 1 covers mu = 0.5's grasp
    assert rougher.quality >= qs[-1] - 1e-6  # ... and finds at least its contacts' Q at mu = 1


def test_motion_scale_and_turning(box_grasp):
    p, r = box_grasp
    points = np.array([c.point for c in r.contacts])
    normals = np.array([c.normal for c in r.contacts])
    v, t = box()
    # moved and scaled: the same Q (radius torque scale; the pyramid frame does not turn)
    moved = part((v * 4.0 + np.array([2.0, -3.0, 7.0]), t))
    q = hull_q(points * 4.0 + [2, -3, 7], normals, moved.center, moved.torque_scale(), MU, 8)
    assert q == pytest.approx(r.quality, rel=1e-9)
    # turned: the pyramid's frame follows the coordinate axes, so Q moves, within the bracket
    # of the circular cones of radius mu cos(pi / m) and mu (MATH.md), themselves between the
    # 24-edge pyramid inside the first and the one around the second
    angles = (0.3, -0.7, 1.1)
    turned = part((rotated(v, angles), t))
    tp = rotated(points, angles)
    tn = rotated(normals, angles)  # (a linear map: the rotation alone)
    tn = tn - rotated(np.zeros((1, 3)), angles)
    lam = turned.torque_scale()
    q_turned = hull_q(tp, tn, turned.center, lam, MU, 8)
    inner = hull_q(points, normals, p.center, r.torque_scale, MU * np.cos(np.pi / 8), 24)
    outer = hull_q(points, normals, p.center, r.torque_scale, MU / np.cos(np.pi / 24), 24)
    assert inner <= q_turned <= outer and inner <= r.quality <= outer


def test_the_command_line_draws_and_writes_the_pyramids(tmp_path):
    path = tmp_path / "box.stl"
    import trimesh

    path.write_bytes(trimesh.Trimesh(*box(), process=False).export(file_type="stl"))
    picture = tmp_path / "grasp.png"
    args = ["--friction", "0.5", "--contacts", "3", "--time-limit", "1", "--quiet"]
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "formclosure",
            "solve",
            str(path),
            *args,
            "--json",
            "--plot",
            str(picture),
        ],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    doc = json.loads(done.stdout[: done.stdout.rindex("}") + 1])
    assert doc["kind"] == "solid" and doc["friction"] == 0.5 and doc["cone_edges"] == 8
    assert all(len(c["forces"]) == 8 for c in doc["contacts"]) and doc["contact_count"] == 3
    assert picture.stat().st_size > 10_000
    text = subprocess.run(
        [sys.executable, "-m", "formclosure", "solve", str(path), *args],
        capture_output=True,
        text=True,
    ).stdout
    assert "3 fingers" in text and "8-edge pyramids" in text
