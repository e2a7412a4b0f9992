"""The bounds' constants, below both ``bounds`` (the NumPy reference) and ``kernels/_bounds.pyx``
(which copies them when it is imported)."""

import numpy as np

SIDE_TOL = 1e-12  # relative: a point this close to a plane lies on it
REFINE_EDGES = 32  # groups with at most this many edges get the refined direction
REFINE_STEPS = (0.08, 0.04, 0.02, 0.01, 0.005, 0.0025)  # pattern-search step sizes (radians)
REFINE_REPEATS = 2  # moves tried per step size
NEIGHBOURS = np.array([(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)], float)
COVER_EDGES = 64  # nodes with at most this many edges get the cover test (``excluded``) ...
COVER_STEPS = 256  # ... which gives up (the node is not excluded) after about this many steps
