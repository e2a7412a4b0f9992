"""The backend switch: the compiled kernels or their NumPy references (``FORMCLOSURE_BACKEND``)."""

from __future__ import annotations

import importlib.util
import os
from functools import cache

from formclosure.base.extras import require

BACKENDS = ("auto", "numpy", "compiled")


@cache
def compiled_available() -> bool:
    """Whether the compiled kernels can run (numba is installed)."""
    return importlib.util.find_spec("numba") is not None


def backend_in_use(backend: str | None = None, ahead_of_time: bool = False) -> str:
    """``"compiled"`` or ``"numpy"``: what the kernels' callers run for ``backend``.

    ``None`` reads ``FORMCLOSURE_BACKEND`` (default ``"auto"``: compiled where it can be).
    ``ahead_of_time``: for a stage whose kernels are compiled when the package is built (the
    edge stage, ``edge/kernels/*.pyx``), which every install has: compiled unless
    ``"numpy"``.  Otherwise (the search's numba kernels) compiled when numba is installed;
    asking for ``"compiled"`` without numba is an error, not a silent fallback.
    """
    backend = backend or os.environ.get("FORMCLOSURE_BACKEND", "auto")
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "numpy":
        return "numpy"
    if ahead_of_time:
        return "compiled"
    if not compiled_available():
        if backend == "compiled":
            require("numba", "fast", "the compiled backend (FORMCLOSURE_BACKEND=compiled)")
        return "numpy"
    return "compiled"
