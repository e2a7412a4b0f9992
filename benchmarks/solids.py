"""The solid bench (``make bench`` runs it after the planar one; ``make bench-solids`` alone):
the seven-locator fixture of solid parts against IPOPT and against a sampling planner.

- **Per face set**: the local climb (SLSQP with the exact facet gradients) against IPOPT
  (``crosscheck.ipopt_solid``), 20 random starts each on the same face sets; the best Q of
  each, seconds per start, and whether IPOPT ever beats the climb's best.
- **Whole parts**: ``optimal_grasp`` with time limits of 1, 10 and 60 s on a box, an
  L-bracket, a plate with holes and meshes written by other programs (pybullet's data):
  Q, the certified upper bound, the relative gap and status; Q recomputed by Qhull.
- **Against sampling** (Dex-Net's way: area-weighted random contacts, the best of 10^4 and
  10^5): Q and seconds, beside the search's Q at 10 s.
- **Reading**: a 1.3-million-triangle binary STL read and checked (closed, manifold,
  orientable, not crossing itself), whole process.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
from archive import publish  # (benchmarks/archive.py: every run kept in results/runs/)

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))  # the test parts (box, extrusions)
OUT = ROOT / "benchmarks" / "results"
DATA = ROOT / "tests" / "data" / "solids"
CAD = ROOT / "benchmarks" / "data" / "cad"

import formclosure as fc  # noqa: E402
from formclosure.crosscheck import ipopt_solid  # noqa: E402
from formclosure.solids import local  # noqa: E402
from formclosure.solids.optimal import recomputed_quality  # noqa: E402
from formclosure.solids.search import SolidSearch  # noqa: E402
from solid_parts import box, l_bracket, plate_with_holes  # noqa: E402


def parts() -> dict:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = {
            "box 3 x 2 x 1": fc.Polyhedron(*box()),
            "L-bracket": fc.Polyhedron(*l_bracket()),
            "plate with two holes": fc.Polyhedron(*plate_with_holes()),
        }
        for name in ("jenga.obj", "random_009.obj", "finger_tip_left.stl", "shape_sorter.obj"):
            out[f"{name} (pybullet)"] = fc.read_part(DATA / name)[0]
        for name in ("fixture_block.stl", "l_bracket.stl", "flange.stl", "fixture_block.step"):
            out[f"{name} (CadQuery)"] = fc.read_part(CAD / name)[0]
    return out


def margin_of(name: str) -> float:
    """The CAD parts (millimetres) are solved with a 1 mm margin, the others with none."""
    return 1.0 if "CadQuery" in name else 0.0


def face_set_section(part, name: str, sets: int = 6, starts: int = 20) -> dict:
    """The climb against IPOPT, ``starts`` random starts each, on ``sets`` face sets (the
    best ones a short search meets)."""
    lam = part.torque_scale()
    search = SolidSearch(part, lam, 0.0, seed=5)
    search.sample(20_000, climbs=0)
    rng = np.random.default_rng(5)
    # face sets with closure among the samples
    seen: list[tuple[int, ...]] = []
    tree = search.tree
    for _ in range(200):
        search.best_q, search.best = 0.0, None
        search.sample(2048, climbs=0)
        if search.best is not None and tuple(sorted(search.best[0])) not in seen:
            seen.append(tuple(sorted(search.best[0])))
        if len(seen) >= sets:
            break
    rows = []
    for faces in seen:
        # the climb from `starts` random starts on these faces
        climb_q, climb_s = 0.0, []
        for _ in range(starts):
            pick = [search._on_face(f, 1)[0] for f in faces]
            cells = search.piece_cells[pick]
            st = []
            for c in cells:
                r = rng.random(2)
                if r.sum() > 1:
                    r = 1 - r
                t = tree.corners[c]
                st.append(t[0] + r[0] * (t[1] - t[0]) + r[1] * (t[2] - t[0]))
            regions = [tree.region_of[c] for c in cells]
            t0 = time.perf_counter()
            q, _ = local.climb(tree.a, tree.b, regions, np.array(st))
            climb_s.append(time.perf_counter() - t0)
            climb_q = max(climb_q, q)
        t0 = time.perf_counter()
        ipopt_q, _ = ipopt_solid(part, list(faces), lam, starts=starts, seed=7)
        ipopt_s = (time.perf_counter() - t0) / starts
        rows.append(
            {
                "faces": [part.labels[f] for f in faces],
                "climb_q": climb_q,
                "ipopt_q": ipopt_q,
                "climb_s_per_start": float(np.median(climb_s)),
                "ipopt_s_per_start": ipopt_s,
            }
        )
    return {"part": name, "starts": starts, "rows": rows}


def whole_part(part, name: str, limits=(1.0, 10.0, 60.0)) -> list[dict]:
    out = []
    for limit in limits:
        t0 = time.perf_counter()
        r = fc.optimal_grasp(part, margin=margin_of(name), time_limit=limit)
        seconds = time.perf_counter() - t0
        ipopt_q, _ = ipopt_solid(part, list(r.faces), r.torque_scale, margin_of(name))
        out.append(
            {
                "part": name,
                "faces": len(part.labels),
                "margin": margin_of(name),
                "ipopt_on_faces": ipopt_q,
                "limit_s": limit,
                "seconds": seconds,
                "quality": r.quality,
                "upper_bound": r.upper_bound_global,
                "relative_gap": r.gap / r.quality if r.quality > 0 else None,
                "status": r.status,
                "qhull_agrees": abs(recomputed_quality(r) - r.quality) <= 1e-9,
                "climbs": r.stats["climbs"],
                "nodes": r.stats["nodes"],
            }
        )
    return out


def sampling(part, name: str, counts=(10_000, 100_000), seed: int = 99) -> dict:
    """Dex-Net's way: area-weighted random contacts, the best of each count."""
    lam = part.torque_scale()
    out = {"part": name}
    for n in counts:
        search = SolidSearch(part, lam, margin_of(name), seed=seed)
        t0 = time.perf_counter()
        search.sample(n, climbs=0)
        out[f"best_of_{n}"] = search.best_q
        out[f"seconds_{n}"] = time.perf_counter() - t0
    return out


def reading_section() -> dict:
    import trimesh

    path = Path("/tmp/formclosure-bench-sphere.stl")
    mesh = trimesh.creation.icosphere(subdivisions=8)
    mesh.export(path)
    code = (
        "import time; t = time.perf_counter(); import formclosure as fc; "
        f"p, notes = fc.read_part({str(path)!r}); print(time.perf_counter() - t, len(p.triangles))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    seconds, triangles = done.stdout.split()
    return {"triangles": int(triangles), "seconds": float(seconds), "bytes": path.stat().st_size}


def whole_process_box(options=("--time-limit", "1")) -> dict:
    """``formclosure solve box.stl --json --quiet <options>`` in a fresh process."""
    import trimesh

    path = Path("/tmp/formclosure-bench-box.stl")
    trimesh.Trimesh(*box(), process=False).export(path)
    t0 = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "formclosure", "solve", str(path), "--json", "--quiet", *options],
        capture_output=True,
        text=True,
        check=True,
    )
    doc = json.loads(done.stdout)
    return {"seconds": time.perf_counter() - t0, "quality": doc["quality"], "gap": doc["gap"]}


def markdown(rep: dict) -> str:
    lines = [
        "# Solids: the seven-locator fixture",
        "",
        f"Run {rep['date']} on {rep['machine']}.",
        "",
    ]
    lines += [
        "## Whole parts",
        "",
        "| part | faces | limit | Q | upper bound | relative gap | status | IPOPT on its faces |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rep["whole"]:
        gap = "-" if r["relative_gap"] is None else f"{r['relative_gap']:.3g}"
        lines.append(
            f"| {r['part']} | {r['faces']} | {r['limit_s']:g} s | {r['quality']:.6f} | "
            f"{r['upper_bound']:.6f} | {gap} | {r['status']} | {r['ipopt_on_faces']:.6f} |"
        )
    lines += [
        "",
        "Q recomputed from the printed contacts by Qhull: "
        + (
            "agrees on every row (1e-9)."
            if all(r["qhull_agrees"] for r in rep["whole"])
            else "DISAGREES on some row."
        ),
    ]
    lines += [
        "",
        "## Against a sampling planner (area-weighted random contacts, Dex-Net's way)",
        "",
        "| part | best of 10^4 | best of 10^5 (seconds) | search at 10 s |",
        "|---|---|---|---|",
    ]
    ten = {r["part"]: r for r in rep["whole"] if r["limit_s"] == 10.0}
    for s in rep["sampling"]:
        lines.append(
            f"| {s['part']} | {s['best_of_10000']:.6f} | {s['best_of_100000']:.6f} "
            f"({s['seconds_100000']:.2f} s) | {ten[s['part']]['quality']:.6f} |"
        )
    lines += [
        "",
        "## Per face set: the climb against IPOPT (20 random starts each)",
        "",
        "| part | faces | climb's best Q | IPOPT's best Q | climb s/start | IPOPT s/start |",
        "|---|---|---|---|---|---|",
    ]
    for sec in rep["face_sets"]:
        for r in sec["rows"]:
            lines.append(
                f"| {sec['part']} | {','.join(r['faces'])} | {r['climb_q']:.6f} | "
                f"{r['ipopt_q']:.6f} | {1e3 * r['climb_s_per_start']:.1f} ms | "
                f"{1e3 * r['ipopt_s_per_start']:.1f} ms |"
            )
    rd = rep["reading"]
    lines += [
        "",
        "## Reading",
        "",
        f"A {rd['triangles']:,}-triangle binary STL ({rd['bytes'] / 1e6:.0f} MB) read and "
        f"checked in {rd['seconds']:.2f} s, whole process.",
        "",
        f"`formclosure solve box.stl --json --time-limit 1`: {rep['box_process']['seconds']:.2f} s "
        "whole process.",
    ]
    return "\n".join(lines) + "\n"


def main() -> None:
    import platform

    rep = {
        "date": time.strftime("%Y-%m-%d"),
        "machine": f"{platform.machine()}, {platform.python_version()}",
    }
    all_parts = parts()
    limits = (0.5, 10.0, 1.0) if "--quick" in sys.argv else (1.0, 10.0, 60.0)
    rep["whole"] = [row for name, p in all_parts.items() for row in whole_part(p, name, limits)]
    rep["sampling"] = [sampling(p, name) for name, p in all_parts.items()]
    rep["face_sets"] = [
        face_set_section(all_parts[name], name)
        for name in ("box 3 x 2 x 1", "L-bracket", "finger_tip_left.stl (pybullet)")
    ]
    rep["reading"] = reading_section()
    rep["box_process"] = whole_process_box()
    publish("solids", rep, markdown(rep), OUT)


if __name__ == "__main__":
    main()
