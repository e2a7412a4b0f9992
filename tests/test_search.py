"""Upper bounds (never below the true Q) and the best-first search (equal to Algorithm 1)."""

from __future__ import annotations

import warnings
from itertools import combinations, combinations_with_replacement, product

import numpy as np
import pytest
from scipy.spatial import ConvexHull

import formclosure as fc
from formclosure.crosscheck import ipopt_contacts
from formclosure.edge.edge_optimal import edge_optimal_contacts_many
from formclosure.geometry.samples import random_edge_sets, random_polygon
from formclosure.model.wrench import sphere_directions
from formclosure.search import branch_and_bound as search
from formclosure.search.bounds import GroupBound, hull_bound, torque_axis_bound
from formclosure.search.kernels import _bounds as bounds_compiled
from formclosure.search.level_test import TIGHTEN_GAP

SETS = random_edge_sets(800, seed=21)
ANGLES = np.array([s[1] for s in SETS])
LO = np.array([s[2] for s in SETS])
HI = np.array([s[3] for s in SETS])


@pytest.fixture(scope="module")
def optima():
    return edge_optimal_contacts_many(ANGLES, LO, HI).quality


def test_hull_bound_is_the_hull_radius_and_above_q(optima):
    hb = hull_bound(ANGLES, LO, HI)
    assert np.all(hb >= optima - 1e-12)
    assert np.all(np.maximum(torque_axis_bound(LO, HI), 0.0) >= hb - 1e-12)
    for k in range(0, 800, 9):  # against an independent convex hull (qhull)
        a = ANGLES[k]
        ends = [np.column_stack([np.cos(a), np.sin(a), t]) for t in (LO[k], HI[k])]
        try:
            equations = ConvexHull(np.concatenate(ends)).equations
            exact = max(0.0, float((-equations[:, 3]).min()))
        except Exception:  # flat hull (e.g. two contacts on one edge and a line)
            exact = 0.0
        assert hb[k] == pytest.approx(exact, abs=1e-9), k


def small_table(seed: int, n: int = 10) -> fc.EdgeTable:
    rng = np.random.default_rng(seed)
    a = np.sort(rng.uniform(0, 2 * np.pi, n))
    lo = rng.uniform(-1.5, 0.5, n)
    return fc.EdgeTable(a, lo, lo + rng.uniform(0.05, 2.0, n))


def node_sets(ranges) -> np.ndarray:
    return search._expand(tuple(tuple(r) for r in ranges))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_group_bounds_are_above_every_set_they_cover(seed):
    table = small_table(seed)
    order = search.cluster_order(table.angles, table.tau_min, table.tau_max)
    a, lo, hi = table.angles[order], table.tau_min[order], table.tau_max[order]
    rng = np.random.default_rng(seed)
    nodes = []
    for _ in range(60):
        cuts = np.sort(rng.choice(np.arange(1, 10), 3, replace=False))
        bounds = [0, *cuts, 10]
        slots = sorted(rng.choice(4, 4))  # ranges repeat when two slots share one
        nodes.append([(bounds[s], bounds[s + 1]) for s in slots])
    ranges = np.array(nodes)
    parent = sphere_directions(16)[rng.integers(0, 16, len(nodes))]
    numpy_bound, _ = search.Bounds(a, lo, hi, "numpy").nodes(ranges, parent, -np.inf)
    compiled_bound, _ = search.Bounds(a, lo, hi, "compiled").nodes(ranges, parent, -np.inf)
    np.testing.assert_allclose(compiled_bound, numpy_bound, atol=1e-12)
    for k, r in enumerate(nodes):
        sets = node_sets(r)
        if len(sets) == 0:
            continue
        q = edge_optimal_contacts_many(a[sets], lo[sets], hi[sets], sets).quality
        assert numpy_bound[k] >= q.max() - 1e-12, (r, numpy_bound[k], q.max())
        assert numpy_bound[k] >= hull_bound(a[sets], lo[sets], hi[sets]).max() - 1e-12


def _random_nodes(rng, n: int, count: int, widest: int) -> list:
    """Nodes of ``n`` edges: four ranges (repeats when slots share one) of at most ``widest``."""
    nodes = []
    while len(nodes) < count:
        cuts = np.sort(rng.choice(np.arange(1, n), 3, replace=False))
        bounds = [int(rng.integers(max(0, cuts[0] - widest), cuts[0])), *cuts]
        bounds.append(int(rng.integers(cuts[2] + 1, min(n, cuts[2] + widest) + 1)))
        node = [(bounds[s], bounds[s + 1]) for s in sorted(rng.choice(4, 4))]
        if max(e - s for s, e in node) <= widest:
            nodes.append(node)
    return nodes


@pytest.mark.parametrize("seed", [1, 2])
def test_the_cover_test_excludes_only_nodes_below_the_level(seed):
    """A node the cover test excludes has no set with r(H) (so Q) above the level; on nodes of
    at most three edges a group (where it never gives up) it is exact against a brute force over
    every choice of one edge per group; the compiled test gives the same answers."""
    table = small_table(seed, n=40)
    order = search.cluster_order(table.angles, table.tau_min, table.tau_max)
    a, lo, hi = table.angles[order], table.tau_min[order], table.tau_max[order]
    numpy_side, compiled_side = (search.Bounds(a, lo, hi, b) for b in ("numpy", "compiled"))
    rng = np.random.default_rng(seed)
    nodes = _random_nodes(rng, 40, 120, 3) + _random_nodes(rng, 40, 80, 12)
    ranges = np.array(nodes)
    support = numpy_side.groups.table[0]  # (E, K): each edge's support in each grid direction
    for level in (0.2, 0.4, 0.6):
        cut = numpy_side.excluded(ranges, level)
        assert np.array_equal(compiled_side.excluded(ranges, level), cut)
        assert 0 < cut.sum() < len(nodes), level
        for k, node in enumerate(nodes):
            sets = node_sets(node)
            r_h = hull_bound(a[sets], lo[sets], hi[sets]).max() if len(sets) else 0.0
            if cut[k]:
                assert r_h <= level + 1e-12, (node, level, r_h)
            if max(e - s for s, e in node) <= 3:  # exact
                covers = any(
                    np.all(np.any(support[list(choice)] > level, axis=0))
                    for choice in product(*(range(s, e) for s, e in node))
                )
                assert cut[k] == (not covers), (node, level)
    # what a single direction cannot see: nodes the group bound keeps, the cover test drops
    bound, _ = numpy_side.nodes(ranges, np.tile([0.0, 0.0, 1.0], (len(nodes), 1)), -np.inf)
    assert np.any(numpy_side.excluded(ranges, 0.4) & (bound > 0.4))


@pytest.mark.parametrize("n", [1, 2, 7, 64, 301])
def test_cluster_order_is_a_kd_tree_of_the_halving(n):
    """Every range the search's halving makes is split by the coordinate of its largest
    spread: the left half is not beyond the right half there (ties included)."""
    rng = np.random.default_rng(n)
    a = rng.uniform(0, 2 * np.pi, n)
    lo = np.round(rng.uniform(-1, 0, n), 1)  # ties
    hi = lo + rng.uniform(0, 1, n)
    order = search.cluster_order(a, lo, hi)
    assert sorted(order) == list(range(n))
    np.testing.assert_array_equal(search.cluster_order(a, lo, hi, compiled=True), order)
    features = np.column_stack([np.cos(a), np.sin(a), lo, hi])[order]
    stack = [(0, n)]
    while stack:
        start, stop = stack.pop()
        if stop - start <= 1:
            continue
        mid = start + (stop - start) // 2
        coord = int(np.argmax(np.ptp(features[start:stop], axis=0)))
        assert features[start:mid, coord].max() <= features[mid:stop, coord].min()
        stack += [(start, mid), (mid, stop)]


@pytest.mark.parametrize("n", [1, 2, 7, 64, 301])
def test_compiled_support_table_equals_numpy(n):
    """The group bound's table of range maxima, built in one compiled pass: the same values."""
    rng = np.random.default_rng(n)
    a = rng.uniform(0, 2 * np.pi, n)
    lo = rng.uniform(-1, 0, n)
    hi = lo + np.where(rng.uniform(size=n) < 0.2, 0.0, rng.uniform(0, 1, n))
    ref = GroupBound(a, lo, hi, search._DIRECTIONS)
    fast = GroupBound(a, lo, hi, search._DIRECTIONS, compiled=True)
    np.testing.assert_array_equal(fast.table, ref.table)


def test_compiled_group_bounds_follow_numpy_on_nodes_of_many_edges():
    """Nodes of up to 32 edges (all refined), each slot a range or a repeat: the compiled
    kernel's pattern search looks only at the segments near the support, the NumPy one at
    all of them; the bounds and directions agree, with and without a level to prune at."""
    table = small_table(11, n=48)
    order = search.cluster_order(table.angles, table.tau_min, table.tau_max)
    a, lo, hi = table.angles[order], table.tau_min[order], table.tau_max[order]
    rng = np.random.default_rng(11)
    nodes = []
    while len(nodes) < 200:
        cuts = np.sort(rng.choice(np.arange(1, 48), 3, replace=False))
        bounds = [int(rng.integers(0, cuts[0])), *cuts, int(rng.integers(cuts[2] + 1, 49))]
        node = [(bounds[s], bounds[s + 1]) for s in sorted(rng.choice(4, 4))]
        if sum(e - s for s, e in dict.fromkeys(node)) <= 32:
            nodes.append(node)
    ranges = np.array(nodes)
    parent = sphere_directions(16)[rng.integers(0, 16, len(nodes))]
    numpy_side, compiled_side = (search.Bounds(a, lo, hi, b) for b in ("numpy", "compiled"))
    want, _ = numpy_side.nodes(ranges, parent, -np.inf)
    got, direction = compiled_side.nodes(ranges, parent, -np.inf)
    np.testing.assert_allclose(got, want, atol=1e-12)
    # the direction found gives the bound: the support of the node's segments there
    points = compiled_side.groups.points
    for k, node in enumerate(nodes):
        edges = sorted(set().union(*(range(*r) for r in node)))
        support = (points[edges] @ direction[k]).max()
        assert max(support, 0.0) == pytest.approx(got[k], abs=1e-12)
    # at a level: cut below it exactly where the NumPy bound is, the same bound elsewhere
    level = float(np.median(want))
    numpy_cut, _ = numpy_side.nodes(ranges, parent, level)
    compiled_cut, _ = compiled_side.nodes(ranges, parent, level)
    assert np.array_equal(compiled_cut <= level, numpy_cut <= level)
    above = numpy_cut > level
    assert 0 < above.sum() < len(nodes)
    np.testing.assert_allclose(compiled_cut[above], numpy_cut[above], atol=1e-12)


def test_compiled_set_bounds_and_expansion_follow_numpy():
    table = small_table(7, n=14)
    a, lo, hi = table.angles, table.tau_min, table.tau_max
    numpy_side = search.Bounds(a, lo, hi, "numpy")
    compiled_side = search.Bounds(a, lo, hi, "compiled")
    sets = np.array([c for c in combinations_with_replacement(range(14), 4)])
    sets = sets[1 + (np.diff(sets, axis=1) != 0).sum(axis=1) >= 3]
    hull = numpy_side.sets(sets, np.inf)  # no level: r(H) alone
    np.testing.assert_allclose(hull, hull_bound(a[sets], lo[sets], hi[sets]), atol=1e-15)
    compiled_hull = np.empty(len(sets))
    bounds_compiled.hull_bounds(a, compiled_side.groups.points, sets, compiled_hull)
    np.testing.assert_allclose(compiled_hull, hull, atol=1e-15)
    for level in (np.inf, 0.0, float(np.median(hull[hull > 0])), 0.5 * hull.max()):
        got, want = compiled_side.sets(sets, level), numpy_side.sets(sets, level)
        dropped = want <= level  # (the compiled kernel stops at a bound that shows it)
        assert np.array_equal(got <= level, dropped)
        np.testing.assert_allclose(got[~dropped], want[~dropped], atol=1e-13)
        # a set is cut to the level where the level test proves it below the level; a set
        # kept above it only to a higher level the test proves, where r(H) was loose
        cut = hull > want
        assert np.all(want >= np.minimum(hull, level))
        if np.isfinite(level):
            below = numpy_side.below(sets, level)
            assert np.array_equal(want[cut] == level, below[cut])
            assert np.array_equal(cut & (want == level), (hull > level) & below)
            assert np.array_equal(compiled_side.below(sets, level), below)
            assert 0 < cut.sum() or level == 0.0
            raised = np.flatnonzero(cut & (want > level))
            assert np.all(hull[raised] - level > TIGHTEN_GAP * hull[raised])
            assert numpy_side.below(sets[raised], want[raised]).all()
    nodes = [((0, 3), (3, 6), (6, 10), (10, 14)), ((0, 7), (0, 7), (7, 14), (7, 14))]
    up = np.array([[0.0, 0.0, 1.0], [0.3, 0.1, 0.9]])
    for prune in (-np.inf, 0.3):
        got = compiled_side.expand(nodes, up, prune)
        want = numpy_side.expand(nodes, up, prune)
        assert np.array_equal(np.sort(got, axis=0), np.sort(want, axis=0))
    assert len(compiled_side.expand(nodes, up, -np.inf)) == sum(len(node_sets(r)) for r in nodes)


def parts():
    """Random parts of 4-24 edges, rectangles, regular polygons and parts with parallel
    edges (a hexagon, an L-shape, a notched plate)."""
    rng = np.random.default_rng(17)
    out = [random_polygon(rng, n, convex=n % 3 == 0, scale=1.0) for n in (4, 7, 11, 16, 24)]
    out.append(np.array([(0, 0), (3, 0), (3, 1), (0, 1)], float))
    for n in (5, 8, 12):
        t = 2 * np.pi * np.arange(n) / n
        out.append(np.column_stack([np.cos(t), np.sin(t)]))
    out.append(np.array([(0, 0), (4, 0), (4, 1), (1, 1), (1, 3), (0, 3)], float))
    out.append(np.array([(0, 0), (6, 0), (6, 4), (4, 4), (4, 3), (2, 3), (2, 4), (0, 4)], float))
    return out


@pytest.mark.parametrize("k", range(11))
@pytest.mark.filterwarnings("ignore::formclosure.GeometryWarning")
def test_best_first_equals_the_paper_rule(k):
    v = parts()[k]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fc.GeometryWarning)
        part = fc.Polygon(v)
    margin = 0.02 * np.ptp(v, axis=0).max()
    paper = fc.optimal_grasp(part, margin, "radius", search="paper")
    best = fc.optimal_grasp(part, margin, "radius")
    assert best.quality == pytest.approx(paper.quality, abs=1e-9)
    assert best.status == "optimal" and best.gap <= 1e-9
    assert best.upper_bound_global >= best.quality
    assert best.stats["solved"] <= paper.stats["solved"] + 16
    table = part.edge_table(margin, "radius")
    for bands in (False, True):  # the branch and bound, and the band search (the default here)
        numpy_run = search.best_first(table, _solver(part, margin), backend="numpy", bands=bands)
        assert numpy_run.quality == pytest.approx(best.quality, abs=1e-12)
        assert numpy_run.upper_bound_global <= numpy_run.quality + 1e-9
        compiled_run = search.best_first(
            table, _solver(part, margin), backend="compiled", bands=bands
        )
        assert compiled_run.upper_bound_global <= compiled_run.quality + 1e-9
        if k < 5:  # the same steps (a regular polygon's equal bounds may differ in the last bit)
            assert compiled_run.stats == numpy_run.stats
    again = fc.optimal_grasp(part, margin, "radius")
    assert again.edges == best.edges  # deterministic


def _solver(part, margin):
    from formclosure.search.object_optimal import _solver as make

    return make(part.edge_table(margin, "radius"), "analytic")


@pytest.mark.parametrize("bands", [False, True])
@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_a_known_quality_starts_the_search_as_its_incumbent(backend, bands):
    part = fc.Polygon(random_polygon(np.random.default_rng(2), 20, convex=False, scale=1.0))
    table, solve = part.edge_table(0.01, "radius"), _solver(part, 0.01)
    full = search.best_first(table, solve, backend=backend, bands=bands)
    # the optimum handed in: nothing beats it, the proof stands, fewer sets are solved
    proof = search.best_first(table, solve, backend=backend, known=full.quality, bands=bands)
    assert proof.best_set is None and proof.finished and proof.quality == full.quality
    assert proof.upper_bound_global <= full.quality + 1e-9
    assert proof.stats.solved < full.stats.solved
    # a quality just below it: the search still finds the optimal set
    below = search.best_first(table, solve, backend=backend, known=full.quality - 1e-3, bands=bands)
    assert below.best_set == full.best_set and below.quality == full.quality


def _d_shape(n: int) -> fc.Polygon:
    """A disc with one flat (a D-shaped shaft), the arc in ``n - 1`` edges."""
    start, stop = np.pi - np.arcsin(0.8), 2 * np.pi + np.arcsin(0.8)
    t = np.linspace(start, stop, n)
    return fc.Polygon(np.column_stack([np.cos(t), np.sin(t)]))


def test_datum_sets_have_two_contacts_on_the_widest_edge():
    rng = np.random.default_rng(4)
    for n in (4, 5, 13):
        lo = -rng.uniform(0.1, 1.0, n)
        hi = rng.uniform(0.1, 1.0, n)
        datum = int(np.argmax(hi - lo))
        got = np.concatenate(list(search.datum_sets(lo, hi)))
        others = [e for e in range(n) if e != datum]
        want = [sorted([datum, datum, a, b]) for a, b in combinations(others, 2)]
        assert got.tolist() == want


def test_the_datum_sets_give_a_flat_on_an_arc_its_incumbent_early():
    """On a D shape the dives follow loose hull radii into sets with one contact on the flat
    (Q ~ 0.01) for most of the search; two contacts on the datum edge (the flat) find a
    near-optimal grasp within the first few per cent of the bounds (87 % without)."""
    part = _d_shape(80)
    table = part.edge_table(0.0, "radius")
    for backend in ("numpy", "compiled"):
        seen = []
        r = search.best_first(table, _solver(part, 0.0), progress=seen.append, backend=backend)
        assert r.finished and r.upper_bound_global <= r.quality + 1e-9
        early = next(s["bounded"] for s in seen if s["quality"] >= 0.99 * r.quality)
        assert early <= 0.2 * r.stats.bounded, (backend, early, r.stats.bounded)


def test_loose_hull_radii_are_tightened_and_not_solved_first():
    """On a D shape one contact on the flat and three on the arc give hull radii above the
    optimum (two contacts on the flat) but a tiny Q; their bounds come down to levels the
    test proves, so the search does not solve them first (797 sets solved at 80 edges
    without it, 20 with it).  Both queues take the same path."""
    part = _d_shape(80)
    table = part.edge_table(0.0, "radius")
    r = search.best_first(table, _solver(part, 0.0))
    assert r.finished and r.upper_bound_global <= r.quality + 1e-9
    assert r.stats.solved <= 60
    assert list(r.best_set).count(len(table) - 1) == 2  # two contacts on the flat
    q_ip, _, _ = ipopt_contacts(
        table.angles[list(r.best_set)],
        table.tau_min[list(r.best_set)],
        table.tau_max[list(r.best_set)],
    )
    assert r.quality == pytest.approx(q_ip, abs=1e-8)
    small = _d_shape(40)
    table = small.edge_table(0.0, "radius")
    runs = [
        search.best_first(table, _solver(small, 0.0), backend=b, bands=False)
        for b in ("numpy", "compiled")
    ]
    assert runs[0].stats == runs[1].stats and runs[0].best_set == runs[1].best_set


def test_time_limit_reports_a_certified_gap():
    rng = np.random.default_rng(5)  # a part whose proof takes seconds (300 edges: < 0.5 s)
    part = fc.Polygon(random_polygon(rng, 1000, convex=False, scale=1.0))
    r = fc.optimal_grasp(part, 0.0005, "radius", time_limit=0.5)
    assert r.status.startswith("time limit")
    assert r.upper_bound_global > r.quality + 1e-9 and np.isfinite(r.upper_bound_global)
    assert r.gap == pytest.approx(r.upper_bound_global - r.quality)
    if r.form_closure:  # what was found is a real grasp of that quality
        assert fc.quality([c.angle for c in r.contacts], r.torques) == pytest.approx(r.quality)
    with pytest.raises(ValueError, match="time_limit"):
        fc.optimal_grasp(part, 0.0005, "radius", time_limit=0)
    with pytest.raises(ValueError, match="search must be"):
        fc.optimal_grasp(part, 0.0005, "radius", search="random")


def test_progress_reports_incumbent_and_bound():
    rng = np.random.default_rng(3)
    part = fc.Polygon(random_polygon(rng, 40, convex=False, scale=1.0))
    seen = []
    r = fc.optimal_grasp(part, 0.005, "radius", progress=seen.append)
    assert seen and all(s["upper_bound"] >= s["quality"] - 1e-12 for s in seen)
    assert seen[-1]["quality"] == pytest.approx(r.quality)
    assert [s["quality"] for s in seen] == sorted(s["quality"] for s in seen)


def test_a_few_popped_sets_wait_for_the_children_of_a_node_above_them():
    """Sets popped under a node with a higher bound wait until that node is split, so one
    solver call takes them with the sets its children bring (6 calls on this part before)."""
    rng = np.random.default_rng(5)
    part = [fc.Polygon(random_polygon(rng, n, convex=False, scale=1.0)) for n in (8, 16, 32)][2]
    table, calls = part.edge_table(0.005, "radius"), []

    def solve(sets, cutoff=None):
        calls.append(len(sets))
        return _solver(part, 0.005)(sets, cutoff)

    r = search.best_first(table, solve, bands=False)
    assert r.finished and r.upper_bound_global <= r.quality + 1e-9
    assert len(calls) <= 4 and sum(calls) == r.stats.solved
    paper = fc.optimal_grasp(part, 0.005, "radius", search="paper")
    assert r.quality == pytest.approx(paper.quality, abs=1e-9)


@pytest.mark.parametrize("bands", [False, True])
@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_an_interrupt_mid_round_keeps_the_proof(backend, bands):
    """Ctrl-C while the popped sets are being solved: what the round took off the queue stays
    in the certified bound, which must not fall below the true optimum."""
    rng = np.random.default_rng(11)
    part = fc.Polygon(random_polygon(rng, 40, convex=False, scale=1.0))
    table = part.edge_table(0.005, "radius")
    counted = []

    def count(sets, cutoff=None):
        counted.append(len(sets))
        return _solver(part, 0.005)(sets, cutoff)

    full = search.best_first(table, count, backend=backend, bands=bands)
    for stop_at in range(1, min(len(counted), 3) + 1):
        calls = []

        def solve(sets, cutoff=None, stop_at=stop_at, calls=calls):
            calls.append(len(sets))
            if len(calls) == stop_at:
                raise KeyboardInterrupt
            return _solver(part, 0.005)(sets, cutoff)

        r = search.best_first(table, solve, backend=backend, bands=bands)
        assert not r.finished and r.stopped == "interrupted"
        assert r.upper_bound_global >= full.quality - 1e-12
        assert r.quality <= full.quality + 1e-12
