"""The best-first search on several threads: the same steps and the same answer as on one.

A round's nodes are split and bounded side by side (``_queue._split_parallel``) and queued
in the order popped, so the queue after a round is the one a single thread leaves, entry for
entry; these tests compare that queue, and whole searches, across thread counts.
"""

from __future__ import annotations

import json
import subprocess
import sys
import warnings

import numpy as np
import pytest

import formclosure as fc
from conftest import run
from formclosure.geometry.samples import random_polygon
from formclosure.search import branch_and_bound as search
from formclosure.search.kernels import _queue
from formclosure.search.object_optimal import _solver

pytestmark = pytest.mark.filterwarnings("ignore::formclosure.GeometryWarning")


def star(n: int, seed: int) -> fc.Polygon:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fc.GeometryWarning)
        return fc.Polygon(random_polygon(np.random.default_rng(seed), n, convex=False, scale=1.0))


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="gcc's OpenMP on Linux")
def test_the_compiled_core_is_built_with_openmp():
    # without OpenMP (a compiler that lacks it) every thread count runs one thread
    assert _queue.OPENMP


def _queue_after_rounds(table, rounds: int, threads: int):
    """A queue after ``rounds`` rounds of pop and split (no sets solved: the prune is 0)."""
    b = search.BranchAndBound(table, None, None, None, "compiled", 0.0, False, threads)
    b.build_queue()
    q = b.queue
    for _ in range(rounds):
        q.pop_round(0.3, search.ROUND_NODES, search.ROUND_SETS[1])
        q.split_pending(0.3)
    return q


@pytest.mark.parametrize("threads", [2, 3, 64])
def test_a_round_on_threads_leaves_the_queue_one_thread_leaves(threads):
    table = star(150, 4).edge_table(0.005, "radius")
    one, many = (_queue_after_rounds(table, 20, t) for t in (1, threads))
    # the later rounds split 64 nodes each (the threads had work), leaving a queue to compare
    assert one.counters[_queue.NODES] > 10 * search.ROUND_NODES and len(one) > 300
    assert np.array_equal(one.counters, many.counters)
    size, used, free = (int(one.counters[k]) for k in (_queue.SIZE, _queue.USED, _queue.FREE))
    key, seq, slot, kind, item, dirs, free_slots, _ = zip(one.heap, many.heap, strict=True)
    for a, b in (key, seq, slot):  # by heap position
        assert np.array_equal(a[:size], b[:size])
    for a, b in (kind, item, dirs):  # by payload slot
        assert np.array_equal(a[:used], b[:used])
    assert np.array_equal(free_slots[0][:free], free_slots[1][:free])


@pytest.mark.parametrize(("n", "seed"), [(40, 1), (90, 2), (130, 3)])
def test_every_thread_count_takes_the_same_steps(n, seed):
    table = star(n, seed).edge_table(0.005, "radius")
    solve = _solver(table, "analytic")
    one = search.best_first(table, solve, bands=False, threads=1)
    assert one.finished and one.stats.nodes > 50
    for threads in (2, 5):
        other = search.best_first(table, solve, bands=False, threads=threads)
        assert other.stats == one.stats
        assert np.array_equal(other.best_set, one.best_set)
        assert other.quality == one.quality
        assert other.upper_bound_global == one.upper_bound_global


def test_threads_in_optimal_grasp_with_fixture_constraints():
    part = star(100, 6)  # (more than the band search's 64 edges: the queue)
    free = fc.optimal_grasp(part, 0.005, threads=1)
    for kwargs in ({}, {"fixed": [free.contacts[0].point]}, {"keep_out": [(-2, -2, 0, 0)]}):
        one = fc.optimal_grasp(part, 0.005, threads=1, **kwargs)
        assert one.stats["nodes"] > 20, kwargs
        two = fc.optimal_grasp(part, 0.005, threads=2, **kwargs)
        assert two.status == one.status == "optimal", kwargs
        assert two.stats == one.stats, kwargs
        assert two.quality == one.quality
        assert [c.point for c in two.contacts] == [c.point for c in one.contacts]


def test_the_robust_search_and_the_default_get_their_threads(monkeypatch):
    from formclosure.base.backend import cores

    seen = []
    best_first = search.best_first

    def spy(*args, threads=1, **kwargs):
        seen.append(threads)
        return best_first(*args, threads=threads, **kwargs)

    monkeypatch.setattr(search, "best_first", spy)
    part = star(12, 2)
    fc.optimal_grasp(part, 0.01, tolerance=0.001, threads=3)
    fc.optimal_grasp(part, 0.01)
    assert seen == [3, cores()]


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "2", 1025])
def test_bad_thread_counts_are_refused(bad):
    with pytest.raises(ValueError, match="threads must be a whole number from 1 to 1024"):
        fc.optimal_grasp(star(12, 1), threads=bad)
    with pytest.raises(fc.BatchError, match="threads"):
        fc.solve_many([], threads=bad)


def test_the_command_takes_threads(tmp_path):
    part = tmp_path / "star.json"
    part.write_text(json.dumps({"vertices": star(70, 8).vertices.tolist()}))
    outs = [run("solve", part, "--json", "--threads", t) for t in (1, 2)]
    for done in outs:
        assert done.returncode == 0, done.stderr
    a, b = (json.loads(done.stdout) for done in outs)
    assert a["quality"] == b["quality"] and a["stats"] == b["stats"]
    bad = run("solve", part, "--threads", "0")
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines() == [
        "formclosure solve: argument --threads: expected 1 to 1024 threads, got '0' (see --help)"
    ]


FORKED_CHILD = """
import multiprocessing, warnings
import numpy as np
import formclosure as fc
from formclosure.geometry.samples import random_polygon
warnings.simplefilter("ignore")
part = fc.Polygon(random_polygon(np.random.default_rng(3), 130, convex=False, scale=1.0))
from formclosure.search.kernels import _queue
def nodes(_):
    return fc.optimal_grasp(part, 0.005, threads=2).stats["nodes"], _queue.parallel()
here = nodes(0)  # (the parent's threads start)
with multiprocessing.get_context("fork").Pool(2) as pool:
    print(*here, *(x for pair in pool.map(nodes, range(2)) for x in pair))
"""


def test_a_forked_child_solves_after_its_parent_ran_threads():
    # GNU OpenMP's threads do not survive fork(): the child bounds on one thread (the same
    # steps) instead of waiting forever for them
    done = subprocess.run(
        [sys.executable, "-c", FORKED_CHILD], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    here, threaded, *children = done.stdout.split()
    assert threaded == "True"  # the parent ran threads
    assert int(here) > 100 and children == [here, "False", here, "False"]


def test_the_pacer_takes_the_faster_thread_count():
    from formclosure.search.branch_and_bound import Pacer

    def run(pacer, seconds_per_node, rounds=2000):
        counts = []
        for _ in range(rounds):
            t = pacer.choose(64)
            counts.append(t)
            pacer.record(t, 64, 64 * seconds_per_node[t])
        return counts

    busy = run(Pacer(2), {1: 1e-4, 2: 1e-3})  # a loaded machine: the threads wait
    assert busy.count(2) <= 12  # the first try, then probes ever less often
    assert busy[-500:].count(2) <= 1
    quiet = run(Pacer(2), {1: 1e-4, 2: 0.6e-4})
    assert quiet.count(1) <= 12 and quiet[-500:].count(1) <= 1
    # the load comes and goes: the pacer follows within a probe interval
    pacer = Pacer(2)
    run(pacer, {1: 1e-4, 2: 1e-3}, 100)
    later = run(pacer, {1: 1e-4, 2: 0.5e-4}, 400)
    assert later[-100:].count(2) >= 99
    assert Pacer(1).choose(64) == 1 and Pacer(4).choose(1) == 1


def test_the_default_thread_count_keeps_within_the_cgroup_quota(monkeypatch):
    from formclosure.base import backend

    files = {"/sys/fs/cgroup/cpu.max": "150000 100000\n"}  # a container's --cpus 1.5
    monkeypatch.setattr(backend, "_read", files.get)
    backend._cgroup_quota.cache_clear()
    try:
        assert backend._cgroup_quota() == 2
        assert backend.cores() <= 2
        files["/sys/fs/cgroup/cpu.max"] = "max 100000\n"  # no quota
        backend._cgroup_quota.cache_clear()
        assert backend._cgroup_quota() is None
        del files["/sys/fs/cgroup/cpu.max"]  # cgroup v1
        files["/sys/fs/cgroup/cpu/cpu.cfs_quota_us"] = "50000\n"
        files["/sys/fs/cgroup/cpu/cpu.cfs_period_us"] = "100000\n"
        backend._cgroup_quota.cache_clear()
        assert backend._cgroup_quota() == 1 and backend.cores() == 1
    finally:
        backend._cgroup_quota.cache_clear()


def test_the_pacer_keeps_to_one_thread_while_other_processes_keep_the_cores():
    from formclosure.search.branch_and_bound import Pacer

    class Load:  # other processes' busy cores, as OtherLoad would read them
        def __init__(self, busy):
            self.busy = busy

        def first(self):
            return self.busy

        def sample(self):
            return self.busy

    pacer = Pacer(2, Load(1.0))
    pacer.free = 0  # (a machine of two cores)
    counts = []
    for _ in range(200):
        t = pacer.choose(64)
        counts.append(t)
        pacer.record(t, 64, 64 * {1: 1e-4, 2: 0.6e-4}[t])  # (threads would win if they ran)
    assert set(counts) == {1}
    quiet = Pacer(2, Load(0.1))
    quiet.free = 0
    assert quiet.choose(64) == 2  # a little load elsewhere leaves the threads their cores


def test_other_load_sees_a_busy_process():
    import subprocess
    import sys
    import time

    from formclosure.base.backend import OtherLoad

    load = OtherLoad()
    if load.last is None:
        pytest.skip("no /proc/stat on this system")
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.3)
        load.sample()
        time.sleep(0.7)
        seen = load.sample()
    finally:
        busy.kill()
        busy.wait()
    assert seen is not None and seen >= 0.6  # (one core kept busy; this process asleep)
    assert OtherLoad.first() is not None
