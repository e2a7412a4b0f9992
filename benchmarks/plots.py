"""The performance page's plots and headline table, from one bench run's JSON.

    python benchmarks/plots.py [report.json]     (default: out/bench/report.json, else the
                                                  committed run in benchmarks/results/)

Writes ``docs/_static/perf/{edges,per_set,batch}.svg`` and ``docs/performance_figures.md``
(the table the performance page and the README show).  ``make bench`` runs it after the bench.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
FIGURES = ROOT / "docs" / "_static" / "perf"
TABLE = ROOT / "docs" / "performance_figures.md"
plt.rcParams.update({"svg.hashsalt": "formclosure", "font.size": 9})  # the same file each run


def _save(fig, name: str) -> None:
    FIGURES.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(FIGURES / name, metadata={"Date": None})
    plt.close(fig)


def edges_plot(rep: dict) -> None:
    """Time to the proven optimum against the number of edges (log-log)."""
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    rows = rep["random_polygons"]["polygons"]
    for search, style, label in (
        ("best-first", "o-", "frictionless, best-first (the default)"),
        ("paper", "s--", "frictionless, Algorithm 1 (search='paper')"),
    ):
        pts = sorted((r["edges"], r["seconds"]) for r in rows if r["search"] == search)
        if pts:
            ax.plot(*zip(*pts, strict=True), style, label=label)
    friction = rep.get("friction", {}).get("rows", [])
    for k, style in ((2, "^-"), (3, "v-"), (4, "d-")):
        pts = sorted((r["edges"], r["seconds"]) for r in friction if r["contacts"] == k)
        if pts:
            ax.plot(*zip(*pts, strict=True), style, label=f"friction, {k} fingers")
    for r in rep.get("real_world", []):
        ax.plot(r["vertices"], r["seconds"], "k*", markersize=9)
        ax.annotate(Path(r["file"]).stem, (r["vertices"], r["seconds"]), textcoords="offset "
                    "points", xytext=(-50, 6))  # fmt: skip
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("edges of the part")
    ax.set_ylabel("seconds to the proven optimum (one process)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    _save(fig, "edges.svg")


def per_set_plot(rep: dict) -> None:
    """Time per edge set: the analytic solver (batched, single, every structure) and IPOPT."""
    e = rep["edge_sets"]
    rows = [
        ("batched edge_optimal_many", e["batched_ms_per_set"], None),
        ("single edge_optimal", e["single"]["median_ms"], e["single"]),
        ("every structure enumerated", e["enumeration"]["median_ms"], e["enumeration"]),
        ("IPOPT, both classes", e["ipopt"]["median_ms"], e["ipopt"]),
        ("brute force, 50 per edge", e["brute_force_50"]["median_ms"], e["brute_force_50"]),
    ]
    fig, ax = plt.subplots(figsize=(6.4, 2.8))
    y = range(len(rows))
    ax.barh(list(y), [r[1] for r in rows], color=["#2da44e"] * 3 + ["#cf222e", "#888"])
    for k, (_, med, spread) in enumerate(rows):
        if spread:
            ax.plot([spread["p10_ms"], spread["p90_ms"]], [k, k], "k-", lw=1)
        ax.text(med * 1.15, k, f"{med:.3g} ms", va="center", fontsize=8)
    ax.set_yticks(list(y), [r[0] for r in rows])
    ax.invert_yaxis()
    ax.set_xscale("log")
    ax.set_xlabel(f"ms per edge set (median, p10-p90 bar; {e['sets']} random sets)")
    ax.set_xlim(right=max(r[1] for r in rows) * 8)
    _save(fig, "per_set.svg")


def batch_plot(rep: dict) -> None:
    b = rep["batch"]
    rows = [
        ("formclosure batch, 2 workers", b["batch_2_workers_parts_per_s"]),
        ("formclosure batch, 1 worker", b["batch_1_workers_parts_per_s"]),
        ("shell loop of formclosure solve --json", b["shell_loop_parts_per_s"]),
    ]
    fig, ax = plt.subplots(figsize=(6.4, 2.0))
    ax.barh(range(len(rows)), [r[1] for r in rows], color="#1f6feb")
    for k, (_, v) in enumerate(rows):
        ax.text(v + 0.5, k, f"{v:.1f}", va="center", fontsize=8)
    ax.set_yticks(range(len(rows)), [r[0] for r in rows])
    ax.invert_yaxis()
    ax.set_xlabel(f"parts per second ({b['parts']} parts, median {b['edges_median']:.0f} edges)")
    _save(fig, "batch.svg")


def table(rep: dict) -> str:
    """The headline figures, one row each, with the run's date and machine."""
    m = rep["machine"]
    polys = {(r["edges"], r["search"]): r for r in rep["random_polygons"]["polygons"]}
    e, b, s = rep["edge_sets"], rep["batch"], rep["startup"]
    paper_ms = rep["paper_object"]["best_first_median_ms"]
    rows = [
        ("the paper's part, proven optimal", f"{paper_ms:.2g} ms"),
        ("examples/bracket.dxf (160 edges), proven", f"{rep['bracket']['seconds'] * 1e3:.0f} ms"),
    ]
    for n in (64, 256):
        if (n, "best-first") in polys:
            seconds = polys[(n, "best-first")]["seconds"]
            rows.append((f"random {n}-edge polygon, proven", f"{seconds:.3g} s"))
    for r in rep.get("real_world", []):
        rows.append((f"{Path(r['file']).name} ({r['vertices']:,} edges), {r['status']}",
                     f"{r['seconds']:.1f} s"))  # fmt: skip
    rows += [
        ("one edge set (Algorithm 2), median", f"{e['single']['median_ms']:.2g} ms "
         f"(IPOPT {e['ipopt']['median_ms']:.2g} ms)"),
        ("`formclosure solve` process / `import formclosure`",
         f"{s['solve_process_s']:.2f} s / {s['import_s']:.2f} s"),
        ("batch of 200 small parts, 2 workers", f"{b['batch_2_workers_parts_per_s']:.0f} parts/s"),
    ]  # fmt: skip
    lines = [
        f"Run of {m.get('date', 'an undated run')} on {m['cpus']} cores ({m['processor']}, "
        f"Python {m['python']}, NumPy {m['numpy']}), one process each:",
        "",
        "| what | time |",
        "|---|---|",
        *[f"| {a} | {t} |" for a, t in rows],
    ]
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> None:
    default = ROOT / "out" / "bench" / "report.json"
    path = Path(argv[0]) if argv else (default if default.exists() else
                                       ROOT / "benchmarks" / "results" / "report.json")  # fmt: skip
    rep = json.loads(path.read_text())
    edges_plot(rep)
    per_set_plot(rep)
    batch_plot(rep)
    TABLE.write_text(table(rep))
    print(f"plots of {path} in {FIGURES.relative_to(ROOT)}, table in {TABLE.relative_to(ROOT)}")


if __name__ == "__main__":
    main(sys.argv[1:])
