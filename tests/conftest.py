"""Shared fixtures: the paper's Fig. 6 table and seeded random edge sets."""

from __future__ import annotations

import numpy as np
import pytest

import formclosure as fc
from formclosure.samples import random_edge_sets  # noqa: F401 (re-exported for the tests)

FIG6 = {
    "angles": [0.0, 4.9574, 5.9160, 3.7002, 2.7744, 4.1123, 1.5708, 0.7854],
    "tau_min": [-0.5979, 0.0179, -2.1544, 0.8559, 0.2943, -2.4130, -0.5539, -0.6937],
    "tau_max": [0.3021, 1.1548, -0.8615, 1.6993, 1.5872, -0.2108, 2.1461, 0.3376],
}


@pytest.fixture(scope="session")
def fig6() -> fc.EdgeTable:
    return fc.EdgeTable(FIG6["angles"], FIG6["tau_min"], FIG6["tau_max"])


def describe(kind, a, lo, hi) -> str:
    """A reproducible description of one edge set for failure reports."""
    fmt = np.array2string
    return (
        f"[{kind}] angles={fmt(a, precision=17, separator=', ')} "
        f"tau_min={fmt(lo, precision=17, separator=', ')} "
        f"tau_max={fmt(hi, precision=17, separator=', ')}"
    )
