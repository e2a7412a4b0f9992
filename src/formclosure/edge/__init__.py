"""Algorithm 2: the edge-optimal grasp of one set of contact edges, batched over many sets.

In the order the solver runs: ``force_space`` bounds (``model``), ``closure_region`` (which
orientation classes hold form closure), ``interior_point`` (the class optimum's structure),
``structure_newton`` (its Lagrange system, eq. 26-27), ``certificate`` (KKT proof),
``class_optimum`` (the three together), ``enumeration`` (every structure: the fallback and the
paper's way, with ``candidates``, ``constraints`` eq. 32, ``polynomials``, ``lagrange_newton``),
and ``edge_optimal`` (the public entry points).  ``kernels/`` holds their compiled twins
(Cython): ``_interior_point`` (``interior_point`` and ``structure_newton``),
``_class_optimum``, the first stages (``_front``) and all stages of a batch in one call
(``_edge_optimal``).
"""
