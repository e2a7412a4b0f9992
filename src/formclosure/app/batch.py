"""``formclosure batch``: a library of part files in, one results table out, on Dask.

Each part is one flat row (``COLUMNS``: the same columns in Parquet, CSV and JSON lines).
Rows are written as they finish; a rerun with the same output skips every part whose file
content and options are unchanged.  Parts are read and solved on the workers
(``solve_row``); the client only hashes files and writes rows.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import signal
import socket
import time
import traceback
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import fields
from datetime import UTC, datetime
from functools import cache
from glob import glob
from pathlib import Path

import numpy as np

from formclosure.app.document import (
    SolveOptions,
    StatusLine,
    file_error,
    no_grasp_message,
    solve_document,
    solve_file,
    solve_kit,
)
from formclosure.base.backend import check_threads, cores
from formclosure.base.errors import BatchError, FormClosureError
from formclosure.base.extras import require
from formclosure.geometry.polygon import Polygon
from formclosure.readers import SOLID_SUFFIXES

PART_SUFFIXES = (".json", ".csv", ".dxf", ".svg", ".wkt", ".geojson")
PART_SUFFIXES += SOLID_SUFFIXES  # (the mesh and STEP files, as the readers name them)
CONTACTS = 7  # contact columns: four for a planar part, seven for a solid's fixture
OUT_SUFFIXES = (".parquet", ".csv", ".jsonl")

CONTACT_COLUMNS = (
    ("edge", "string"),  # the edge label (a solid: the face's, F1 ...)
    ("number", "int64"),  # the part's 0-based edge (face) number
    ("x", "float64"),
    ("y", "float64"),
    ("z", "float64"),  # a solid's contacts only
    ("nx", "float64"),  # inward unit normal
    ("ny", "float64"),
    ("nz", "float64"),
    ("torque", "float64"),  # planar contacts only
    ("source", "string"),
    ("fixed", "bool"),  # placed by the designer (--fix)
    ("hole_i", "int64"),  # a modular fixture's locator: its hole (i, j) on the plate
    ("hole_j", "int64"),
)
COLUMNS: tuple[tuple[str, str], ...] = (
    ("file", "string"),
    ("sha256", "string"),
    ("status", "string"),
    ("error", "string"),  # empty when solved: the one line `formclosure solve` prints
    ("form_closure", "bool"),
    ("quality", "float64"),
    ("gap", "float64"),  # certified: upper_bound_global - quality (of the worst case, robust)
    ("upper_bound", "float64"),
    ("upper_bound_global", "float64"),
    ("worst_case_quality", "float64"),  # with a tolerance
    ("nominal_optimum", "float64"),  # with a tolerance
    ("torque_scale", "float64"),  # the lambda used
    ("kit_count", "int64"),  # batch --modular: the valid fixtures with closure,
    ("kit_angle", "float64"),  # and the best's pose: plate = R(angle) part + (tx, ty)
    ("kit_tx", "float64"),
    ("kit_ty", "float64"),
    *[(f"c{k}_{name}", kind) for k in range(1, CONTACTS + 1) for name, kind in CONTACT_COLUMNS],
    ("stats_search", "string"),
    ("stats_edge_sets", "int64"),
    ("stats_solved", "int64"),
    ("stats_bounded", "int64"),
    ("stats_nodes", "int64"),
    ("stats_evaluated", "int64"),
    ("read_s", "float64"),
    ("solve_s", "float64"),
    ("total_s", "float64"),
    ("solved_at", "string"),  # UTC, ISO 8601
    ("worker", "string"),  # host:pid
    *[(f"opt_{f.name}", "string") for f in fields(SolveOptions)],
    ("notes", "string"),
    ("version", "string"),
)
COLUMN_NAMES = tuple(name for name, _ in COLUMNS)
WORKER_FAILED = "worker failed"  # a row of a part whose worker died: a rerun solves it again
QUIET_WORKERS = "DASK_LOGGING__DISTRIBUTED"  # the workers' Dask log level, set at their start
COLUMN_TYPES = dict(COLUMNS)


@cache
def version() -> str:
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as package_version

    try:
        return package_version("formclosure")
    except PackageNotFoundError:
        return "unknown"


def expand_parts(patterns: Iterable[str | os.PathLike]) -> list[str]:
    """Part files of ``patterns``: a directory gives the part files it holds (recursively), a
    glob the part files it matches, a file itself (a missing file gets its error row)."""
    out: list[str] = []
    for pattern in patterns:
        text = os.fspath(pattern)
        path = Path(text)
        if path.is_dir():
            files = [
                str(f)
                for f in sorted(path.rglob("*"))
                if f.is_file() and f.suffix.lower() in PART_SUFFIXES
            ]
            if not files:
                raise BatchError(
                    f"{text}: the directory holds no part files ({', '.join(PART_SUFFIXES)})"
                )
        elif any(ch in text for ch in "*?["):
            files = [
                f
                for f in sorted(glob(text, recursive=True))
                if Path(f).is_file() and Path(f).suffix.lower() in PART_SUFFIXES
            ]
            if not files:
                raise BatchError(f"{text}: the pattern matches no part files")
        else:
            files = [text]
        out.extend(files)
    if not out:
        raise BatchError("no part files given")
    return list(dict.fromkeys(out))


def file_digest(path: str) -> str | None:
    """SHA-256 of the file's content, None when it cannot be read (its row says why)."""
    h = hashlib.sha256()
    try:
        with open(path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
    except OSError:
        return None
    return h.hexdigest()


def _base_row(path: str, digest: str | None, options: SolveOptions) -> dict:
    row = dict.fromkeys(COLUMN_NAMES)
    row.update(file=path, sha256=digest, error="", version=version())
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    for f, text in zip(fields(SolveOptions), _options_key(options), strict=True):
        row[f"opt_{f.name}"] = text
    return row


def solve_row(
    path: str,
    digest: str | None,
    options: SolveOptions,
    report: str | None = None,
    threads: int | None = None,
) -> dict:
    """One part's row (runs on a worker).  Never raises: a bad file is a row with its error.
    ``report``: the command line to name in the part's HTML report, which the row then
    carries as ``_report`` (the client writes it and drops the key).  ``threads``: the
    search's (``optimal_grasp``; the row does not depend on it)."""
    start = time.perf_counter()
    row = _base_row(path, digest, options)
    try:
        if options.modular:
            _fill_kit(row, path, solve_kit(path, options), report)
            row["total_s"] = time.perf_counter() - start
            row["solved_at"] = datetime.now(UTC).isoformat(timespec="seconds")
            return row
        solved = solve_file(path, options, threads=threads)
    except FormClosureError as exc:
        row.update(status="error", error=file_error(path, str(exc)))
    except OSError as exc:
        row.update(status="error", error=f"{exc.filename or path}: {exc.strerror or exc}")
    except Exception as exc:  # a defect: keep the batch going, and say where
        where = traceback.extract_tb(exc.__traceback__)[-1]
        row.update(
            status="error",
            error=f"{path}: internal error {type(exc).__name__}: {exc} "
            f"({Path(where.filename).name}:{where.lineno}); please report it",
        )
    else:
        _fill(row, path, solved, options)
        if report is not None:
            from formclosure.app.report import html_report, solid_html_report

            doc = solve_document(path, solved.result, None, solved.lam)
            doc["tolerance"] = solved.robust
            if doc.get("kind") == "solid":
                row["_report"] = solid_html_report(
                    doc, solved.result, solved.notes, report, version()
                )
            else:
                row["_report"] = html_report(
                    doc,
                    solved.result,
                    solved.part if isinstance(solved.part, Polygon) else None,
                    notes=solved.notes,
                    command=report,
                    version=version(),
                )
    row["total_s"] = time.perf_counter() - start
    row["solved_at"] = datetime.now(UTC).isoformat(timespec="seconds")
    return row


def _fill_kit(row: dict, path: str, solved, report: str | None) -> None:
    """A modular kit's row: the count, the best fixture's Q and pose, its three locators
    (``c1``-``c3``, with their holes) and its clamp (``c4``); ``c5``-``c7`` empty."""
    from formclosure.app.document import modular_document

    result = solved.result
    doc = modular_document(path, result, solved.lam, solved.notes)
    best = result.best
    row.update(
        status=result.status,
        form_closure=best is not None,
        quality=best.quality if best is not None else 0.0,
        upper_bound_global=result.upper_bound_rest if result.status != "optimal" else None,
        torque_scale=solved.lam,
        kit_count=result.count,
        read_s=solved.read_seconds,
        solve_s=solved.solve_seconds,
        notes="; ".join(solved.notes) or None,
        stats_search="modular",
    )
    if best is not None:
        part, frame = result.part, result.part.frame
        row.update(kit_angle=best.angle, kit_tx=best.translation[0], kit_ty=best.translation[1])
        contacts = [(p.label, p.edge, p.point, p.hole) for p in best.locators]
        contacts.append((best.clamp.label, best.clamp.edge, best.clamp.point, None))
        for k, (label, number, point, hole) in enumerate(contacts, start=1):
            normal = frame.inward[part.labels.index(label)]
            row.update(
                {
                    f"c{k}_edge": label,
                    f"c{k}_number": number,
                    f"c{k}_x": point[0],
                    f"c{k}_y": point[1],
                    f"c{k}_nx": float(normal[0]),
                    f"c{k}_ny": float(normal[1]),
                    f"c{k}_torque": solved.lam * part.torque(np.asarray(point), normal),
                    f"c{k}_fixed": hole is not None,  # the pins are the fixed locators
                    f"c{k}_hole_i": None if hole is None else hole[0],
                    f"c{k}_hole_j": None if hole is None else hole[1],
                }
            )
    else:
        reasons = ", ".join(f"{n} {why}" for why, n in result.rejected.items() if n)
        row["error"] = f"{path}: no valid fixture with closure" + (
            f" ({reasons})" if reasons else ""
        )
    if report is not None:
        from formclosure.app.report import modular_html_report

        row["_report"] = modular_html_report(doc, result, solved.notes, report, version())


def _fill(row: dict, path: str, solved, options: SolveOptions) -> None:
    doc = solve_document(path, solved.result, None, solved.lam)
    row.update(
        status=doc["status"],
        form_closure=doc["form_closure"],
        quality=doc["quality"],
        gap=doc["gap"],
        upper_bound=doc["upper_bound"],
        upper_bound_global=doc["upper_bound_global"],
        torque_scale=doc["torque_scale"],
        read_s=solved.read_seconds,
        solve_s=solved.solve_seconds,
        notes="; ".join(solved.notes) or None,
    )
    if solved.robust is not None:
        row["worst_case_quality"] = solved.robust["worst_case_quality"]
        row["nominal_optimum"] = solved.robust["nominal_optimum"]
    solid = doc.get("kind") == "solid"
    for k, c in enumerate(doc["contacts"], start=1):
        point = c["point"] or (None, None)
        normal = c["normal"]
        row.update(
            {
                f"c{k}_edge": c["label"] if solid else c["edge"],
                f"c{k}_number": c["face"] if solid else doc["edge_numbers"][k - 1],
                f"c{k}_x": point[0],
                f"c{k}_y": point[1],
                f"c{k}_z": point[2] if solid else None,
                f"c{k}_nx": normal[0],
                f"c{k}_ny": normal[1],
                f"c{k}_nz": normal[2] if solid else None,
                f"c{k}_torque": None if solid else c["torque"],
                f"c{k}_source": None if solid else c["source"],
                f"c{k}_fixed": c["fixed"],
            }
        )
    for name in ("search", "edge_sets", "solved", "bounded", "nodes", "evaluated"):
        row[f"stats_{name}"] = doc["stats"].get(name)
    if not solved.result.form_closure:
        row["error"] = f"{path}: {no_grasp_message(solved.result, options.time_limit)}"


# --- the results file -------------------------------------------------------------------


def _to_text(value) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def _from_text(value: str, kind: str):
    if value == "":
        return None
    if kind == "float64":
        return float(value)
    if kind == "int64":
        return int(value)
    if kind == "bool":
        return value.lower() == "true"
    return value


class ResultsFile:
    """The output table, written row by row as parts finish (crash-safe).

    JSON lines and CSV are appended and flushed row by row; Parquet cannot be appended, so
    rows go to a journal beside it (``<out>.journal.jsonl``) and the Parquet file is rewritten
    from it when the batch ends.  ``finish`` leaves one row per file (the latest)."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self.kind = self.path.suffix.lower()
        if self.kind not in OUT_SUFFIXES:
            raise BatchError(
                f"--out {self.path}: use a {', '.join(OUT_SUFFIXES)} file name for the results"
            )
        if self.kind == ".parquet":
            _require_pyarrow()
        self.journal = (
            self.path.with_name(self.path.name + ".journal.jsonl")
            if self.kind == ".parquet"
            else self.path
        )
        self._handle = None

    def load(self) -> list[dict]:
        """Rows already written (a row cut off by a crash is dropped)."""
        rows: list[dict] = []
        if self.kind == ".parquet" and self.path.exists():
            import pyarrow.parquet as pq

            try:
                rows.extend(pq.read_table(self.path).to_pylist())
            except Exception as exc:
                raise BatchError(f"{self.path}: cannot read the results ({exc})") from None
        if self.kind == ".csv":
            rows.extend(self._load_csv())
        elif self.journal.exists():
            rows.extend(self._load_jsonl(self.journal))
        return rows

    def _load_jsonl(self, path: Path) -> list[dict]:
        rows = []
        with open(path, encoding="utf-8") as f:
            for line in f:
                try:
                    row = json.loads(line)
                except json.JSONDecodeError:
                    continue  # a line cut off by a crash
                if isinstance(row, dict) and "file" in row:
                    rows.append({name: row.get(name) for name in COLUMN_NAMES})
        return rows

    def _load_csv(self) -> list[dict]:
        if not self.path.exists():
            return []
        with open(self.path, newline="", encoding="utf-8") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header is None:
                return []
            if tuple(header) != COLUMN_NAMES:
                raise BatchError(
                    f"{self.path}: not a results table of this formclosure version (other "
                    "columns); choose another --out or remove it"
                )
            rows = [
                {n: _from_text(v, COLUMN_TYPES[n]) for n, v in zip(COLUMN_NAMES, rec, strict=True)}
                for rec in reader
                if len(rec) == len(COLUMN_NAMES)
            ]
        for row in rows:
            row["error"] = row["error"] or ""  # empty when solved, in every format
        return rows

    def append(self, row: dict) -> None:
        if self._handle is None:
            self.journal.parent.mkdir(parents=True, exist_ok=True)
            new = not self.journal.exists() or self.journal.stat().st_size == 0
            self._handle = open(self.journal, "a", newline="", encoding="utf-8")  # noqa: SIM115
            if self.kind == ".csv" and new:
                csv.writer(self._handle).writerow(COLUMN_NAMES)
        if self.kind == ".csv":
            csv.writer(self._handle).writerow([_to_text(row[n]) for n in COLUMN_NAMES])
        else:
            self._handle.write(json.dumps(_json_safe(row)) + "\n")
        self._handle.flush()

    def finish(self, rows: list[dict]) -> None:
        """Write ``rows`` (one per file) as the whole table, atomically."""
        if self._handle is not None:
            self._handle.close()
            self._handle = None
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_name(self.path.name + ".tmp")
        if self.kind == ".parquet":
            import pyarrow.parquet as pq

            pq.write_table(to_table(rows), tmp)
        elif self.kind == ".csv":
            with open(tmp, "w", newline="", encoding="utf-8") as f:
                w = csv.writer(f)
                w.writerow(COLUMN_NAMES)
                w.writerows([_to_text(r[n]) for n in COLUMN_NAMES] for r in rows)
        else:
            with open(tmp, "w", encoding="utf-8") as f:
                f.writelines(json.dumps(_json_safe(r)) + "\n" for r in rows)
        os.replace(tmp, self.path)
        if self.kind == ".parquet" and self.journal.exists():
            self.journal.unlink()


def _json_safe(row: dict) -> dict:
    return {
        k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()
    }


def _require_pyarrow() -> None:
    require("pyarrow", "batch", "Parquet output", "use --out results.csv / results.jsonl")


def to_table(rows: Sequence[dict]):
    """The rows as a ``pyarrow.Table`` with the fixed schema (``COLUMNS``)."""
    _require_pyarrow()
    import pyarrow as pa

    types = {
        "string": pa.string(),
        "float64": pa.float64(),
        "int64": pa.int64(),
        "bool": pa.bool_(),
    }
    schema = pa.schema([(name, types[kind]) for name, kind in COLUMNS])
    return pa.Table.from_pylist([{n: r.get(n) for n in COLUMN_NAMES} for r in rows], schema=schema)


# --- running a batch --------------------------------------------------------------------


def _option_text(value) -> str | None:
    """An option as its row stores it: numbers as floats' text, so that 1 and 1.0 agree."""
    if value is None or value == ():
        return None
    if isinstance(value, int | float) and not isinstance(value, bool):
        return repr(float(value))
    return str(value)


def _options_key(options: SolveOptions) -> tuple:
    return tuple(_option_text(getattr(options, f.name)) for f in fields(SolveOptions))


def _identity(row: dict) -> tuple:
    """A row's part: its file, the content's hash and the options (as ``_options_key``)."""
    return (row["file"], row["sha256"], tuple(row[f"opt_{f.name}"] for f in fields(SolveOptions)))


def solve_many(
    paths: Iterable[str | os.PathLike],
    *,
    client=None,
    workers: int | None = None,
    out: str | os.PathLike | None = None,
    force: bool = False,
    progress: Callable[[dict], None] | None = None,
    table: bool = False,
    reports: str | os.PathLike | None = None,
    command: str = "formclosure.solve_many",
    threads: int | None = None,
    **options,
) -> list[dict] | object:
    """Solve many part files; one flat row per part (``COLUMNS``).

    Args:
        paths: part files, directories (their part files, recursively) and globs.
        client: a ``distributed.Client`` to run on (an existing cluster); else ``workers``
            local processes (a ``LocalCluster``), else in this process, one part after another.
        out: a ``.parquet``, ``.csv`` or ``.jsonl`` file: rows are written as they finish, and
            parts already there with the same file content and options are skipped (unless
            ``force``).
        progress: called with ``{"done", "total", "failed", "skipped", "rate"}`` per part.
        table: return a ``pyarrow.Table`` instead of a list of dicts.
        reports: a folder for one HTML report per part solved in this run (``<file name>-
            <hash of its path>.html``) and ``index.html`` listing every part (linking the
            reports there); ``command`` is the command line they name.
        threads: each part's search runs on this many threads (``optimal_grasp``; the rows
            do not depend on it).  Default: every core in this process; on a local cluster
            the cores shared among its workers; on a given ``client``, one per part (its
            workers are the parallelism).
        options: as ``formclosure solve``: ``margin``, ``torque_scale``, ``chord_tolerance``,
            ``join_tolerance``, ``layer``, ``path_id``, ``search``, ``time_limit``,
            ``tolerance``, ``boxes``; ``pitch``, ``pin_radius`` and ``plate`` for a modular
            kit's fixtures instead (``formclosure batch --modular``).

    Returns:
        One row per part file, in the order of ``paths`` (skipped parts included).

    Examples:
        >>> import formclosure as fc
        >>> rows = fc.solve_many(['examples/paper_object.json'], margin=0.05)
        >>> rows[0]['status'], round(rows[0]['quality'], 7)
        ('optimal', 0.3141075)
    """
    try:
        opts = SolveOptions(**options)
    except TypeError as exc:
        known = ", ".join(f.name for f in fields(SolveOptions))
        raise BatchError(f"solve_many: {exc} (options: {known})") from None
    try:
        threads = None if threads is None else check_threads(threads)
    except ValueError as exc:
        raise BatchError(f"solve_many: {exc}") from None
    files = expand_parts(paths)
    sink = ResultsFile(out) if out is not None else None
    previous = sink.load() if sink is not None else []
    key = _options_key(opts)
    digests = {f: file_digest(f) for f in files}
    kept = {} if force else {_identity(r): r for r in previous if r["status"] != WORKER_FAILED}
    rows: dict[str, dict] = {}
    todo = []
    for f in files:
        hit = kept.get((f, digests[f], key)) if digests[f] is not None else None
        if hit is not None:
            rows[f] = hit
        else:
            todo.append(f)
    state = {"done": 0, "failed": 0, "skipped": len(files) - len(todo), "total": len(todo)}
    started = time.perf_counter()
    if progress is not None:
        progress({**state, "rate": 0.0})

    folder = None if reports is None else Path(reports)
    if folder is not None:
        folder.mkdir(parents=True, exist_ok=True)

    def record(row: dict) -> None:
        text = row.pop("_report", None)
        if text is not None and folder is not None:
            (folder / report_name(row["file"])).write_text(text, encoding="utf-8")
        rows[row["file"]] = row
        if sink is not None:
            sink.append(row)
        state["done"] += 1
        state["failed"] += bool(row["error"])
        if progress is not None:
            elapsed = max(time.perf_counter() - started, 1e-9)
            progress({**state, "rate": state["done"] / elapsed})

    try:
        if not todo:
            pass
        elif client is None and workers is None:
            for f in todo:
                record(solve_row(f, digests[f], opts, command if folder else None, threads))
        else:
            report = command if folder else None
            if threads is None:  # the workers are the parallelism
                threads = 1 if client is not None else max(1, cores() // int(workers))
            _run_distributed(todo, digests, opts, client, workers, record, report, threads)
    finally:
        if sink is not None:
            done = {r["file"] for r in rows.values()}
            others = [r for r in _latest(previous) if r["file"] not in done]
            sink.finish([rows[f] for f in files if f in rows] + others)
    result = BatchRows(rows[f] for f in files if f in rows)
    if folder is not None:
        from formclosure.app.report import index_html

        made = {r["file"]: report_name(r["file"]) for r in result}
        made = {f: name for f, name in made.items() if (folder / name).exists()}
        (folder / "index.html").write_text(
            index_html(result, made, command, version()), encoding="utf-8"
        )
    return to_table(result) if table else result


def report_name(path: str) -> str:
    """The report file of a part: its name and a hash of its path (parts of one name in two
    folders do not meet)."""
    return f"{Path(path).name}-{hashlib.sha256(path.encode()).hexdigest()[:8]}.html"


class BatchRows(list):
    """The rows of ``solve_many`` (a list of dicts), shown in Jupyter as a compact table."""

    COLUMNS = ("file", "status", "quality", "gap", "c1_edge", "c2_edge", "c3_edge", "c4_edge")

    def _repr_html_(self) -> str:
        from formclosure.display.picture import rows_html

        solved = sum(1 for r in self if not r.get("error"))
        return f"<p>{len(self)} parts, {solved} solved</p>" + rows_html(self, self.COLUMNS)


def _latest(rows: list[dict]) -> list[dict]:
    """One row per file, the last written."""
    return list({r["file"]: r for r in rows}.values())


def _run_distributed(todo, digests, opts, client, workers, record, report=None, threads=1) -> None:
    require("distributed", "batch", "a batch on Dask workers")
    from distributed import Client, LocalCluster, as_completed

    own = []
    try:
        if client is None:
            cluster = _local_cluster(LocalCluster, int(workers))
            own.append(cluster)
            client = Client(cluster)
            own.append(client)
        futures = {
            client.submit(solve_row, f, digests[f], opts, report, threads, pure=False): f
            for f in todo
        }
        try:
            for future in as_completed(futures):
                path = futures[future]
                try:
                    row = future.result()
                except Exception as exc:  # the worker died or the task was lost
                    row = _base_row(path, digests[path], opts)
                    row.update(
                        status=WORKER_FAILED,
                        error=f"{path}: the worker solving it failed ({type(exc).__name__}: "
                        f"{exc}); rerun to retry",
                    )
                record(row)
        except BaseException:
            client.cancel(list(futures))
            raise
    finally:
        for thing in reversed(own):
            thing.close()


def _local_cluster(local_cluster, workers: int):
    """A LocalCluster of ``workers`` processes.  They start with Ctrl-C ignored (inherited)
    and their Dask logging at CRITICAL (a part that fails is a row, and a worker that loses
    the scheduler while the batch stops is no news): the client alone handles Ctrl-C, and
    closes them."""
    import logging

    import dask

    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if _main_thread() else None
    environ = os.environ.get(QUIET_WORKERS)
    quiet = {f"distributed.nanny.pre-spawn-environ.{QUIET_WORKERS}": "critical"}
    try:
        with dask.config.set(quiet), warnings.catch_warnings():
            # distributed's own words on stderr ("Port 8787 is already in use"): not ours
            warnings.simplefilter("ignore", UserWarning)
            return local_cluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=logging.CRITICAL,
            )
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
        if environ is None:  # the nanny sets it here too, before spawning
            os.environ.pop(QUIET_WORKERS, None)
        else:
            os.environ[QUIET_WORKERS] = environ


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def connect(address: str, timeout: float = 10.0):
    """A client of the Dask scheduler at ``address`` (a clear error when it is not there)."""
    require("distributed", "batch", "--scheduler")
    from distributed import Client

    try:
        return Client(address, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as exc:
        raise BatchError(
            f"--scheduler {address}: cannot reach the Dask scheduler ({exc})"
        ) from None


class BatchProgress(StatusLine):
    """A progress bar on stderr (a terminal only): done / total, failures, rate, time left."""

    def __call__(self, info: dict) -> None:
        if not self.enabled:
            return
        if info["done"] == 0:
            rest = f"starting ({info['skipped']} already done)"
        else:
            left = (info["total"] - info["done"]) / info["rate"]
            rest = f"{info['failed']} failed  {info['rate']:.2f} parts/s  ~{left:.0f} s left"
        self.show(f"{self.bar(info['done'], info['total'])}  {rest}")
