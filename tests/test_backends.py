"""The whole-part search under both backends: the NumPy reference (``FORMCLOSURE_BACKEND=numpy``)
solves every part the compiled core solves, with the same optimum, the same edges and the same
search statistics; a time limit gives a certified gap in both."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

import formclosure as fc
from formclosure.base.backend import backend_in_use
from formclosure.geometry.samples import random_polygon

BACKENDS = ("numpy", "compiled")
PAPER = json.loads(
    (Path(__file__).resolve().parent.parent / "examples" / "paper_object.json").read_text()
)["vertices"]


def _part(n: int, seed: int) -> fc.Polygon:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fc.GeometryWarning)
        return fc.Polygon(random_polygon(np.random.default_rng(seed), n, convex=False, scale=1.0))


def _solve(monkeypatch, backend: str, part, **kw):
    monkeypatch.setenv("FORMCLOSURE_BACKEND", backend)
    assert backend_in_use() == backend
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fc.GeometryWarning)
        return fc.optimal_grasp(part, margin=0.005, **kw)


# 32 edges: the band search; 80: the branch and bound; 256 (seed 6, ~40 s in NumPy): the size
# at which the NumPy backend once crashed in the structure Newton step (an empty batch)
@pytest.mark.parametrize(("n", "seed"), [(32, 32), (80, 80), (256, 6)])
def test_numpy_and_compiled_prove_the_same_optimum_with_the_same_steps(monkeypatch, n, seed):
    part = _part(n, seed)
    got = {b: _solve(monkeypatch, b, part) for b in BACKENDS}
    ref, fast = got["numpy"], got["compiled"]
    assert ref.status == fast.status == "optimal"
    assert ref.quality == pytest.approx(fast.quality, abs=1e-12)
    assert ref.edges == fast.edges
    assert ref.stats == fast.stats
    assert ref.upper_bound_global == pytest.approx(fast.upper_bound_global, abs=1e-12)
    np.testing.assert_allclose(ref.torques, fast.torques, atol=1e-9)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_time_limit_gives_a_certified_gap_in_both_backends(monkeypatch, backend):
    part = _part(256, 6)
    optimum = _solve(monkeypatch, "compiled", part).quality
    stopped = _solve(monkeypatch, backend, part, time_limit=0.05)
    assert stopped.status.startswith("time limit"), stopped.status
    assert stopped.upper_bound_global >= optimum - 1e-12
    assert stopped.quality <= optimum + 1e-12
    assert stopped.gap == pytest.approx(stopped.upper_bound_global - stopped.quality)


@pytest.mark.parametrize(("n", "k"), [(0, 3), (12, 4), (32, 3)])
def test_frictional_searches_take_the_same_steps_in_both_backends(monkeypatch, n, k):
    """With friction (mu 0.5): the compiled ball radius and certificate programme against
    the NumPy radius and SciPy's HiGHS, on the paper's part (n = 0) and random stars."""
    part = fc.Polygon(PAPER) if n == 0 else _part(n, n)
    got = {b: _solve(monkeypatch, b, part, friction=0.5, contacts=k) for b in BACKENDS}
    ref, fast = got["numpy"], got["compiled"]
    assert ref.status == fast.status == "optimal"
    assert ref.quality == pytest.approx(fast.quality, abs=1e-12)
    assert ref.edges == fast.edges
    assert ref.stats == fast.stats
