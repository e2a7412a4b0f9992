"""The outline's compiled kernels (Cython, built by pip), each the twin of the NumPy reference in
``geometry.polygon``: ``_outline`` computes the Fig. 6 rows of the usable edges and the contact
points of a grasp.  ``FORMCLOSURE_BACKEND=numpy`` runs the references instead."""
