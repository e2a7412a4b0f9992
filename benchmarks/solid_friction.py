"""The frictional solid bench (``make bench`` runs it; ``make bench-solid-friction`` alone):
three and four frictional fingers on solid parts, against IPOPT and against a sampling planner.

- **Whole parts**: ``optimal_grasp(part, friction=0.5, contacts=3)`` with time limits of 2 and
  10 s (and four fingers at 10 s) on a box, an L-bracket, the 3-D bracket of the examples, a
  mesh from pybullet's data and a CadQuery part: Q, the certified bound, the relative gap;
  Q rebuilt from the printed points and forces by Qhull; IPOPT on the answer's faces.
- **Against sampling** (a sampling planner's way, as Dex-Net samples: area-weighted random
  finger placements, each scored by the same Q): the exact best of 10^3, 10^4 and 10^5
  placements (every one's support bound computed, then Q by Qhull in that order until no
  unscored placement's bound beats the best), its seconds, and the search's Q at 10 s.
- **Per face set**: ``face_optimal`` (2 s) against IPOPT from 20 random starts on the same
  faces: Q of each and seconds.
- **Whole process**: ``formclosure solve box.stl --friction 0.5 --contacts 3 --time-limit 2``.
"""

from __future__ import annotations

import sys
import time
import warnings
from pathlib import Path

import numpy as np
from archive import publish  # (benchmarks/archive.py: every run kept in results/runs/)
from scipy.spatial import ConvexHull

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))  # the test parts (box, extrusions)
OUT = ROOT / "benchmarks" / "results"
MU = 0.5

from solids import whole_process_box  # noqa: E402  (benchmarks/solids.py)

import formclosure as fc  # noqa: E402
from formclosure.crosscheck import ipopt_solid_friction  # noqa: E402
from formclosure.solids.friction import primitive_wrenches, quality  # noqa: E402
from formclosure.solids.friction_search import FrictionSolidSearch  # noqa: E402
from solid_parts import box, l_bracket  # noqa: E402


def parts() -> dict:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return {
            "box 3 x 2 x 1": (fc.Polyhedron(*box()), 0.0),
            "L-bracket": (fc.Polyhedron(*l_bracket()), 0.0),
            "bracket_3d.stl (examples)": (
                fc.read_part(ROOT / "examples" / "bracket_3d.stl")[0],
                1.0,
            ),
            "jenga.obj (pybullet)": (fc.read_part(ROOT / "tests/data/solids/jenga.obj")[0], 0.0),
            "fixture_block.stl (CadQuery)": (
                fc.read_part(ROOT / "benchmarks/data/cad/fixture_block.stl")[0],
                1.0,
            ),
        }


def qhull_q(r) -> float:
    """Q from the result's printed points and forces alone."""
    w = [
        np.r_[f, r.torque_scale * np.cross(np.asarray(c.point) - r.part.center, f)]
        for c in r.contacts
        for f in np.asarray(c.forces)
    ]
    return max(0.0, float(-ConvexHull(np.array(w)).equations[:, -1].max()))


def whole_part(part, margin, name, contacts=3, limits=(2.0, 10.0)) -> list[dict]:
    out = []
    for limit in limits:
        t0 = time.perf_counter()
        r = fc.optimal_grasp(part, friction=MU, contacts=contacts, margin=margin, time_limit=limit)
        seconds = time.perf_counter() - t0
        ipopt_q = 0.0
        if r.form_closure:
            ipopt_q, _ = ipopt_solid_friction(
                part, list(r.faces), r.torque_scale, MU, margin=margin, starts=8
            )
        out.append(
            {
                "part": name,
                "fingers": contacts,
                "faces": len(part.labels),
                "limit_s": limit,
                "seconds": seconds,
                "quality": r.quality,
                "upper_bound": r.upper_bound_global,
                "relative_gap": r.gap / r.quality if r.quality > 0 else None,
                "status": r.status,
                "qhull_agrees": r.form_closure and abs(qhull_q(r) - r.quality) <= 1e-9,
                "ipopt_on_faces": ipopt_q,
                "nodes": r.stats.get("nodes"),
            }
        )
    return out


def best_of(part, margin, n: int, seed: int = 99) -> tuple[float, float]:
    """The exact best Q of ``n`` area-weighted random 3-finger placements, and the seconds."""
    search = FrictionSolidSearch(part, part.torque_scale(), margin, 3, MU, 8, seed=seed)
    t0 = time.perf_counter()
    faces, st, _ = search.placements(n)
    estimate = np.empty(n)
    for lo in range(0, n, 8192):  # the support bound of each placement
        f, x = faces[lo : lo + 8192], st[lo : lo + 8192]
        w = search.pa[f] + np.einsum("nkmij,nkj->nkmi", search.pb[f], x)
        estimate[lo : lo + 8192] = (
            (w.reshape(len(f), -1, 6) @ search.directions.T).max(axis=1).min(axis=1)
        )
    best = 0.0
    for k in np.argsort(-estimate, kind="stable").tolist():
        if estimate[k] <= best:
            break  # no placement left can beat the best: it is the best of the n
        best = max(best, quality(primitive_wrenches(search.pa, search.pb, faces[k], st[k])))
    return best, time.perf_counter() - t0


def sampling(part, margin, name, search_q) -> dict:
    out = {"part": name, "search_10s": search_q}
    for n in (1_000, 10_000, 100_000):
        q, seconds = best_of(part, margin, n)
        out[f"best_of_{n}"], out[f"seconds_{n}"] = q, seconds
    return out


def face_sets(part, margin, name, sets) -> list[dict]:
    rows = []
    lam = part.torque_scale()
    for faces in sets:
        t0 = time.perf_counter()
        r = fc.face_optimal(part, faces, margin=margin, friction=MU, time_limit=2)
        ours_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        numbers = [part.labels.index(f) for f in faces]
        q, _ = ipopt_solid_friction(part, numbers, lam, MU, margin=margin, starts=20, seed=3)
        rows.append(
            {
                "part": name,
                "faces": faces,
                "quality": r.quality,
                "upper_bound": r.upper_bound_global,
                "seconds": ours_s,
                "ipopt_q": q,
                "ipopt_seconds": time.perf_counter() - t0,
            }
        )
    return rows


def markdown(rep: dict) -> str:
    lines = [
        "# Solids: three and four frictional fingers (mu = 0.5, 8-edge pyramids)",
        "",
        f"Run {rep['date']} on {rep['machine']}.",
        "",
        "## Whole parts",
        "",
        "| part | fingers | faces | limit | Q | upper bound | relative gap | status | "
        "IPOPT on its faces (8 starts) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rep["whole"]:
        gap = "-" if r["relative_gap"] is None else f"{r['relative_gap']:.3g}"
        lines.append(
            f"| {r['part']} | {r['fingers']} | {r['faces']} | {r['limit_s']:g} s | "
            f"{r['quality']:.6f} | {r['upper_bound']:.6f} | {gap} | {r['status']} | "
            f"{r['ipopt_on_faces']:.6f} |"
        )
    agree = all(r["qhull_agrees"] for r in rep["whole"] if r["quality"] > 0)
    lines += [
        "",
        "Q rebuilt from the printed points and forces by Qhull: "
        + ("agrees on every row (1e-9)." if agree else "DISAGREES on some row."),
        "",
        "## Against a sampling planner (the exact best of N area-weighted random placements)",
        "",
        "| part | best of 10^3 | best of 10^4 | best of 10^5 (seconds) | search at 10 s | "
        "search / best of 10^5 |",
        "|---|---|---|---|---|---|",
    ]
    for s in rep["sampling"]:
        ratio = s["search_10s"] / s["best_of_100000"] if s["best_of_100000"] > 0 else float("inf")
        lines.append(
            f"| {s['part']} | {s['best_of_1000']:.6f} | {s['best_of_10000']:.6f} | "
            f"{s['best_of_100000']:.6f} ({s['seconds_100000']:.1f} s) | {s['search_10s']:.6f} | "
            f"{ratio:.3f} |"
        )
    lines += [
        "",
        "## Per face set: face_optimal (2 s) against IPOPT (20 random starts)",
        "",
        "| part | faces | Q | upper bound | seconds | IPOPT's best Q | IPOPT seconds |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rep["face_sets"]:
        lines.append(
            f"| {r['part']} | {','.join(r['faces'])} | {r['quality']:.6f} | "
            f"{r['upper_bound']:.6f} | {r['seconds']:.2f} | {r['ipopt_q']:.6f} | "
            f"{r['ipopt_seconds']:.2f} |"
        )
    b = rep["box_process"]
    lines += [
        "",
        f"`formclosure solve box.stl --friction 0.5 --contacts 3 --time-limit 2`: "
        f"{b['seconds']:.2f} s whole process, Q {b['quality']:.6f}, certified gap {b['gap']:.3g}.",
    ]
    return "\n".join(lines) + "\n"


def main() -> None:
    import platform

    rep = {
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "machine": f"{platform.machine()}, {__import__('os').cpu_count()} cpus, python "
        f"{platform.python_version()}",
    }
    all_parts = parts()
    rep["whole"] = []
    for name, (part, margin) in all_parts.items():
        rep["whole"] += whole_part(part, margin, name)
    for name in ("box 3 x 2 x 1", "L-bracket"):
        part, margin = all_parts[name]
        rep["whole"] += whole_part(part, margin, name, contacts=4, limits=(10.0,))
    ten = {
        r["part"]: r["quality"] for r in rep["whole"] if r["limit_s"] == 10 and r["fingers"] == 3
    }
    rep["sampling"] = [
        sampling(part, margin, name, ten[name]) for name, (part, margin) in all_parts.items()
    ]
    box_part, _ = all_parts["box 3 x 2 x 1"]
    bracket, bm = all_parts["bracket_3d.stl (examples)"]
    rep["face_sets"] = face_sets(
        box_part, 0.0, "box 3 x 2 x 1", [["F3", "F3", "F4"], ["F1", "F2", "F3"]]
    )
    rep["face_sets"] += face_sets(bracket, bm, "bracket_3d.stl (examples)", [["F3", "F5", "F6"]])
    rep["box_process"] = whole_process_box(
        ("--friction", "0.5", "--contacts", "3", "--time-limit", "2")
    )
    publish("solid_friction", rep, markdown(rep), OUT)


if __name__ == "__main__":
    main()
