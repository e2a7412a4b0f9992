"""Modular fixtures (three pins on a lattice of holes and a clamp): every fixture found, against
an independent brute force over finely sampled lattice angles; every clamp against the
certified fixed-contact search; the geometry of every pin checked by GEOS."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import shapely

import formclosure as fc
from formclosure.modular.clamp import NIL

ROOT = Path(__file__).resolve().parent.parent
PAPER = json.loads((ROOT / "examples" / "paper_object.json").read_text())["vertices"]
# a rectangle with a notch: parallel and opposite edges, a concave corner
NOTCHED = [(0, 0), (4, 0), (4, 1.2), (2.6, 1.2), (2.6, 2.0), (0, 2.0)]


def _keys(fixtures, size: float) -> set:
    """Each fixture as its three locators' edges and touching points, rounded."""
    out = set()
    for locators in fixtures:
        rows = sorted((e, round(x / size, 6), round(y / size, 6)) for e, (x, y) in locators)
        out.add(tuple(rows))
    return out


def brute_force(part: fc.Polygon, pitch: float, r: float, margin: float, samples: int = 720):
    """Every valid pose of three pins, found without the enumeration's algebra: for two pins on
    two edges' grown lines at holes 0 and b, the translation at each sampled lattice angle
    solves two equations; the third pin's signed distance to its grown line changes sign
    between samples where a pose is, and bisection finds it.  Validity is checked on the
    pose found: touching points within the usable edges, pins 2r apart, discs clear of the
    part (shapely)."""
    k, s0, s1, p0, p1 = part.usable_spans(margin)
    m = -part.frame.inward[k]
    g = np.einsum("ij,ij->i", m, p0) + r
    d = (p1 - p0) / np.linalg.norm(p1 - p0, axis=1)[:, None]
    length = np.linalg.norm(p1 - p0, axis=1)
    size = float(np.ptp(part.vertices, axis=0).max())
    reach = float(np.max(np.linalg.norm(part.vertices[:, None] - part.vertices[None], axis=-1)))
    reach += 2 * r
    n = int(reach / pitch) + 1
    grid = np.array(
        [(i, j) for i in range(-n, n + 1) for j in range(-n, n + 1) if (i, j) != (0, 0)]
    )
    grid = grid[pitch * np.hypot(*grid.T) <= reach]
    phi = np.linspace(0.0, 2 * np.pi, samples + 1)
    poly = shapely.Polygon(part.vertices)
    found = []

    def turned(v, ang):  # d R(ang) v: ``ang`` broadcast against ``v[..., 0]``
        cos, sin = np.cos(ang), np.sin(ang)
        return pitch * np.stack(
            [cos * v[..., 0] - sin * v[..., 1], sin * v[..., 0] + cos * v[..., 1]], axis=-1
        )

    def translation(e1, e2, b, ang):  # m1 . T = g1, m2 . (T + d R b) = g2: (S, 2)
        a = np.array([m[e1], m[e2]])
        rb = turned(b, ang)
        rhs = np.stack([np.full_like(ang, g[e1]), g[e2] - rb @ m[e2]], axis=-1)
        return np.linalg.solve(a, rhs.T).T

    ends = np.stack([p0, p1], axis=1) + r * m[:, None, :]
    far = np.linalg.norm(ends[:, None, :, None] - ends[None, :, None, :], axis=-1).max(axis=(2, 3))
    tol = 1e-9 * size
    for e1 in range(len(k)):
        for e2 in range(len(k)):
            if abs(m[e1, 0] * m[e2, 1] - m[e1, 1] * m[e2, 0]) < 1e-9:
                continue  # (parallel: another pair of the same fixture is not)
            for b in grid[pitch * np.hypot(*grid.T) <= far[e1, e2] + tol]:
                # the third pin's holes c and edges e3 it can reach from the first two
                near = pitch * np.hypot(*grid.T)[:, None] <= far[e1][None, :] + tol
                near &= pitch * np.hypot(*(grid - b).T)[:, None] <= far[e2][None, :] + tol
                near &= (grid != b).any(axis=1)[:, None]
                ci, e3 = np.nonzero(near)
                t = translation(e1, e2, b, phi)  # (S, 2)
                third = t[:, None, :] + turned(grid[ci][None], phi[:, None])  # (S, P, 2)
                res = np.einsum("spj,pj->sp", third, m[e3]) - g[e3]
                h, pair = np.nonzero(np.sign(res[:-1]) * np.sign(res[1:]) <= 0)
                if not len(h):
                    continue
                lo, hi = phi[h], phi[h + 1]
                c, e3 = grid[ci[pair]], e3[pair]

                def f(ang, e1=e1, e2=e2, b=b, c=c, e3=e3):  # pin 3's distance to its line
                    third = translation(e1, e2, b, ang) + turned(c, ang)
                    return np.einsum("sj,sj->s", third, m[e3]) - g[e3]

                flo = f(lo)
                for _ in range(50):  # bisection, every hit at once
                    mid = 0.5 * (lo + hi)
                    fm = f(mid)
                    same = np.sign(fm) == np.sign(flo)
                    lo, flo, hi = (
                        np.where(same, mid, lo),
                        np.where(same, fm, flo),
                        np.where(same, hi, mid),
                    )
                ang = 0.5 * (lo + hi)
                t0 = translation(e1, e2, b, ang)
                centres = np.stack([t0, t0 + turned(b, ang), t0 + turned(c, ang)], axis=1)
                edges = np.column_stack([np.full(len(h), e1), np.full(len(h), e2), e3])
                touch = centres - r * m[edges]
                s = np.einsum("hij,hij->hi", touch - p0[edges], d[edges])
                ok = np.all((s >= -tol) & (s <= length[edges] + tol), axis=1)
                holes = np.stack([np.zeros_like(c), np.broadcast_to(b, c.shape), c], axis=1)
                apart = np.min(
                    [np.hypot(*(holes[:, i] - holes[:, j]).T) for i, j in ((0, 1), (0, 2), (1, 2))],
                    axis=0,
                )
                ok &= apart * pitch >= 2 * r - tol
                clear = shapely.distance(poly, shapely.points(centres.reshape(-1, 2))).reshape(
                    -1, 3
                )
                ok &= clear.min(axis=1) >= r - tol
                for row in np.flatnonzero(ok):
                    found.append(
                        [
                            (part.numbers[k[e]], tuple(p))
                            for e, p in zip(edges[row], touch[row], strict=True)
                        ]
                    )
    return _keys(found, size)


def _api_keys(result, size):
    return _keys([[(p.edge, p.point) for p in f.locators] for f in result.fixtures], size)


@pytest.mark.parametrize(
    "vertices, pitch, r, margin",
    [(PAPER, 1.0, 0.2, 0.05), (NOTCHED, 1.0, 0.15, 0.0)],
    ids=["paper", "notched"],
)
def test_every_fixture_the_brute_force_finds(vertices, pitch, r, margin):
    part = fc.Polygon(vertices)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = fc.modular_fixtures(part, pitch, r, margin=margin, top=None)
    size = float(np.ptp(part.vertices, axis=0).max())
    brute = brute_force(part, pitch, r, margin)
    listed = _api_keys(result, size)
    assert result.count == len(listed) > 10
    assert listed <= brute  # every listed fixture is a valid pose
    # the brute force's others have no closure: no clamp on a dense sampling closes them
    for key in sorted(brute - listed)[:40]:
        points = [(x * size, y * size) for _, x, y in key]
        assert _sampled_best_clamp(part, points, margin) <= NIL  # (Q of rounding: none)
    assert result.stats["distinct"] == len(brute)


def _sampled_best_clamp(part, points, margin, per_edge: int = 200, edges=None) -> float:
    """Q of the three contacts at ``points`` (on ``edges``, 0-based numbers; else the nearest
    usable edge's) with a clamp at the best of ``per_edge`` points on every usable edge
    (fc.quality: no enumeration code involved)."""
    lam = part.torque_scale()
    k, s0, s1, p0, p1 = part.usable_spans(margin)
    frame = part.frame
    fixed = []
    for n, (x, y) in enumerate(points):
        if edges is not None:
            e = [part.numbers[j] for j in k].index(edges[n])
        else:
            e = int(
                np.argmin(
                    [
                        shapely.distance(shapely.LineString([a, b]), shapely.Point(x, y))
                        for a, b in zip(p0, p1, strict=True)
                    ]
                )
            )
        fixed.append((frame.angle[k[e]], lam * part.torque(np.array([x, y]), frame.inward[k[e]])))
    u = np.linspace(0, 1, per_edge)
    best = 0.0
    for e in range(len(k)):
        pts = p0[e] + u[:, None] * (p1[e] - p0[e])
        tau = [lam * part.torque(p, frame.inward[k[e]]) for p in pts]
        angles = np.array([[a for a, _ in fixed] + [frame.angle[k[e]]]] * per_edge)
        torques = np.array([[t for _, t in fixed] + [t4] for t4 in tau])
        best = max(best, float(np.max(fc.quality(angles, torques))))
    return best


def test_the_best_clamps_equal_the_certified_fixed_contact_search():
    part = fc.Polygon(PAPER)
    result = fc.modular_fixtures(part, 0.5, 0.1, margin=0.05, top=10)
    assert result.status == "optimal" and result.count > 1000 and len(result.fixtures) == 10
    qs = [f.quality for f in result.fixtures]
    assert qs == sorted(qs, reverse=True)
    poly = shapely.Polygon(part.vertices)
    for f in result.fixtures:
        grasp = fc.optimal_grasp(part, margin=0.05, fixed=[p.point for p in f.locators])
        assert grasp.status == "optimal"
        assert f.quality == pytest.approx(grasp.quality, rel=1e-9, abs=1e-12)
        sampled = _sampled_best_clamp(part, [p.point for p in f.locators], 0.05)
        assert sampled <= f.quality + 1e-12
        centres = np.array([p.centre for p in f.locators])
        holes = np.array([p.hole for p in f.locators])
        assert np.allclose(f.to_plate(centres), 0.5 * holes, atol=1e-12)  # pins on holes
        assert np.allclose(shapely.distance(poly, shapely.points(centres)), 0.1, atol=1e-12)
        assert holes.min(axis=0).tolist() == [0, 0]


def test_the_best_fixture_does_not_depend_on_where_the_part_is_drawn():
    part = fc.Polygon(PAPER)
    a = fc.modular_fixtures(part, 0.5, 0.1, margin=0.05, top=3)
    for shift in ((10.25, -3.5), (1e6, -2e6)):  # (far away: solved about the part's centre)
        moved = fc.Polygon(np.asarray(PAPER) + shift)
        b = fc.modular_fixtures(moved, 0.5, 0.1, margin=0.05, top=3)
        assert a.count == b.count and a.stats["distinct"] == b.stats["distinct"]
        assert [f.quality for f in a.fixtures] == pytest.approx(
            [f.quality for f in b.fixtures], rel=1e-9
        )
        best = b.fixtures[0]
        centres = np.array([p.centre for p in best.locators])
        holes = np.array([p.hole for p in best.locators])
        assert np.allclose(best.to_plate(centres), 0.5 * holes, atol=1e-8)
        assert np.allclose([p.point for p in best.locators],
                           np.array([p.point for p in a.fixtures[0].locators]) + shift)  # fmt: skip


def test_a_plate_keeps_the_holes_on_it_and_lowers_the_count():
    part = fc.Polygon(NOTCHED)
    free = fc.modular_fixtures(part, 1.0, 0.15, top=5)
    small = fc.modular_fixtures(part, 1.0, 0.15, top=5, plate=(3.0, 2.0))
    assert 0 < small.count < free.count
    assert small.rejected["off the plate"] > 0
    assert small.fixtures[0].quality <= free.fixtures[0].quality + 1e-12
    for f in small.fixtures:
        holes = np.array([p.hole for p in f.locators])
        assert holes.min() >= 0 and holes[:, 0].max() <= 3 and holes[:, 1].max() <= 2


def test_no_fixture_says_why_and_bad_kits_are_refused():
    part = fc.Polygon([(0, 0), (1, 0), (1, 1), (0, 1)])
    none = fc.modular_fixtures(part, 10.0, 0.1)  # every other hole too far: no three pins
    assert none.count == 0 and none.fixtures == [] and none.best is None
    # pins of radius 5 round a unit square: two of three are always on one side or on two
    # sides that meet, and then they overlap
    crowded = fc.modular_fixtures(part, 1.0, 5.0)
    assert crowded.count == 0 and crowded.rejected["pins overlap each other"] > 0
    for kwargs, words in [
        ({"pitch": 0.0, "pin_radius": 0.1}, "pitch must be a positive number"),
        ({"pitch": 1.0, "pin_radius": -1}, "pin_radius must be a positive number"),
        ({"pitch": 1.0, "pin_radius": 0.1, "top": 0}, "top must be"),
        ({"pitch": 1.0, "pin_radius": 0.1, "plate": (1.0,)}, "plate must be"),
    ]:
        with pytest.raises(fc.InvalidKit, match=words):
            fc.modular_fixtures(part, **kwargs)
    with pytest.raises(fc.InvalidKit, match="planar part"):
        fc.modular_fixtures(fc.EdgeTable([0, 2, 4], [0, 0, 0], [1, 1, 1]), 1.0, 0.1)


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "formclosure", *args], capture_output=True, text=True, cwd=ROOT
    )


def test_the_command_line(tmp_path):
    done = _cli(
        "modular",
        "examples/paper_object.json",
        "--pitch",
        "0.5",
        "--pin-radius",
        "0.1",
        "--margin",
        "0.05",
        "--top",
        "3",
        "--json",
        "--plot",
        str(tmp_path / "m.png"),
    )
    assert done.returncode == 0, done.stderr
    doc = json.loads(done.stdout)
    assert doc["status"] == "optimal" and doc["count"] > 1000 and len(doc["fixtures"]) == 3
    best = doc["fixtures"][0]
    assert set(best) == {"quality", "pose", "locators", "clamp"}
    assert set(best["pose"]) == {"angle", "translation"}
    assert [set(p) >= {"hole", "edge", "point"} for p in best["locators"]] == [True] * 3
    assert (tmp_path / "m.png").stat().st_size > 10_000
    text = _cli("modular", "examples/paper_object.json", "--pitch", "0.5", "--pin-radius", "0.1")
    assert text.returncode == 0 and "valid fixtures with closure" in text.stdout
    for bad, words in [
        (["--pitch", "0", "--pin-radius", "0.1"], "expected a positive number"),
        (["--pitch", "1", "--pin-radius", "0.1", "--plate", "3"], "W,H"),
        (["--pin-radius", "0.1"], "--pitch"),
    ]:
        done = _cli("modular", "examples/paper_object.json", *bad)
        assert done.returncode == 2 and words in done.stderr
        assert "Traceback" not in done.stderr and len(done.stderr.strip().splitlines()) <= 3
    solid = _cli("modular", "examples/bracket_3d.stl", "--pitch", "10", "--pin-radius", "3")
    assert solid.returncode == 2 and "planar part" in solid.stderr
    assert len(solid.stderr.strip().splitlines()) == 1


def test_jupyter_and_the_report_show_the_fixtures(tmp_path):
    import xml.etree.ElementTree as ET

    result = fc.modular_fixtures(fc.Polygon(PAPER), 0.5, 0.1, margin=0.05, top=4)
    svg = ET.fromstring(result._repr_svg_())
    pins = [c for c in svg.iter("{http://www.w3.org/2000/svg}circle") if c.get("fill") == "#1f77b4"]
    assert len(pins) == 3  # the best fixture's three pins, on the plate's holes
    assert f"{result.fixtures[0].quality:.7f}" in result._repr_html_()
    assert result._repr_html_().count("<tr>") == 1 + 4  # the table of the best four
    none = fc.modular_fixtures(fc.Polygon(PAPER), 10.0, 0.1)
    assert "no valid fixture" in none._repr_svg_()
    report = tmp_path / "kit.html"
    done = _cli("modular", "examples/paper_object.json", "--pitch", "0.5", "--pin-radius", "0.1",
                "--margin", "0.05", "--top", "4", "--html", str(report))  # fmt: skip
    assert done.returncode == 0, done.stderr
    text = report.read_text()
    assert f"{result.count} valid fixtures with closure" in text
    assert text.count("<svg") == 4 and "ruled out: a pin overlaps the part" in text


def test_a_batch_of_parts_with_one_kit(tmp_path):
    from formclosure.app.batch import solve_many

    out = tmp_path / "kit.csv"
    parts = [str(ROOT / "examples" / n) for n in ("bracket.dxf", "bracket_3d.stl")]
    rows = solve_many(parts, out=out, pitch=25, pin_radius=6, reports=tmp_path / "html")
    bracket, solid = rows
    alone = fc.modular_fixtures(fc.read_part(parts[0])[0], 25, 6, top=1)
    assert bracket["status"] == "optimal" and not bracket["error"]
    assert bracket["kit_count"] == alone.count
    assert bracket["quality"] == pytest.approx(alone.best.quality, rel=1e-12)
    holes = [(bracket[f"c{k}_hole_i"], bracket[f"c{k}_hole_j"]) for k in (1, 2, 3)]
    assert holes == [p.hole for p in alone.best.locators]
    assert bracket["c4_edge"] == alone.best.clamp.label and bracket["c4_hole_i"] is None
    assert bracket["kit_angle"] == pytest.approx(alone.best.angle)
    assert "modular fixtures need a planar outline" in solid["error"]
    assert any(p.name.startswith("bracket.dxf") for p in (tmp_path / "html").iterdir())
    again = solve_many(parts, out=out, pitch=25, pin_radius=6)  # resumed: nothing solved again
    assert [r["solved_at"] for r in again] == [r["solved_at"] for r in rows]
    other = solve_many(parts[:1], out=out, pitch=20, pin_radius=6)  # another kit: solved
    assert other[0]["opt_pitch"] == "20.0" and other[0]["kit_count"] != bracket["kit_count"]
    for args, words in [
        (["--modular", "--pitch", "25"], "--modular needs --pitch D and --pin-radius R"),
        (["--pitch", "25", "--pin-radius", "6"], "go with --modular"),
    ]:
        done = _cli("batch", parts[0], "--out", str(tmp_path / "x.csv"), *args)
        assert done.returncode == 2 and words in done.stderr


def test_a_kit_too_fine_is_refused_or_stopped_in_time():
    part = fc.read_part(ROOT / "examples" / "bracket.dxf")[0]
    with pytest.raises(fc.LimitExceeded, match="use a coarser pitch"):
        fc.modular_fixtures(part, 2.0, 0.5)
    late = fc.modular_fixtures(part, 2.0, 0.5, time_limit=1.0, top=1)
    assert late.status == "time limit" and late.upper_bound_rest == float("inf")
    assert late.stats["edges_done"] < late.stats["usable_edges"]
    small = fc.Polygon([(0, 0), (0.4, 0), (0.4, 0.3), (0, 0.3)])  # smaller than the pitch
    tiny = fc.modular_fixtures(small, 1.0, 0.4)
    assert tiny.status == "optimal" and tiny.count == len(
        fc.modular_fixtures(small, 1.0, 0.4, top=None).fixtures
    )


def test_a_pin_touching_at_a_corner_is_a_locator():
    square = fc.Polygon([(0, 0), (2, 0), (2, 2), (0, 2)])
    kit = fc.modular_fixtures(square, 1.0, 1.0, top=None)  # pins of radius 1 on a unit lattice
    corners = {tuple(v) for v in square.vertices.tolist()}
    at_corner = [f for f in kit.fixtures if any(p.point in corners for p in f.locators)]
    assert at_corner and kit.count > len(at_corner)
    for f in at_corner[:5]:  # the clamp as good as the best of a dense sampling, and no better
        sampled = _sampled_best_clamp(
            square, [p.point for p in f.locators], 0.0, edges=[p.edge for p in f.locators]
        )
        assert sampled <= f.quality + 1e-12 and sampled >= f.quality - 1e-3


def test_the_pose_equation_kernels_agree_and_solve_the_contacts():
    from formclosure.generated.casadi import modular as casadi_kernels
    from formclosure.generated.numpy import modular as numpy_kernels
    from formclosure.generated.scalar import modular as scalar_kernels

    rng = np.random.default_rng(44)
    a = rng.uniform(0, 2 * np.pi, (20, 3))
    m = np.stack([np.cos(a), np.sin(a)], axis=-1)
    g, b, c = rng.normal(size=(20, 3)), rng.integers(-4, 5, (20, 2)), rng.integers(-4, 5, (20, 2))
    coef, alpha = numpy_kernels.pose_equation(m.reshape(-1, 6), g, b, c, 0.7)
    for i in range(20):
        args = (m[i].ravel(), g[i], b[i].astype(float), c[i].astype(float), 0.7)
        s_coef, s_alpha = scalar_kernels.pose_equation(*args)
        c_coef, c_alpha = casadi_kernels.pose_equation(*args)
        assert np.allclose(coef[i], s_coef) and np.allclose(alpha[i], s_alpha)
        assert np.allclose(coef[i], np.array(c_coef).ravel())
    assert np.allclose(np.einsum("nk,nkj->nj", alpha, m), 0.0)  # alpha eliminates T
    # at a root phi, the translation solving two contacts solves the third
    big_a, big_b, big_c = coef.T
    ok = np.abs(big_c) < np.hypot(big_a, big_b)
    assert ok.sum() >= 5
    with np.errstate(invalid="ignore"):
        phi = np.arctan2(big_b, big_a) + np.arccos(big_c / np.hypot(big_a, big_b))
    for i in np.flatnonzero(ok):
        turn = np.array([[np.cos(phi[i]), -np.sin(phi[i])], [np.sin(phi[i]), np.cos(phi[i])]])
        holes = 0.7 * np.array([[0, 0], turn @ b[i], turn @ c[i]])
        t = np.linalg.solve(m[i, :2], g[i, :2] - np.einsum("kj,kj->k", m[i, :2], holes[:2]))
        assert m[i, 2] @ (t + holes[2]) == pytest.approx(g[i, 2], abs=1e-9)
