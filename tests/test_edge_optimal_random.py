"""Analytic edge optima against the IPOPT cross-check on 2,000 seeded random edge sets."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
import pytest

import formclosure as fc
from conftest import describe
from formclosure.crosscheck import brute_force_contacts, ipopt_contacts
from formclosure.edge_optimal import edge_optimal_contacts
from formclosure.samples import random_edge_sets

SETS = random_edge_sets(2000, seed=7)
REPORT = Path(__file__).resolve().parent.parent / "out" / "edge_optimal_failures.txt"


@pytest.fixture(scope="module")
def solved():
    return [(s, edge_optimal_contacts(*s[1:])) for s in SETS]


def test_mix_of_cases():
    kinds = Counter(k for k, *_ in SETS)
    assert kinds["two on one edge"] >= 0.2 * len(SETS)
    assert kinds["opposite pair"] >= 0.1 * len(SETS)
    assert kinds["two opposite pairs"] > 0 and kinds["narrow ranges"] > 0


def test_analytic_matches_ipopt(solved):
    failures, uncertified, closure = [], [], 0
    for (kind, a, lo, hi), r in solved:
        q_ip, _, _ = ipopt_contacts(a, lo, hi)
        problems = []
        if abs(r.quality - q_ip) > 1e-7:
            problems.append(f"Q analytic {r.quality:.12g} vs IPOPT {q_ip:.12g}")
        if np.any(r.torques < lo) or np.any(r.torques > hi):
            problems.append(f"torques {r.torques} outside their ranges")
        if abs(fc.quality(a, r.torques) - r.quality) > 1e-12:
            problems.append("reported quality differs from quality(angles, torques)")
        if r.quality > r.upper_bound + 1e-12:
            problems.append("Q above the upper bound Q_f")
        if problems:
            failures.append(describe(kind, a, lo, hi) + ": " + "; ".join(problems))
        if r.quality > 0:
            closure += 1
            if not r.diagnostics.certified:
                uncertified.append(describe(kind, a, lo, hi))
    REPORT.parent.mkdir(exist_ok=True)
    REPORT.write_text("\n".join(failures + ["uncertified: " + u for u in uncertified]) + "\n")
    assert closure > 0.4 * len(SETS), "too few sets with closure to mean anything"
    assert closure < len(SETS), "no set without closure"
    assert not failures, f"{len(failures)} sets disagree (all in {REPORT}):\n" + "\n".join(
        failures[:10]
    )
    assert not uncertified, f"{len(uncertified)} optima not certified:\n" + "\n".join(
        uncertified[:10]
    )


def test_brute_force_never_beats_analytic(solved):
    subset = [x for x in solved if x[1].quality > 0][:12]
    for (kind, a, lo, hi), r in subset:
        q_b, _ = brute_force_contacts(a, lo, hi, samples=30)
        assert r.quality >= q_b - 1e-12, describe(kind, a, lo, hi)
