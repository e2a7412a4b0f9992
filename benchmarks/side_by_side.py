"""This version against another one on one machine state: the same parts, warm, the two
interpreters alternating (``--rounds``), medians.  ``make bench`` compares with the numba
path's run through a yardstick (IPOPT per set), because the machine's speed swings 2x
between runs; this times both versions in the same minutes instead, and a shell loop of
``formclosure solve --json`` of each (``--shell`` parts).

The numba path (commit 8030764, the run issue 26's targets came from), for ``--other``::

    git worktree add /tmp/numba 8030764
    python3 -m venv /tmp/nbv
    /tmp/nbv/bin/pip install "numba>=0.60" numpy scipy casadi
    /tmp/nbv/bin/pip install --no-deps -e /tmp/numba
    .venv/bin/python benchmarks/side_by_side.py --other /tmp/nbv/bin/python

The parts are written by this version (the bench's seeded stars, the paper's part, the
example DXF files as read here) and handed to both as vertices; each search must give the
same Q in both versions.  The other version's first process compiles numba's kernels (about
a minute, cached after).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

# (name, margin, torque scale): the bench's rows (the paper's part with its lambda = 1)
PARTS = (
    ("the paper's part", 0.05, 1.0),
    ("32-edge star", 0.005, "radius"),
    ("64-edge star", 0.005, "radius"),
    ("256-edge star", 0.005, "radius"),
    ("bracket.dxf", 0.0, "radius"),
    ("d_shaft.dxf", 0.0, "radius"),
)

# run by each interpreter: warm searches of every part for at least SECONDS each, medians
CHILD = r"""
import json, statistics, sys, time, warnings
import formclosure as fc
warnings.simplefilter("ignore")
parts, seconds = json.load(open(sys.argv[1])), float(sys.argv[2])
kw = {"threads": 1} if "threads" in fc.optimal_grasp.__code__.co_varnames else {}
out = {}
for name, (vertices, margin, scale) in parts.items():
    p = fc.Polygon(vertices)
    r = fc.optimal_grasp(p, margin, scale, **kw)
    runs, end = [], time.perf_counter() + seconds
    while len(runs) < 3 or time.perf_counter() < end:
        t = time.perf_counter()
        fc.optimal_grasp(p, margin, scale, **kw)
        runs.append(time.perf_counter() - t)
    out[name] = [statistics.median(runs), r.quality]
print(json.dumps(out))
"""


def parts() -> dict:
    """The parts as vertices, with their margins and torque scales."""
    from formclosure.geometry.samples import random_polygon
    from formclosure.readers import read_part

    rng = np.random.default_rng(5)
    stars = {n: random_polygon(rng, n, convex=False, scale=1.0) for n in (8, 16, 32, 64, 256)}
    paper = json.loads((ROOT / "examples" / "paper_object.json").read_text())["vertices"]
    out = {}
    for name, margin, scale in PARTS:
        if name.endswith(".dxf"):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                vertices = read_part(ROOT / "examples" / name)[0].vertices.tolist()
        elif name.endswith("star"):
            vertices = stars[int(name.split("-")[0])].tolist()
        else:
            vertices = paper
        out[name] = (vertices, margin, scale)
    return out


def shell_loops(pythons: dict, count: int, rounds: int) -> dict:
    """Parts per second of a shell loop of ``formclosure solve --json`` over the bench's first
    ``count`` batch parts, each version's loop in turn ``rounds`` times (medians)."""
    from run import write_batch_parts  # (the bench's batch parts; run.py is beside this file)

    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    loop = 'for f in "$1"/*.json; do "$2" solve "$f" --json >/dev/null; done'
    out: dict[str, list[float]] = {name: [] for name in pythons}
    with tempfile.TemporaryDirectory() as folder:
        write_batch_parts(Path(folder), count)
        for _ in range(rounds):
            for name, python in pythons.items():
                exe = str(Path(python).with_name("formclosure"))
                start = time.perf_counter()
                subprocess.run(["bash", "-c", loop, "-", folder, exe], env=env, check=True)
                out[name].append(count / (time.perf_counter() - start))
    return {name: statistics.median(v) for name, v in out.items()}


def run(python: str, path: Path, seconds: float) -> dict:
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    env.pop("PYTHONDONTWRITEBYTECODE", None)  # (the other version's cache of compiled kernels)
    done = subprocess.run(
        [python, "-c", CHILD, str(path), str(seconds)],
        env=env,
        cwd=tempfile.gettempdir(),  # (not this checkout's src/ on the path)
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--other", required=True, help="the other version's Python")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=3.0, help="per part and process")
    parser.add_argument("--shell", type=int, default=20, help="parts for the shell loops")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "parts.json"
        path.write_text(json.dumps(parts()))
        run(args.other, path, 0.0)  # (its kernels loaded or compiled once, untimed)
        times: dict[str, list[dict]] = {"this": [], "other": []}
        for _ in range(args.rounds):
            times["other"].append(run(args.other, path, args.seconds))
            times["this"].append(run(sys.executable, path, args.seconds))
    print("| part | other ms | this ms | this / other | same Q |")
    print("|---|---|---|---|---|")
    for name, _, _ in PARTS:
        a = statistics.median(r[name][0] for r in times["other"])
        b = statistics.median(r[name][0] for r in times["this"])
        same = abs(times["other"][0][name][1] - times["this"][0][name][1]) <= 1e-9
        print(
            f"| {name} | {1e3 * a:.3f} | {1e3 * b:.3f} | {b / a:.2f} | {'yes' if same else 'NO'} |"
        )
    if args.shell:
        loops = shell_loops({"other": args.other, "this": sys.executable}, args.shell, args.rounds)
        print(
            f"\nshell loop of formclosure solve --json over {args.shell} parts: other "
            f"{loops['other']:.2f}, this {loops['this']:.2f} parts per second "
            f"({loops['this'] / loops['other']:.1f}x)"
        )


if __name__ == "__main__":
    main()
