"""The search's compiled kernels (numba), each the twin of a NumPy reference one level up:
``bounds`` (``search.bounds``, ``search.level_test``, ``search.bands``' listing) and ``queue``
(``branch_and_bound``'s heap, splits and dives)."""
