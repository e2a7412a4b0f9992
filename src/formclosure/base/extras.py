"""Optional dependencies: which extra each feature needs, and one clear error without it.

``pip install formclosure`` reads every supported part file and solves it; pictures, batches on
Dask and the page in the browser (``formclosure serve``) are extras (README, "Install").
"""

from __future__ import annotations

import importlib
from types import ModuleType

from formclosure.base.errors import MissingExtra

EXTRAS = {
    "plot": "matplotlib",
    "batch": "dask, distributed and pyarrow",
    "serve": "starlette, uvicorn and python-multipart",
}


def require(module: str, extra: str, feature: str, otherwise: str = "") -> ModuleType:
    """``module`` imported, or :class:`MissingExtra` naming ``feature``, the extra to install
    and, when given, what to do ``otherwise``."""
    try:
        return importlib.import_module(module)
    except ImportError:
        alternative = f", or {otherwise}" if otherwise else ""
        raise MissingExtra(
            f"{feature} needs the '{extra}' extra ({EXTRAS[extra]}): "
            f"pip install 'formclosure[{extra}]'{alternative}"
        ) from None
