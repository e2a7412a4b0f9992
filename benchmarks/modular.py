"""The modular fixture bench (``make bench`` runs it; ``make bench-modular`` alone): every
fixture of three pins on a lattice of holes and a clamp, the best 10 proven.

- **Whole process**: ``formclosure modular PART --json`` on the paper's part (pitch 0.5 and
  0.25, pins of radius 0.1, margin 0.05) and on ``examples/bracket.dxf`` (pitch 25 mm, pins
  of radius 6 mm), the median of three processes; the count of valid fixtures, the best Q and
  that Q as a fraction of the part's unconstrained optimum (``optimal_grasp``, the same
  margin and torque scale).
- **Against a brute force** (the tests' independent enumeration: lattice angles sampled every
  half degree, bisection where the third pin crosses its line): the same fixtures, and the
  time of each, in this process.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
from archive import publish  # (benchmarks/archive.py: every run kept in results/runs/)

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
OUT = ROOT / "benchmarks" / "results"

import formclosure as fc  # noqa: E402
from test_modular import NOTCHED, PAPER, _api_keys, brute_force  # noqa: E402

CASES = (
    ("the paper's part", "examples/paper_object.json", 0.5, 0.1, 0.05),
    ("the paper's part", "examples/paper_object.json", 0.25, 0.1, 0.05),
    ("examples/bracket.dxf (100 x 60 mm, 208 edges)", "examples/bracket.dxf", 25.0, 6.0, 0.0),
)


def whole_process(path: str, pitch: float, r: float, margin: float, repeats: int = 3) -> dict:
    cmd = [sys.executable, "-m", "formclosure", "modular", path, "--pitch", str(pitch),
           "--pin-radius", str(r), "--margin", str(margin), "--json"]  # fmt: skip
    seconds, doc = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        done = subprocess.run(cmd, capture_output=True, text=True, check=True, cwd=ROOT)
        seconds.append(time.perf_counter() - start)
        doc = json.loads(done.stdout)
    return {"seconds": statistics.median(seconds), "seconds_each": seconds, "doc": doc}


def rows() -> list[dict]:
    out = []
    for name, path, pitch, r, margin in CASES:
        run = whole_process(path, pitch, r, margin)
        doc = run["doc"]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            part = fc.read_part(ROOT / path)[0]
            free = fc.optimal_grasp(part, margin=margin)
        best = doc["fixtures"][0]["quality"] if doc["fixtures"] else 0.0
        out.append(
            {
                "part": name,
                "pitch": pitch,
                "pin_radius": r,
                "margin": margin,
                "seconds": run["seconds"],
                "seconds_each": run["seconds_each"],
                "count": doc["count"],
                "status": doc["status"],
                "best_q": best,
                "unconstrained_q": free.quality,
                "fraction": best / free.quality,
                "stats": doc["stats"],
            }
        )
    return out


def peer() -> list[dict]:
    """Our enumeration against the brute force of the tests, on the same fixtures."""
    out = []
    for name, vertices, pitch, r, margin in (
        ("the paper's part", PAPER, 1.0, 0.2, 0.05),
        ("a notched rectangle", NOTCHED, 1.0, 0.15, 0.0),
    ):
        part = fc.Polygon(vertices)
        size = float(np.ptp(part.vertices, axis=0).max())
        start = time.perf_counter()
        result = fc.modular_fixtures(part, pitch, r, margin=margin, top=None)
        ours = time.perf_counter() - start
        start = time.perf_counter()
        brute = brute_force(part, pitch, r, margin)
        theirs = time.perf_counter() - start
        out.append(
            {
                "part": name,
                "pitch": pitch,
                "pin_radius": r,
                "margin": margin,
                "enumeration_s": ours,
                "brute_force_s": theirs,
                "ratio": theirs / ours,
                "valid": result.stats["distinct"],
                "brute_force_valid": len(brute),
                "with_closure": result.count,
                "all_found": _api_keys(result, size) <= brute
                and result.stats["distinct"] == len(brute),
            }
        )
    return out


def markdown(rep: dict) -> str:
    lines = [
        "# formclosure modular fixture bench",
        "",
        "Machine: " + rep["machine"],
        "",
        "## Whole process (`formclosure modular PART --json`, the best 10 proven; median of 3)",
        "",
        "| part | pitch | pin radius | margin | s | valid fixtures | status | best Q | "
        "unconstrained Q | fraction |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rep["rows"]:
        lines.append(
            f"| {r['part']} | {r['pitch']:g} | {r['pin_radius']:g} | {r['margin']:g} | "
            f"{r['seconds']:.2f} | {r['count']} | {r['status']} | {r['best_q']:.6f} | "
            f"{r['unconstrained_q']:.6f} | {r['fraction']:.3f} |"
        )
    lines += [
        "",
        "- targets (issue 44): the paper's part at pitch 0.5 <= 2 s; at 0.25 and the bracket "
        "<= 30 s",
        "",
        "## Against a brute force over sampled lattice angles (every fixture, in-process)",
        "",
        "| part | pitch | pin radius | enumeration s | brute force s | brute / ours | valid | "
        "with closure | same fixtures |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rep["peer"]:
        lines.append(
            f"| {r['part']} | {r['pitch']:g} | {r['pin_radius']:g} | {r['enumeration_s']:.3f} | "
            f"{r['brute_force_s']:.1f} | {r['ratio']:.0f}x | {r['valid']} | {r['with_closure']} | "
            f"{'yes' if r['all_found'] else 'NO'} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    import platform

    rep = {
        "machine": f"{platform.platform()}, {platform.processor()}, python "
        f"{platform.python_version()}, numpy {np.__version__}",
        "rows": rows(),
        "peer": peer(),
    }
    publish("modular", rep, markdown(rep), OUT)


if __name__ == "__main__":
    main()
