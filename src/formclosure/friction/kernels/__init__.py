"""The frictional search's compiled kernels (Cython, built by pip, no GIL), each the twin of a
NumPy reference one level up: ``_cones`` (``cones._nearest_facet``, ``cones.quality`` and the
hull of ``cones.box_bound``: ball radii of wrench hulls) and ``_programme`` (the structure
certificate's linear programme, ``certificate._multipliers``; the certificate itself,
``certificate._structure_bounds_below_numpy``; the climb, ``local._climb_numpy``)."""
