"""The backend switch: the compiled core or the NumPy references (``FORMCLOSURE_BACKEND``)."""

from __future__ import annotations

import importlib
import operator
import os
import time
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


class OtherLoad:
    """How many cores other processes keep busy, machine-wide: the busy time of ``/proc/stat``
    less this process's own CPU time (``os.times``, every thread of it), over the wall time
    since the last reading.  ``first()`` is the instant guess before there is an interval:
    the runnable tasks of ``/proc/loadavg`` less this process's own.  None where the system
    does not say (not Linux)."""

    BUSY = (0, 1, 2, 5, 6, 7)  # user, nice, system, irq, softirq, steal (not idle, iowait)

    def __init__(self) -> None:
        self.tick = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
        self.last = self._reading()

    def _reading(self):
        text = _read("/proc/stat")
        if text is None:
            return None
        try:
            fields = [int(x) for x in text.split("\n", 1)[0].split()[1:]]
            busy = sum(fields[k] for k in self.BUSY if k < len(fields)) / self.tick
        except ValueError:
            return None
        t = os.times()
        return time.perf_counter(), busy, t.user + t.system

    def sample(self) -> float | None:
        """Cores busy elsewhere since the last call (or since this was made)."""
        now = self._reading()
        last, self.last = self.last, now
        if now is None or last is None or now[0] - last[0] <= 0.0:
            return None
        return max(0.0, ((now[1] - last[1]) - (now[2] - last[2])) / (now[0] - last[0]))

    @staticmethod
    def first() -> float | None:
        text = _read("/proc/loadavg")
        if text is None:
            return None
        try:
            running = int(text.split()[3].split("/")[0])
            own = 0
            for task in os.listdir("/proc/self/task"):
                stat = _read(f"/proc/self/task/{task}/stat") or ""
                own += stat.rpartition(")")[2].split()[:1] == ["R"]
        except (ValueError, IndexError, OSError):
            return None
        return float(max(0, running - max(own, 1)))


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
