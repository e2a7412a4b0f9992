"""The backend switch: the compiled core or the NumPy references (``FORMCLOSURE_BACKEND``)."""

from __future__ import annotations

import importlib
import operator
import os
from functools import cache

BACKENDS = ("auto", "numpy", "compiled")


@cache
def compiled_available() -> bool:
    """Whether the compiled core (the extension modules pip builds) is there; one that is
    there but does not load is an error that says why."""
    name = "formclosure.search.kernels._queue"  # (by name: the base layer names no layer above)
    try:
        importlib.import_module(name)
    except ModuleNotFoundError as error:
        if error.name != name:
            raise
        return False
    return True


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


def cores() -> int:
    """The cores this process may use: its CPU affinity where the system says, and no more
    than its control group's CPU quota (a container's ``--cpus``), rounded up."""
    try:
        count = max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # (not on every system)
        count = max(1, os.cpu_count() or 1)
    quota = _cgroup_quota()
    return count if quota is None else max(1, min(count, quota))


@cache
def _cgroup_quota() -> int | None:
    """The CPU quota of this process's control group in whole cores (cgroup v2 ``cpu.max``,
    or v1 ``cpu.cfs_quota_us`` over ``cpu.cfs_period_us``), None when there is none."""
    import math

    for path, read in (
        ("/sys/fs/cgroup/cpu.max", lambda text: text.split()),
        (
            "/sys/fs/cgroup/cpu/cpu.cfs_quota_us",
            lambda text: [text.strip(), _read("/sys/fs/cgroup/cpu/cpu.cfs_period_us")],
        ),
    ):
        text = _read(path)
        if text is None:
            continue
        try:
            quota, period = read(text)[:2]
            if quota in ("max", "-1") or period is None:
                return None
            return max(1, math.ceil(int(quota) / int(period)))
        except (ValueError, TypeError, ZeroDivisionError):
            return None
    return None


def _read(path: str) -> str | None:
    try:
        with open(path, encoding="ascii") as f:
            return f.read()
    except OSError:
        return None


def check_threads(threads: int | None) -> int:
    """``threads`` for a search: a whole number from 1 to 1024; ``None``: every core."""
    if threads is None:
        return cores()
    try:
        count = operator.index(threads)  # (int, NumPy integers; not floats)
    except TypeError:
        count = None
    if count is None or isinstance(threads, bool) or not 1 <= count <= 1024:
        raise ValueError(f"threads must be a whole number from 1 to 1024, got {threads!r}")
    return count
