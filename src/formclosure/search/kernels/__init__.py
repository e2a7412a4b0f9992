"""The search's compiled kernels (Cython, built by pip), each the twin of a NumPy reference one
level up: ``_bounds`` (``search.bounds``, ``search.level_test``, ``search.bands``' listing) and
``_queue`` (``branch_and_bound``'s heap, splits and dives)."""
