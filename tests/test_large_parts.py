"""Parts beyond the full grid of directions (issue 28): the group bounds' table sized to its
budget by a coarser lattice, the queue stopped at its budget with a certified gap, and parts
too large for either refused in one line."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import formclosure as fc
from formclosure.geometry.samples import random_polygon
from formclosure.search import branch_and_bound as search

pytestmark = pytest.mark.filterwarnings("ignore::formclosure.GeometryWarning")


def star(n: int, seed: int) -> fc.Polygon:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fc.GeometryWarning)
        return fc.Polygon(random_polygon(np.random.default_rng(seed), n, convex=False, scale=1.0))


def test_the_table_keeps_the_full_lattice_while_it_fits_and_halves_it_beyond():
    assert len(search.search_directions(1000)) == search.directions_count(search.DIRECTIONS)
    last = search.DIRECTIONS
    for edges in (10_000, 20_000, 50_000, 100_000, search.max_search_edges()):
        u = search.search_directions(edges)
        lattice = (len(u) - 2) * 4 // 5  # (directions_count: lattice + lattice / 4 + 2)
        assert search.directions_count(lattice) == len(u)
        assert lattice <= last and search.table_bytes(edges, lattice) <= search.TABLE_BYTES
        if lattice < search.DIRECTIONS:  # the finest lattice that fits
            assert search.table_bytes(edges, 2 * lattice) > search.TABLE_BYTES
        np.testing.assert_allclose(np.linalg.norm(u, axis=1), 1.0)
        last = lattice
    assert last == search.COARSEST
    assert search.search_directions(search.max_search_edges() + 1) is None


@pytest.mark.parametrize("seed", [1, 2])
def test_a_coarser_lattice_finds_the_same_optimum(monkeypatch, seed):
    part = star(90, seed)
    full = fc.optimal_grasp(part, 0.005, threads=1)
    # a budget that only the coarsest lattice meets at 90 edges
    monkeypatch.setattr(search, "TABLE_BYTES", search.table_bytes(90, search.COARSEST))
    assert len(search.search_directions(90)) == search.directions_count(search.COARSEST)
    coarse = fc.optimal_grasp(part, 0.005, threads=1)
    assert coarse.status == full.status == "optimal"
    assert coarse.quality == pytest.approx(full.quality, abs=1e-12)
    assert coarse.edges == full.edges
    assert coarse.stats["bounded"] != full.stats["bounded"]  # (the other grid was used)


def test_the_queue_stops_at_its_budget_with_a_certified_gap(monkeypatch):
    part = star(150, 3)
    full = fc.optimal_grasp(part, 0.005, threads=1)
    # room for what one round may push and 500 entries more: the first rounds only
    entries = search.ROUND_NODES * (5 * search.LEAF_SETS + 5) + search.ROUND_NODES + 500
    monkeypatch.setattr(search, "QUEUE_BYTES", entries * search._ENTRY_BYTES)
    capped = fc.optimal_grasp(part, 0.005, threads=1)
    assert capped.status == "memory limit" and capped.stats["stopped"] == "memory limit"
    assert capped.quality <= full.quality + 1e-12
    assert capped.upper_bound_global >= full.quality - 1e-12  # the gap holds the optimum
    assert capped.gap == pytest.approx(capped.upper_bound_global - capped.quality, abs=1e-12)
    assert capped.gap > 0


def test_a_part_too_large_for_the_coarsest_table_is_refused(monkeypatch):
    monkeypatch.setattr(search, "TABLE_BYTES", search.table_bytes(60, search.COARSEST))
    with pytest.raises(fc.LimitExceeded, match="usable edges; the best-first search's group"):
        fc.optimal_grasp(star(100, 4), 0.005)
