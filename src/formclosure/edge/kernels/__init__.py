"""The edge stage's compiled kernels (Cython, built by pip), each the twin of a NumPy reference
one level up: ``_interior_point`` (``edge.interior_point`` and ``edge.structure_newton``),
``_class_optimum`` (``edge.class_optimum``), ``_front`` (the force-space bounds and closure
classes of ``edge.edge_optimal``), and ``_edge_optimal``: a batch of sets through all of
``edge_optimal_contacts_many``'s stages in one call (the sets it defers take the staged
steps).  ``FORMCLOSURE_BACKEND=numpy`` runs the references instead."""
