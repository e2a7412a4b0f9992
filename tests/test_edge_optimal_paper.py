"""The paper's Examples 1-4 on the printed Fig. 6 table (reference values: MATH.md)."""

from __future__ import annotations

import numpy as np
import pytest

import formclosure as fc
from formclosure.crosscheck import brute_force_edge_optimal, ipopt_edge_optimal

EXAMPLES = [
    ("Example 1", ["E6", "E1", "E7", "E4"], 0.4040017),
    ("Example 2", ["E2", "E8", "E5", "E6"], 0.3999266),
    ("Example 3", ["E2", "E8", "E5", "E4"], 0.0986021),
    ("Example 4", ["E2", "E5", "E5", "E8"], 0.0986021),
]


@pytest.mark.parametrize("name, edges, q", EXAMPLES, ids=[e[0] for e in EXAMPLES])
def test_paper_examples(fig6, name, edges, q):
    r = fc.edge_optimal(fig6, edges)
    assert r.quality == pytest.approx(q, abs=1e-7)
    assert r.status == "optimal" and r.diagnostics.certified
    assert r.edges == tuple(fig6.index(e) for e in edges)
    _, angles, lo, hi = fig6.contact_data(edges)
    assert np.all(r.torques >= lo) and np.all(r.torques <= hi)
    assert fc.quality(angles, r.torques) == pytest.approx(r.quality, abs=1e-12)
    assert r.quality <= r.upper_bound + 1e-12
    ip = ipopt_edge_optimal(fig6, edges)
    assert r.quality == pytest.approx(ip.quality, abs=1e-7)


def test_example1_contacts_and_bounds(fig6):
    """Example 1: Q_f = 0.4665, C_13 = 0.2956, C_24 = 0.2756, s = 3 (printed to 4 decimals)."""
    r = fc.edge_optimal(fig6, ["E6", "E1", "E7", "E4"])
    np.testing.assert_allclose(r.torques, [-1.0819, 0.3021, -0.5539, 1.5742], atol=1e-4)
    fs = fc.force_space(fig6.angles[[5, 0, 6, 3]])
    assert fs.upper_bound == pytest.approx(0.4665, abs=1e-4)
    assert sorted(fs.internal_bounds) == pytest.approx([0.2756, 0.2956], abs=1e-4)
    assert fs.case == 3 and r.diagnostics.case == 3


def test_example2_beats_the_printed_point(fig6):
    """The paper's printed contacts give 0.399910; the optimum has tau_1 inside its edge."""
    edges = ["E2", "E8", "E5", "E6"]
    r = fc.edge_optimal(fig6, edges)
    _, angles, lo, hi = fig6.contact_data(edges)
    printed = fc.quality(angles, [1.1548, -0.4940, 1.0218, -2.4130])
    assert printed == pytest.approx(0.399910, abs=2e-6)
    assert r.quality > printed + 1e-5
    np.testing.assert_allclose(r.torques, [1.13150, -0.47362, 1.00188, -2.4130], atol=2e-5)
    assert lo[0] < r.torques[0] < hi[0]
    assert r.diagnostics.at_extremes == (3,)
    assert len(r.diagnostics.active_faces) == 3


def test_example4_two_contacts_on_one_edge(fig6):
    """Two contacts on E5 are interchangeable, and the optimum is not unique (MATH.md): E2, E8
    and one E5 contact sit at their lower ends; the other E5 contact may move without changing
    Q, as far as the paper's point (at E5's upper end)."""
    r = fc.edge_optimal(fig6, ["E2", "E5", "E5", "E8"])
    assert r.diagnostics.case == 1  # C_13 >= Q_f and C_24 >= Q_f (triangular P_f)
    tau = r.torques
    np.testing.assert_allclose([tau[0], tau[3], min(tau[1], tau[2])], [0.0179, -0.6937, 0.2943])
    _, angles, _, _ = fig6.contact_data(["E2", "E5", "E5", "E8"])
    paper = fc.quality(angles, [0.0179, 0.2943, 1.5872, -0.6937])
    assert r.quality == pytest.approx(paper, abs=1e-9)


def test_brute_force_never_beats_analytic(fig6):
    for _, edges, _ in EXAMPLES:
        r = fc.edge_optimal(fig6, edges)
        b = brute_force_edge_optimal(fig6, edges, samples=24)
        assert r.quality >= b.quality - 1e-12
        assert b.quality > 0.8 * r.quality  # the grid is fine enough to be meaningful


def test_no_closure_is_a_result_not_an_error(fig6):
    r = fc.edge_optimal(fig6, ["E1", "E1", "E2", "E2"])
    assert r.quality == 0.0 and not r.form_closure
    assert r.status.startswith("no form closure")
    # an exactly antiparallel pair with the other two forces on one side: origin on P_f's edge
    t = fc.EdgeTable([0.3, 0.3 + np.pi, 1.0, 2.0], [-1, -1, -1, -1], [1, 1, 1, 1])
    r = fc.edge_optimal(t, [0, 1, 2, 3])
    assert r.quality == 0.0 and "P_f" in r.status
    # on the printed table E3 and E5 are antiparallel only to 4 decimals: a sliver of closure
    r = fc.edge_optimal(fig6, ["E3", "E5", "E6", "E2"])
    assert 0.0 < r.quality < 1e-5 and r.diagnostics.certified
