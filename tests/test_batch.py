"""``formclosure batch`` on a real Dask LocalCluster: 30 parts of every format, bad ones as
error rows, every good row equal to ``formclosure solve --json``, kill and resume."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import write_formats
from formclosure.app import cli
from formclosure.app.batch import COLUMN_NAMES, ResultsFile, solve_many
from formclosure.geometry.samples import random_polygon

distributed = pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
BAD = {"truncated.dxf", "truncated.json", "bowtie.json", "no_closure.json"}


@pytest.fixture(scope="module")
def library(tmp_path_factory) -> Path:
    """30 part files: 4 outlines in 6 formats, 2 files other programs wrote, 4 bad ones."""
    folder = tmp_path_factory.mktemp("library")
    rng = np.random.default_rng(11)
    for k, n in enumerate((7, 12, 40, 90)):
        vertices = random_polygon(rng, n, convex=k % 2 == 0, scale=10.0).tolist()
        write_formats(folder, vertices, stem=f"part{k}")
    shutil.copy(EXAMPLES / "bracket_lines.dxf", folder)  # LINE + ARC, a hole
    shutil.copy(EXAMPLES / "plate.svg", folder)  # matplotlib's savefig
    text = (EXAMPLES / "bracket.dxf").read_text()
    (folder / "truncated.dxf").write_text(text[: len(text) // 2])
    (folder / "truncated.json").write_text('{"vertices": [[0, 0], [4, 0], [4, 3')
    (folder / "bowtie.json").write_text(json.dumps({"vertices": [[0, 0], [2, 2], [2, 0], [0, 2]]}))
    edges = [{"angle": a, "torque": [-1.0, 1.0]} for a in (0.0, 0.5, 1.0, 1.5)]
    (folder / "no_closure.json").write_text(json.dumps({"edges": edges}))  # a half-plane
    assert len(list(folder.iterdir())) == 30
    return folder


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as c:
        yield c


def command_doc(path: str, capsys) -> tuple[int, dict | None, str]:
    """What ``formclosure solve PATH --json`` prints (in this process)."""
    capsys.readouterr()
    code = cli.main(["solve", path, "--json", "--quiet"])
    out, err = capsys.readouterr()
    return code, (json.loads(out) if out.strip() else None), err.strip()


def test_a_batch_on_a_local_cluster_equals_solve(library, cluster, tmp_path, capsys):
    out = tmp_path / "results.parquet"
    with distributed.Client(cluster) as client:
        rows = solve_many([library], client=client, out=out)
    files = sorted(str(f) for f in library.iterdir())
    assert [r["file"] for r in rows] == files
    assert {Path(r["file"]).name for r in rows if r["error"]} == BAD
    for row in rows:
        code, doc, err = command_doc(row["file"], capsys)
        if row["error"]:
            assert code == 2 and err == f"formclosure: {row['error']}", row["file"]
            continue
        assert code == 0, row["file"]
        assert row["status"] == doc["status"] == "optimal"
        for key in ("quality", "gap", "upper_bound", "upper_bound_global", "torque_scale"):
            assert row[key] == pytest.approx(doc[key], abs=1e-12), (row["file"], key)
        for k, c in enumerate(doc["contacts"], start=1):
            assert row[f"c{k}_edge"] == c["edge"]
            assert row[f"c{k}_number"] == doc["edge_numbers"][k - 1]
            assert row[f"c{k}_source"] == c["source"]
            np.testing.assert_allclose(
                [row[f"c{k}_x"], row[f"c{k}_y"], row[f"c{k}_nx"], row[f"c{k}_ny"]],
                c["point"] + c["normal"],
                atol=1e-12,
            )
            assert row[f"c{k}_torque"] == pytest.approx(c["torque"], abs=1e-12)
        assert row["stats_solved"] == doc["stats"]["solved"]
        assert row["stats_edge_sets"] == doc["stats"]["edge_sets"]
    # two workers took part; the table on disk is the rows
    assert len({r["worker"] for r in rows}) == 2
    import pyarrow.parquet as pq

    assert pq.read_table(out).to_pylist() == rows
    assert not (tmp_path / "results.parquet.journal.jsonl").exists()


def test_csv_and_parquet_agree(library, tmp_path):
    rows = solve_many(sorted(library.glob("part0.*")) + [library / "bowtie.json"])
    for name in ("r.csv", "r.jsonl", "r.parquet"):
        sink = ResultsFile(tmp_path / name)
        sink.finish(rows)
        back = sink.load()
        assert back == rows, name
        assert list(back[0]) == list(COLUMN_NAMES)


def run_batch(*args, **kw):
    return subprocess.Popen(
        [sys.executable, "-m", "formclosure", "batch", *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its cluster's processes too, for killpg
        # Ctrl-C as a terminal's foreground job has it, even where this runs with SIGINT
        # ignored (a background job of a shell: `make test &` ignores it in every child)
        preexec_fn=_default_sigint,
        **kw,
    )


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def written(path: Path) -> dict[str, dict]:
    rows = ResultsFile(path).load() if path.exists() else []
    return {r["file"]: r for r in rows}


def test_kill_midway_and_rerun_completes_without_redoing(library, tmp_path):
    out = tmp_path / "results.jsonl"
    proc = run_batch(library, "--out", out, "--workers", "2", "--quiet")
    deadline = time.monotonic() + 180
    while len(written(out)) < 3 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = written(out)
    assert 3 <= len(before) < 30, "the batch should have been killed midway"
    proc = run_batch(library, "--out", out, "--workers", "2", "--quiet")
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 1  # the bad files are error rows
    after = written(out)
    assert sorted(after) == sorted(str(f) for f in library.iterdir())
    for f, row in before.items():  # finished rows were not redone
        assert after[f] == row, f
    assert f"({len(before)} already in {out})" in err
    assert len(out.read_text().splitlines()) == 30  # one row per part
    # a changed file is redone, the others are not; --force redoes all
    changed = library / "part0.csv"
    changed.write_text(changed.read_text() + "\n")
    proc = run_batch(library, "--out", out, "--workers", "1", "--quiet")
    _, err = proc.communicate(timeout=300)
    assert "(29 already in" in err and "1 run in" in err
    assert written(out)[str(changed)]["sha256"] != after[str(changed)]["sha256"]


def test_ctrl_c_stops_cleanly_and_keeps_the_rows(library, tmp_path):
    # parts that take their whole time limit keep the batch running well after its first
    # rows (the 30 of the library alone can all finish between two looks at the journal, and
    # so did random 300-edge stars once the search got fast): near-circular 400-gons, whose
    # many nearly equal sets are not proven in 1.5 s
    slow = tmp_path / "slow"
    slow.mkdir()
    rng = np.random.default_rng(3)
    for k in range(6):
        t = np.linspace(0.0, 2.0 * np.pi, 400, endpoint=False) + rng.uniform(0, 1e-3, 400)
        v = np.c_[np.cos(t), np.sin(t)] * (1.0 + rng.uniform(0, 1e-3, 400))[:, None]
        (slow / f"circle{k}.json").write_text(json.dumps({"vertices": v.tolist()}))
    total = 30 + 6
    out = tmp_path / "results.parquet"
    limit = ("--time-limit", "1.5")
    proc = run_batch(library, slow, "--out", out, "--workers", "2", *limit)
    journal = tmp_path / "results.parquet.journal.jsonl"
    deadline = time.monotonic() + 180
    while len(written_jsonl(journal)) < 3 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGINT)  # as Ctrl-C does: the client and its workers
    stdout, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted after" in err and stdout == ""
    kept = written(out)
    assert 3 <= len(kept) < total and not journal.exists()  # the Parquet file holds them
    proc = run_batch(library, slow, "--out", out, "--workers", "2", "--quiet", *limit)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 1 and f"({len(kept)} already in" in err
    assert len(written(out)) == total


def written_jsonl(path: Path) -> list[str]:
    return path.read_text().splitlines() if path.exists() else []


def test_scheduler_address_and_exit_codes(library, cluster, tmp_path):
    good = [library / "part0.json", library / "plate.svg"]
    out = tmp_path / "good.csv"
    proc = run_batch(*good, "--out", out, "--scheduler", cluster.scheduler_address)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert "2 parts, 2 solved, 0 errors" in err and cluster.scheduler_address in err
    assert len(written(out)) == 2
    proc = run_batch(*good, "--out", out, "--scheduler", cluster.scheduler_address, "--force")
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0 and "(0 already in" in err
    for args in (
        (tmp_path / "none" / "*.json", "--out", out),  # matches nothing
        (*good, "--out", tmp_path / "r.xlsx"),  # an unknown table format
        (*good, "--out", out, "--workers", "0"),
        (*good,),  # no --out
    ):
        proc = run_batch(*args)
        stdout, err = proc.communicate(timeout=120)
        assert proc.returncode == 2, args
        assert stdout == "" and len(err.strip().splitlines()) == 1 and "Traceback" not in err
