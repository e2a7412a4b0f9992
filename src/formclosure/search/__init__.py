"""The whole-part search: the object-optimal grasp over every edge set of a part.

``bounds`` (upper bounds on Q of sets and of groups of them), ``level_test`` (a cheap proof
that a set cannot reach a level), ``bands`` (every set above a level at once, for small
parts), ``branch_and_bound`` (best-first over groups of sets), ``object_optimal``
(``optimal_grasp``: the part's table, the search, the contacts).  ``kernels/`` holds their
compiled twins (Cython): ``_bounds`` and the branch and bound's queue ``_queue``.

``best_first``, ``SearchResult`` and ``SearchStats`` stay importable from here (the module
``formclosure.search`` of version 0.1).
"""

from formclosure.search.branch_and_bound import SearchResult, SearchStats, best_first

__all__ = ["SearchResult", "SearchStats", "best_first"]
