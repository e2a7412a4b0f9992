"""Fixture constraints: keep-out zones, allowed edges, fixed contacts.

The constrained optimum is checked against the unconstrained solver run on an edge table
clipped here by hand (interval arithmetic on each edge, written independently of
``fixture.pieces``), against sampled placements on the allowed pieces, and against IPOPT on
the winning set's clipped bounds."""

from __future__ import annotations

import json
import warnings

import ezdxf
import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import formclosure as fc
from conftest import run
from formclosure.crosscheck import ipopt_contacts
from formclosure.geometry.samples import random_polygon
from formclosure.readers import read_part

PAPER = [(0, 0), (0, 1), (1.2, 1.3), (1.7, 2.6), (2.2, 1.8), (1.7, 0.5), (3.6, -0.8), (0.8, -0.8)]
MARGIN = 0.05


def quiet_polygon(v) -> fc.Polygon:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fc.GeometryWarning)
        return fc.Polygon(v)


def solve(part, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fc.GeometryWarning)
        return fc.optimal_grasp(part, margin=kw.pop("margin", MARGIN), **kw)


def clipped_by_hand(part: fc.Polygon, margin: float, boxes, lam: float):
    """Rows (angle, tau_lo, tau_hi, edge label, s0, s1): each usable edge minus the open
    interior of every box, by Liang-Barsky intervals on the edge's arc length."""
    rows = []
    for e, p0, p1 in part.usable_edges(margin):
        d = (p1 - p0) / np.linalg.norm(p1 - p0)
        k = part.labels.index(e.label)
        s_start = float((p0 - part.vertices[k]) @ d)
        keep = [(0.0, float(np.linalg.norm(p1 - p0)))]
        for x0, y0, x1, y1 in boxes:
            lo, hi = -np.inf, np.inf  # the open interval of t where p0 + t d is inside
            for c, dc, a, b in ((p0[0], d[0], x0, x1), (p0[1], d[1], y0, y1)):
                if abs(dc) < 1e-15:
                    if not a < c < b:
                        lo, hi = 1.0, 0.0
                    continue
                t1, t2 = sorted(((a - c) / dc, (b - c) / dc))
                lo, hi = max(lo, t1), min(hi, t2)
            if lo >= hi:
                continue
            keep = [
                piece
                for a, b in keep
                for piece in ((a, min(b, lo)), (max(a, hi), b))
                if piece[1] - piece[0] > 1e-12
            ]
        for a, b in keep:
            ends = [p0 + t * d for t in (a, b)]
            t = [lam * part.torque(p, e.normal) for p in ends]
            angle = float(np.mod(np.arctan2(e.normal[1], e.normal[0]), 2 * np.pi))
            rows.append((angle, min(t), max(t), e.label, s_start + a, s_start + b))
    return rows


def table_of(rows) -> fc.EdgeTable:
    return fc.EdgeTable(
        [r[0] for r in rows],
        [r[1] for r in rows],
        [r[2] for r in rows],
        [f"r{k}" for k in range(len(rows))],
    )


def parts_and_zones():
    """Seeded random parts with boxes that cut some of their edges."""
    rng = np.random.default_rng(25)
    out = [(quiet_polygon(PAPER), [(-0.1, 0.2, 0.1, 0.6), (3.0, -1.0, 4.0, 0.0)])]
    for n in (6, 9, 12, 16):
        v = random_polygon(rng, n, convex=False, scale=1.0)
        lo, hi = v.min(axis=0), v.max(axis=0)
        boxes = []
        for _ in range(3):
            c = rng.uniform(lo, hi)
            w = rng.uniform(0.05, 0.4, 2) * (hi - lo)
            boxes.append((c[0] - w[0], c[1] - w[1], c[0] + w[0], c[1] + w[1]))
        out.append((quiet_polygon(v), boxes))
    return out


@pytest.mark.parametrize("k", range(5))
def test_the_constrained_optimum_is_the_solver_on_the_table_clipped_by_hand(k):
    part, boxes = parts_and_zones()[k]
    got = solve(part, keep_out=boxes)
    lam = part.torque_scale("radius")
    rows = clipped_by_hand(part, MARGIN, boxes, lam)
    want = fc.optimal_grasp(table_of(rows), torque_scale=1.0)
    assert got.status == want.status == "optimal"
    assert got.quality == pytest.approx(want.quality, abs=1e-12)
    assert got.upper_bound_global <= got.quality + 1e-9
    # the same pieces, row for row
    assert len(got.table) == len(rows)
    np.testing.assert_allclose(got.table.tau_min, [r[1] for r in rows], atol=1e-12)
    np.testing.assert_allclose(got.table.tau_max, [r[2] for r in rows], atol=1e-12)
    zones = shapely.union_all([shapely.box(*b) for b in boxes])
    for c in got.contacts:  # on the outline, on the edge it names, never strictly in a zone
        assert not shapely.contains_xy(zones, *c.point)
        e = part.edges[part.labels.index(c.label)]
        d, q = e.end - e.start, np.asarray(c.point) - e.start
        assert abs(d[0] * q[1] - d[1] * q[0]) < 1e-9
    # IPOPT on the winning set's clipped ranges, started from its own grid
    t, sel = got.table, list(got.table_edges)
    q, _, _ = ipopt_contacts(t.angles[sel], t.tau_min[sel], t.tau_max[sel])
    assert q == pytest.approx(got.quality, abs=1e-7)
    # both searches agree
    paper = solve(part, keep_out=boxes, search="paper")
    assert paper.quality == pytest.approx(got.quality, abs=1e-9)


@pytest.mark.parametrize("k", range(3))
def test_sampled_placements_on_the_allowed_pieces_never_beat_the_optimum(k):
    part, boxes = parts_and_zones()[k]
    got = solve(part, keep_out=boxes)
    rows = clipped_by_hand(part, MARGIN, boxes, part.torque_scale("radius"))
    rng = np.random.default_rng(k)
    a = np.array([r[0] for r in rows])
    lo, hi = np.array([r[1] for r in rows]), np.array([r[2] for r in rows])
    best = 0.0
    for _ in range(40):
        pick = rng.integers(0, len(rows), (5000, 4))
        tau = lo[pick] + rng.uniform(0, 1, pick.shape) * (hi[pick] - lo[pick])
        best = max(best, float(np.max(fc.quality(a[pick], tau))))
    assert best <= got.quality + 1e-12
    assert best >= 0.5 * got.quality  # the sampling reaches the neighbourhood


def test_a_zone_that_covers_nothing_changes_nothing():
    part = quiet_polygon(PAPER)
    free = solve(part)
    for zone in ((10, 10, 11, 11), shapely.Point(-5, -5).buffer(1.0)):
        boxed = solve(part, keep_out=[zone])
        assert boxed.quality == free.quality and boxed.edges == free.edges
        assert boxed.stats == free.stats
        assert [c.point for c in boxed.contacts] == [c.point for c in free.contacts]


def test_allowed_edges_are_the_solver_on_those_rows():
    part = quiet_polygon(PAPER)
    allowed = ["E1", "E3", "E5", "E6", "E8"]
    got = solve(part, allowed_edges=allowed)
    table = part.edge_table(MARGIN)
    rows = [table.labels.index(a) for a in allowed]
    want = fc.optimal_grasp(
        fc.EdgeTable(table.angles[rows], table.tau_min[rows], table.tau_max[rows], allowed)
    )
    assert got.quality == pytest.approx(want.quality, abs=1e-12)
    assert {c.label for c in got.contacts} <= set(allowed)
    # numbers (0-based, as the result's edges) name the same edges
    again = solve(part, allowed_edges=[0, 2, 4, 5, 7])
    assert again.quality == got.quality


@pytest.mark.parametrize("seed", range(4))
def test_three_fixed_contacts_at_an_optimum_give_back_its_fourth(seed):
    v = random_polygon(np.random.default_rng(seed), 10 + 3 * seed, convex=False, scale=1.0)
    part = quiet_polygon(v)
    free = solve(part, margin=0.01)
    points = [c.point for c in free.contacts]
    for drop in range(4):
        fixed = points[:drop] + points[drop + 1 :]
        got = solve(part, margin=0.01, fixed=fixed)
        assert got.status == "optimal"
        assert got.quality == pytest.approx(free.quality, abs=1e-12)
        (placed,) = [c for c in got.contacts if not c.fixed]
        assert placed.label == free.contacts[drop].label
        np.testing.assert_allclose(placed.point, points[drop], atol=1e-7)
        np.testing.assert_allclose(
            sorted(c.point for c in got.contacts if c.fixed), sorted(fixed), atol=1e-12
        )  # (their feet on the outline: within rounding of the points given)
    # all four fixed: evaluated; one fixed: the search places three
    four = solve(part, margin=0.01, fixed=points)
    assert four.quality == pytest.approx(free.quality, abs=1e-12) and four.stats["solved"] == 1
    one = solve(part, margin=0.01, fixed=points[:1], search="paper")
    assert one.quality == pytest.approx(free.quality, abs=1e-12)


def test_fixed_contacts_away_from_the_optimum_are_kept_and_the_rest_is_best():
    part = quiet_polygon(PAPER)
    fixed = [(0.0, 0.5), (1.7, -0.8)]
    got = solve(part, fixed=fixed)
    np.testing.assert_allclose(sorted(c.point for c in got.contacts if c.fixed), sorted(fixed))
    # the best over every placement of the two others, by brute force on a grid
    table = part.edge_table(MARGIN)
    lam = part.torque_scale("radius")
    f_tau = [
        lam * part.torque(np.array(p), e.normal)
        for p, e in zip(fixed, (part.edges[0], part.edges[6]), strict=True)
    ]
    f_angle = [table.angles[0], table.angles[6]]
    grid = np.linspace(0, 1, 41)
    best = 0.0
    for i in range(len(table)):
        for j in range(i, len(table)):
            ti = table.tau_min[i] + grid * (table.tau_max[i] - table.tau_min[i])
            tj = table.tau_min[j] + grid * (table.tau_max[j] - table.tau_min[j])
            a, b = np.meshgrid(ti, tj)
            tau = np.column_stack(
                [np.full(a.size, f_tau[0]), np.full(a.size, f_tau[1]), a.ravel(), b.ravel()]
            )
            ang = np.broadcast_to(
                [f_angle[0], f_angle[1], table.angles[i], table.angles[j]], tau.shape
            )
            best = max(best, float(np.max(fc.quality(ang, tau))))
    assert best <= got.quality + 1e-12
    assert best >= got.quality - 0.02


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.lists(
        st.tuples(st.floats(-0.5, 3.8), st.floats(-1.0, 2.8), st.floats(0.05, 1.5), st.booleans()),
        min_size=1,
        max_size=3,
    )
)
def test_no_contact_ever_lies_strictly_inside_a_zone(zones):
    part = quiet_polygon(PAPER)
    shapes = [
        shapely.Point(x, y).buffer(r / 2) if disc else shapely.box(x, y, x + r, y + r / 2)
        for x, y, r, disc in zones
    ]
    got = solve(part, keep_out=shapes)
    region = shapely.union_all(shapes)
    for c in got.contacts:
        assert not shapely.contains_xy(region, *c.point), (c, region.wkt)
    if got.form_closure:
        assert got.upper_bound_global >= got.quality
        assert got.quality <= solve(part).quality + 1e-12  # constraints never help


def test_an_impossible_problem_is_an_answer():
    part = quiet_polygon(PAPER)
    everything = solve(part, keep_out=[(-5, -5, 5, 5)])
    assert not everything.form_closure and "no usable piece" in everything.status
    assert "the keep-out zones" in everything.status
    few = solve(part, allowed_edges=["E1", "E2", "E3"])
    assert not few.form_closure and "allowed edges E1, E2, E3" in few.status
    # two fixed contacts on one side: nothing can complete them, and the status says so
    stuck = solve(part, fixed=[(0.0, 0.5), (0.0, 0.7)], allowed_edges=["E1", "E8"])
    assert not stuck.form_closure and "2 fixed contacts" in stuck.status


@pytest.mark.parametrize(
    ("kw", "words"),
    [
        ({"fixed": [(0.5, 0.5)]}, ["0.5 off the outline", "nearest edge is E1", "(0, 0.5)"]),
        ({"fixed": [(0, 1)]}, ["corner of edges E1 and E2"]),
        ({"fixed": [(0, 0.5)], "keep_out": [(-1, 0, 1, 1)]}, ["inside a keep-out zone"]),
        ({"fixed": [(0, 0.5), (0, 0.5)]}, ["given twice"]),
        ({"fixed": [(0, 0.1 * k) for k in range(1, 6)]}, ["5 fixed contacts"]),
        ({"allowed_edges": ["E9"]}, ["allowed edge 'E9'"]),
        ({"keep_out": [(1, 1, 0, 0)]}, ["xmin < xmax"]),
        ({"keep_out": [shapely.LineString([(0, 0), (1, 1)])]}, ["no area", "buffer"]),
    ],
)
def test_bad_constraints_are_typed_errors_that_say_what_and_where(kw, words):
    with pytest.raises(fc.InvalidConstraint) as info:
        solve(quiet_polygon(PAPER), **kw)
    for w in words:
        assert w in str(info.value), str(info.value)


def test_constraints_need_an_outline():
    table = quiet_polygon(PAPER).edge_table(MARGIN, 1.0)
    with pytest.raises(fc.InvalidConstraint, match="need the part's outline"):
        fc.optimal_grasp(table, keep_out=[(0, 0, 1, 1)])


def test_fixed_contacts_get_no_box_in_the_robust_grasp():
    part = quiet_polygon(PAPER)
    fixed = [c.point for c in solve(part).contacts][:2]
    for boxes in ("clipped", "inside"):
        robust = solve(part, tolerance=0.05, boxes=boxes, fixed=fixed, keep_out=[(3, -1, 4, 0)])
        assert robust.status == "optimal", robust.status
        kept = sorted(c.point for c in robust.contacts if c.fixed)
        np.testing.assert_allclose(kept, sorted(fixed), atol=1e-12)
        worst = fc.worst_case_quality(part, robust, 0.05)
        assert worst.quality == pytest.approx(robust.worst_case_quality, abs=1e-9)
        assert np.all(
            np.isclose(worst.box[:, 0], worst.box[:, 1]) == [c.fixed for c in robust.contacts]
        )


def dxf_with_zones(path, vertices, zones, circle=False):
    doc = ezdxf.new()
    msp = doc.modelspace()
    msp.add_lwpolyline(vertices, close=True)
    doc.layers.add("KEEPOUT")
    for x0, y0, x1, y1 in zones:
        msp.add_lwpolyline(
            [(x0, y0), (x1, y0), (x1, y1), (x0, y1)], close=True, dxfattribs={"layer": "KEEPOUT"}
        )
    if circle:  # larger than the part: a zone, never taken for the part
        msp.add_circle((1.5, 0.9), 20, dxfattribs={"layer": "KEEPOUT"})
    doc.saveas(path)


def test_keep_out_layer_and_the_same_zones_as_boxes_agree(tmp_path):
    zones = [(-0.1, 0.2, 0.1, 0.6), (3.0, -1.0, 4.0, 0.0)]
    path = tmp_path / "part.dxf"
    dxf_with_zones(path, PAPER, zones)
    common = ["solve", path, "--margin", "0.05", "--json"]
    boxes = [a for z in zones for a in ("--keep-out", ",".join(map(str, z)))]
    by_box = run(*common, *boxes)
    by_layer = run(*common, "--keep-out-layer", "KEEPOUT")
    assert by_box.returncode == 0 and by_layer.returncode == 0, by_layer.stderr
    a, b = json.loads(by_box.stdout), json.loads(by_layer.stdout)
    assert a["quality"] == pytest.approx(b["quality"], abs=1e-12)
    assert a["edges"] == b["edges"]
    assert "2 keep-out zones from layer 'KEEPOUT'" in by_layer.stderr
    for doc in (a, b):
        zone = shapely.from_wkt(doc["constraints"]["keep_out"])
        assert zone.area == pytest.approx(0.08 + 1.0)
    assert a["quality"] < json.loads(run(*common).stdout)["quality"]  # the zones cut the optimum


def test_keep_out_layer_circle_covers_and_the_layer_is_never_the_part(tmp_path):
    path = tmp_path / "part.dxf"
    dxf_with_zones(path, PAPER, [], circle=True)
    done = run("solve", path, "--json", "--keep-out-layer", "KEEPOUT")
    doc = json.loads(done.stdout)
    assert done.returncode == 2 and not doc["form_closure"]  # the circle covers the part
    assert "no usable piece" in doc["status"]
    # without the option the circle would be the part (the largest loop); with it, never
    assert len(read_part(path)[0].edges) > 100
    assert len(read_part(path, keep_out_layer="KEEPOUT")[0].edges) == len(PAPER)


def test_keep_out_id_in_an_svg(tmp_path):
    path = tmp_path / "part.svg"
    d = " ".join(f"{'M' if k == 0 else 'L'} {x * 10} {-y * 10}" for k, (x, y) in enumerate(PAPER))
    path.write_text(
        '<svg xmlns="http://www.w3.org/2000/svg" width="100" height="100">'
        f'<path id="part" d="{d} Z"/>'
        '<rect id="clamp" x="30" y="0" width="10" height="10" fill="red" fill-opacity="0.3"/>'
        "</svg>"
    )
    by_id = json.loads(run("solve", path, "--json", "--quiet", "--keep-out-id", "clamp").stdout)
    boxed = json.loads(run("solve", path, "--json", "--quiet", "--keep-out=30,-10,40,0").stdout)
    assert by_id["quality"] == pytest.approx(boxed["quality"], abs=1e-12)
    assert by_id["constraints"]["keep_out"] is not None


def test_the_command_line_echoes_the_constraints_and_marks_fixed_contacts(tmp_path):
    part = quiet_polygon(PAPER)
    p = solve(part).contacts[0].point
    path = tmp_path / "paper.json"
    path.write_text(json.dumps({"vertices": PAPER}))
    done = run(
        "solve",
        path,
        "--margin",
        "0.05",
        "--json",
        "--quiet",
        "--fix",
        f"{p[0]},{p[1]}",
        "--keep-out=-1,-1,0.5,-0.5",
        "--allowed-edges",
        "E1,E4,E6,E7,E8",
    )
    doc = json.loads(done.stdout)
    assert done.returncode == 0, done.stderr
    k = doc["constraints"]
    assert k["allowed_edges"] == ["E1", "E4", "E6", "E7", "E8"] and k["fixed"] == [list(p)]
    assert shapely.from_wkt(k["keep_out"]).equals(shapely.box(-1, -1, 0.5, -0.5))
    assert [c["fixed"] for c in doc["contacts"]].count(True) == 1
    table = run("solve", path, "--margin", "0.05", "--quiet", "--fix", f"{p[0]},{p[1]}")
    assert "* fixed contact" in table.stdout
    bad = run("solve", path, "--fix", "9,9")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    assert "off the outline" in bad.stderr
