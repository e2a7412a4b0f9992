"""The band search: its listing of covering sets (exact) and its proofs (equal to the branch
and bound and to Algorithm 1)."""

from __future__ import annotations

import warnings
from itertools import combinations_with_replacement

import numpy as np
import pytest

import formclosure as fc
from formclosure.geometry.samples import random_polygon
from formclosure.search import bands
from formclosure.search import branch_and_bound as search
from formclosure.search.bounds import hull_bound
from formclosure.search.kernels import _bounds as bounds_compiled
from formclosure.search.object_optimal import _solver as make_solver


def _brute_force(covers: np.ndarray) -> np.ndarray:
    """Every candidate set (at least three distinct edges) whose edges cover every column of
    ``covers (E, K)``, in lexicographic order."""
    rows = [
        s
        for s in combinations_with_replacement(range(covers.shape[0]), 4)
        if len(set(s)) >= 3 and covers[list(s)].any(axis=0).all()
    ]
    return np.array(rows, dtype=np.int64).reshape(-1, 4)


def _masks(covers: np.ndarray) -> tuple[list[int], int]:
    bits = np.packbits(covers, axis=1, bitorder="little")
    return [int.from_bytes(r.tobytes(), "little") for r in bits], (1 << covers.shape[1]) - 1


def _compiled(support: np.ndarray, level: float, limit: int = bands.BAND_SETS):
    out, counters = np.empty((1 << 14, 4), dtype=np.int64), np.zeros(2, dtype=np.int64)
    bounds_compiled.covering_sets(support, level, limit, out, counters)
    return out[: min(int(counters[0]), len(out))], int(counters[1]), int(counters[0])


def _lex(rows: np.ndarray) -> np.ndarray:
    return rows[np.lexsort(rows.T[::-1])]


@pytest.mark.parametrize("seed", range(6))
def test_covering_sets_are_exactly_the_sets_whose_edges_cover_the_grid(seed):
    """Against a brute force over every candidate set, on random supports (3-14 edges, some
    directions covered by few edges, some edges covering everything); each set once; the
    compiled kernel lists the same rows in the same order after the same number of nodes."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 15))
    support = rng.uniform(0.0, 1.0, (n, 70)) ** rng.uniform(0.3, 3.0)
    if seed % 2:
        support[0] = 2.0  # an edge that covers every direction: completions of one pick
    for level in (0.3, 0.6, 0.8, 0.95):
        covers = support > level
        want = _brute_force(covers)
        rows, nodes = bands.covering_sets(*_masks(covers))
        assert len({tuple(r) for r in rows}) == len(rows)  # no set twice
        np.testing.assert_array_equal(_lex(rows), want)
        fast, fast_nodes, total = _compiled(support, level)
        np.testing.assert_array_equal(fast, rows)
        assert fast_nodes == nodes and total == len(rows)


@pytest.mark.parametrize("directions", [1, 63, 64, 131])
def test_the_compiled_listing_reads_nan_ties_and_partial_blocks_as_the_reference(directions):
    """The compiled listing reads its directions 64 to a block (two at a time by SSE2, the odd
    one alone): supports that are NaN (covering nothing), equal to the level (not above it)
    and grids that end inside a block list the reference's rows."""
    rng = np.random.default_rng(directions)
    support = rng.uniform(0.0, 1.0, (9, directions)) ** 0.25  # (most edges cover most)
    support[rng.uniform(size=support.shape) < 0.1] = np.nan
    level = 0.5
    support[rng.uniform(size=support.shape) < 0.1] = level
    support[0, ::2] = 2.0  # every other direction covered by one edge
    covers = support > level
    rows, nodes = bands.covering_sets(*_masks(covers))
    assert len(rows) > 0  # (some sets cover the grid)
    np.testing.assert_array_equal(_lex(rows), _brute_force(covers))
    fast, fast_nodes, total = _compiled(support, level)
    np.testing.assert_array_equal(fast, rows)
    assert fast_nodes == nodes and total == len(rows)


def test_covering_sets_stop_past_their_limit():
    support = np.random.default_rng(3).uniform(0.0, 1.0, (12, 40))
    full, _ = bands.covering_sets(*_masks(support > 0.3))
    assert len(full) > 60
    rows, nodes = bands.covering_sets(*_masks(support > 0.3), limit=50)
    fast, fast_nodes, total = _compiled(support, 0.3, limit=50)
    assert 50 < len(rows) < len(full) and total == len(rows) and fast_nodes == nodes
    np.testing.assert_array_equal(fast, rows)


def test_a_band_holds_every_set_above_its_level():
    """On a 20-edge part at levels around its optimum: every set whose r(H) is above the
    level is in the band (the cover test is exact for single sets up to the grid)."""
    part = fc.Polygon(random_polygon(np.random.default_rng(8), 20, convex=False, scale=1.0))
    table = part.edge_table(0.005, "radius")
    b = search.Bounds(table.angles, table.tau_min, table.tau_max, "numpy", ranges=False)
    every = _brute_force(np.ones((len(table), 1), dtype=bool))
    r_h = hull_bound(table.angles[every], table.tau_min[every], table.tau_max[every])
    q = fc.optimal_grasp(part, 0.005, "radius", search="paper").quality
    for level in (0.7 * q, q, 1.1 * q):
        rows, _ = bands.covering_sets(
            b.groups.cover_masks(level), (1 << b.groups.directions.shape[0]) - 1
        )
        listed = {tuple(r) for r in rows}
        above = {tuple(s) for s in every[r_h > level]}
        assert above <= listed and len(listed) < len(every) / 4, level


def _part(n: int, seed: int = 5) -> fc.Polygon:
    return fc.Polygon(random_polygon(np.random.default_rng(seed), n, convex=False, scale=1.0))


@pytest.mark.parametrize("n", [12, 32, 64])
def test_the_band_search_proves_the_branch_and_bounds_optimum(n):
    """The same optimum as the branch and bound, proven, with far fewer sets bounded; the
    NumPy reference and the compiled kernels take the same steps."""
    part = _part(n)
    table = part.edge_table(0.005, "radius")
    solve = make_solver(table, "analytic")
    tree = search.best_first(table, solve, bands=False)
    band = search.best_first(table, solve, bands=True)
    assert band.finished and band.upper_bound_global <= band.quality + 1e-9
    assert band.quality == pytest.approx(tree.quality, abs=1e-9)
    assert band.stats.bounded < tree.stats.bounded
    if n <= 32:
        reference = search.best_first(table, solve, bands=True, backend="numpy")
        assert reference.stats == band.stats and reference.best_set == band.best_set


@pytest.mark.parametrize("buffer", [1, 4, 40])
def test_the_compiled_band_search_takes_the_references_steps_whatever_its_buffers(
    monkeypatch, buffer
):
    """Bands larger than the compiled listing's buffers are listed again with room for them
    (``band_descent`` stops there without counting the band): the same bands, nodes, sets
    bounded and solved as the NumPy reference, and the same best set."""
    part = _part(32)
    table = part.edge_table(0.005, "radius")
    solve = make_solver(table, "analytic")
    reference = search.best_first(table, solve, bands=True, backend="numpy")
    monkeypatch.setattr(bands, "BUFFER_SETS", buffer)
    got = search.best_first(table, solve, bands=True)
    assert got.stats == reference.stats and got.best_set == reference.best_set
    assert got.stats.rounds >= 2  # the empty bands at the top, then the one with sets


@pytest.mark.parametrize("limit", [3, 140])
def test_a_band_too_large_hands_over_to_the_branch_and_bound(monkeypatch, limit):
    """With small bands allowed the search hands over, at the first band with sets (3) or
    after solving one whose best set falls short of its level, so that the next band, at the
    incumbent, is too large (140 on this part: bands of 128 and 146 sets); the branch and
    bound goes on from that incumbent to the same proven optimum."""
    part = _part(32, seed=14)
    table = part.edge_table(0.005, "radius")
    solve = make_solver(table, "analytic")
    want = search.best_first(table, solve, bands=False)
    outcomes = []
    run = bands.BandSearch.run

    def spy(self, expired):
        outcomes.append((run(self, expired), self.incumbent()))
        return outcomes[-1][0]

    monkeypatch.setattr(bands, "BAND_SETS", limit)
    monkeypatch.setattr(bands.BandSearch, "run", spy)
    got = search.best_first(table, solve, bands=True)
    ((outcome, incumbent),) = outcomes
    assert outcome == "handed over" and (incumbent > 0.0) == (limit == 140)
    assert got.finished and got.upper_bound_global <= got.quality + 1e-9
    assert got.quality == pytest.approx(want.quality, abs=1e-9)


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_the_band_search_stops_at_its_time_limit_with_a_certified_bound(backend):
    part = _part(40, seed=3)
    table = part.edge_table(0.005, "radius")
    solve = make_solver(table, "analytic")
    full = search.best_first(table, solve, bands=True, backend=backend)
    stopped = search.best_first(table, solve, bands=True, backend=backend, time_limit=1e-9)
    assert not stopped.finished and stopped.stopped == "time limit"
    assert stopped.upper_bound_global >= full.quality and stopped.best_set is None
    r = fc.optimal_grasp(part, 0.005, "radius", time_limit=1e-9)
    assert r.status.startswith("time limit") and r.upper_bound_global >= full.quality


@pytest.mark.filterwarnings("ignore::formclosure.GeometryWarning")
def test_the_band_search_proves_a_triangle_with_two_contacts_on_one_edge():
    """Three edges: the only candidate sets double one edge; the band search alone proves
    Algorithm 1's optimum."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fc.GeometryWarning)
        tri = fc.Polygon([(0, 0), (1, 0), (0, 1)])
    table = tri.edge_table(0.0, "radius")
    r = search.best_first(table, make_solver(table, "analytic"), bands=True)
    assert r.finished and r.stats.nodes > 0 and len(set(r.best_set)) == 3
    paper = fc.optimal_grasp(tri, 0.0, "radius", search="paper")
    assert paper.quality > 0.0 and r.quality == pytest.approx(paper.quality, abs=1e-12)
    assert r.upper_bound_global <= r.quality + 1e-9


def test_the_band_search_refuses_parts_beyond_its_word_of_edges():
    """Forced on a part of more than 64 edges (the compiled listing's one 64-bit word), it
    says so; by default such a part goes to the branch and bound alone."""
    part = _part(80)
    table = part.edge_table(0.005, "radius")
    solve = make_solver(table, "analytic")
    with pytest.raises(ValueError, match="at most 64 edges, the table has 80"):
        search.best_first(table, solve, bands=True)
    r = search.best_first(table, solve)
    assert r.finished and r.stats.rounds > 0 and r.upper_bound_global <= r.quality + 1e-9
