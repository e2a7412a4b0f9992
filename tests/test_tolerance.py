"""Locator tolerance: worst cases against sampling, regions, the robust optimum against a grid
of placements and against IPOPT's epigraph solve."""

from __future__ import annotations

import json
from itertools import product
from pathlib import Path

import numpy as np
import pytest

import formclosure as fc
from conftest import run
from formclosure.crosscheck import ipopt_robust_contacts
from formclosure.edge.edge_optimal import EdgeOptimalResult, edge_optimal_contacts_many
from formclosure.geometry.samples import random_edge_sets, random_polygon
from formclosure.readers import read_part
from formclosure.search.object_optimal import edge_sets
from formclosure.tolerance.robust import robust_edge_optimal_many
from formclosure.tolerance.worst_case import box_worst_case

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SAMPLES = 10_000
CORNERS = np.array(list(product((0, 1), repeat=4)))


def closure_sets(n: int, seed: int):
    """Random edge sets with an edge optimum, the kinds of ``random_edge_sets`` mixed."""
    sets = random_edge_sets(n, seed)
    a = np.array([s[1] for s in sets])
    lo, hi = np.array([s[2] for s in sets]), np.array([s[3] for s in sets])
    keep = edge_optimal_contacts_many(a, lo, hi).quality > 0
    return a[keep], lo[keep], hi[keep]


A, LO, HI = closure_sets(60, seed=13)


def clipped_box(tau, lo, hi, h):
    """The test's own box: every torque within +-h of tau, clipped to [lo, hi]."""
    return np.maximum(tau - h, lo), np.minimum(tau + h, hi)


def sample_box(rng, b_lo, b_hi):
    """``SAMPLES`` uniform points of the box, its 16 corners among them."""
    inner = rng.uniform(b_lo, b_hi, size=(SAMPLES - 16, 4))
    return np.vstack([np.where(CORNERS == 1, b_hi, b_lo), inner])


def table_grasps():
    """Edge-table grasps: each set's optimum (often at torque extremes) and a random placement
    with closure, with a random tolerance."""
    rng = np.random.default_rng(4)
    out = []
    for k in range(12):
        table = fc.EdgeTable(A[k], LO[k], HI[k])
        best = fc.edge_optimal(table, [0, 1, 2, 3])
        while True:
            tau = rng.uniform(LO[k], HI[k])
            q = fc.quality(A[k], tau)
            if q > 0 or rng.random() < 0.02:
                break
        if q <= 0:
            tau, q = best.torques, best.quality
        placed = EdgeOptimalResult(q, tau, (0, 1, 2, 3), "a random placement", 0.0)
        for grasp in (best, placed):
            r = float(rng.uniform(0.005, 0.3) * np.mean(HI[k] - LO[k]))
            out.append(pytest.param(table, grasp, r, id=f"set{k}-{grasp.status[:8]}-r{r:.3f}"))
    return out


@pytest.mark.parametrize(("table", "grasp", "r"), table_grasps())
def test_worst_case_is_the_least_q_of_the_box(table, grasp, r):
    wc = fc.worst_case_quality(table, grasp, r)
    b_lo, b_hi = clipped_box(np.asarray(grasp.torques), table.tau_min, table.tau_max, r)
    np.testing.assert_allclose(wc.box, np.column_stack([b_lo, b_hi]), atol=1e-15)
    q = fc.quality(table.angles, sample_box(np.random.default_rng(7), b_lo, b_hi))
    assert q.min() >= wc.quality - 1e-12
    # the corner it reports is a corner of the box, and attains the worst case
    assert np.all(
        np.isclose(wc.torques, b_lo, atol=1e-15) | np.isclose(wc.torques, b_hi, atol=1e-15)
    )
    if wc.quality > 0.0:
        assert fc.quality(table.angles, wc.torques) == pytest.approx(wc.quality, abs=1e-12)
        assert q.min() == pytest.approx(wc.quality, abs=1e-12)  # the least sample is a corner
    else:  # then the corners do not share a class with closure: some corner or the path is 0
        assert q.min() < grasp.quality


def test_many_worst_cases_are_positive():
    """The sampling test above is not vacuous: most tolerances keep closure."""
    cases = [p.values for p in table_grasps()]
    positive = [fc.worst_case_quality(t, g, r).quality > 0 for t, g, r in cases]
    assert sum(positive) >= 0.6 * len(cases)


@pytest.mark.parametrize("seed", [3, 8])
def test_worst_case_on_an_outline_moves_contacts_along_their_edges(seed):
    """On a polygon: move each contact by a length s in [-r, r] along its edge (within the
    usable part), compute its torque from the geometry, and never fall below the worst case."""
    rng = np.random.default_rng(seed)
    part = fc.Polygon(random_polygon(rng, 7, convex=seed % 2 == 0, scale=40.0))
    margin = 0.5
    grasp = fc.optimal_grasp(part, margin)
    assert grasp.form_closure
    lam = part.torque_scale("radius")
    r = 1.5
    wc = fc.worst_case_quality(part, grasp, r)
    usable = {e.label: (p0, p1, e.normal) for e, p0, p1 in part.usable_edges(margin)}
    points, normals = [], []
    for c in grasp.contacts:
        p0, p1, n = usable[c.label]
        d = (p1 - p0) / np.linalg.norm(p1 - p0)
        at = float(np.dot(np.asarray(c.point) - p0, d))
        s = rng.uniform(max(at - r, 0.0), min(at + r, np.linalg.norm(p1 - p0)), SAMPLES)
        points.append(p0 + s[:, None] * d)
        normals.append(n)
    points = np.stack(points, axis=1)  # (SAMPLES, 4, 2)
    normals = np.array(normals)
    rel = points - part.center
    tau = lam * (rel[..., 0] * normals[:, 1] - rel[..., 1] * normals[:, 0])
    angles = np.arctan2(normals[:, 1], normals[:, 0])
    q = fc.quality(angles, tau)
    assert wc.quality > 0.0
    assert q.min() >= wc.quality - 1e-12
    assert q.min() <= wc.quality + 0.05 * grasp.quality  # and the samples come close to it
    # the attaining corner's points lie on the edges, within r of the contacts
    for c, p in zip(grasp.contacts, wc.points, strict=True):
        assert np.linalg.norm(p - np.asarray(c.point)) <= r + 1e-9
    rel = wc.points - part.center
    corner_tau = lam * (rel[:, 0] * normals[:, 1] - rel[:, 1] * normals[:, 0])
    np.testing.assert_allclose(corner_tau, wc.torques, atol=1e-9)
    assert fc.quality(angles, corner_tau) == pytest.approx(wc.quality, abs=1e-9)


@pytest.mark.parametrize("k", range(0, 12, 2))
@pytest.mark.parametrize("fraction", [0.5, 0.8])
def test_contact_regions(k, fraction):
    table = fc.EdgeTable(A[k], LO[k], HI[k])
    grasp = fc.edge_optimal(table, [0, 1, 2, 3])
    reg = fc.contact_regions(table, grasp, fraction)
    assert reg.level == pytest.approx(fraction * grasp.quality)
    b_lo, b_hi = clipped_box(grasp.torques, LO[k], HI[k], reg.tolerance)
    np.testing.assert_allclose(reg.torques, np.column_stack([b_lo, b_hi]), atol=1e-12)
    q = fc.quality(A[k], sample_box(np.random.default_rng(k), b_lo, b_hi))
    assert q.min() >= reg.level - 1e-12
    # r + 1e-6 breaks it, unless the box already covers every usable range
    wider = fc.worst_case_quality(table, grasp, reg.tolerance + 1e-6)
    if np.all(b_lo <= LO[k]) and np.all(b_hi >= HI[k]):
        assert wider.quality >= reg.level
    else:
        assert wider.quality < reg.level
    # each contact alone: its interval keeps the level, a step beyond it (inside the range)
    # loses it
    for m in range(4):
        line = np.repeat(grasp.torques[None], 401, axis=0)
        line[:, m] = np.linspace(*reg.alone[m], 401)
        assert fc.quality(A[k], line).min() >= reg.level - 1e-12
        for side, end, step in ((0, LO[k][m], -1e-6), (1, HI[k][m], 1e-6)):
            beyond = reg.alone[m, side] + step
            if (beyond - end) * step < 0:  # still inside the range
                probe = grasp.torques.copy()
                probe[m] = beyond
                assert fc.quality(A[k], probe) < reg.level


def grid_best(angles, lo, hi, h, boxes, n=7):
    """The best worst case over a grid of nominal placements: clipped boxes, each axis n
    points and the points h inside each end (where the boxes stop being clipped); boxes
    inside, n points of ``[lo + h, hi - h]``."""
    axes = []
    for a, b in zip(lo, hi, strict=True):
        if boxes == "inside":
            if a + h > b - h:
                return 0.0
            axes.append(np.linspace(a + h, b - h, n))
            continue
        pts = np.linspace(a, b, n)
        if b - a > 2 * h:
            pts = np.append(pts, [a + h, b - h])
        axes.append(np.unique(pts))
    nominal = np.array(list(product(*axes)))
    boxes = np.stack(clipped_box(nominal, lo, hi, h), axis=2)
    worst, _ = box_worst_case(angles, boxes)
    return float(worst.max())


@pytest.mark.parametrize("boxes", ["clipped", "inside"])
@pytest.mark.parametrize("h", [0.0, 0.03, 0.12])
def test_robust_optimum_beats_every_grid_placement_and_is_attained(h, boxes):
    n = 16
    rr = robust_edge_optimal_many(A[:n], LO[:n], HI[:n], h, boxes)
    nominal = edge_optimal_contacts_many(A[:n], LO[:n], HI[:n]).quality
    assert np.all(rr.quality <= nominal + 1e-12)  # worst case <= Q <= the nominal optimum
    if h == 0.0:
        np.testing.assert_allclose(rr.quality, nominal, atol=1e-9)
    for k in range(n):
        if boxes == "inside" and rr.quality[k] > 0:  # the box lies inside the usable ranges
            assert np.all(rr.torques[k] - h >= LO[k] - 1e-12), k
            assert np.all(rr.torques[k] + h <= HI[k] + 1e-12), k
        if rr.quality[k] > 0:
            b_lo, b_hi = clipped_box(rr.torques[k], LO[k], HI[k], h)
            attained, _ = box_worst_case(A[k], np.column_stack([b_lo, b_hi]))
            assert attained == pytest.approx(rr.quality[k], abs=1e-10), k
        elif boxes == "inside" and np.any(HI[k] - LO[k] < 2 * h):
            assert "shorter than the box" in rr.status[k]
        grid = grid_best(A[k], LO[k], HI[k], h, boxes)
        assert rr.quality[k] >= grid - 1e-10, k
        assert rr.upper_bound[k] >= rr.quality[k]
    assert np.all(np.isfinite(rr.upper_bound))  # a proof for every set, at worst Q_f
    assert np.mean(rr.certified[rr.quality > 0]) >= 0.7
    assert np.count_nonzero(rr.quality > 0) >= n // 2


def test_inside_boxes_never_beat_clipped_boxes():
    clipped = robust_edge_optimal_many(A, LO, HI, 0.05, "clipped")
    inside = robust_edge_optimal_many(A, LO, HI, 0.05, "inside")
    assert np.all(inside.quality <= clipped.quality + 1e-9)
    assert np.any(inside.quality < clipped.quality - 1e-6)  # ends matter on some sets


@pytest.mark.parametrize(("h", "boxes"), [(0.02, "clipped"), (0.1, "clipped"), (0.1, "inside")])
def test_robust_optimum_equals_ipopt_epigraph(h, boxes):
    n = 8
    rr = robust_edge_optimal_many(A[:n], LO[:n], HI[:n], h, boxes)
    for k in range(n):
        q_ipopt, _ = ipopt_robust_contacts(A[k], LO[k], HI[k], h, boxes)
        assert rr.quality[k] >= q_ipopt - 1e-9, k  # IPOPT never finds a better placement
        assert rr.upper_bound[k] >= q_ipopt - 1e-9, k  # the proof holds
        if rr.certified[k]:
            assert rr.quality[k] == pytest.approx(q_ipopt, abs=1e-7), k


@pytest.fixture(scope="module")
def paper_robust():
    part, _ = read_part(EXAMPLES / "paper_object.json")
    nominal = fc.optimal_grasp(part, 0.05)
    robust = fc.optimal_grasp(part, 0.05, tolerance=0.05)
    return part, nominal, robust


def test_robust_grasp_of_the_paper_object(paper_robust):
    part, nominal, robust = paper_robust
    assert robust.status == "optimal" and robust.tolerance == 0.05
    # its worst case is the exact worst case of its placement, and beats the nominal optimum's
    wc = fc.worst_case_quality(part, robust, 0.05)
    assert wc.quality == pytest.approx(robust.worst_case_quality, abs=1e-10)
    assert robust.worst_case_quality >= fc.worst_case_quality(part, nominal, 0.05).quality
    assert robust.quality <= nominal.quality + 1e-12  # it gives up nominal Q for it
    assert robust.upper_bound_global >= robust.worst_case_quality
    # the search against every edge set solved: no set has a better robust optimum
    table = robust.table
    sets = edge_sets(len(table.labels))
    rr = robust_edge_optimal_many(
        table.angles[sets], table.tau_min[sets], table.tau_max[sets], robust.torque_scale * 0.05
    )
    assert robust.worst_case_quality == pytest.approx(rr.quality.max(), abs=1e-9)


def test_robust_grasp_with_boxes_inside_keeps_the_margin(paper_robust):
    part, nominal, clipped = paper_robust
    inside = fc.optimal_grasp(part, 0.05, tolerance=0.05, boxes="inside")
    assert inside.status == "optimal" and inside.boxes == "inside"
    assert inside.worst_case_quality <= clipped.worst_case_quality
    lam = inside.torque_scale
    lo, hi = inside.table.tau_min, inside.table.tau_max
    for e, t in zip(inside.table_edges, inside.torques, strict=True):
        assert lo[e] + lam * 0.05 - 1e-12 <= t <= hi[e] - lam * 0.05 + 1e-12
    wc = fc.worst_case_quality(part, inside, 0.05)
    assert wc.quality == pytest.approx(inside.worst_case_quality, abs=1e-10)
    with pytest.raises(fc.InvalidTolerance, match="boxes must be one of"):
        fc.optimal_grasp(part, 0.05, tolerance=0.05, boxes="loose")


def run_cli(*args):
    proc = run(*args)
    return proc.returncode, proc.stdout, proc.stderr


def test_cli_tolerance_and_regions(paper_robust, tmp_path):
    _, nominal, robust = paper_robust
    code, out, err = run_cli(
        "solve",
        EXAMPLES / "paper_object.json",
        "--margin",
        "0.05",
        "--tolerance",
        "0.05",
        "--regions",
        "0.5",
        "--json",
        "--quiet",
        "--plot",
        tmp_path / "robust.png",
    )
    assert code == 0, err
    doc = json.loads(out)
    t = doc["tolerance"]
    assert t["r"] == 0.05 and t["boxes"] == "clipped"
    assert t["worst_case_quality"] == pytest.approx(robust.worst_case_quality, abs=1e-12)
    assert t["nominal_optimum"] == pytest.approx(nominal.quality, abs=1e-12)
    assert t["nominal_given_up"] == pytest.approx(nominal.quality - robust.quality, abs=1e-12)
    assert t["nominal_optimum_worst_case"] <= t["worst_case_quality"]
    g = doc["regions"]
    assert g["level"] == pytest.approx(0.5 * doc["quality"])
    assert np.array(g["segments"]).shape == (4, 2, 2)
    assert (tmp_path / "robust.png").stat().st_size > 10_000


def test_cli_tolerance_curve(tmp_path):
    code, out, err = run_cli(
        "tolerance",
        EXAMPLES / "paper_object.json",
        "--margin",
        "0.05",
        "--max",
        "0.1",
        "--steps",
        "3",
        "--json",
        "--plot",
        tmp_path / "curve.png",
    )
    assert code == 0, err
    doc = json.loads(out)
    assert doc["r"] == pytest.approx([0.0, 0.05, 0.1])
    assert doc["robust"][0] == pytest.approx(doc["optimal"][0], abs=1e-12)
    assert doc["robust_inside"][0] == pytest.approx(doc["optimal"][0], abs=1e-12)
    assert all(b >= a - 1e-12 for a, b in zip(doc["optimal"], doc["robust"], strict=True))
    assert all(b <= a + 1e-12 for a, b in zip(doc["robust"], doc["robust_inside"], strict=True))
    robust = doc["robust"]
    assert all(x >= y for x, y in zip(robust[:-1], robust[1:], strict=True))  # falls with r
    assert (tmp_path / "curve.png").stat().st_size > 10_000


def test_bad_tolerances_are_typed_errors():
    table = fc.EdgeTable(A[0], LO[0], HI[0])
    grasp = fc.edge_optimal(table, [0, 1, 2, 3])
    for bad in (-0.1, float("nan"), float("inf"), "wide"):
        with pytest.raises(fc.InvalidTolerance, match="non-negative length"):
            fc.worst_case_quality(table, grasp, bad)
    for bad in (0.0, 1.0, 1.5):
        with pytest.raises(fc.InvalidTolerance, match="between 0 and 1"):
            fc.contact_regions(table, grasp, bad)
    with pytest.raises(fc.InvalidTolerance, match="pass the EdgeTable"):
        fc.worst_case_quality(None, grasp, 0.1)
    none = EdgeOptimalResult(0.0, grasp.torques, (0, 1, 2, 3), "no closure", 0.0)
    with pytest.raises(fc.InvalidTolerance, match="no form closure"):
        fc.worst_case_quality(table, none, 0.1)
    with pytest.raises(fc.InvalidTolerance, match="non-negative length"):
        fc.optimal_grasp(table, tolerance=-1.0)
    code, out, err = run_cli("solve", EXAMPLES / "paper_object.json", "--tolerance", "-1")
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert "--tolerance" in err and "non-negative length" in err
