"""Solid parts: the mesh checks, the faces, Q in R^6 against Qhull, the bounds against
sampled placements, the search against IPOPT from random starts, invariance."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import shapely

from formclosure import GeometryWarning, InvalidPolyhedron, Polyhedron, face_optimal, optimal_grasp
from formclosure.crosscheck import ipopt_solid
from formclosure.generated.numpy import solids as kernels
from formclosure.solids.bounds import level_test
from formclosure.solids.optimal import recomputed_quality
from formclosure.solids.quality import facet_gradients, hull_quality, simplex_quality
from formclosure.solids.search import SolidSearch
from solid_parts import box, l_bracket, plate_with_holes, rotated


def part(mesh, **kw) -> Polyhedron:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GeometryWarning)
        return Polyhedron(*mesh, **kw)


# -- the part ---------------------------------------------------------------------------------
def test_box_faces_normals_and_centre():
    p = part(box((3.0, 2.0, 1.0), center=(1.0, -2.0, 0.5)))
    assert p.labels == ("F1", "F2", "F3", "F4", "F5", "F6")
    assert p.volume == pytest.approx(6.0)
    assert np.allclose(p.center, (1.0, -2.0, 0.5))
    for k in range(6):
        # inward: from the face's centre towards the centre of mass
        towards = p.center - p.face_origins[k]
        assert towards @ p.face_normals[k] > 0
        e1, e2 = p.face_axes[k]
        assert np.allclose(np.cross(e1, e2), p.face_normals[k])
    assert sorted(np.round(p.face_areas, 12)) == [2.0, 2.0, 3.0, 3.0, 6.0, 6.0]


def test_faces_with_holes_and_the_margin():
    p = part(plate_with_holes())
    assert len(p.labels) == 34
    top = int(np.argmax(p.face_normals[:, 2] < -0.5))  # the face at z = 1, facing down inward
    assert len(p.face_polygon(top).interiors) == 2
    margin = 0.1
    pieces = p.pieces(margin)
    for f in np.unique(pieces.face):
        outline = p.face_polygon(int(f))
        corners = pieces.corners[pieces.face == f].reshape(-1, 2)
        gaps = shapely.distance(shapely.points(corners), outline.boundary)
        assert gaps.min() >= margin - 1e-9
        assert outline.buffer(1e-9).contains(shapely.MultiPoint(corners))


def test_face_numbering_follows_the_file():
    v, t = box()
    p = part((v, t[::-1]))  # the last triangles first
    q = part((v, t))
    assert np.allclose(p.face_normals, q.face_normals[::-1])


def _edge_to_edge():
    """Two cubes that share one edge (four triangles on it)."""
    v1, t1 = box((1.0, 1.0, 1.0))
    v2, t2 = box((1.0, 1.0, 1.0), center=(1.0, 1.0, 0.0))
    return np.vstack([v1, v2]), np.vstack([t1, t2 + len(v1)])


BAD = {
    "open": lambda v, t: (v, t[:-1]),
    "non-manifold": lambda v, t: _edge_to_edge(),
    "nan": lambda v, t: (np.where(np.arange(len(v))[:, None] == 2, np.nan, v), t),
    "flat": lambda v, t: (v * [1.0, 1.0, 0.0], t),
    "index": lambda v, t: (v, np.vstack([t[:-1], [[0, 1, 99]]])),
    "too few": lambda v, t: (v, t[:3]),
}
MESSAGES = {
    "open": "not closed: 3 open edges, the first at",
    "non-manifold": "not manifold",
    "nan": "coordinates must be finite",
    "flat": "zero volume",
    "index": "refers to vertex",
    "too few": "needs four",
}


@pytest.mark.parametrize("kind", sorted(BAD))
def test_bad_meshes_one_line(kind):
    v, t = BAD[kind](*box())
    with pytest.raises(InvalidPolyhedron) as info:
        Polyhedron(v, t)
    message = str(info.value)
    assert MESSAGES[kind] in message
    assert "\n" not in message


def test_repairs_are_notes():
    v, t = box()
    flipped = t.copy()
    flipped[[1, 4]] = flipped[[1, 4]][:, ::-1]
    v2, t2 = box(center=(10.0, 0.0, 0.0), size=(1.0, 1.0, 1.0))
    mesh = (np.vstack([v, v2]), np.vstack([flipped, t[:1], t2 + len(v)]))
    with pytest.warns(GeometryWarning) as caught:
        p = Polyhedron(*mesh)
    notes = " | ".join(str(w.message) for w in caught)
    assert "turned 2 triangles of inconsistent winding" in notes
    assert "repeated triangles" in notes
    assert "2 bodies; the largest by volume is used" in notes
    assert p.volume == pytest.approx(6.0)
    assert np.allclose(p.center, 0.0)


def test_inside_out_mesh_is_turned():
    v, t = box()
    p = part((v, t[:, ::-1]))
    assert p.volume == pytest.approx(6.0)
    assert all(p.face_normals[k] @ (p.center - p.face_origins[k]) > 0 for k in range(6))


# -- the kernels and Q ---------------------------------------------------------------------
def test_face_wrench_kernel_against_numpy():
    rng = np.random.default_rng(3)
    n = rng.normal(size=(50, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    r, e = rng.normal(size=(50, 3)), rng.normal(size=(50, 6))
    lam, st = rng.random(50) + 0.5, rng.normal(size=(50, 2))
    w, jac = kernels.face_wrench(n, r, e, lam, st)
    p = r + st[:, :1] * e[:, :3] + st[:, 1:] * e[:, 3:]
    assert np.allclose(w, np.hstack([n, lam[:, None] * np.cross(p, n)]))
    jac = jac.reshape(50, 6, 2)
    assert np.allclose(jac[:, 3:, 0], lam[:, None] * np.cross(e[:, :3], n))
    assert np.allclose(jac[:, :3], 0.0)


def test_facet_plane_kernel_against_numpy():
    rng = np.random.default_rng(4)
    w = rng.normal(size=(40, 6, 6))
    normal, offset, distance = kernels.facet_plane(w.reshape(40, 36))
    d = w[:, 1:] - w[:, :1]
    assert np.allclose(np.einsum("bi,bki->bk", normal, d), 0.0, atol=1e-9)
    assert np.allclose(offset, np.linalg.det(np.swapaxes(w, 1, 2)))
    assert np.allclose(np.abs(distance), np.abs(offset) / np.linalg.norm(normal, axis=1))


def _random_simplices(count, rng, inside=True):
    out = []
    while len(out) < count:
        w = rng.normal(size=(7, 6))
        if inside:
            w = w - w.mean(axis=0) + 0.1 * rng.normal(size=6)
        out.append(w)
    return np.array(out)


def test_simplex_quality_equals_qhull():
    rng = np.random.default_rng(5)
    w = np.concatenate([_random_simplices(200, rng), _random_simplices(100, rng, False)])
    q = simplex_quality(w)
    hull = np.array([hull_quality(x) for x in w])
    assert np.max(np.abs(q - hull)) < 1e-9
    assert (q > 0).sum() > 50 and (q == 0).sum() > 50  # both cases met


def test_facet_gradients_by_finite_differences():
    rng = np.random.default_rng(6)
    w = _random_simplices(1, rng)[0]
    d, grad = facet_gradients(w)
    h = 1e-6
    for i in range(7):
        for c in range(6):
            step = np.zeros_like(w)
            step[i, c] = h
            up, _ = facet_gradients(w + step)
            down, _ = facet_gradients(w - step)
            assert np.allclose((up - down) / (2 * h), grad[:, i, c], atol=1e-6)


# -- bounds: never below a sampled placement -----------------------------------------------
def _sample_in(tree, cell, rng, count):
    corners = tree.corners[cell]
    r = rng.random((count, 2))
    flip = r.sum(axis=1) > 1
    r[flip] = 1 - r[flip]
    return corners[0] + r[:, :1] * (corners[1] - corners[0]) + r[:, 1:] * (corners[2] - corners[0])


def _node_samples(tree, node, rng, count=300):
    w = []
    for c in node:
        st = _sample_in(tree, c, rng, count)
        w.append(tree.a[tree.face[c]] + st @ tree.b[tree.face[c]].T)
    return simplex_quality(np.stack(w, axis=1))


def _descend(tree, cell, rng, depth):
    while tree.children[cell] is not None or tree.corners[cell] is None or depth > 0:
        if tree.corners[cell] is not None:
            if depth == 0:
                break
            depth -= 1
        cell = tree.split(cell)[int(rng.integers(2))]
    return cell


@pytest.mark.parametrize("mesh", [box, l_bracket])
def test_hull_bound_is_above_every_sampled_placement(mesh):
    p = part(mesh())
    search = SolidSearch(p, p.torque_scale(), 0.05)
    tree = search.tree
    rng = np.random.default_rng(7)
    search.sample(2000, climbs=1)
    faces = search.best[0]  # a face set with closure: nodes on it, of every size
    checked = 0
    for trial in range(60):
        top = [tree.face_roots[f] for f in faces] if trial % 3 else [tree.root] * 7
        node = tuple(sorted(_descend(tree, c, rng, int(rng.integers(0, 5))) for c in top))
        bound = search.bound(node, np.inf)
        q = _node_samples(tree, node, rng)
        assert q.max() <= max(bound, 0.0) + 1e-12  # (a negative bound: no closure)
        checked += int(q.max() > 0)
    assert checked > 5


def test_level_test_proves_only_what_holds():
    p = part(box())
    best = face_optimal(p, ["F1", "F2", "F3", "F4", "F4", "F5", "F6"], time_limit=2)
    a, b = p.wrench_maps(best.torque_scale)
    rng = np.random.default_rng(8)
    proofs = 0
    for size in (1e-4, 1e-3, 1e-2):
        for level_factor in (0.98, 1.0 + 1e-3, 1.05):
            centres, corners, cells = [], [], []
            for c in best.contacts:
                st = np.asarray(c.position) + size * rng.normal(size=2)
                tri = st + size * np.array([[0.0, 0.0], [1.0, 0.2], [0.3, 1.0]]) - size / 2
                w = a[c.face] + tri @ b[c.face].T
                corners.append(w)
                centres.append(w.mean(axis=0))
                cells.append((c.face, tri))
            level = level_factor * best.quality
            proven = level_test(np.array([centres]), [corners], level)[0]
            if proven:
                proofs += 1
                r = rng.random((2000, 7, 2))
                flip = r.sum(axis=2) > 1
                r[flip] = 1 - r[flip]
                w = []
                for k, (f, tri) in enumerate(cells):
                    st = tri[0] + r[:, k, :1] * (tri[1] - tri[0]) + r[:, k, 1:] * (tri[2] - tri[0])
                    w.append(a[f] + st @ b[f].T)
                assert simplex_quality(np.stack(w, axis=1)).max() < level
    assert proofs >= 2  # it proves what it should: small cells, a level above the optimum


# -- the search ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def box_fixture():
    p = part(box())
    return p, optimal_grasp(p, time_limit=3)


def test_box_fixture_against_qhull_and_ipopt(box_fixture):
    p, r = box_fixture
    assert r.form_closure and len(r.contacts) == 7
    assert abs(recomputed_quality(r) - r.quality) < 1e-9
    q_ipopt, _ = ipopt_solid(p, r.faces, r.torque_scale)
    assert q_ipopt <= r.quality + 1e-9
    assert r.quality <= r.upper_bound_global
    for c in r.contacts:  # every contact on its face
        assert abs((np.asarray(c.point) - p.face_origins[c.face]) @ p.face_normals[c.face]) < 1e-12


def test_the_certificate_holds_on_every_face_set_ipopt_tries(box_fixture):
    p, r = box_fixture
    rng = np.random.default_rng(9)
    for _ in range(4):
        faces = sorted([0, 1, 2, 3, 4, 5] + [int(rng.integers(6))])
        q, _ = ipopt_solid(p, faces, r.torque_scale, starts=8, seed=int(rng.integers(99)))
        assert q <= r.upper_bound_global + 1e-12


def test_l_bracket_beats_sampling():
    p = part(l_bracket())
    r = optimal_grasp(p, time_limit=3)
    assert r.stats["samples"] >= 4096
    search = SolidSearch(p, r.torque_scale, 0.0, seed=3)
    search.sample(10_000)  # the sampling planner's best of 10^4 (no climbs counted)
    assert r.quality >= search.best_q - 1e-12
    assert abs(recomputed_quality(r) - r.quality) < 1e-9


def test_quality_is_invariant_under_motion_and_scale():
    v, t = l_bracket()
    faces = ["F1", "F2", "F3", "F3", "F5", "F6", "F8"]
    base_part = part((v, t))
    moved_part = part((rotated(v, scale=7.5, shift=(3, -1, 20)), t))
    base = face_optimal(base_part, faces, time_limit=2)
    moved = face_optimal(moved_part, faces, time_limit=2)
    assert base.quality > 0
    # the same contacts, moved with the part: the same Q (the default torque scale)
    points = rotated(np.array([c.point for c in base.contacts]), scale=7.5, shift=(3, -1, 20))
    lam = moved_part.torque_scale()
    n = moved_part.face_normals[[c.face for c in base.contacts]]
    w = np.hstack([n, lam * np.cross(points - moved_part.center, n)])
    assert hull_quality(w) == pytest.approx(base.quality, rel=1e-9)
    # and each search's answer within the other's certified interval
    assert moved.quality <= base.upper_bound_global * (1 + 1e-9)
    assert base.quality <= moved.upper_bound_global * (1 + 1e-9)


def test_fixed_contacts_and_keep_out_boxes():
    p = part(box())
    point = (-1.5, 0.2, 0.1)
    r = optimal_grasp(p, time_limit=2, fixed=[point], keep_out=[(-2, -2, 0.2, 0, 2, 1)])
    fixed = [c for c in r.contacts if c.fixed]
    assert len(fixed) == 1 and np.allclose(fixed[0].point, point)
    for c in r.contacts:
        x, y, z = c.point
        assert not (x < 0 and z > 0.2 + 1e-12)


def test_keep_out_meshes_cut_what_lies_inside_them():
    """A mesh zone (a clamp's body) takes from each face what lies strictly inside it: an
    axis-aligned block takes what the same box takes; a non-convex L-shaped block its L; a
    block resting on a face from outside its footprint; an open mesh is refused."""
    from formclosure.base.errors import InvalidConstraint
    from formclosure.geometry.polyhedron import mesh_zone
    from solid_parts import extrude

    p = part(box())  # 3 x 2 x 1 about the origin; the top face is z = 0.5
    top = int(np.argmax(p.face_normals[:, 2] < -0.5))  # (inward normal -z)
    bounds = (-2.0, -2.0, 0.2, 0.0, 2.0, 1.0)
    block = mesh_zone(box((2.0, 4.0, 0.8), (-1.0, 0.0, 0.6)))
    for k in range(len(p.labels)):
        a, b = p.face_polygon(k, 0.0, [bounds]), p.face_polygon(k, 0.0, [block])
        assert a.symmetric_difference(b).area < 1e-9, p.labels[k]
    assert p.face_polygon(top, 0.0, [block]).area == pytest.approx(3.0 * 2.0 / 2.0)
    bv, bt = box((2.0, 4.0, 0.8), (-1.0, 0.0, 0.6))
    soup = (bv[bt].reshape(-1, 3), np.arange(3 * len(bt)).reshape(-1, 3))  # as STL stores it
    assert p.face_polygon(top, 0.0, [soup]).area == pytest.approx(3.0)
    ell = shapely.Polygon([(0, -2), (2, -2), (2, 2), (1, 2), (1, 0), (0, 0)])
    v, t = extrude(ell, 1.0)
    lifted = (v + (0.0, 0.0, 0.25), t)  # from z = 0.25 to 1.25: through the top face
    region = p.face_polygon(top, 0.0, [lifted])
    inside_face = ell.intersection(shapely.box(-1.5, -1.0, 1.5, 1.0))
    assert region.area == pytest.approx(6.0 - inside_face.area, abs=1e-9)
    resting = (v + (-1.0, 0.0, 0.5), t)  # its bottom on the top face, from outside
    assert p.face_polygon(top, 0.0, [resting]).area == pytest.approx(
        6.0 - ell.intersection(shapely.box(-0.5, -1.0, 2.5, 1.0)).area, abs=1e-9
    )
    r = optimal_grasp(p, time_limit=2, keep_out=[lifted])
    assert r.form_closure
    for c in r.contacts:
        x, y, z = c.point
        assert not (0.25 < z < 1.25 and ell.contains(shapely.Point(x, y)))
    assert r.quality <= optimal_grasp(p, time_limit=2).upper_bound_global * (1 + 1e-9)
    open_mesh = (v, t[:-1])
    with pytest.raises(InvalidConstraint, match="keep-out mesh: the mesh is not closed"):
        optimal_grasp(p, time_limit=1, keep_out=[open_mesh])


def test_keep_out_mesh_on_the_command_line(tmp_path):
    import json
    import subprocess
    import sys

    import trimesh

    from solid_parts import extrude

    trimesh.Trimesh(*box(), process=False).export(tmp_path / "box.stl")
    ell = shapely.Polygon([(0, -2), (2, -2), (2, 2), (1, 2), (1, 0), (0, 0)])
    v, t = extrude(ell, 1.0)
    trimesh.Trimesh(v + (0, 0, 0.25), t, process=False).export(tmp_path / "clamp.stl")
    exe = [sys.executable, "-m", "formclosure", "solve", str(tmp_path / "box.stl")]
    done = subprocess.run(
        [*exe, "--keep-out-mesh", str(tmp_path / "clamp.stl"), "--time-limit", "1", "--json"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    for c in json.loads(done.stdout)["contacts"]:
        x, y, z = c["point"]
        assert not (0.25 < z < 1.25 and ell.contains(shapely.Point(x, y)))
    done = subprocess.run(
        [*exe, "--keep-out-mesh", str(tmp_path / "nope.stl")], capture_output=True, text=True
    )
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "nope.stl" in done.stderr


def test_a_tessellated_cylinder_says_it_can_turn():
    n = 256
    angle = np.linspace(0, 2 * np.pi, n, endpoint=False)
    outline = shapely.Polygon(np.column_stack([np.cos(angle), np.sin(angle)]))
    from solid_parts import extrude

    r = optimal_grasp(part(extrude(outline, 2.0)), time_limit=2)
    assert r.upper_bound_global < 0.02
    assert any("nearly a solid of revolution" in n for n in r.notes)


@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_a_mesh_that_crosses_itself(backend):
    from formclosure.geometry.intersect import first_crossing

    v, t = box()
    assert first_crossing(v, t, backend) is None
    dented = v.copy()
    dented[7] = (0.0, 0.0, 0.0)  # a dent to the centre: still a solid
    assert first_crossing(dented, t, backend) is None
    through = v.copy()
    through[7] = (-2.0, 0.2, 0.1)  # a corner pushed out through the opposite face
    i, j = first_crossing(through, t, backend)
    assert 7 in t[i] or 7 in t[j]
    with pytest.raises(InvalidPolyhedron, match="intersects itself: triangles at"):
        Polyhedron(through, t)


def test_the_compiled_crossing_test_is_its_reference():
    from formclosure.geometry.intersect import first_crossing

    rng = np.random.default_rng(11)
    for _ in range(20):
        v, t = l_bracket()
        k = int(rng.integers(len(v)))
        v = v.copy()
        v[k] += rng.normal(scale=1.5, size=3)
        a, b = first_crossing(v, t, "compiled"), first_crossing(v, t, "numpy")
        assert (a is None) == (b is None)
