"""Shared fixtures: the paper's Fig. 6 table and seeded random edge sets."""

from __future__ import annotations

import numpy as np
import pytest

import formclosure as fc

FIG6 = {
    "angles": [0.0, 4.9574, 5.9160, 3.7002, 2.7744, 4.1123, 1.5708, 0.7854],
    "tau_min": [-0.5979, 0.0179, -2.1544, 0.8559, 0.2943, -2.4130, -0.5539, -0.6937],
    "tau_max": [0.3021, 1.1548, -0.8615, 1.6993, 1.5872, -0.2108, 2.1461, 0.3376],
}


@pytest.fixture(scope="session")
def fig6() -> fc.EdgeTable:
    return fc.EdgeTable(FIG6["angles"], FIG6["tau_min"], FIG6["tau_max"])


KINDS = (
    "two on one edge",
    "opposite pair",
    "two opposite pairs",
    "narrow ranges",
    "wide ranges",
    "general",
    "two on one edge",
    "opposite pair",
    "general",
    "any directions",
)


def random_edge_sets(n: int, seed: int) -> list[tuple[str, np.ndarray, np.ndarray, np.ndarray]]:
    """Seeded edge sets (kind, angles, tau_min, tau_max) covering the degenerate cases."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        kind = KINDS[k % len(KINDS)]
        while True:
            a = rng.uniform(0.0, 2.0 * np.pi, 4)
            if kind == "any directions":
                break
            s = np.sort(a)
            if np.max(np.diff(np.append(s, s[0] + 2 * np.pi))) < np.pi:
                break
        lo = rng.uniform(-1.5, 0.5, 4)
        hi = lo + rng.uniform(0.05, 2.5, 4)
        if kind == "two on one edge":
            a[1], lo[1], hi[1] = a[0], lo[0], hi[0]
        elif kind == "opposite pair":
            a[2] = a[0] + np.pi
        elif kind == "two opposite pairs":
            a[2], a[3] = a[0] + np.pi, a[1] + np.pi
        elif kind == "narrow ranges":
            hi = lo + 0.005
        elif kind == "wide ranges":
            lo = rng.uniform(-6.0, -2.0, 4)
            hi = rng.uniform(2.0, 6.0, 4)
        out.append((kind, a, lo, hi))
    return out


def describe(kind, a, lo, hi) -> str:
    """A reproducible description of one edge set for failure reports."""
    fmt = np.array2string
    return (
        f"[{kind}] angles={fmt(a, precision=17, separator=', ')} "
        f"tau_min={fmt(lo, precision=17, separator=', ')} "
        f"tau_max={fmt(hi, precision=17, separator=', ')}"
    )
