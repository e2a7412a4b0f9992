"""Batched edge optima against IPOPT, the single-set path and the enumeration (2,000 sets)."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
import pytest

import formclosure as fc
from conftest import describe
from formclosure.crosscheck import brute_force_contacts, ipopt_contacts
from formclosure.edge.edge_optimal import (
    edge_optimal_contacts,
    edge_optimal_contacts_many,
    structure_name,
)
from formclosure.geometry.samples import random_edge_sets

SETS = random_edge_sets(2000, seed=7)
ANGLES = np.array([s[1] for s in SETS])
LO = np.array([s[2] for s in SETS])
HI = np.array([s[3] for s in SETS])
# two contacts on one edge are one edge twice; the others four edges
EDGES = np.array([[0, 0, 1, 2] if k == "two on one edge" else [0, 1, 2, 3] for k, *_ in SETS])
REPORT = Path(__file__).resolve().parent.parent / "out" / "edge_optimal_failures.txt"
TOL = 1e-9


@pytest.fixture(scope="module")
def batch():
    return edge_optimal_contacts_many(ANGLES, LO, HI, EDGES)


def test_mix_of_cases():
    kinds = Counter(k for k, *_ in SETS)
    assert kinds["two on one edge"] >= 0.2 * len(SETS)
    assert kinds["opposite pair"] >= 0.1 * len(SETS)
    assert kinds["two opposite pairs"] > 0 and kinds["narrow ranges"] > 0


def test_batched_matches_ipopt(batch):
    failures, closure = [], 0
    for k, (kind, a, lo, hi) in enumerate(SETS):
        q, tau = batch.quality[k], batch.torques[k]
        q_ip, _, _ = ipopt_contacts(a, lo, hi)
        problems = []
        if abs(q - q_ip) > TOL:
            problems.append(f"Q batched {q:.12g} vs IPOPT {q_ip:.12g}")
        if np.any(tau < lo) or np.any(tau > hi):
            problems.append(f"torques {tau} outside their ranges")
        if abs(fc.quality(a, tau) - q) > 1e-12:
            problems.append("reported quality differs from quality(angles, torques)")
        if q > batch.upper_bound[k] + 1e-12:
            problems.append("Q above the upper bound Q_f")
        if q > 0:
            closure += 1
            if not batch.certified[k] or batch.status[k] != "optimal":
                problems.append(f"not certified: {batch.status[k]}")
        elif not batch.status[k].startswith("no form closure"):
            problems.append(f"Q = 0 with status {batch.status[k]!r}")
        if problems:
            failures.append(describe(kind, a, lo, hi) + ": " + "; ".join(problems))
    REPORT.parent.mkdir(exist_ok=True)
    REPORT.write_text("\n".join(failures) + "\n")
    assert closure > 0.4 * len(SETS), "too few sets with closure to mean anything"
    assert closure < len(SETS), "no set without closure"
    assert not failures, f"{len(failures)} sets fail (all in {REPORT}):\n" + "\n".join(
        failures[:10]
    )


def test_statuses_say_why(batch):
    """Each reason for no closure occurs, and each is the one the input has."""
    status = Counter(batch.status)
    assert status["optimal"] > 0
    assert status["no form closure: the origin is not strictly inside P_f"] > 0
    assert status["no form closure: no contact positions on these edges"] > 0
    for k in np.flatnonzero(batch.quality == 0):
        if "P_f" in batch.status[k]:
            assert batch.upper_bound[k] <= 1e-12


def test_single_set_is_the_batch_of_one(batch):
    for k in range(0, len(SETS), 37):
        r = edge_optimal_contacts(ANGLES[k], LO[k], HI[k], EDGES[k])
        assert r.quality == pytest.approx(batch.quality[k], abs=1e-12)
        assert r.status == batch.status[k]
        # ties (two contacts on one edge mirror the classes) may pick either optimum
        assert fc.quality(ANGLES[k], r.torques) == pytest.approx(batch.quality[k], abs=1e-12)


def test_enumeration_agrees_on_a_sample(batch):
    """The paper's route (every structure, closed forms and 1-D searches) on every 25th set."""
    sample = np.arange(0, len(SETS), 25)
    enum = edge_optimal_contacts_many(
        ANGLES[sample], LO[sample], HI[sample], EDGES[sample], method="enumeration"
    )
    # the enumeration certifies to 1e-6 of the gradient scale, so it may stop a little short
    gap = batch.quality[sample] - enum.quality
    assert np.all(gap >= -1e-12), f"enumeration better by {-gap.min():.3g}"
    assert np.all(gap <= 1e-7), f"enumeration worse by {gap.max():.3g}"
    assert np.array_equal(enum.quality > 0, batch.quality[sample] > 0)


def test_result_diagnostics(batch):
    k = int(np.flatnonzero(batch.quality > 0)[0])
    r = batch.result(k)
    d = r.diagnostics
    assert d.certified and d.certificate_residual < 1e-8
    assert d.orientation in (1, -1)
    assert d.searched[0] == "interior point"
    assert d.root_iterations > 0
    assert set(d.at_extremes) <= {0, 1, 2, 3} and len(d.active_faces) >= 1
    free = 4 - len(d.at_extremes)
    assert d.structure == structure_name(free, len(d.active_faces))


def test_brute_force_never_beats_batched(batch):
    subset = [k for k in range(len(SETS)) if batch.quality[k] > 0][:12]
    for k in subset:
        q_b, _ = brute_force_contacts(ANGLES[k], LO[k], HI[k], samples=30)
        assert batch.quality[k] >= q_b - 1e-12, describe(*SETS[k])
