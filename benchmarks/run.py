"""``make bench``: the analytic solver against IPOPT and brute force, side by side.

Writes ``out/bench/report.md`` and ``out/bench/report.json``.  All ratios compare methods
measured in the same run on the same machine; nothing here is asserted.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
import warnings
from pathlib import Path

import casadi
import numpy as np
from archive import keep  # (benchmarks/archive.py: every run kept in results/runs/)

import formclosure as fc
from formclosure.crosscheck import brute_force_contacts, ipopt_contacts
from formclosure.edge.edge_optimal import edge_optimal_contacts, edge_optimal_contacts_many
from formclosure.geometry.samples import random_edge_sets, random_polygon
from formclosure.model.force_space import force_space
from formclosure.search.object_optimal import edge_sets

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "out" / "bench"


def machine() -> dict:
    from datetime import UTC, datetime

    return {
        "date": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),  # (the run's start)
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "casadi": casadi.__version__,
        "cython": _cython_version(),
    }


def _cython_version() -> str:
    """The Cython that built the compiled core (``pip show``-free: the build's own record)."""
    try:
        import Cython

        return Cython.__version__
    except ImportError:
        return "not installed (the core was built in pip's build environment)"


def spread(values) -> dict:
    v = np.asarray(values, dtype=float)
    return {
        "median_ms": float(np.median(v) * 1e3),
        "p10_ms": float(np.percentile(v, 10) * 1e3),
        "p90_ms": float(np.percentile(v, 90) * 1e3),
        "max_ms": float(np.max(v) * 1e3),
    }


def timed(fn, *args):
    t = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - t


def ipopt_yardstick_ms() -> float:
    """IPOPT's median ms per set on the first ``YARDSTICK_SETS`` seeded sets of the edge-sets
    table, timed here and now (``yardstick``)."""
    times = []
    for _, a, lo, hi in random_edge_sets(YARDSTICK_SETS, seed=3):
        times.append(timed(ipopt_contacts, a, lo, hi)[1])
    return 1e3 * statistics.median(times)


def edge_sets_section(n: int, brute: int, enumerated: int, repeats: int) -> dict:
    """Batched, single-set, enumeration, IPOPT and brute force on the same seeded sets."""
    sets = random_edge_sets(n, seed=3)
    angles = np.array([s[1] for s in sets])
    lo = np.array([s[2] for s in sets])
    hi = np.array([s[3] for s in sets])
    edge_optimal_contacts_many(angles[:20], lo[:20], hi[:20])  # warm
    batch_runs = []
    for _ in range(repeats):
        batch, t = timed(edge_optimal_contacts_many, angles, lo, hi)
        batch_runs.append(t)
    t_batch = statistics.median(batch_runs) / n
    t_single, t_ip, dq, d_single = [], [], [], []
    for k, (_, a, l_, h) in enumerate(sets):
        r, ts = timed(edge_optimal_contacts, a, l_, h)
        (q_ip, _, _), ti = timed(ipopt_contacts, a, l_, h)
        t_single.append(ts)
        t_ip.append(ti)
        dq.append(abs(batch.quality[k] - q_ip))
        d_single.append(abs(batch.quality[k] - r.quality))
    t_enum, d_enum = [], []
    for k in range(0, n, max(1, n // enumerated))[:enumerated]:
        r, te = timed(edge_optimal_contacts, angles[k], lo[k], hi[k], (0, 1, 2, 3), "enumeration")
        t_enum.append(te)
        d_enum.append(batch.quality[k] - r.quality)
    t_bf, bf_gap = [], []
    for k in [k for k in range(n) if batch.quality[k] > 0][:brute]:
        (q_b, _), tb = timed(brute_force_contacts, angles[k], lo[k], hi[k], 50)
        t_bf.append(tb)
        bf_gap.append(batch.quality[k] - q_b)
    closure = batch.quality > 0
    return {
        "sets": n,
        "with_closure": int(closure.sum()),
        "certified": int((batch.certified & closure).sum()),
        "batched_ms_per_set": t_batch * 1e3,
        "batched_runs": repeats,
        "single": spread(t_single),
        "enumeration": spread(t_enum) | {"sets": len(t_enum)},
        "ipopt": spread(t_ip),
        "ipopt_first_median_ms": 1e3 * float(np.median(t_ip[:YARDSTICK_SETS])),
        "brute_force_50": spread(t_bf) | {"sets": len(t_bf)},
        "ipopt_over_batched": float(np.median(t_ip) / t_batch),
        "ipopt_over_single_ratio_of_medians": float(np.median(t_ip) / np.median(t_single)),
        "ipopt_over_enumeration_ratio_of_medians": float(np.median(t_ip) / np.median(t_enum)),
        "brute_over_single_ratio_of_medians": float(np.median(t_bf) / np.median(t_single)),
        "largest_abs_dq_vs_ipopt": float(np.max(dq)),
        "largest_abs_dq_single_vs_batched": float(np.max(d_single)),
        "largest_q_batched_minus_enumeration": float(np.max(d_enum)),
        "smallest_q_batched_minus_enumeration": float(np.min(d_enum)),
        "min_q_batched_minus_brute": float(np.min(bf_gap)),
    }


def paper_section(repeats: int) -> dict:
    """The paper's object with the paper's lambda = 1 (every row), margin 0.05."""
    verts = json.loads((ROOT / "examples" / "paper_object.json").read_text())["vertices"]
    part = fc.Polygon(verts)

    def grasp(search="paper", method="analytic"):
        return fc.optimal_grasp(part, 0.05, 1.0, method, search=search)

    for search in ("paper", "best-first"):
        grasp(search)  # warm
    runs = [timed(grasp)[1] for _ in range(repeats)]
    bf_runs = [timed(grasp, "best-first")[1] for _ in range(repeats)]
    ipopt_local = ipopt_yardstick_ms()
    bf = grasp("best-first")
    r_ip, t_ip = timed(grasp, "paper", "ipopt")
    r = grasp()
    table = part.edge_table(0.05, 1.0)
    t = time.perf_counter()
    best = 0.0
    samples = 16
    for s in edge_sets(len(table)):
        sel = list(s)
        if force_space(table.angles[sel]).closure_possible:
            q, _ = brute_force_contacts(
                table.angles[sel], table.tau_min[sel], table.tau_max[sel], samples
            )
            best = max(best, q)
    t_bf = time.perf_counter() - t
    return {
        "analytic_median_ms": statistics.median(runs) * 1e3,
        "analytic_runs": repeats,
        "quality": r.quality,
        "edges": [c.label for c in r.contacts],
        "stats": r.stats,
        "ipopt_algorithm1_ms": t_ip * 1e3,
        "ipopt_quality": r_ip.quality,
        "exhaustive_brute_force_ms": t_bf * 1e3,
        "exhaustive_brute_force_samples_per_edge": samples,
        "exhaustive_brute_force_quality": best,
        "best_first_median_ms": statistics.median(bf_runs) * 1e3,
        "ipopt_local_ms": ipopt_local,
        "best_first_quality": bf.quality,
        "best_first_edges": [c.label for c in bf.contacts],
        "best_first_stats": bf.stats,
        "best_first_gap": bf.gap,
    }


# The numba path's run (its report of commit 8030764, kept; the README's tables of the numba
# kernels), where issue 26's "today" comes from: IPOPT per set of its edge-sets table (the same
# code and seeded sets now: a yardstick of the machine's speed, which swings 2x between runs
# here) against this run's
NUMBA_REPORT = ROOT / "benchmarks" / "data" / "numba_run_8030764.json"
NUMBA_TARGETS = {"star32_ms": 0.5, "paper_ms": 1.0}  # issue 26: <= 0.5 ms and <= 1 ms
# The machine's speed moves within a run too (minutes apart): the yardstick is timed again
# next to each of those searches, in its process, on the first YARDSTICK_SETS of the seeded
# sets, and scaled to the whole table's median by the edge-sets section's ratio of the two
YARDSTICK_SETS = 100

# a search runs again while its runs so far took less than REPEAT_S, up to REPEATS runs, and
# the median counts (the first run in a fresh process is the slowest: a search of 0.35 s warm
# took 0.56 s first, and a rule on the first run alone timed it once)
REPEAT_S = 5.0
REPEATS = 11
PROCESSES = 3  # fresh processes per search where the two searches are compared


def _proof_seconds(part, margin, torque_scale, quality: float) -> float:
    """The best-first search with the optimum handed in as the incumbent: the proof alone
    (the bounds and the few sets they cannot exclude), what no incumbent can make cheaper."""
    from formclosure.search import branch_and_bound as search
    from formclosure.search.object_optimal import _solver

    table = part.edge_table(margin, torque_scale)
    solve = _solver(table, "analytic")
    runs = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        search.best_first(table, solve, known=quality)
        runs.append(time.perf_counter() - start)
    return statistics.median(runs)


def _peak_rss() -> float:
    """This process's peak resident set size in bytes.

    Linux's ``ru_maxrss`` of a spawned process starts at the RSS of the parent it was forked
    from (the kernel keeps the larger of the old and the new memory's high-water marks across
    exec), so it would report the benchmark's own parent; ``VmHWM`` is this process's alone.
    """
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return float(line.split()[1]) * 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024.0


def _search_run(
    vertices,
    margin,
    search,
    budget,
    torque_scale="radius",
    proof=False,
    threads=1,
    yardstick=False,
) -> dict:
    """One whole-part search in this (fresh) process: time, statistics, proof, peak RSS.

    A search runs again while its runs took less than ``REPEAT_S`` in all, up to ``REPEATS``
    runs, and the median counts (both searches alike); ``proof``: also time the proof alone
    (``_proof_seconds``).  ``threads``: the best-first search's (one, unless the threads
    section says otherwise: the tables compare searches, not cores).  ``yardstick``: IPOPT's
    time per set next to the search (``ipopt_yardstick_ms``).
    """
    warnings.simplefilter("ignore")
    part = fc.Polygon(vertices)
    # a search on a small random part first (every kernel's first call, the caches of NumPy
    # and SciPy) before the clock starts
    warm = random_polygon(np.random.default_rng(1), 12, convex=False, scale=1.0)
    fc.optimal_grasp(fc.Polygon(warm), 0.005, torque_scale, search=search, threads=threads)
    runs = []
    while not runs or (sum(runs) < REPEAT_S and len(runs) < REPEATS):
        start = time.perf_counter()
        r = fc.optimal_grasp(
            part, margin, torque_scale, search=search, time_limit=budget, threads=threads
        )
        runs.append(time.perf_counter() - start)
    seconds = statistics.median(runs)
    extra = {}
    if proof:
        extra["proof_seconds"] = _proof_seconds(part, margin, torque_scale, r.quality)
    if yardstick:
        extra["ipopt_local_ms"] = ipopt_yardstick_ms()
    peak = _peak_rss()
    return {
        "edges": len(part.edges),
        "usable_edges": len(r.table),
        "search": search,
        "seconds": seconds,
        "runs": len(runs),
        **extra,
        "peak_mib": peak / 2**20,
        "quality": r.quality,
        "status": r.status,
        "gap": r.gap,
        "contacts": [c.label for c in r.contacts],
        **{k: v for k, v in r.stats.items() if k != "search"},
    }


def _in_fresh_process(*args) -> dict:
    with multiprocessing.get_context("spawn").Pool(1) as pool:
        return pool.apply(_search_run, args)


def _seconds(s: float) -> str:
    """Three decimals, or three significant digits below 0.1 s (a search of a millisecond)."""
    return f"{s:.3f}" if s >= 0.1 else f"{s:.3g}"


def _median_process(runs: list[dict]) -> dict:
    """The run of median time among runs in separate processes, with every process's time."""
    chosen = sorted(runs, key=lambda r: r["seconds"])[len(runs) // 2]
    return {**chosen, "processes": len(runs), "seconds_each": [r["seconds"] for r in runs]}


def polygons_section(sizes, paper_sizes, budget: float) -> dict:
    """Whole-part searches on seeded random star polygons, each in a fresh process; where
    the two searches are compared, each runs in ``PROCESSES`` fresh processes (alternating)
    and the median process counts: one process's speed can differ from the next by up to 2x
    on this machine (the same search, 1.0 and 2.1 ms)."""
    rng = np.random.default_rng(5)
    rows = []
    for n in sizes:
        v = random_polygon(rng, n, convex=False, scale=1.0).tolist()
        if n not in paper_sizes:
            rows.append(_in_fresh_process(v, 0.005, "best-first", budget, "radius", False))
            continue
        runs: dict[str, list[dict]] = {"best-first": [], "paper": []}
        for _ in range(PROCESSES):
            runs["best-first"].append(
                _in_fresh_process(v, 0.005, "best-first", budget, "radius", True, 1, n == 32)
            )
            runs["paper"].append(_in_fresh_process(v, 0.005, "paper", budget))
        rows += [_median_process(runs["best-first"]), _median_process(runs["paper"])]
    ratios, proof = {}, {}
    for n in paper_sizes:
        pair = {r["search"]: r for r in rows if r["edges"] == n}
        if "paper" in pair and "best-first" in pair:
            ratios[str(n)] = pair["paper"]["seconds"] / pair["best-first"]["seconds"]
            proof[str(n)] = pair["paper"]["seconds"] / pair["best-first"]["proof_seconds"]
    return {
        "polygons": rows,
        "paper_over_best_first": ratios,
        "paper_over_proof": proof,
        "budget_s": budget,
    }


def threads_section(sizes=(256, 1000), pairs=(3, 2)) -> dict:
    """The best-first search on 1 and 2 threads (issue 26: >= 1.6x on the 1,000-edge star),
    the random stars of the whole-part table, each run in a fresh process, the thread counts
    alternating; the median process of each counts.  Both take the same steps (checked)."""
    rng = np.random.default_rng(5)
    stars = {}
    for n in (8, 16, 32, 64, 256, 1000, 80):  # (drawn as polygons_section draws them)
        stars[n] = random_polygon(rng, n, convex=False, scale=1.0).tolist()
    out = {}
    for n, count in zip(sizes, pairs, strict=True):
        runs: dict[int, list[dict]] = {1: [], 2: []}
        for _ in range(count):
            for threads in (1, 2):
                runs[threads].append(
                    _in_fresh_process(
                        stars[n], 0.005, "best-first", 600.0, "radius", False, threads
                    )
                )
        one, two = (_median_process(runs[t]) for t in (1, 2))
        same = all(
            r[k] == one[k] for r in runs[1] + runs[2] for k in ("bounded", "solved", "quality")
        )
        out[str(n)] = {
            "one_thread_s": one["seconds"],
            "two_threads_s": two["seconds"],
            "speedup": one["seconds"] / two["seconds"],
            "seconds_each": {t: [r["seconds"] for r in runs[t]] for t in (1, 2)},
            "same_steps": same,
        }
    return out


def _large_run(n: int, limit: float) -> dict:
    """One search on a large random star (``large_section``) in this (fresh) process."""
    warnings.simplefilter("ignore")
    part = fc.Polygon(random_polygon(np.random.default_rng(n), n, convex=False, scale=1.0))
    start = time.perf_counter()
    r = fc.optimal_grasp(part, 0.0005, time_limit=limit)
    seconds = time.perf_counter() - start
    from formclosure.search.branch_and_bound import search_directions

    return {
        "edges": n,
        "usable_edges": len(r.table),
        "directions": len(search_directions(len(r.table))),
        "seconds": seconds,
        "quality": r.quality,
        "gap": r.gap,
        "status": r.status,
        "peak_mib": _peak_rss() / 2**20,
        "nodes": r.stats["nodes"],
    }


def large_section(sizes=(4000, 10_000, 100_000), limit: float = 60.0) -> list[dict]:
    """Random stars beyond the full grid's comfort (issue 28): each answered within the
    time limit with a certified gap, and its peak RSS, in a fresh process (every core)."""
    out = []
    for n in sizes:
        with multiprocessing.get_context("spawn").Pool(1) as pool:
            out.append(pool.apply(_large_run, (n, limit)))
    return out


def _outline_run(name: str, limit: float) -> dict:
    """Read a real-world outline (``benchmarks/data``) and search it, in this (fresh) process."""
    from formclosure.readers import read_part

    warnings.simplefilter("ignore")
    start = time.perf_counter()
    part, _ = read_part(ROOT / "benchmarks" / "data" / name)
    read_s = time.perf_counter() - start
    start = time.perf_counter()
    r = fc.optimal_grasp(part, 0.0, time_limit=limit)
    return {
        "file": f"benchmarks/data/{name}",
        "vertices": len(part.vertices),
        "usable_edges": len(r.table),
        "read_s": read_s,
        "seconds": time.perf_counter() - start,
        "quality": r.quality,
        "gap": r.gap,
        "status": r.status,
        "peak_mib": _peak_rss() / 2**20,
        "nodes": r.stats["nodes"],
    }


def real_world_section(names=("brooklyn.geojson",), limit: float = 60.0) -> list[dict]:
    """Real-world outlines written by other programs (issue 28's 10,000-edge target): read and
    proven within ``--time-limit``, in a fresh process each (every core)."""
    out = []
    for name in names:
        with multiprocessing.get_context("spawn").Pool(1) as pool:
            out.append(pool.apply(_outline_run, (name, limit)))
    return out


LOAD_PARTS = (
    ("Brooklyn (14,957 vertices)", ROOT / "benchmarks" / "data" / "brooklyn.geojson"),
    ("examples/bracket.dxf", ROOT / "examples" / "bracket.dxf"),
)


def _solve_process(path: Path, threads: int | None, limit: float) -> tuple[float, dict]:
    """``formclosure solve`` in a fresh process: its whole time and its document."""
    cmd = [sys.executable, "-m", "formclosure", "solve", str(path), "--json", "--quiet"]
    cmd += ["--time-limit", str(limit)] + ([] if threads is None else ["--threads", str(threads)])
    start = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return time.perf_counter() - start, json.loads(done.stdout)


def load_section(repeats: int = 3, limit: float = 180.0) -> dict:
    """Threads under load (issue 48): whole ``formclosure solve`` processes with the default
    threads and with ``--threads 1``, alternating, on a quiet machine and with a busy process
    on every core but one (bounded in time), the median of ``repeats`` each."""
    from formclosure.base.backend import cores

    busy = max(cores() - 1, 1)
    rows = []
    for loaded in (False, True):
        procs = []
        if loaded:
            code = "import time\nend = time.time() + 3600\nwhile time.time() < end: pass"
            procs = [subprocess.Popen([sys.executable, "-c", code]) for _ in range(busy)]
            time.sleep(1.0)
        try:
            for name, path in LOAD_PARTS:
                runs: dict = {None: [], 1: []}
                docs = {}
                for _ in range(repeats):
                    for threads in (None, 1):
                        seconds, doc = _solve_process(path, threads, limit)
                        runs[threads].append(seconds)
                        docs[threads] = doc
                default, one = statistics.median(runs[None]), statistics.median(runs[1])
                rows.append(
                    {
                        "part": name,
                        "loaded": loaded,
                        "busy_processes": busy if loaded else 0,
                        "default_s": default,
                        "one_thread_s": one,
                        "ratio": default / one,
                        "same_q": docs[None]["quality"] == docs[1]["quality"],
                        "status": docs[None]["status"],
                        "runs": repeats,
                    }
                )
        finally:
            for proc in procs:
                proc.kill()
                proc.wait()
    return {"cores": cores(), "rows": rows}


def file_section(name: str, budget: float) -> dict:
    """The best-first search on an example part file (default reader options, margin 0)."""
    from formclosure.readers import read_part

    part, notes = read_part(ROOT / "examples" / name)
    return {
        "file": f"examples/{name}",
        "notes": notes,
        **_in_fresh_process(part.vertices.tolist(), 0.0, "best-first", budget),
    }


def constraints_section(runs: int = 9) -> dict:
    """Fixture constraints against the free search on the bench parts, in this process (the
    kernels warm), the four runs interleaved ``runs`` times (medians): a keep-out zone that
    covers nothing (the constraints' own cost: the piece table and its bookkeeping), a clamp
    zone over a corner of the part's box (a tenth of its width and height: edges cut into
    pieces), and one fixed contact at the free optimum's first point."""
    from formclosure.readers import read_part

    rng = np.random.default_rng(25)
    paper = json.loads((ROOT / "examples" / "paper_object.json").read_text())["vertices"]
    parts = [("paper object", fc.Polygon(paper), 0.05)]
    for n in (32, 64, 256):
        parts.append((f"{n}-edge star", fc.Polygon(random_polygon(rng, n, False, 1.0)), 0.005))
    parts.append(("bracket.dxf", read_part(ROOT / "examples" / "bracket.dxf")[0], 0.0))
    rows = []
    for name, part, margin in parts:
        lo, hi = part.vertices.min(axis=0), part.vertices.max(axis=0)
        w = 0.1 * (hi - lo)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", fc.GeometryWarning)
            point = fc.optimal_grasp(part, margin).contacts[0].point
            cases = {
                "free": {},
                "zone covering nothing": {"keep_out": [(*(hi + 10.0), *(hi + 11.0))]},
                "clamp zone": {"keep_out": [(*(lo - w), *(lo + w))]},
                "one fixed contact": {"fixed": [point]},
            }
            times: dict[str, list[float]] = {case: [] for case in cases}
            results = {}
            for _ in range(runs if len(part.edges) < 200 else 3):
                for case, kw in cases.items():
                    t = time.perf_counter()
                    results[case] = fc.optimal_grasp(part, margin, **kw)
                    times[case].append(time.perf_counter() - t)
        free_s = float(np.median(times["free"]))
        row = {"part": name, "edges": len(part.edges), "free_s": free_s}
        for case in cases:
            r, sec = results[case], float(np.median(times[case]))
            row[case] = {
                "seconds": sec,
                "ratio": sec / free_s,
                "quality": r.quality,
                "status": r.status,
                "pieces": len(r.table),
            }
        rows.append(row)
    return {"rows": rows, "runs": runs}


def _friction_part(name: str, vertices, k: int, time_limit: float) -> dict:
    """One frictional whole-part search (mu 0.5) in this process: the median of 5 warm runs
    when one takes under 0.5 s, and this process's peak RSS."""
    warnings.simplefilter("ignore")
    part = fc.Polygon(vertices)
    paper = json.loads((ROOT / "examples" / "paper_object.json").read_text())["vertices"]
    fc.optimal_grasp(fc.Polygon(paper), friction=0.5, contacts=k)  # (warm: imports, caches)
    times, r = [], None
    for _ in range(5):
        t = time.perf_counter()
        r = fc.optimal_grasp(part, friction=0.5, contacts=k, time_limit=time_limit)
        times.append(time.perf_counter() - t)
        if times[-1] >= 0.5:
            break
    return {
        "part": name,
        "edges": len(part.edges),
        "contacts": k,
        "seconds": float(np.median(times)),
        "quality": r.quality,
        "status": r.status,
        "gap": r.gap,
        "bounded": r.stats.get("bounded"),
        "listed_sets": r.stats.get("listed_sets"),
        "edge_sets": r.stats.get("edge_sets"),
        "peak_mib": _peak_rss() / 2**20,
    }


def friction_section(time_limit: float = 60.0) -> dict:
    """Frictional grasps (mu 0.5): whole parts with two, three and four fingers (status, gap,
    seconds, peak RSS; each part and finger count in a fresh process), and per edge set the
    single-set and batched searches against IPOPT from random starts (``crosscheck``)."""
    from formclosure.crosscheck import ipopt_friction_contacts
    from formclosure.friction import search as friction

    paper_v = json.loads((ROOT / "examples" / "paper_object.json").read_text())["vertices"]
    rng = np.random.default_rng(24)
    parts = [("paper object", paper_v, (2, 3, 4))]
    for n, ks in ((12, (2, 3, 4)), (32, (2, 3, 4)), (64, (2, 3)), (256, (2, 3)), (1000, (2, 3))):
        parts.append((f"{n}-edge star", random_polygon(rng, n, False, 1.0).tolist(), ks))
    rows = []
    for name, vertices, ks in parts:
        for k in ks:
            with multiprocessing.get_context("spawn").Pool(1) as pool:
                rows.append(pool.apply(_friction_part, (name, vertices, k, time_limit)))
    # per edge set: 20 sets of three of the paper's edges that hold the part
    paper = fc.Polygon(paper_v)
    table = paper.edge_table()
    every = friction.edge_sets(len(table), 3)
    q = friction.best_first(table, 0.5, every, time_limit, shared=False).quality
    sets = every[q > 0][:20]
    fc.edge_optimal(table, tuple(sets[0]), friction=0.5)  # (warm)
    single = [timed(lambda s=s: fc.edge_optimal(table, tuple(s), friction=0.5))[1] for s in sets]
    many, batched = timed(lambda: friction.best_first(table, 0.5, sets, time_limit, shared=False))
    ipopt, agree = [], []
    for s, want in zip(sets, many.quality, strict=True):
        a, d = table.angles[s], table.distances[s]
        lo, hi = table.tau_min[s], table.tau_max[s]
        starts = lo + (hi - lo) * rng.uniform(size=(8, 3))
        (got, _), sec = timed(ipopt_friction_contacts, a, d, lo, hi, 0.5, starts)
        ipopt.append(sec)
        agree.append(abs(got - want) <= 1e-6 or got < want)
    return {
        "rows": rows,
        "sets": len(sets),
        "batched_per_set_s": batched / len(sets),
        "single_set_s": float(np.median(single)),
        "ipopt_per_set_s": float(np.median(ipopt)),
        "ipopt_starts": 8,
        "ipopt_never_better": bool(all(agree)),
        "certified_sets": int(sum(many.upper_bound - many.quality <= 1e-8)),
    }


def outline_section(n: int = 1_000_000) -> dict:
    """Reading, merging and validating a million-vertex outline (GEOS), and a CSV of it."""
    import tempfile

    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    r = 1.0 + 0.3 * np.cos(7 * t)
    v = np.column_stack([r * np.cos(t), r * np.sin(t)])
    out = {"vertices": n}
    start = time.perf_counter()
    fc.Polygon(v)
    out["polygon_s"] = time.perf_counter() - start
    from formclosure.readers import read_part

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "big.csv"
        np.savetxt(path, v, delimiter=",", fmt="%.17g")
        start = time.perf_counter()
        read_part(path)
        out["csv_read_and_validate_s"] = time.perf_counter() - start
    return out


def write_batch_parts(folder: Path, parts: int) -> list[int]:
    """The batch section's seeded parts as ``part000.json``, ... in ``folder``; their edges."""
    rng = np.random.default_rng(9)
    edges = []
    for k in range(parts):
        n = int(rng.integers(6, 40))
        edges.append(n)
        v = random_polygon(rng, n, convex=bool(k % 2), scale=50.0).tolist()
        (folder / f"part{k:03d}.json").write_text(json.dumps({"vertices": v}))
    return edges


def batch_section(parts: int) -> dict:
    """``formclosure batch`` on generated parts with 1 and 2 local workers, against a shell
    loop of ``formclosure solve --json`` over the same files (each pays start and import)."""
    import shutil
    import subprocess
    import tempfile

    folder = Path(tempfile.mkdtemp(prefix="formclosure-bench-"))
    edges = write_batch_parts(folder, parts)
    exe = str(Path(sys.executable).with_name("formclosure"))
    # as a user's shell runs it: bytecode caches written (a first run writes them)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    subprocess.run([exe, "solve", str(folder / "part000.json")], env=env, capture_output=True)
    out = {"parts": parts, "edges_median": float(np.median(edges)), "edges_max": max(edges)}
    for workers in (1, 2):
        results = folder / f"results{workers}.parquet"
        t = time.perf_counter()
        subprocess.run(
            [exe, "batch", str(folder), "--out", str(results), "--workers", str(workers)],
            check=False,
            capture_output=True,
            env=env,
        )
        out[f"batch_{workers}_workers_parts_per_s"] = parts / (time.perf_counter() - t)
    loops = {
        "shell_loop_parts_per_s": 'for f in "$1"/*.json; do "$2" solve "$f" --json >/dev/null;done',
        # the floor: an interpreter that imports NumPy and nothing of ours, as often
        "numpy_loop_per_s": 'for f in "$1"/*.json; do "$3" -c "import numpy"; done',
    }
    for key, loop in loops.items():
        t = time.perf_counter()
        subprocess.run(
            ["bash", "-c", loop, "-", str(folder), exe, sys.executable], check=False, env=env
        )
        out[key] = parts / (time.perf_counter() - t)
    out["batch_2_over_shell_loop"] = (
        out["batch_2_workers_parts_per_s"] / out["shell_loop_parts_per_s"]
    )
    shutil.rmtree(folder, ignore_errors=True)
    return out


STARTUP_PROBE = """
import time
t0 = time.perf_counter()
import formclosure as fc
t1 = time.perf_counter()
from formclosure.readers import read_part
part = read_part("examples/paper_object.json")[0]
t2 = time.perf_counter()
fc.optimal_grasp(part, 0.05, 1.0)
print(t1 - t0, time.perf_counter() - t2)
"""


def startup_section(runs: int = 5) -> dict:
    """What a new process pays (issue 26): ``formclosure solve`` on the paper's part, whole
    process, and in a fresh interpreter ``import formclosure`` and the first ``optimal_grasp``
    (medians of ``runs``; bytecode caches written by a first run)."""
    import subprocess

    exe = str(Path(sys.executable).with_name("formclosure"))
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    solve, imports, first = [], [], []
    for k in range(runs + 1):
        t = time.perf_counter()
        subprocess.run(
            [exe, "solve", "examples/paper_object.json"],
            cwd=ROOT,
            env=env,
            capture_output=True,
            check=True,
        )
        if k:  # (the first run writes the bytecode caches)
            solve.append(time.perf_counter() - t)
        done = subprocess.run(
            [sys.executable, "-c", STARTUP_PROBE],
            cwd=ROOT,
            env=env,
            capture_output=True,
            text=True,
            check=True,
        )
        a, b = (float(x) for x in done.stdout.split())
        if k:
            imports.append(a)
            first.append(b)
    return {
        "solve_process_s": statistics.median(solve),
        "import_s": statistics.median(imports),
        "first_grasp_ms": 1e3 * statistics.median(first),
    }


def polygon_row(report: dict, edges: int, search: str) -> dict | None:
    """The whole-part table's row of the star with ``edges`` edges and ``search``."""
    rows = report["random_polygons"]["polygons"]
    return next((r for r in rows if r["edges"] == edges and r["search"] == search), None)


def yardstick(rep: dict) -> dict:
    """The small searches against the numba path's run at the same machine speed: IPOPT per
    set over the search's time, against that ratio in the numba run (``numba_run``);
    ``at_numba_speed_ms`` is the search's time scaled to that run's IPOPT.  IPOPT per set is
    the one timed next to the search (``ipopt_local_ms``) scaled to the whole table's median
    (``ipopt_ms``); without one, the edge-sets table's median, timed minutes before."""
    numba = numba_run()
    e = rep["edge_sets"]
    whole = e["ipopt"]["median_ms"]
    scale = whole / e["ipopt_first_median_ms"] if "ipopt_first_median_ms" in e else None
    star = polygon_row(rep, 32, "best-first")
    now = {"paper_ms": (rep["paper_object"]["best_first_median_ms"], rep["paper_object"])}
    if star is not None:
        now["star32_ms"] = (1e3 * star["seconds"], star)
    out = {"edge_sets_ipopt_ms": whole, "numba_ipopt_ms": numba["ipopt_ms"]}
    for key, (ms, row) in now.items():
        local = row.get("ipopt_local_ms")
        ipopt_ms = whole if local is None or scale is None else local * scale
        out[key] = {
            "ms": ms,
            "ipopt_ms": ipopt_ms,
            "timed_next_to_it": local is not None and scale is not None,
            "ipopt_over_search": ipopt_ms / ms,
            "numba_ms": numba[key],
            "numba_ipopt_over_search": numba["ipopt_ms"] / numba[key],
            "speed_up_over_numba": (ipopt_ms / ms) / (numba["ipopt_ms"] / numba[key]),
            "at_numba_speed_ms": ms * numba["ipopt_ms"] / ipopt_ms,
            "target_ms": NUMBA_TARGETS[key],
        }
    return out


def numba_run() -> dict:
    """The numba run's IPOPT per set and its 32-edge star's and paper's part's best-first
    searches, ms (``NUMBA_REPORT``)."""
    old = json.loads(NUMBA_REPORT.read_text())
    star = polygon_row(old, 32, "best-first")
    return {
        "ipopt_ms": old["edge_sets"]["ipopt"]["median_ms"],
        "star32_ms": 1e3 * star["seconds"],
        "paper_ms": old["paper_object"]["best_first_median_ms"],
    }


def numba_rows(rep: dict) -> list[tuple[str, float, float, float]]:
    """Every row this run shares with the numba run (``NUMBA_REPORT``): ``(row, numba, now,
    now at the numba run's machine speed)``, times in seconds, smaller is faster; the scale is
    the edge-sets table's IPOPT per set of the two runs."""
    old = json.loads(NUMBA_REPORT.read_text())
    scale = old["edge_sets"]["ipopt"]["median_ms"] / rep["edge_sets"]["ipopt"]["median_ms"]
    pairs = []
    e0, e1 = old["edge_sets"], rep["edge_sets"]
    pairs.append(
        ("edge sets, batched, per set", e0["batched_ms_per_set"], e1["batched_ms_per_set"])
    )
    for key, name in (("single", "edge sets, single set"), ("enumeration", "enumeration")):
        pairs.append((f"{name}, median", e0[key]["median_ms"], e1[key]["median_ms"]))
    pairs.append(("edge sets, single set, worst", e0["single"]["max_ms"], e1["single"]["max_ms"]))
    pairs = [(name, a / 1e3, b / 1e3) for name, a, b in pairs]
    p0, p1 = old["paper_object"], rep["paper_object"]
    for key, name in (
        ("analytic_median_ms", "Algorithm 1"),
        ("best_first_median_ms", "best-first"),
    ):
        pairs.append((f"the paper's part, {name}", p0[key] / 1e3, p1[key] / 1e3))

    for r in old["random_polygons"]["polygons"]:
        now = polygon_row(rep, r["edges"], r["search"])
        if now is not None:
            counts = f" (runs: {r.get('runs', '-')} / {now.get('runs', '-')})"
            pairs.append(
                (f"{r['edges']} edges, {r['search']}{counts}", r["seconds"], now["seconds"])
            )
    for key in ("bracket", "d_shaft"):
        if key in rep and key in old:
            counts = f" (runs: {old[key].get('runs', '-')} / {rep[key].get('runs', '-')})"
            pairs.append((key + counts, old[key]["seconds"], rep[key]["seconds"]))
    b0, b1 = old.get("batch", {}), rep.get("batch", {})
    for key, name in (
        ("batch_1_workers_parts_per_s", "formclosure batch, 1 worker, per part"),
        ("batch_2_workers_parts_per_s", "formclosure batch, 2 workers, per part"),
        ("shell_loop_parts_per_s", "shell loop of formclosure solve --json, per part"),
    ):
        if key in b0 and key in b1:
            pairs.append((name, 1 / b0[key], 1 / b1[key]))
    return [(name, a, b, b * scale) for name, a, b in pairs]


def _numba_table(rep: dict) -> list[str]:
    if not NUMBA_REPORT.exists():
        return []
    old = json.loads(NUMBA_REPORT.read_text())
    lines = [
        "## Against the numba path (the run of commit 8030764), at the same machine speed",
        "",
        f"IPOPT per set of the edge-sets table (the same code and seeded sets in both runs): "
        f"{old['edge_sets']['ipopt']['median_ms']:.2f} ms then, "
        f"{rep['edge_sets']['ipopt']['median_ms']:.2f} ms in this run; this run's times scaled "
        "by their ratio (the machine's speed swings 2x between runs here, and moves within a "
        "run: a row's spell can differ from the edge-sets table's).",
        "",
        "Runs: how many runs' median each time is, in the numba run and in this one (the first "
        "run in a fresh process is the slowest). `benchmarks/side_by_side.py` times the two "
        "versions on one machine state instead.",
        "",
        "| row | numba ms | this run ms | this run / numba | at the same speed |",
        "|---|---|---|---|---|",
    ]
    slower = []
    for name, a, b, scaled in numba_rows(rep):
        ms = [f"{1e3 * x:.4g}" if x < 10 else f"{1e3 * x:,.0f}" for x in (a, b)]
        lines.append(f"| {name} | {ms[0]} | {ms[1]} | {b / a:.2f} | {scaled / a:.2f} |")
        if scaled > a:
            slower.append(name)
    lines += [
        "",
        "- target: no row slower than the numba path; at the same speed, slower: "
        + (", ".join(slower) if slower else "none"),
        "",
    ]
    return lines


def _yardstick_lines(rep: dict) -> list[str]:
    y = yardstick(rep)
    names = {"star32_ms": "the 32-edge star", "paper_ms": "the paper's part (lambda 1)"}
    lines = []
    for key, name in names.items():
        if key not in y:
            continue
        r = y[key]
        where = "timed next to the search" if r["timed_next_to_it"] else "the edge-sets table's"
        lines.append(
            f"- {name} at the numba run's machine speed (IPOPT per set as the yardstick, "
            f"{where}: {r['ipopt_ms']:.2f} ms, against {y['numba_ipopt_ms']:.2f} ms in the numba "
            f"run, commit 8030764): IPOPT per set / search = {r['ipopt_over_search']:.1f} against "
            f"{r['numba_ipopt_over_search']:.1f} with numba ({r['numba_ms']:.2f} ms), "
            f"{r['speed_up_over_numba']:.2f}x faster: {r['at_numba_speed_ms']:.2f} ms there "
            f"(target <= {r['target_ms']} ms)"
        )
    return lines


def threads_markdown(rep: dict) -> list[str]:
    """The threads and the threads-under-load tables (``markdown`` and ``--threads-only``)."""
    lines: list[str] = []
    t = rep.get("threads")
    if t:
        lines += [
            "## Threads (the best-first search, random stars as above, fresh processes)",
            "",
            "| edges | 1 thread s | 2 threads s | speed-up | same steps |",
            "|---|---|---|---|---|",
        ]
        for n, r in t.items():
            lines.append(
                f"| {n} | {_seconds(r['one_thread_s'])} | {_seconds(r['two_threads_s'])} | "
                f"{r['speedup']:.2f}x | {'yes' if r['same_steps'] else 'NO'} |"
            )
        lines += ["", "- target: the 1,000-edge star >= 1.6x on 2 threads", ""]
    load = rep.get("load")
    if load:
        lines += [
            f"## Threads under load (whole processes; {load['cores']} cores; busy processes on "
            "every core but one)",
            "",
            "| part | machine | default threads s | --threads 1 s | default / one | same Q |",
            "|---|---|---|---|---|---|",
        ]
        for r in load["rows"]:
            machine = f"{r['busy_processes']} busy" if r["loaded"] else "quiet"
            lines.append(
                f"| {r['part']} | {machine} | {r['default_s']:.2f} | {r['one_thread_s']:.2f} | "
                f"{r['ratio']:.2f} | {'yes' if r['same_q'] else 'NO'} |"
            )
        lines += ["", "- target (issue 48): under load, default <= 1.15x --threads 1", ""]
    return lines


def markdown(rep: dict) -> str:
    e, p, g = rep["edge_sets"], rep["paper_object"], rep["random_polygons"]
    bf = e["brute_force_50"]
    lines = [
        "# formclosure benchmark",
        "",
        "Machine: " + ", ".join(f"{k} {v}" for k, v in rep["machine"].items()),
        "",
        f"## Edge sets ({e['sets']} seeded random sets, {e['with_closure']} with closure, "
        f"{e['certified']} certified)",
        "",
        "| method | median ms | p10 | p90 | max |",
        "|---|---|---|---|---|",
        f"| batched: one `edge_optimal_many` call, per set | {e['batched_ms_per_set']:.3f} | "
        "- | - | - |",
    ]
    rows = (
        ("single set: `edge_optimal`", e["single"]),
        (f"enumeration of every structure ({e['enumeration']['sets']} sets)", e["enumeration"]),
        ("IPOPT, both classes", e["ipopt"]),
        (f"brute force, 50/edge ({bf['sets']} sets)", bf),
    )
    for name, st in rows:
        lines.append(
            f"| {name} | {st['median_ms']:.2f} | {st['p10_ms']:.2f} | {st['p90_ms']:.2f} "
            f"| {st['max_ms']:.1f} |"
        )
    lines += [
        "",
        f"- IPOPT per set / batched per set: {e['ipopt_over_batched']:.0f} (target >= 100)",
        f"- IPOPT / single set, ratio of medians: {e['ipopt_over_single_ratio_of_medians']:.2f}"
        f" (target >= 5); worst single set {e['single']['max_ms']:.1f} ms (target <= 20)",
        "- IPOPT / enumeration, ratio of medians: "
        f"{e['ipopt_over_enumeration_ratio_of_medians']:.2f}; brute force / single set: "
        f"{e['brute_over_single_ratio_of_medians']:.0f}",
        f"- largest |dQ| against IPOPT: {e['largest_abs_dq_vs_ipopt']:.2e} (target 1e-9); "
        f"single set against batched: {e['largest_abs_dq_single_vs_batched']:.1e}; "
        "batched minus enumeration: "
        f"{e['smallest_q_batched_minus_enumeration']:.1e} .. "
        f"{e['largest_q_batched_minus_enumeration']:.1e}; "
        f"smallest Q_batched - Q_brute: {e['min_q_batched_minus_brute']:.2e}",
        "",
        "## The paper's object (lambda = 1, margin 0.05)",
        "",
        f"- Algorithm 1 (search='paper'): median {p['analytic_median_ms']:.1f} ms over "
        f"{p['analytic_runs']} warm runs (target 20 ms), Q = {p['quality']:.7f} on "
        f"{', '.join(p['edges'])}, stats {p['stats']}",
        f"- best-first search: median {p['best_first_median_ms']:.1f} ms (target 5 ms), Q = "
        f"{p['best_first_quality']:.7f} on {', '.join(p['best_first_edges'])}, solved "
        f"{p['best_first_stats']['solved']} sets (target <= 26), gap {p['best_first_gap']:.1e}",
        f"- Algorithm 1 with IPOPT in step 5.1: {p['ipopt_algorithm1_ms']:.1f} ms, "
        f"Q = {p['ipopt_quality']:.7f}",
        f"- exhaustive brute force ({p['exhaustive_brute_force_samples_per_edge']} samples per "
        f"edge, every closure set): {p['exhaustive_brute_force_ms']:.0f} ms, "
        f"Q = {p['exhaustive_brute_force_quality']:.7f}",
        "",
        "## Whole parts (best-first search; Algorithm 1 where listed)",
        "",
        "Seeded random star polygons, margin 0.005, torque scale 'radius'; each size in a fresh "
        f"process (peak RSS is that process's), time limit {g['budget_s']:.0f} s; a search "
        f"runs again while its runs took less than {REPEAT_S:g} s in all, up to {REPEATS} runs, "
        "and the median counts (the runs column); where Algorithm 1 is "
        f"listed, each search ran in {PROCESSES} fresh processes in turn and the process of "
        "median time is shown (a process's speed can differ from the next one's by 2x here).",
        "",
        "| edges | search | seconds | runs | peak RSS MiB | edge sets | bounded | solved | Q "
        "| gap | status |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    by_size = sorted(g["polygons"], key=lambda r: r["edges"])  # 80 is drawn last (seeds)
    files = [rep[k] for k in ("bracket", "d_shaft") if k in rep]
    for r in by_size + files:
        name = Path(r["file"]).name + " " if "file" in r else ""
        lines.append(
            f"| {name}{r['edges']} | {r['search']} | {_seconds(r['seconds'])} | "
            f"{r.get('runs', '-')} | {r['peak_mib']:.0f} | {r['edge_sets']} | "
            f"{r.get('bounded', '-')} | {r['solved']} | {r['quality']:.6f} "
            f"| {r['gap']:.1e} | {r['status']} |"
        )
    lines += [""]
    for n, ratio in sorted(g["paper_over_best_first"].items(), key=lambda kv: int(kv[0])):
        row = next(r for r in g["polygons"] if r["edges"] == int(n) and "proof_seconds" in r)
        lines.append(
            f"- {n} edges: Algorithm 1 / best-first time = {ratio:.1f} (target >= 100); the "
            f"proof alone (the optimum handed in) takes {1e3 * row['proof_seconds']:.1f} ms, "
            f"Algorithm 1 / proof = {g['paper_over_proof'][n]:.1f}"
        )
    lines += _yardstick_lines(rep)
    lines += [
        "- targets: 64 edges <= 1 s, 256 <= 5 s, 1,000 <= 30 s, peak RSS <= 1 GiB, every result "
        "proven optimal (gap <= 1e-9); the bracket <= 5 s (the D shaft has no target: one flat on "
        "an arc, where hull radii are loose)",
        "",
    ]
    lines += _numba_table(rep)
    c = rep.get("constraints")
    if c:
        lines += [
            "## Fixture constraints (median of warm runs in one process; ratio to the free search)",
            "",
            "| part | free search s | zone covering nothing | clamp zone (pieces) | one fixed "
            "contact |",
            "|---|---|---|---|---|",
        ]
        for r in c["rows"]:
            z, k, f = r["zone covering nothing"], r["clamp zone"], r["one fixed contact"]
            lines.append(
                f"| {r['part']} ({r['edges']} edges) | {_seconds(r['free_s'])} | "
                f"{z['ratio']:.2f}x | {k['ratio']:.2f}x ({k['pieces']}) | {f['ratio']:.2f}x |"
            )
        worst = max(r["zone covering nothing"]["ratio"] for r in c["rows"])
        lines += [
            "",
            f"- target: constraints cost at most 10 % over the free search; a zone covering "
            f"nothing (the constraints' own cost) is at most {worst:.2f}x here; a clamp zone "
            "and a fixed contact change the problem (more rows; a search over three contacts)",
            "",
        ]
    s = rep.get("startup")
    if s:
        lines += [
            "## A new process (the compiled core, no JIT)",
            "",
            f"- `formclosure solve examples/paper_object.json`: {s['solve_process_s']:.2f} s, "
            "whole process (median of 5; target <= 0.5 s)",
            f"- in a fresh interpreter: `import formclosure` {s['import_s']:.2f} s (target "
            f"<= 0.3 s), then the first `optimal_grasp` {s['first_grasp_ms']:.1f} ms (target "
            "<= 50 ms)",
            "",
        ]
    fr = rep.get("friction")
    if fr:
        lines += [
            "## Frictional grasps (mu = 0.5; status and certified gap; fresh process each)",
            "",
            "| part | contacts | seconds | Q | status | gap | sets listed / all | boxes "
            "| peak MiB |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for r in fr["rows"]:
            listed = r["listed_sets"] if r["listed_sets"] is not None else "-"
            lines.append(
                f"| {r['part']} ({r['edges']} edges) | {r['contacts']} | "
                f"{_seconds(r['seconds'])} | {r['quality']:.7f} | {r['status']} | "
                f"{r['gap']:.1e} | {listed} / {r['edge_sets']} | {r['bounded']} | "
                f"{r['peak_mib']:.0f} |"
            )
        ip = fr["ipopt_per_set_s"]
        lines += [
            "",
            f"- per edge set ({fr['sets']} sets of three of the paper's edges with closure): "
            f"IPOPT ({fr['ipopt_starts']} random starts) {1e3 * ip:.1f} ms, single set "
            f"{1e3 * fr['single_set_s']:.2f} ms ({ip / fr['single_set_s']:.0f}x), batched "
            f"{1e3 * fr['batched_per_set_s']:.2f} ms a set ({ip / fr['batched_per_set_s']:.0f}x)"
            f"; {fr['certified_sets']} of {fr['sets']} proven; IPOPT never better: "
            f"{'yes' if fr['ipopt_never_better'] else 'NO'}",
            "- targets: 3 fingers proven, the paper's part <= 10 ms, 64 edges <= 1 s, 256 <= 5 s,"
            " 1,000 <= 60 s; 2 fingers no slower; peak <= 1 GiB; per set batched >= 100x and "
            "single >= 10x IPOPT",
            "",
        ]
    o = rep.get("outline")
    if o:
        lines += [
            f"## A {o['vertices']:,}-vertex outline",
            "",
            f"- `Polygon` (merge and GEOS validation): {o['polygon_s']:.2f} s; read from CSV and "
            f"validated: {o['csv_read_and_validate_s']:.2f} s (target <= 5 s)",
            "",
        ]
    b = rep.get("batch")
    if b:
        lines += [
            f"## Batches of parts ({b['parts']} generated outlines, median {b['edges_median']:.0f}"
            f" edges, up to {b['edges_max']})",
            "",
            "| how | parts per second |",
            "|---|---|",
            f"| `formclosure batch`, 1 worker | {b['batch_1_workers_parts_per_s']:.1f} |",
            f"| `formclosure batch`, 2 workers | {b['batch_2_workers_parts_per_s']:.1f} |",
            f"| shell loop of `formclosure solve --json` | {b['shell_loop_parts_per_s']:.1f} |",
            f"| the floor: a shell loop of `python -c 'import numpy'` | "
            f"{b['numpy_loop_per_s']:.1f} |",
            "",
            f"- batch with 2 workers / shell loop: {b['batch_2_over_shell_loop']:.1f} (cluster "
            "start included); shell loop 1.2 parts per second with numba (the run of "
            f"2026-12-17): {b['shell_loop_parts_per_s'] / 1.2:.1f}x that (target 5x); a "
            f"process is {1 / b['shell_loop_parts_per_s'] - 1 / b['numpy_loop_per_s']:.3f} s "
            "more than an interpreter that imports NumPy, whose loop alone is "
            f"{b['numpy_loop_per_s'] / 1.2:.1f}x numba's in this run (no change to formclosure "
            "can pass that)",
            "",
        ]
    big = rep.get("large")
    if big:
        lines += [
            "## Large parts (random stars, margin 0.0005, --time-limit 60, every core)",
            "",
            "| edges | directions | seconds | Q | certified gap | status | nodes | peak RSS MiB |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for r in big:
            lines.append(
                f"| {r['edges']} | {r['directions']} | {r['seconds']:.1f} | {r['quality']:.6f} "
                f"| {r['gap']:.3g} | {r['status']} | {r['nodes']} | {r['peak_mib']:.0f} |"
            )
        lines += ["", "- target: answered within the limit, a certified gap, peak RSS <= 4 GiB", ""]
    real = rep.get("real_world")
    if real:
        lines += [
            "## Real-world outlines (margin 0, --time-limit 60, every core)",
            "",
            "| file | vertices | usable edges | read s | search s | Q | gap | status "
            "| peak RSS MiB |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for r in real:
            lines.append(
                f"| {r['file']} | {r['vertices']} | {r['usable_edges']} | {r['read_s']:.2f} | "
                f"{r['seconds']:.1f} | {r['quality']:.6f} | {r['gap']:.3g} | {r['status']} | "
                f"{r['peak_mib']:.0f} |"
            )
        lines += ["", "- target: a 10,000-edge real-world outline proven optimal in <= 60 s", ""]
    lines += threads_markdown(rep)
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sets", type=int, default=1000)
    parser.add_argument("--brute", type=int, default=20)
    parser.add_argument("--enumerated", type=int, default=100)
    # drawn in this order from one seed: 80 (the most Algorithm 1 takes) last keeps the others
    parser.add_argument("--sizes", type=int, nargs="*", default=[8, 16, 32, 64, 256, 1000, 80])
    parser.add_argument("--paper-sizes", type=int, nargs="*", default=[8, 16, 32, 64, 80])
    parser.add_argument("--budget", type=float, default=120.0, help="seconds per search")
    parser.add_argument("--parts", type=int, default=200, help="parts for the batch section")
    parser.add_argument(
        "--threads-only",
        action="store_true",
        help="only the threads and threads-under-load sections, into results/threads.md",
    )
    args = parser.parse_args()
    warnings.simplefilter("ignore", RuntimeWarning)
    if args.threads_only:
        rep = {"machine": machine(), "threads": threads_section(), "load": load_section()}
        text = "\n".join(
            [
                "# formclosure threads benchmark",
                "",
                "Machine: " + ", ".join(f"{k} {v}" for k, v in rep["machine"].items()),
                "",
            ]
            + threads_markdown(rep)
        )
        OUT.mkdir(parents=True, exist_ok=True)
        (OUT / "threads.json").write_text(json.dumps(rep, indent=2))
        (OUT / "threads.md").write_text(text)
        keep("threads", rep, text)
        print(text)
        return
    rep = {
        "machine": machine(),
        "edge_sets": edge_sets_section(args.sets, args.brute, args.enumerated, 3),
        "paper_object": paper_section(5),
        "startup": startup_section(),
        "random_polygons": polygons_section(args.sizes, args.paper_sizes, args.budget),
        "threads": threads_section(),
        "load": load_section(),
        "large": large_section(),
        "real_world": real_world_section(),
        "bracket": file_section("bracket.dxf", args.budget),
        "d_shaft": file_section("d_shaft.dxf", args.budget),
        "constraints": constraints_section(),
        "friction": friction_section(),
        "outline": outline_section(),
        "batch": batch_section(args.parts),
    }
    rep["numba_yardstick"] = yardstick(rep)
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "report.json").write_text(json.dumps(rep, indent=2))
    (OUT / "report.md").write_text(markdown(rep))
    keep("report", rep, markdown(rep))
    print(markdown(rep))
    print(f"report: {OUT / 'report.md'}")


if __name__ == "__main__":
    main()
