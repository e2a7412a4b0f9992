"""The search's per-set level test: it never excludes a set that reaches the level."""

from __future__ import annotations

import numpy as np

from formclosure.crosscheck import ipopt_contacts
from formclosure.edge.edge_optimal import edge_optimal_contacts_many
from formclosure.geometry.samples import random_edge_sets
from formclosure.model.wrench import face_distances
from formclosure.search.bounds import hull_bound
from formclosure.search.kernels import _bounds as bounds_compiled
from formclosure.search.level_test import TIGHTEN_GAP, below_level, tightened

SETS = random_edge_sets(1500, seed=21)
ANGLES = np.array([s[1] for s in SETS])
LO = np.array([s[2] for s in SETS])
HI = np.array([s[3] for s in SETS])
# small boxes, as on parts of many short edges (where the test is meant to do its work)
CENTRE = 0.5 * (LO + HI)
SMALL_LO, SMALL_HI = CENTRE - 0.05 * (HI - LO), CENTRE + 0.05 * (HI - LO)


def _compiled(angles, lo, hi, level):
    out = np.empty(angles.shape[0], dtype=bool)
    bounds_compiled.below_level_all(angles, lo, hi, np.asarray(level, dtype=float), out)
    return out


def test_never_excludes_a_set_at_or_below_its_optimum():
    for lo, hi in ((LO, HI), (SMALL_LO, SMALL_HI)):
        q = edge_optimal_contacts_many(ANGLES, lo, hi).quality
        closure = q > 0
        for below in (0.0, 1e-9, 1e-4, 0.1):
            level = np.maximum(q - below, 1e-9)[closure]
            assert not below_level(ANGLES[closure], lo[closure], hi[closure], level).any()
            assert not _compiled(ANGLES[closure], lo[closure], hi[closure], level).any()


def test_never_excludes_a_set_that_ipopt_or_a_sampled_grasp_reaches():
    """Independently of the analytic solver: IPOPT's optimum and random torques in the box."""
    rng = np.random.default_rng(4)
    for k in range(0, 300, 3):
        q_ip, _, _ = ipopt_contacts(ANGLES[k], LO[k], HI[k])
        tau = rng.uniform(LO[k], HI[k], size=(200, 4))
        sampled = max(max(face_distances(ANGLES[k], t, c).min() for c in (1, -1)) for t in tau)
        for q in (q_ip, sampled):
            if q > 1e-9:
                assert not below_level(ANGLES[k : k + 1], LO[k : k + 1], HI[k : k + 1], q)[0], k


def test_excludes_sets_well_below_the_level_and_compiled_agrees():
    """The test must be able to exclude: above the optimum, most sets go (small boxes: all
    but a few), and the compiled kernel decides every set as the NumPy reference does."""
    for lo, hi, share in ((LO, HI, 0.5), (SMALL_LO, SMALL_HI, 0.95)):
        q = edge_optimal_contacts_many(ANGLES, lo, hi).quality
        closure = q > 0
        level = q[closure] + 0.05
        ref = below_level(ANGLES[closure], lo[closure], hi[closure], level)
        assert ref.mean() > share
        fast = _compiled(ANGLES[closure], lo[closure], hi[closure], level)
        assert np.array_equal(ref, fast)


def test_tightened_bounds_stay_above_the_optimum_and_tighten_loose_hulls():
    """A tightened bound is a level the test proves: never below the set's optimum, above the
    incumbent, at most r(H); a hull radius far above its optimum comes down (on these random
    sets few are; the D shape in test_search shows what it does to a search)."""
    for lo, hi in ((LO, HI), (SMALL_LO, SMALL_HI)):
        q = edge_optimal_contacts_many(ANGLES, lo, hi).quality
        hull = hull_bound(ANGLES, lo, hi)
        for incumbent in (1e-9, 0.02, 0.1):
            keep = (hull > incumbent) & ~below_level(ANGLES, lo, hi, incumbent)
            bound = tightened(ANGLES[keep], lo[keep], hi[keep], incumbent, hull[keep])
            assert np.all(bound >= q[keep] - 1e-12)
            assert np.all(bound > incumbent) and np.all(bound <= hull[keep])
            loose = hull[keep] - incumbent > TIGHTEN_GAP * hull[keep]
            if lo is SMALL_LO and incumbent == 0.02:
                # the hulls far above their optimum come down
                far = loose & (hull[keep] > 2.0 * q[keep] + 0.05)
                assert (bound[far] < hull[keep][far]).mean() > 0.5
