"""The backend switch: the compiled core or the NumPy references (``FORMCLOSURE_BACKEND``)."""

from __future__ import annotations

import importlib.util
import os
from functools import cache

BACKENDS = ("auto", "numpy", "compiled")


@cache
def compiled_available() -> bool:
    """Whether the compiled core (the extension modules pip builds) is there."""
    return importlib.util.find_spec("formclosure.search.kernels._queue") is not None


def backend_in_use(backend: str | None = None) -> str:
    """``"compiled"`` or ``"numpy"``: what the kernels' callers run for ``backend``.

    ``None`` reads ``FORMCLOSURE_BACKEND`` (default ``"auto"``: the compiled core, which every
    install builds; ``"numpy"`` runs the NumPy references).  A copy whose compiled core was
    never built (a source tree on ``sys.path``) is an error, not a silent fallback.
    """
    backend = backend or os.environ.get("FORMCLOSURE_BACKEND", "auto")
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "numpy":
        return "numpy"
    if not compiled_available():
        raise RuntimeError(
            "formclosure's compiled core is not built (a source tree without pip install?): "
            "pip install . builds it, or set FORMCLOSURE_BACKEND=numpy"
        )
    return "compiled"
