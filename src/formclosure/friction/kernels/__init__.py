"""The frictional search's compiled kernels (Cython, built by pip), each the twin of a NumPy
reference one level up: ``_cones`` (``cones._nearest_facet``, the ball radius of a hull) and
``_programme`` (``certificate._multipliers_highs``, the structure certificate's linear
programme)."""
