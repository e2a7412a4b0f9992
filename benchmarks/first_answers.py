"""First answers (``make bench`` runs it; ``make bench-first`` alone): what a new process pays
on the example files, and a shell loop over DXF parts.

- **Fresh interpreter, every planar file of ``examples/``**: ``import formclosure``, reading
  the file (``fc.read_part``), the first ``optimal_grasp`` (the part's defaults) and a
  second one, each timed inside the process; medians of ``RUNS`` processes after one that
  writes the bytecode caches.
- **Whole process**: ``formclosure solve <file> --json`` on each file; the DXF files also with
  ``FORMCLOSURE_DXF=ezdxf`` (the reference reader, as every DXF was read before the light
  path): the peer in the same run.
- **Shell loop over ``LOOP_PARTS`` DXF parts** (closed LWPOLYLINEs of 6 to 40 vertices, near
  convex, some edges outward arcs (bulges), written by ezdxf): parts per second with the
  light path and with the reference, and the floor (a shell loop of
  ``python -c "import numpy"``).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from archive import publish  # (benchmarks/archive.py: every run kept in results/runs/)

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "benchmarks" / "results"
RUNS = 5
LOOP_PARTS = 50
PLANAR = (".dxf", ".json", ".svg")

PROBE = """
import sys, time
t0 = time.perf_counter()
import formclosure as fc
t1 = time.perf_counter()
part = fc.read_part(sys.argv[1])[0]
t2 = time.perf_counter()
result = fc.optimal_grasp(part)
t3 = time.perf_counter()
assert result.status == "optimal", result.status
fc.optimal_grasp(part)
print(t1 - t0, t2 - t1, t3 - t2, time.perf_counter() - t3)
"""


def environment(reference: bool = False) -> dict:
    """A user's shell (bytecode caches written); ``reference``: DXF through ezdxf."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONDONTWRITEBYTECODE",)}
    env.pop("FORMCLOSURE_DXF", None)
    if reference:
        env["FORMCLOSURE_DXF"] = "ezdxf"
    return env


def timed(cmd: list[str], env: dict, runs: int = RUNS) -> float:
    """The median seconds of ``runs`` whole processes (after one that writes caches)."""
    seconds = []
    for k in range(runs + 1):
        t = time.perf_counter()
        subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, check=True)
        if k:
            seconds.append(time.perf_counter() - t)
    return statistics.median(seconds)


def file_rows() -> list[dict]:
    exe = str(Path(sys.executable).with_name("formclosure"))
    rows = []
    for path in sorted((ROOT / "examples").iterdir()):
        if path.suffix not in PLANAR:
            continue
        inside = []
        for k in range(RUNS + 1):
            done = subprocess.run(
                [sys.executable, "-c", PROBE, str(path)],
                cwd=ROOT,
                env=environment(),
                capture_output=True,
                text=True,
                check=True,
            )
            if k:
                inside.append([float(x) for x in done.stdout.split()])
        a, r, s, w = (statistics.median(col) for col in zip(*inside, strict=True))
        row = {"file": path.name, "import_s": a, "read_s": r, "first_solve_ms": 1e3 * s}
        row["second_solve_ms"] = 1e3 * w
        cmd = [exe, "solve", str(path.relative_to(ROOT)), "--json"]
        row["process_s"] = timed(cmd, environment())
        if path.suffix == ".dxf":
            row["process_ezdxf_s"] = timed(cmd, environment(reference=True))
        rows.append(row)
    return rows


def write_dxf_parts(folder: Path, parts: int) -> None:
    import ezdxf

    rng = np.random.default_rng(21)
    for k in range(parts):
        n = int(rng.integers(6, 40))
        angles = np.sort(rng.uniform(0, 2 * np.pi, n))
        radii = 40.0 * (1.0 + 0.05 * rng.random(n))  # (near convex: outward bulges never cross)
        bulges = np.where(rng.random(n) < 0.15, rng.uniform(0.02, 0.1, n), 0.0)
        points = [
            (float(r * np.cos(a)), float(r * np.sin(a)), float(b))
            for r, a, b in zip(radii, angles, bulges, strict=True)
        ]
        doc = ezdxf.new(units=4)
        doc.modelspace().add_lwpolyline(points, format="xyb", close=True)
        doc.saveas(folder / f"part{k:03d}.dxf")


def loop_section(parts: int = LOOP_PARTS) -> dict:
    exe = str(Path(sys.executable).with_name("formclosure"))
    folder = Path(tempfile.mkdtemp(prefix="formclosure-first-"))
    write_dxf_parts(folder, parts)
    loop = 'for f in "$1"/*.dxf; do "$2" solve "$f" --json >/dev/null || exit 1; done'
    floor = 'for f in "$1"/*.dxf; do "$3" -c "import numpy"; done'
    out = {"parts": parts}
    for key, script, reference in [
        ("light_parts_per_s", loop, False),
        ("ezdxf_parts_per_s", loop, True),
        ("numpy_floor_per_s", floor, False),
    ]:
        cmd = ["bash", "-c", script, "-", str(folder), exe, sys.executable]
        quiet = {"env": environment(reference), "check": True, "stderr": subprocess.DEVNULL}
        subprocess.run(cmd, **quiet)  # (caches)
        t = time.perf_counter()
        subprocess.run(cmd, **quiet)
        out[key] = parts / (time.perf_counter() - t)
    out["light_over_ezdxf"] = out["light_parts_per_s"] / out["ezdxf_parts_per_s"]
    return out


def markdown(rep: dict) -> str:
    lines = [
        "# First answers",
        "",
        f"Run {rep['date']} on {rep['machine']}.",
        "",
        "## A fresh process on each planar example (medians of 5 processes)",
        "",
        "| file | `import formclosure` s | read s | first solve ms (target <= 50) | "
        "the second solve ms | `formclosure solve --json` s | the same with ezdxf s |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rep["files"]:
        ref = f"{r['process_ezdxf_s']:.3f}" if "process_ezdxf_s" in r else "-"
        lines.append(
            f"| {r['file']} | {r['import_s']:.3f} | {r['read_s']:.3f} | "
            f"{r['first_solve_ms']:.1f} | {r['second_solve_ms']:.1f} | {r['process_s']:.3f} | "
            f"{ref} |"
        )
    b = next((r for r in rep["files"] if r["file"] == "bracket.dxf"), None)
    loop = rep["loop"]
    lines += [
        "",
        f"- `formclosure solve examples/bracket.dxf --json`: {b['process_s']:.3f} s whole "
        f"process (target <= 0.35 s); {b['process_ezdxf_s']:.3f} s reading with ezdxf"
        if b
        else "",
        "- the first solve less the second is what a new process pays once (imports, LAPACK's "
        "look-up, the compiled core's start); the second is the search itself",
        "",
        f"## A shell loop of `formclosure solve --json` over {loop['parts']} DXF parts",
        "",
        "| reader | parts per second |",
        "|---|---|",
        f"| light path (`readers.dxf_tags`) | {loop['light_parts_per_s']:.2f} |",
        f"| ezdxf (`FORMCLOSURE_DXF=ezdxf`, the reader before) | {loop['ezdxf_parts_per_s']:.2f} |",
        f"| the floor: `python -c 'import numpy'` | {loop['numpy_floor_per_s']:.2f} |",
        "",
        f"- light / ezdxf: {loop['light_over_ezdxf']:.2f}x (target >= 2.5x)",
        "",
    ]
    return "\n".join(lines)


def main() -> None:
    import platform
    from datetime import date

    rep = {
        "date": date.today().isoformat(),
        "machine": f"{platform.machine()}, {os.cpu_count()} cpus, {platform.python_version()}",
        "files": file_rows(),
        "loop": loop_section(),
    }
    publish("first_answers", rep, markdown(rep), OUT)


if __name__ == "__main__":
    main()
