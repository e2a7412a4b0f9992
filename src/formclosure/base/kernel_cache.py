"""Where numba caches the compiled kernels: one directory per version of the package's source.

numba checks a cached kernel against its own source file only; a kernel that calls a kernel
of another module, or reads a constant from one (numba freezes globals when it compiles),
would keep running the old code after that module changed.  So the compiled modules define
their kernels with :func:`njit`, which points numba's cache at ``__pycache__/numba-<digest>``,
the digest of every source file of the package and of its generated kernels (unless the user
chose a cache directory, ``NUMBA_CACHE_DIR``): any change of the source compiles every kernel
anew.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import shutil
from contextlib import contextmanager
from functools import cache
from pathlib import Path

import numba

PACKAGE = Path(__file__).resolve().parents[1]
# the package and its generated kernels (which the compiled modules compile too; located, not
# imported: this module sits below everything the package holds)
GENERATED = Path(importlib.util.find_spec("formclosure.generated").origin).resolve().parent
SOURCES = (PACKAGE, GENERATED)


@cache
def source_digest() -> str:
    """A digest of every ``.py`` file of the package and of ``generated`` (names, contents)."""
    h = hashlib.sha256()
    for root in SOURCES:
        for path in sorted(root.rglob("*.py")):
            h.update(str(path.relative_to(root)).encode())
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


@contextmanager
def directory():
    """Kernels decorated inside this block cache under the source digest's directory."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        yield
        return
    old = numba.config.CACHE_DIR
    here = PACKAGE / "__pycache__" / f"numba-{source_digest()}"
    if not here.exists():  # the caches of earlier versions of the source are stale
        for stale in here.parent.glob("numba-*"):
            shutil.rmtree(stale, ignore_errors=True)
    numba.config.CACHE_DIR = str(here)
    try:
        yield
    finally:
        numba.config.CACHE_DIR = old


def njit(function):
    """``numba.njit(cache=True)`` with the cache in :func:`directory`."""
    with directory():
        return numba.njit(cache=True)(function)
