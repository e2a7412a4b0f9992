"""``formclosure serve``: the designer's page and the HTTP API under it (Starlette on uvicorn).

The API (README, "The page and its API"):

- ``POST /api/solve``: a multipart form, the part file in ``part`` and the options named as
  the command line's with ``_`` for ``-``; answers ``formclosure solve --json``'s document.
  Its id (header ``X-Formclosure-Result``) names the result for the two below.
- ``GET /api/results/{id}/report``: the self-contained HTML report; ``.../views``: the force
  and wrench space views (a solid: its four views) as SVG.
- ``POST /api/part``: the part as read, for drawing (outline, usable edges, centre, notes).
- ``GET /api/progress?tab=T``, ``POST /api/cancel`` (``tab``): the solve in flight of a tab.

Every solve runs in a thread pool sized to the cores, off the event loop, with a time limit;
a tab (the form field ``tab``) has one solve at a time: its next one, a cancel or the
browser going away stops it at the search's next step (its progress callback raises).
Uploads are written into a temporary directory that is removed when the request ends.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import re
import shlex
import socket
import sys
import tempfile
import threading
import time
import uuid
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from formclosure.app import arguments as arg
from formclosure.app.document import (
    SolveOptions,
    file_error,
    once,
    read,
    solve_document,
    solve_file,
)
from formclosure.base.backend import cores
from formclosure.base.errors import FormClosureError
from formclosure.geometry import is_solid
from formclosure.geometry.edge_table import EdgeTable
from formclosure.geometry.polygon import GeometryWarning, Polygon
from formclosure.readers import FORMATS

MAX_UPLOAD = 20 * 1024 * 1024  # bytes of a request (--max-upload)
TIME_LIMIT = 10.0  # seconds of a solve that does not say (--time-limit)
MAX_TIME_LIMIT = 120.0  # the most a request may ask for (--max-time-limit)
QUEUE_PER_WORKER = 32  # solves queued or running per worker before the server answers 503
RESULTS_KEPT = 64  # results the report and views can be fetched for (the latest)
NAME_CHARACTERS = re.compile(r"[^A-Za-z0-9._ -]")


class Cancelled(Exception):
    """A solve stopped because its tab started another, cancelled it or went away."""


class HTTPError(Exception):
    """An answer ``{"error": message}`` with an HTTP status."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


def _contacts(text: str) -> int:
    value = arg.count("contacts")(text)
    if value not in (2, 3, 4, 7):
        raise argparse.ArgumentTypeError(f"expected 2, 3, 4 or 7 contacts, got {text!r}")
    return value


# form field: (SolveOptions field, parse); the repeatable ones take a tuple of every value
FIELDS = {
    "margin": ("margin", arg.length),
    "torque_scale": ("torque_scale", arg.scale),
    "friction": ("friction", arg.friction),
    "contacts": ("contacts", _contacts),
    "cone_edges": ("cone_edges", arg.count("pyramid edges", 3, 64)),
    "time_limit": ("time_limit", arg.seconds),
    "chord_tolerance": ("chord_tolerance", arg.length),
    "join_tolerance": ("join_tolerance", arg.positive),
    "layer": ("layer", str),
    "path": ("path_id", str),
    "allowed_edges": ("allowed_edges", arg.edge_list),
    "keep_out_layer": ("keep_out_layer", str),
}
REPEATED = {
    "keep_out": ("keep_out", arg.box),
    "fixed": ("fixed", arg.point),
    "keep_out_id": ("keep_out_ids", str),
}
OTHER_FIELDS = ("part", "tab")


@dataclass
class Settings:
    """What ``formclosure serve`` was started with."""

    max_upload: int = MAX_UPLOAD
    time_limit: float = TIME_LIMIT
    max_time_limit: float = MAX_TIME_LIMIT
    workers: int = field(default_factory=cores)
    max_queue: int | None = None  # solves queued or running (None: 32 per worker)


@dataclass
class Job:
    """A solve in flight: its tab, progress (the search's latest ``info``) and cancel flag."""

    tab: str | None
    started: float = field(default_factory=time.perf_counter)
    progress: dict = field(default_factory=dict)
    cancelled: threading.Event = field(default_factory=threading.Event)
    reason: str = ""

    def cancel(self, reason: str) -> None:
        self.reason = self.reason or reason
        self.cancelled.set()

    def report(self, info: dict) -> None:  # the search's progress callback
        self.progress = dict(info)
        if self.cancelled.is_set():
            raise Cancelled(self.reason)


@dataclass
class Solved:
    """A result kept for its report and views."""

    doc: dict
    solution: object  # PartSolution
    command: str


class Server:
    """The pool, the solves in flight by tab, and the latest results."""

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self.pool = ThreadPoolExecutor(settings.workers, thread_name_prefix="formclosure-solve")
        self.lock = threading.Lock()
        self.jobs: dict[str, Job] = {}  # tab -> its solve in flight
        self.pending = 0  # solves queued or running
        self.results: OrderedDict[str, Solved] = OrderedDict()

    def begin(self, tab: str | None) -> Job:
        """A new job; the tab's solve in flight, if any, is cancelled; 503 when the queue
        is full."""
        with self.lock:
            limit = self.settings.max_queue or QUEUE_PER_WORKER * self.settings.workers
            if self.pending >= limit:
                raise HTTPError(
                    503, f"busy: {self.pending} solves are queued or running; try again shortly"
                )
            self.pending += 1
            job = Job(tab)
            if tab is not None:
                old = self.jobs.get(tab)
                if old is not None:
                    old.cancel("cancelled: a newer solve from the same tab replaced it")
                self.jobs[tab] = job
            return job

    def end(self, job: Job) -> None:
        with self.lock:
            self.pending -= 1
            if job.tab is not None and self.jobs.get(job.tab) is job:
                del self.jobs[job.tab]

    def threads(self) -> int:
        """Threads for a solve: the cores shared among the solves in flight."""
        return max(1, self.settings.workers // max(1, self.pending))

    def keep(self, solved: Solved) -> str:
        key = uuid.uuid4().hex
        with self.lock:
            self.results[key] = solved
            while len(self.results) > RESULTS_KEPT:
                self.results.popitem(last=False)
        return key

    def result(self, key: str) -> Solved:
        with self.lock:
            solved = self.results.get(key)
        if solved is None:
            raise HTTPError(404, f"no result {key!r} here (the server keeps the latest "
                            f"{RESULTS_KEPT}); solve again")  # fmt: skip
        return solved


# --- the request's form ------------------------------------------------------------------


@dataclass
class Upload:
    """A request's part file (in a temporary directory) and its options."""

    name: str  # the file's name as uploaded (what messages and documents name)
    path: Path
    options: SolveOptions
    fields: dict  # the option fields as sent (the report's command line)
    tab: str | None


def _name(filename: str | None) -> str:
    """The uploaded file's own name, without directories or unusual characters."""
    name = NAME_CHARACTERS.sub("_", Path((filename or "").replace("\\", "/")).name)[:120]
    return name.strip() or "part"


def _options(form, settings: Settings) -> tuple[SolveOptions, dict]:
    """``SolveOptions`` from the form's fields, each parsed as the command line parses it."""
    values, sent = {}, {}
    for key in form.keys():
        if key not in FIELDS and key not in REPEATED and key not in OTHER_FIELDS:
            known = ", ".join([*OTHER_FIELDS, *FIELDS, *REPEATED])
            raise HTTPError(400, f"unknown field {key!r}; the fields are {known}")
    for key, (option, parse) in {**FIELDS, **REPEATED}.items():
        texts = [t for t in form.getlist(key) if isinstance(t, str) and t.strip() != ""]
        if not texts:
            continue
        if key in FIELDS and len(texts) > 1:
            raise HTTPError(400, f"field {key!r} is given {len(texts)} times; give it once")
        try:
            parsed = [parse(t.strip()) for t in texts]
        except argparse.ArgumentTypeError as exc:
            raise HTTPError(400, f"field {key!r}: {exc}") from None
        values[option] = tuple(parsed) if key in REPEATED else parsed[0]
        sent[key] = [t.strip() for t in texts]
    limit = values.setdefault("time_limit", settings.time_limit)
    if limit > settings.max_time_limit:
        raise HTTPError(
            400,
            f"field 'time_limit': {limit:g} s is above this server's limit of "
            f"{settings.max_time_limit:g} s (formclosure serve --max-time-limit)",
        )
    try:
        return SolveOptions(**values), sent
    except FormClosureError as exc:
        raise HTTPError(400, str(exc)) from None


async def _upload(request, settings: Settings, workdir: str) -> Upload:
    """The part file and options of a multipart request, the file written into ``workdir``."""
    from starlette.datastructures import UploadFile

    kind = request.headers.get("content-type", "")
    if not kind.startswith("multipart/form-data"):
        raise HTTPError(400, "send a multipart/form-data form with the part file in 'part'")
    try:
        form = await request.form(max_files=1, max_fields=200)
    except TooLarge:
        raise
    except Exception as exc:  # (python-multipart's and Starlette's parse errors)
        raise HTTPError(400, f"the form cannot be read: {exc}") from None
    part = form.get("part")
    if not isinstance(part, UploadFile):
        raise HTTPError(400, "no part file: send it in the multipart field 'part'")
    name = _name(part.filename)
    suffix = Path(name).suffix.lower()
    if suffix not in FORMATS:
        raise HTTPError(
            400,
            f"{name}: unknown part file type {suffix or '(no suffix)'!r}; use one of "
            f"{', '.join(FORMATS)}",
        )
    options, sent = _options(form, settings)
    path = Path(workdir) / name
    path.write_bytes(await part.read())
    tab = form.get("tab")
    tab = tab[:80] if isinstance(tab, str) and tab else None
    return Upload(name, path, options, sent, tab)


def _message(exc: Exception, upload: Upload) -> str:
    """A reader's or solver's one-line message, naming the file as uploaded."""
    text = str(exc).replace(str(upload.path), upload.name)
    text = text.replace(str(upload.path.parent) + "/", "")
    return file_error(upload.name, text)


def command_line(upload: Upload) -> str:
    """The ``formclosure solve`` line that gives this request's answer."""
    words = ["formclosure", "solve", upload.name]
    for key, texts in upload.fields.items():
        flag = {"fixed": "--fix"}.get(key, "--" + key.replace("_", "-"))
        for text in texts:
            words.append(f"{flag}={text}" if text.startswith("-") else flag)
            if not text.startswith("-"):
                words.append(text)
    if "time_limit" not in upload.fields:
        words += ["--time-limit", f"{upload.options.time_limit:g}"]
    return shlex.join(words)


# --- the part as read, for drawing ---------------------------------------------------------


def part_document(name: str, part, notes: list[str], margin: float) -> dict:
    """What the page draws: an outline with its edges (usable at ``margin`` or not), the
    centre and the notes; a solid's faces; an edge table's rows."""
    if isinstance(part, Polygon):
        usable = {e.label: (a.tolist(), b.tolist()) for e, a, b in part.usable_edges(margin)}
        lo, hi = part.vertices.min(axis=0), part.vertices.max(axis=0)
        return {
            "part": name,
            "kind": "outline",
            "vertices": part.vertices.tolist(),
            "center": part.center.tolist(),
            "bounds": [*lo.tolist(), *hi.tolist()],
            "area": part.area,
            "edges": [
                {
                    "label": e.label,
                    "start": e.start.tolist(),
                    "end": e.end.tolist(),
                    "usable": usable.get(e.label),
                }
                for e in part.edges
            ],
            "notes": notes,
        }
    if is_solid(part):
        return {
            "part": name,
            "kind": "solid",
            "center": [float(x) for x in part.center],
            "faces": len(part.faces),
            "bounds": [*part.vertices.min(axis=0).tolist(), *part.vertices.max(axis=0).tolist()],
            "notes": notes,
        }
    table: EdgeTable = part
    return {"part": name, "kind": "edge table", "edges": len(table), "notes": notes}


# --- the application -----------------------------------------------------------------------


class TooLarge(Exception):
    """A request body above the upload limit, seen as it streams in."""


def too_large(size: int, limit: int) -> str:
    return (
        f"the upload is {size / 2**20:.1f} MB or more; this server takes at most "
        f"{limit / 2**20:g} MB (formclosure serve --max-upload)"
    )


class BodyLimit:
    """ASGI middleware: a request body above ``limit`` bytes is answered 413 (by its
    Content-Length before reading, or as it streams in)."""

    def __init__(self, app, limit: int) -> None:
        self.app, self.limit = app, limit

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        headers = dict(scope.get("headers") or [])
        length = headers.get(b"content-length", b"").decode("latin-1")
        if length.isdigit() and int(length) > self.limit:
            await self._drain(receive, int(length))
            return await self._refuse(send, int(length))
        seen, started = 0, False

        async def limited():
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.limit:
                    raise TooLarge
            return message

        async def sending(message):
            nonlocal started
            started = started or message["type"] == "http.response.start"
            await send(message)

        try:
            await self.app(scope, limited, sending)
        except TooLarge:
            if not started:
                await self._refuse(send, seen)

    async def _drain(self, receive, length: int) -> None:
        """Read a refused body (up to four limits) before answering: a client still
        sending when the connection closes would not see the answer."""
        if length > 4 * self.limit:
            return
        while True:
            message = await receive()
            if message["type"] != "http.request" or not message.get("more_body"):
                return

    async def _refuse(self, send, size: int) -> None:
        body = json.dumps({"error": too_large(size, self.limit)}).encode()
        await send(
            {
                "type": "http.response.start",
                "status": 413,
                "headers": [
                    (b"content-type", b"application/json"),
                    (b"content-length", str(len(body)).encode()),
                    (b"connection", b"close"),
                ],
            }
        )
        await send({"type": "http.response.body", "body": body})


def create_app(settings: Settings | None = None):
    """The ASGI application (Starlette) of ``formclosure serve``."""
    from starlette.applications import Starlette
    from starlette.responses import FileResponse, HTMLResponse, JSONResponse, Response
    from starlette.routing import Mount, Route
    from starlette.staticfiles import StaticFiles

    settings = settings or Settings()
    server = Server(settings)
    static = Path(str(resources.files("formclosure.app") / "static"))

    def error(status: int, message: str):
        return JSONResponse({"error": message}, status_code=status)

    async def run(request, job: Job, work):
        """``work()`` in the pool, the job cancelled when the browser goes away."""
        loop = asyncio.get_running_loop()
        future = loop.run_in_executor(server.pool, work)
        try:
            while True:
                done, _ = await asyncio.wait([future], timeout=0.1)
                if done:
                    return future.result()
                if await request.is_disconnected():
                    job.cancel("cancelled: the browser went away")
        finally:
            if not future.done():
                job.cancel("cancelled")
                future.add_done_callback(lambda f: f.exception())
            server.end(job)

    async def answer(request, handle):
        """A form request: ``handle(upload)`` answered as JSON, or its error."""
        try:
            with tempfile.TemporaryDirectory(prefix="formclosure-serve-") as workdir:
                upload = await _upload(request, settings, workdir)
                try:
                    return await handle(upload)
                except Cancelled as exc:
                    return error(409, str(exc) or "cancelled")
                except FormClosureError as exc:
                    return error(400, _message(exc, upload))
                except (OSError, UnicodeError) as exc:  # (a reader's library, unexpectedly)
                    return error(400, _message(exc, upload))
        except HTTPError as exc:
            return error(exc.status, str(exc))
        except TooLarge:  # (streamed in without a Content-Length)
            return error(413, too_large(settings.max_upload + 1, settings.max_upload))
        except Exception as exc:  # a defect: one line, never a traceback
            print(f"formclosure serve: internal error: {exc!r}", file=sys.stderr)
            return error(500, f"internal error ({type(exc).__name__}): {exc}")

    async def solve(request):
        async def handle(upload: Upload):
            job = server.begin(upload.tab)
            threads = server.threads()

            def work():
                if job.cancelled.is_set():
                    raise Cancelled(job.reason)
                return solve_file(upload.path, upload.options, job.report, threads)

            solution = await run(request, job, work)
            doc = solve_document(upload.name, solution.result, None, solution.lam)
            doc["tolerance"], doc["regions"] = solution.robust, None  # (as the command's)
            key = server.keep(Solved(doc, solution, command_line(upload)))
            notes = json.dumps(once(list(solution.notes)), ensure_ascii=True)
            return JSONResponse(
                doc, headers={"X-Formclosure-Result": key, "X-Formclosure-Notes": notes}
            )

        return await answer(request, handle)

    async def part(request):
        async def handle(upload: Upload):
            job = server.begin(None)

            def work():
                import warnings

                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always", GeometryWarning)
                    shape, notes = read(upload.path, upload.options)
                    doc = part_document(upload.name, shape, notes, upload.options.margin)
                doc["notes"] = once(notes + [str(w.message) for w in caught])
                return doc

            return JSONResponse(await run(request, job, work))

        return await answer(request, handle)

    async def progress(request):
        tab = request.query_params.get("tab")
        with server.lock:
            job = server.jobs.get(tab) if tab else None
        if job is None:
            return JSONResponse({"state": "idle"})
        info = {k: v for k, v in job.progress.items() if isinstance(v, int | float | str)}
        return JSONResponse(
            {"state": "running", "elapsed": time.perf_counter() - job.started, **info}
        )

    async def cancel(request):
        try:
            form = await request.form(max_files=0, max_fields=4)
        except Exception:
            return error(400, "send the tab to cancel in the form field 'tab'")
        tab = form.get("tab")
        with server.lock:
            job = server.jobs.get(tab) if isinstance(tab, str) else None
        if job is not None:
            job.cancel("cancelled")
        return JSONResponse({"cancelled": job is not None})

    async def report(request):
        from formclosure.app.batch import version
        from formclosure.app.report import html_report

        try:
            solved = server.result(request.path_params["key"])
        except HTTPError as exc:
            return error(exc.status, str(exc))
        s = solved.solution
        text = html_report(
            solved.doc,
            s.result,
            s.part if isinstance(s.part, Polygon) else None,
            None,
            s.notes,
            solved.command,
            version(),
        )
        stem = Path(str(solved.doc["part"])).stem or "part"
        return HTMLResponse(
            text, headers={"Content-Disposition": f'attachment; filename="{stem}-report.html"'}
        )

    async def views(request):
        from formclosure.display.picture import grasp_views
        from formclosure.display.solid_picture import solid_svg

        try:
            solved = server.result(request.path_params["key"])
        except HTTPError as exc:
            return error(exc.status, str(exc))
        result = solved.solution.result
        if is_solid(solved.solution.part):
            shown = [solid_svg(solved.solution.part, result if result.form_closure else None)]
        else:
            shown = grasp_views(result, 300) if result.form_closure else []
        return JSONResponse({"views": shown})

    async def document(request):
        try:
            return JSONResponse(server.result(request.path_params["key"]).doc)
        except HTTPError as exc:
            return error(exc.status, str(exc))

    async def index(request):
        return FileResponse(static / "index.html", media_type="text/html")

    async def settings_page(request):
        return JSONResponse(
            {
                "max_upload": settings.max_upload,
                "time_limit": settings.time_limit,
                "max_time_limit": settings.max_time_limit,
                "workers": settings.workers,
                "formats": list(FORMATS),
            }
        )

    async def not_found(request, exc):
        status = getattr(exc, "status_code", 404)
        if request.url.path.startswith("/api/"):
            return error(status, f"no {request.method} {request.url.path} here")
        return Response("not found", status_code=status, media_type="text/plain")

    app = Starlette(
        routes=[
            Route("/", index),
            Route("/api/solve", solve, methods=["POST"]),
            Route("/api/part", part, methods=["POST"]),
            Route("/api/progress", progress),
            Route("/api/cancel", cancel, methods=["POST"]),
            Route("/api/settings", settings_page),
            Route("/api/results/{key}", document),
            Route("/api/results/{key}/report", report),
            Route("/api/results/{key}/views", views),
            Mount("/static", StaticFiles(directory=static), name="static"),
        ],
        exception_handlers={404: not_found, 405: not_found},
    )
    app.state.server = server
    limited = BodyLimit(app, settings.max_upload)
    limited.server = server  # (the tests look at the solves in flight)
    return limited


# --- serving -------------------------------------------------------------------------------


def listen(host: str, port: int) -> socket.socket:
    """A listening socket on ``host:port`` (port 0: a free one), or a one-line error."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise FormClosureError(
            f"cannot listen on {host}:{port}: {exc.strerror or exc} (choose another --port "
            "or --host)"
        ) from None
    sock.listen(128)
    sock.set_inheritable(True)
    return sock


def loopback(host: str) -> bool:
    return host in ("localhost", "::1") or host.startswith("127.")


class Running:
    """A server started on a thread (the tests, ``serve(..., block=False)``)."""

    def __init__(self, server, thread: threading.Thread, url: str) -> None:
        self.server, self.thread, self.url = server, thread, url
        self.solves: Server = server.config.app.server  # the pool and the solves in flight

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=10)


def serve(
    host: str = "127.0.0.1",
    port: int = 8000,
    settings: Settings | None = None,
    open_browser: bool = False,
    block: bool = True,
    quiet: bool = False,
):
    """Serve the page and the API on ``host:port`` until interrupted (``block=False``: on a
    thread, returning a :class:`Running` with its ``url`` and ``stop()``)."""
    from formclosure.base.extras import require

    require("uvicorn", "serve", "formclosure serve")
    require("starlette", "serve", "formclosure serve")
    import uvicorn

    settings = settings or Settings()
    sock = listen(host, port)
    shown = f"[{host}]" if ":" in host else host
    url = f"http://{shown}:{sock.getsockname()[1]}"
    config = uvicorn.Config(
        create_app(settings),
        log_level="warning",
        access_log=False,
        timeout_graceful_shutdown=2,
        lifespan="off",
    )
    server = uvicorn.Server(config)
    if not quiet:
        if not loopback(host):
            print(
                f"formclosure: warning: serving on {host}: anyone who can reach this machine "
                "can upload files and use its cores",
                file=sys.stderr,
            )
        print(f"formclosure: the page is at {url} (Ctrl+C stops)", file=sys.stderr)
    if open_browser:
        import webbrowser

        threading.Timer(0.5, webbrowser.open, (url,)).start()
    if block:
        server.run(sockets=[sock])
        return None
    server.install_signal_handlers = lambda: None  # (uvicorn < 0.29 on a thread)
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    for _ in range(500):
        if server.started:
            break
        time.sleep(0.01)
    return Running(server, thread, url)


__all__ = ["Settings", "create_app", "serve"]
