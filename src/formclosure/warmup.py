"""``python -m formclosure.warmup``: compile and cache every numba kernel (``make install``).

It sits above every layer (it solves parts through the public API), so that no kernel module
imports the search that calls it.
"""

from __future__ import annotations

import numpy as np


def warm() -> None:
    """Compile every kernel by solving small parts.

    The random 12-edge part goes through the band search, and through the branch and bound
    (which dives and splits groups there; the square-ish part does not), so that no kernel
    compiles in the middle of a user's first solve.
    """
    import formclosure as fc
    from formclosure.geometry.samples import random_polygon
    from formclosure.search import branch_and_bound
    from formclosure.search.object_optimal import _solver

    fc.optimal_grasp(fc.Polygon([(0, 0), (3, 0), (3, 1), (1, 2), (0, 1)]), 0.1)
    part = fc.Polygon(random_polygon(np.random.default_rng(1), 12, convex=False, scale=1.0))
    fc.optimal_grasp(part, 0.005)
    table = part.edge_table(0.005, "radius")
    branch_and_bound.best_first(table, _solver(table, "analytic"), bands=False)
    # the level test of popped sets at a risen incumbent, which neither search needs there
    bounds = branch_and_bound.Bounds(table.angles, table.tau_min, table.tau_max, "compiled", False)
    bounds.below(np.array([[0, 1, 2, 3]]), 0.1)


if __name__ == "__main__":
    warm()
