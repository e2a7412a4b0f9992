"""Algorithm 1 on the paper's reconstructed part and on random polygons (against IPOPT)."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

import formclosure as fc
from conftest import FIG6
from formclosure.crosscheck import ipopt_contacts
from formclosure.geometry.samples import random_polygon
from formclosure.model.force_space import force_space
from formclosure.search.object_optimal import edge_sets

ROOT = Path(__file__).resolve().parent.parent
PAPER = json.loads((ROOT / "examples" / "paper_object.json").read_text())["vertices"]


@pytest.fixture(scope="module")
def paper_part():
    return fc.Polygon(PAPER)


@pytest.fixture(scope="module")
def paper_grasp(paper_part):
    # the paper's lambda = 1 (the default for outlines is "radius")
    return fc.optimal_grasp(paper_part, margin=0.05, torque_scale=1.0, search="paper")


def test_reconstructed_part_reproduces_fig6(paper_part):
    np.testing.assert_allclose(paper_part.center, [1.403912, 0.352118], atol=1e-6)
    table = paper_part.edge_table(margin=0.05, torque_scale=1.0)  # the paper's lambda
    assert table.labels == tuple(f"E{k}" for k in range(1, 9))
    np.testing.assert_allclose(table.angles, FIG6["angles"], atol=1e-4)
    np.testing.assert_allclose(table.tau_min, FIG6["tau_min"], atol=1e-4)
    np.testing.assert_allclose(table.tau_max, FIG6["tau_max"], atol=1e-4)


def test_object_optimum_of_the_paper(paper_grasp):
    r = paper_grasp
    assert [c.label for c in r.contacts] == ["E1", "E4", "E6", "E7"]
    assert round(r.quality, 4) == 0.4040
    assert r.quality == pytest.approx(0.4040015, abs=1e-7)
    assert {k: r.stats[k] for k in ("edge_sets", "closure_sets", "evaluated")} == {
        "edge_sets": 238,
        "closure_sets": 98,
        "evaluated": 26,
    }
    assert r.stats["search"] == "paper" and r.stats["solved"] >= 26
    assert r.status == "optimal" and r.gap <= 1e-9
    for c in r.contacts:  # the contact points lie on their edges, inside the margins
        edge = next(e for e in fc.Polygon(PAPER).edges if e.label == c.label)
        p = np.array(c.point)
        along = np.dot(p - edge.start, edge.end - edge.start) / edge.length
        assert 0.05 - 1e-9 <= along <= edge.length - 0.05 + 1e-9
        off = (p - edge.start)[0] * edge.normal[0] + (p - edge.start)[1] * edge.normal[1]
        assert abs(off) < 1e-9
    angles = np.array([c.angle for c in r.contacts])
    assert fc.quality(angles, r.torques) == pytest.approx(r.quality, abs=1e-12)


def test_printed_table_gives_the_same_edges(fig6):
    r = fc.optimal_grasp(fig6)
    assert [c.label for c in r.contacts] == ["E1", "E4", "E6", "E7"]
    assert r.quality == pytest.approx(0.4040017, abs=1e-7)
    assert all(c.point is None for c in r.contacts)


def transform(vertices, angle=0.0, shift=(0.0, 0.0), scale=1.0, reverse=False):
    v = np.array(vertices, dtype=float) * scale
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    v = v @ rot.T + np.array(shift)
    return v[::-1] if reverse else v


@pytest.mark.parametrize(
    "kw",
    [
        {"angle": 0.7},
        {"shift": (12.5, -3.25)},
        {"reverse": True},
        {"angle": -2.1, "shift": (-4.0, 9.0), "reverse": True},
    ],
)
def test_rigid_motion_and_reversal_invariance(paper_grasp, kw):
    r = fc.optimal_grasp(fc.Polygon(transform(PAPER, **kw)), margin=0.05, torque_scale=1.0)
    assert r.quality == pytest.approx(paper_grasp.quality, abs=1e-9)


@pytest.mark.parametrize("scale", [0.01, 7.0, 1000.0])
def test_scale_invariance_with_radius_scaling(scale):
    base = fc.optimal_grasp(fc.Polygon(PAPER), margin=0.05, torque_scale="radius")
    r = fc.optimal_grasp(
        fc.Polygon(transform(PAPER, scale=scale)), margin=0.05 * scale, torque_scale="radius"
    )
    assert r.quality == pytest.approx(base.quality, abs=1e-9)
    assert [c.label for c in r.contacts] == [c.label for c in base.contacts]


def exhaustive_ipopt(table):
    best = 0.0
    for s in edge_sets(len(table)):
        sel = list(s)
        if not force_space(table.angles[sel]).closure_possible:
            continue
        q, _, _ = ipopt_contacts(table.angles[sel], table.tau_min[sel], table.tau_max[sel])
        best = max(best, q)
    return best


def test_random_polygons_match_exhaustive_ipopt():
    rng = np.random.default_rng(11)
    failures = []
    for k in range(20):
        n = 4 + k % 7
        convex = k % 3 == 0
        scale = (0.1, 1.0, 25.0)[k % 3]
        v = random_polygon(rng, n, convex, scale)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", fc.GeometryWarning)
            part = fc.Polygon(v)
            r = fc.optimal_grasp(part, margin=0.01 * scale, torque_scale="radius")
            want = exhaustive_ipopt(part.edge_table(0.01 * scale, "radius"))
        if abs(r.quality - want) > 1e-7:
            failures.append(f"polygon {v.tolist()}: analytic {r.quality}, exhaustive {want}")
    assert not failures, "\n".join(failures)


def test_triangle_and_part_without_closure():
    # a triangle is held by four contacts only with two of them on one edge
    part = fc.Polygon([(0, 0), (4, 0), (0, 3)])
    r = fc.optimal_grasp(part, margin=0.1)
    assert r.form_closure and len(set(r.edges)) == 3
    assert r.quality == pytest.approx(exhaustive_ipopt(part.edge_table(0.1)), abs=1e-7)
    table = fc.EdgeTable([0.0, 0.5, 1.0], [-1, -1, -1], [1, 1, 1])
    r = fc.optimal_grasp(table, search="paper")
    assert not r.form_closure and "no form-closure grasp" in r.status
    assert r.stats["closure_sets"] == 0
    r = fc.optimal_grasp(table)  # best-first proves the same without listing the sets
    assert not r.form_closure and "no form-closure grasp" in r.status
    assert r.upper_bound_global == 0.0 and r.stats["solved"] == 0
