"""The edge stage's compiled kernels (numba), each the twin of a NumPy reference one level up:
``interior_point`` (``edge.interior_point`` and ``edge.structure_newton``), ``class_optimum``
(``edge.class_optimum``), ``front`` (the force-space bounds and closure classes of
``edge.edge_optimal``).  ``FORMCLOSURE_BACKEND=numpy`` runs the references instead."""
