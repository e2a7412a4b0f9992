"""The ``formclosure`` command: part files in, optimal contacts and pictures out."""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from formclosure.app import arguments as arg
from formclosure.app.document import (
    PartSolution,
    SolveOptions,
    StatusLine,
    file_error,
    no_grasp_message,
    once,
    read,
    regions_document,
    solve_document,
    solve_file,
)
from formclosure.base.errors import FormClosureError, MissingExtra
from formclosure.base.extras import require
from formclosure.base.status import no_grasp_line
from formclosure.edge.edge_optimal import edge_optimal
from formclosure.geometry import is_solid
from formclosure.geometry.edge_table import EdgeTable
from formclosure.geometry.polygon import GeometryWarning, Polygon
from formclosure.readers import SOLID_SUFFIXES
from formclosure.search.object_optimal import (
    ObjectOptimalResult,
    default_torque_scale,
    grasp_contacts,
    optimal_grasp,
    with_cones,
)

if TYPE_CHECKING:
    from formclosure.geometry.polyhedron import Polyhedron


class UsageError(Exception):
    pass


class _Formatter(argparse.HelpFormatter):
    """argparse's help, its width read as ``shutil.get_terminal_size`` reads it, without
    importing shutil (and its compression modules) in every process: argparse makes a
    formatter for every option it adds."""

    def __init__(self, prog, indent_increment=2, max_help_position=24, width=None):
        if width is None:
            width = _columns() - 2
        super().__init__(prog, indent_increment, max_help_position, width)


def _columns() -> int:
    """The terminal's columns: ``COLUMNS``, else the terminal of stdout, else 80."""
    try:
        columns = int(os.environ.get("COLUMNS", ""))
    except ValueError:
        columns = 0
    if columns <= 0:
        try:
            columns = os.get_terminal_size(sys.__stdout__.fileno()).columns
        except (AttributeError, ValueError, OSError):
            columns = 0
    return columns or 80


class Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", _Formatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str):  # one line, exit code 2 (argparse prints usage otherwise)
        raise UsageError(f"{self.prog}: {message} (see --help)")


def _reading() -> Parser:
    """How a part file is read and its edges measured (every command)."""
    reading = Parser(add_help=False)
    reading.add_argument(
        "--margin",
        type=arg.length,
        default=0.0,
        metavar="M",
        help="security distance excluded at both ends of every edge (the paper's margin; "
        "default 0); it applies at the outline's corners, not at the chord breaks of a "
        "flattened arc or curve",
    )
    reading.add_argument(
        "--torque-scale",
        type=arg.scale,
        default=None,
        metavar="L|radius",
        help="the metric constant lambda of the wrench space w = (f, lambda tau). Default for "
        "outlines: 'radius' = 1 / (largest distance from the centre of mass to the outline), "
        "so Q and the contacts do not depend on the drawing's unit; 1 is the paper's lambda "
        "(and the default for edge tables)",
    )
    reading.add_argument("--layer", metavar="NAME", help="DXF: use only the entities on this layer")
    reading.add_argument(
        "--path",
        dest="path_id",
        metavar="ID",
        help="SVG: the element with this id instead of the largest visible closed outline",
    )
    reading.add_argument(
        "--join-tolerance",
        type=arg.positive,
        default=None,
        metavar="T",
        help="DXF: largest gap between curve ends that still joins them into one outline "
        "(default 1e-6 of the drawing's extent); SVG: points this close are merged (default "
        "1.5 units of the coordinates' last digit, at most 2e-3 of the extent)",
    )
    reading.add_argument(
        "--chord-tolerance",
        type=arg.length,
        default=1e-3,
        metavar="T",
        help="largest distance between an arc or curve and the chords that replace it "
        "(DXF, SVG; default 0.001)",
    )
    return reading


def _whole() -> Parser:
    """How a whole part is solved (solve and batch)."""
    whole = Parser(add_help=False)
    whole.add_argument(
        "--search",
        choices=("best-first", "paper"),
        default="best-first",
        help="whole-part search: best-first branch and bound with a proof (default), or the "
        "paper's Algorithm 1 (Q_f order, for reproduction)",
    )
    whole.add_argument(
        "--time-limit",
        type=arg.seconds,
        default=None,
        metavar="S",
        help="stop after about S seconds with the best grasp found and its certified gap",
    )
    whole.add_argument(
        "--threads",
        type=arg.count("threads"),
        default=None,
        metavar="N",
        help="threads of the best-first search (default: every core; batch: the cores shared "
        "among the workers); any count gives the same answer",
    )
    whole.add_argument(
        "--tolerance",
        type=arg.length,
        default=None,
        metavar="R",
        help="the robust-optimal grasp for locators within +-R (length) of their places: the "
        "best worst-case Q; also reports the nominal optimum and what it gives up",
    )
    whole.add_argument(
        "--boxes",
        choices=("clipped", "inside"),
        default="clipped",
        help="with --tolerance: a box of placements is clipped where it meets the end of the "
        "usable edge (default; what the worst case of a given grasp measures), or kept whole "
        "inside it (the margin as a hard limit)",
    )
    whole.add_argument(
        "--friction",
        type=arg.friction,
        default=0.0,
        metavar="MU",
        help="friction coefficient of every contact (default 0: frictionless); each contact "
        "pushes within its friction cone (unit normal force)",
    )
    whole.add_argument(
        "--contacts",
        type=int,
        choices=(2, 3, 4, 7),
        default=None,
        metavar="K",
        help="number of contacts, 2, 3 or 4 (default 4; solve --edges: one per edge listed; "
        "fewer than four need --friction); a solid's fixture has 7, and with --friction a "
        "solid is grasped by 2, 3 or 4 fingers (default 3)",
    )
    whole.add_argument(
        "--cone-edges",
        type=arg.count("pyramid edges", 3, 64),
        default=None,
        metavar="M",
        help="a solid's friction pyramid: its edges (default 8, as GraspIt! and Dex-Net); "
        "a planar contact's cone has its two edges",
    )
    fixture = whole.add_argument_group("fixture constraints")
    fixture.add_argument(
        "--keep-out",
        type=arg.box,
        action="append",
        default=[],
        metavar="XMIN,YMIN,XMAX,YMAX",
        help="a zone no contact may lie strictly inside (its boundary is allowed; repeatable); "
        "a solid's zone is a box XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX",
    )
    fixture.add_argument(
        "--keep-out-mesh",
        dest="keep_out_meshes",
        action="append",
        default=[],
        metavar="FILE",
        help="a solid: the closed mesh in FILE (STL, OBJ, ...; a clamp's body) is a zone no "
        "contact may lie strictly inside (repeatable)",
    )
    fixture.add_argument(
        "--keep-out-layer",
        metavar="NAME",
        help="DXF: the closed shapes on this layer are keep-out zones (never the part)",
    )
    fixture.add_argument(
        "--keep-out-id",
        dest="keep_out_ids",
        action="append",
        default=[],
        metavar="ID",
        help="SVG: the element with this id is a keep-out zone, never the part (repeatable)",
    )
    fixture.add_argument(
        "--allowed-edges",
        "--allowed-faces",
        type=arg.edge_list,
        metavar="E1,E4,...",
        help="the only edges (a solid: faces, F1,F3,...) contacts may use (labels, or 0-based "
        "numbers)",
    )
    fixture.add_argument(
        "--fix",
        dest="fixed",
        type=arg.point,
        action="append",
        default=[],
        metavar="X,Y",
        help="a contact already placed at this point of the outline; the search places the "
        "others (repeatable, up to four)",
    )
    return whole


def _solve_options(solve: Parser) -> None:
    solve.add_argument(
        "--edges",
        metavar="E6,E1,E7,E4",
        help="four edge labels as in the edge table (repeat one for two contacts on an edge)",
    )
    solve.add_argument(
        "--regions",
        type=arg.fraction,
        default=None,
        metavar="F",
        help="contact regions around the grasp: the largest tolerance keeping Q >= F Q, each "
        "contact's interval on its own (0 < F < 1)",
    )
    solve.add_argument("--json", action="store_true", help="print one JSON document")
    solve.add_argument(
        "--html",
        metavar="FILE",
        help="write a self-contained HTML report: drawing, contact table, Q, gap, status, "
        "tolerance and regions when asked, force and wrench space",
    )
    solve.add_argument("--plot", metavar="FILE", help="write a picture (.png, .svg or .pdf)")
    solve.add_argument(
        "--crosscheck",
        action="store_true",
        help="also solve the winning edge set with IPOPT (per orientation class) and compare",
    )
    solve.add_argument("--quiet", action="store_true", help="no notes or progress bar")


def _tolerance_options(tol: Parser) -> None:
    tol.add_argument("--plot", metavar="FILE", help="write the curve (.png, .svg or .pdf)")
    tol.add_argument(
        "--max",
        dest="r_max",
        type=arg.positive,
        default=None,
        metavar="R",
        help="largest tolerance (default: a tenth of the part's size)",
    )
    tol.add_argument("--steps", type=int, default=8, metavar="N", help="tolerances (default 8)")
    tol.add_argument("--json", action="store_true", help="print the curves as JSON")


def _batch_options(batch: Parser) -> None:
    batch.add_argument("parts", nargs="+", metavar="PART", help="part files, directories, globs")
    batch.add_argument(
        "--out",
        required=True,
        metavar="FILE",
        help="the results table: .parquet, .csv or .jsonl",
    )
    batch.add_argument(
        "--workers",
        type=arg.count("workers"),
        default=None,
        metavar="N",
        help="local worker processes (default: the machine's cores)",
    )
    batch.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on the existing Dask cluster of this scheduler (e.g. tcp://host:8786); the "
        "part files must be readable there at the same paths, formclosure installed",
    )
    batch.add_argument(
        "--force", action="store_true", help="solve every part again, even those already done"
    )
    batch.add_argument(
        "--html",
        metavar="DIR",
        help="write an HTML report per part solved in this run into DIR, and DIR/index.html",
    )
    batch.add_argument("--quiet", action="store_true", help="no progress bar")
    batch.add_argument(
        "--modular",
        action="store_true",
        help="each part's modular fixtures (formclosure modular) instead of its optimal grasp: "
        "the row holds the count and the best fixture (c1-c3 the pins with their holes, c4 "
        "the clamp); needs --pitch and --pin-radius",
    )
    batch.add_argument(
        "--pitch", type=arg.positive, metavar="D", help="--modular: the lattice's pitch"
    )
    batch.add_argument(
        "--pin-radius", type=arg.positive, metavar="R", help="--modular: the pins' radius"
    )
    batch.add_argument(
        "--plate", type=arg.plate, metavar="W,H", help="--modular: the holes within [0, W] x [0, H]"
    )


def _modular_options(modular: Parser) -> None:
    modular.add_argument(
        "--pitch", type=arg.positive, required=True, metavar="D",
        help="the lattice's pitch: holes at (i D, j D), in part units",
    )  # fmt: skip
    modular.add_argument(
        "--pin-radius", type=arg.positive, required=True, metavar="R",
        help="the round pins' radius, in part units",
    )  # fmt: skip
    modular.add_argument(
        "--top", type=arg.count("fixtures"), default=10, metavar="K",
        help="list the best K fixtures (default 10), proven",
    )  # fmt: skip
    modular.add_argument(
        "--plate", type=arg.plate, default=None, metavar="W,H",
        help="every pin's hole within [0, W] x [0, H] (default: an unbounded plate)",
    )  # fmt: skip
    modular.add_argument(
        "--time-limit", type=arg.seconds, default=None, metavar="S",
        help="seconds for placing clamps; then the status says 'time limit' with a bound",
    )  # fmt: skip
    modular.add_argument("--json", action="store_true", help="print the fixtures as JSON")
    modular.add_argument(
        "--html", metavar="FILE", help="write a self-contained HTML report of the fixtures"
    )
    modular.add_argument(
        "--plot", metavar="FILE",
        help="draw the best fixture on the plate and the next ones small (.png, .svg or .pdf)",
    )  # fmt: skip


COMMANDS = ("solve", "tolerance", "batch", "table", "modular", "serve")


def _serve_options(serve: Parser) -> None:
    from formclosure.app import serve as app

    serve.add_argument("--host", default="127.0.0.1", help="address to listen on (default "
                       "127.0.0.1: this machine only)")  # fmt: skip
    serve.add_argument("--port", type=int, default=8000, help="port (default 8000; 0: any free)")
    serve.add_argument("--open", action="store_true", help="open the page in the browser")
    serve.add_argument(
        "--time-limit", type=arg.seconds, default=app.TIME_LIMIT, metavar="S",
        help=f"a solve's time limit when the request gives none (default {app.TIME_LIMIT:g})",
    )  # fmt: skip
    serve.add_argument(
        "--max-time-limit", type=arg.seconds, default=app.MAX_TIME_LIMIT, metavar="S",
        help=f"the most a request may ask for (default {app.MAX_TIME_LIMIT:g})",
    )  # fmt: skip
    serve.add_argument(
        "--max-upload", type=arg.positive, default=app.MAX_UPLOAD / 2**20, metavar="MB",
        help=f"the largest upload in MB (default {app.MAX_UPLOAD / 2**20:g})",
    )  # fmt: skip
    serve.add_argument(
        "--workers", type=arg.count("workers"), default=None, metavar="N",
        help="solves at once (default: the cores this process may use)",
    )  # fmt: skip


def _serve(args) -> int:
    from formclosure.app.serve import Settings, serve

    settings = Settings(
        max_upload=int(args.max_upload * 2**20),
        time_limit=args.time_limit,
        max_time_limit=max(args.max_time_limit, args.time_limit),
    )
    if args.workers is not None:
        settings.workers = args.workers
    if not 0 <= args.port <= 65535:
        raise UsageError(f"formclosure: --port {args.port}: expected 0 to 65535")
    serve(args.host, args.port, settings, args.open)
    return 0


def build_parser(command: str | None = None) -> Parser:
    """The command line's parser.  Given the ``command`` about to run, only its subparser
    and options are built (``formclosure --help`` and an unknown command get every command
    and option): a process is spared most of argparse's set-up."""

    def wanted(name: str) -> bool:
        return command not in COMMANDS or command == name

    def add(name: str, **kw) -> Parser | None:
        return sub.add_parser(name, **kw) if wanted(name) else None

    parser = Parser(
        prog="formclosure",
        description="Optimal four-point form-closure grasps and fixtures of polygonal parts "
        "(Cornella & Suarez): the four frictionless contacts that resist the largest wrench in "
        "every direction (the maximum-ball quality Q); for a solid part (a mesh), its "
        "seven-locator fixture with a certified bound.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    reading = _reading()
    common = Parser(add_help=False, parents=[reading])
    common.add_argument(
        "part",
        help="part file: .json (vertices or edge table), .csv (x,y per line), .dxf, .svg, "
        ".wkt or .geojson; a solid: .stl, .obj, .ply, .off, .3mf, .glb, .step (the step extra)",
    )
    whole = _whole() if wanted("solve") or wanted("batch") else None
    solve = add(
        "solve",
        parents=[common, whole] if wanted("solve") else [],
        help="the object-optimal grasp (Algorithm 1), or the edge-optimal grasp on --edges",
        description="Find the object-optimal grasp G_o (Algorithm 1) or, with --edges, the "
        "edge-optimal grasp G_e on four given edges (Algorithm 2).",
    )
    if wanted("solve"):
        _solve_options(solve)
    tol = add(
        "tolerance",
        parents=[common] if wanted("tolerance") else [],
        help="worst-case Q against locator tolerance r, for the optimal and the robust-optimal "
        "fixtures",
        description="Worst-case quality of the optimal fixture and of the robust-optimal "
        "fixture for each r (boxes clipped at the usable edge ends, and whole inside them) "
        "against the locator tolerance r (a curve to read at a glance).",
    )
    if wanted("tolerance"):
        _tolerance_options(tol)
    batch = add(
        "batch",
        parents=[reading, whole] if wanted("batch") else [],
        help="solve many part files into one results table (Parquet, CSV or JSON lines), on Dask",
        description="Solve every part file (directories and globs expand to the part files "
        "they hold) into one table, one flat row per part, written as parts finish; a rerun "
        "with the same --out skips the parts already there (same file content and options). "
        "Runs on a local Dask cluster, or on an existing one with --scheduler. Exit 0 when "
        "every part was solved, 1 when some rows are errors, 2 on usage errors.",
    )
    if wanted("batch"):
        _batch_options(batch)
    modular = add(
        "modular",
        parents=[common] if wanted("modular") else [],
        help="every fixture a modular kit (three pins on a lattice of holes and a clamp) "
        "builds for a part, best Q first",
        description="Modular fixtures (Brost & Goldberg): three round pins on a square lattice "
        "of holes touch the part's edges and one clamp pushes anywhere on its usable outline. "
        "Every valid fixture is enumerated (the part at any pose on the plate), its clamp "
        "placed optimally, and the best K listed by Q, proven.",
    )
    if wanted("modular"):
        _modular_options(modular)
    serve = add(
        "serve",
        help="the designer's page in the browser, and its HTTP API (the serve extra)",
        description="Serve a local web page: drop a part file, see its proven-optimal grasp, "
        "drag a contact to fix it, draw keep-out zones; and the HTTP API under it "
        "(POST /api/solve). Bound to 127.0.0.1 unless --host says otherwise.",
    )
    if wanted("serve"):
        _serve_options(serve)
    add(
        "table",
        parents=[common] if wanted("table") else [],
        help="print the edge table (Fig. 6): normal angle and real torque range per edge",
        description="Print the Fig. 6-style edge table of a part: inward normal angle and the "
        "real torque range R_i = [tau_min, tau_max] of every usable edge.",
    )
    return parser


class Progress(StatusLine):
    """A progress line on stderr, shown only after about a second and only on a terminal:
    the incumbent Q and the certified gap (best-first), or sets done (the paper's search)."""

    def __init__(self, enabled: bool) -> None:
        super().__init__(enabled)
        self.start = time.perf_counter()

    def __call__(self, info: dict) -> None:
        if not self.enabled or time.perf_counter() - self.start < 1.0:
            return
        if "total" in info:
            bar = self.bar(info["done"], info["total"])
            self.show(f"searching edge sets {bar}  Q {info['quality']:.6f}")
        else:
            gap = info["upper_bound"] - info["quality"]
            self.show(
                f"searching: Q {info['quality']:.6f}, gap {gap:.2e}, "
                f"{info['solved']} sets solved, {info['bounded']} bounded"
            )


def _edge_names(args) -> list[str]:
    """``--edges``: the contact edges (two to four; repeats: two contacts on one edge), which
    ``--contacts``, when given, must count."""
    names = [s.strip() for s in args.edges.split(",") if s.strip()]
    if args.contacts is not None and args.contacts != len(names):
        raise UsageError(
            f"formclosure: --edges lists {len(names)} edges but --contacts is {args.contacts}: "
            "give one edge per contact (repeat an edge for two contacts on it)"
        )
    if len(names) not in (2, 3, 4):
        raise UsageError(
            f"formclosure: --edges lists {len(names)} edges: give two, three or four "
            "(four without --friction)"
        )
    return names


def _edge_result(
    part, table: EdgeTable, names: list[str], margin, torque_scale, friction: float
) -> ObjectOptimalResult:
    """The edge-optimal grasp on ``names``: Algorithm 2 for four frictionless contacts, the
    frictional search's proof of the one set otherwise (``edge_optimal(..., friction=)``)."""
    frictional = friction > 0.0 or len(names) != 4
    r = edge_optimal(table, names, friction=friction if frictional else None)
    contacts = (
        grasp_contacts(part, table, r.edges, r.torques, margin, torque_scale)
        if r.quality > 0
        else ()
    )
    extra = {}
    if frictional:
        contacts = with_cones(contacts, friction)
        extra = {"friction": friction, "contact_count": len(names)}
    stats = {"search": "edges, friction" if frictional else "edges", "edge_sets": 1, "solved": 1}
    return ObjectOptimalResult(
        r.quality,
        tuple(c.edge for c in contacts),
        r.torques,
        r.upper_bound,
        contacts,
        stats,
        r.status,
        table,
        r,
        r.upper_bound if frictional else r.quality + (r.diagnostics.gap if r.diagnostics else 0.0),
        tuple(r.edges),
        float(margin),
        part.torque_scale(torque_scale) if isinstance(part, Polygon) else float(torque_scale),
        **extra,
    )


def _print_table(doc: dict) -> None:
    if not doc["form_closure"]:
        print(no_grasp_line(doc["status"]))
    else:
        print(f"quality Q        {doc['quality']:.7f}")
        print(f"upper bound Q_f  {doc['upper_bound']:.7f}")
        print(f"edges            {', '.join(doc['edges'])}")
        print()
        print(f"torque scale     {doc['torque_scale']:.7g}")
        if doc["friction"] > 0 or doc["contact_count"] != 4:
            print(f"contacts         {doc['contact_count']}, friction {doc['friction']:g}")
        print()
        head = f"{'edge':<8}{'point':>24}  {'normal':>18}  {'torque':>10}  {'along':>10}  source"
        print(head)
        for c in doc["contacts"]:
            pt = "-" if c["point"] is None else f"({c['point'][0]:.5f}, {c['point'][1]:.5f})"
            nm = f"({c['normal'][0]:.4f}, {c['normal'][1]:.4f})"
            at = "-" if c["outline_position"] is None else f"{c['outline_position']:.5g}"
            edge = c["edge"] + (" *" if c["fixed"] else "")
            print(
                f"{edge:<8}{pt:>24}  {nm:>18}  {c['torque']:>10.5f}  {at:>10}  {c['source'] or '-'}"
            )
        if any(c["fixed"] for c in doc["contacts"]):
            print("* fixed contact (--fix)")
    if doc.get("constraints"):
        k = doc["constraints"]
        what = []
        if k["keep_out"]:
            what.append("keep-out zones")
        if k["allowed_edges"]:
            what.append("allowed edges " + ", ".join(k["allowed_edges"]))
        if k["fixed"]:
            what.append(f"{len(k['fixed'])} fixed contact{'s' * (len(k['fixed']) > 1)}")
        print(f"\nconstraints      {'; '.join(what)}")
    s = doc["stats"]
    print()
    if s["search"] == "paper":
        print(
            f"edge sets {s['edge_sets']}, with the origin inside P_f {s['closure_sets']}, "
            f"evaluated {s['evaluated']} (Algorithm 1), solved {s['solved']}"
        )
    elif s["search"] == "best-first, friction":
        print(
            f"edge sets {s['edge_sets']}, boxes bounded {s['bounded']}, split {s['nodes']}; "
            f"no grasp better than {doc['upper_bound_global']:.7f} "
            f"(certified gap {doc['gap']:.1e})"
        )
    elif s["search"].startswith("best-first"):
        print(
            f"edge sets {s['edge_sets']}, bounded {s['bounded']}, solved {s['solved']}; "
            f"no grasp better than {doc['upper_bound_global']:.7f} "
            f"(certified gap {doc['gap']:.1e})"
        )
    if doc.get("tolerance"):
        t = doc["tolerance"]
        print(
            f"robust for +-{t['r']:g}: worst case {t['worst_case_quality']:.7f} ({t['boxes']} "
            f"boxes); nominal Q {t['nominal_quality']:.7f}, giving up "
            f"{t['nominal_given_up']:.7f} of the nominal optimum {t['nominal_optimum']:.7f}"
        )
        if t["nominal_optimum_worst_case"] is not None:
            print(
                f"the nominal optimum's worst case for +-{t['r']:g}: "
                f"{t['nominal_optimum_worst_case']:.7f} (boxes clipped at the edge ends)"
            )
    if doc.get("regions"):
        g = doc["regions"]
        print(
            f"regions: Q >= {g['level']:.7f} ({g['fraction']:g} Q) for every placement within "
            f"+-{g['tolerance']:.6g} of the contacts"
        )
        for c, (a, b), (p, q) in zip(doc["contacts"], g["torques"], g["alone"], strict=True):
            print(f"  {c['edge']:<8} torque {a:.5f} .. {b:.5f}; alone {p:.5f} .. {q:.5f}")
    if doc["crosscheck"]:
        cc = doc["crosscheck"]
        verdict = "agree" if cc["agree"] else "DISAGREE"
        print(
            f"IPOPT cross-check: Q = {cc['quality']:.9f} ({verdict}, |dQ| = {cc['difference']:.2e})"
        )


def _options(args) -> SolveOptions:
    return SolveOptions(
        margin=args.margin,
        torque_scale=args.torque_scale,
        chord_tolerance=args.chord_tolerance,
        join_tolerance=args.join_tolerance,
        layer=args.layer,
        path_id=args.path_id,
        search=getattr(args, "search", "best-first"),
        time_limit=getattr(args, "time_limit", None),
        tolerance=getattr(args, "tolerance", None),
        boxes=getattr(args, "boxes", "clipped"),
        keep_out=tuple(getattr(args, "keep_out", ())),
        keep_out_layer=getattr(args, "keep_out_layer", None),
        keep_out_ids=tuple(getattr(args, "keep_out_ids", ())),
        keep_out_meshes=tuple(getattr(args, "keep_out_meshes", ())),
        allowed_edges=getattr(args, "allowed_edges", None),
        fixed=tuple(getattr(args, "fixed", ())),
        friction=getattr(args, "friction", 0.0),
        contacts=getattr(args, "contacts", None),
        cone_edges=getattr(args, "cone_edges", None),
        pitch=getattr(args, "pitch", None),
        pin_radius=getattr(args, "pin_radius", None),
        plate=getattr(args, "plate", None),
    )


def _solve_edges(args) -> PartSolution:
    """``--edges``: the edge-optimal grasp on the given edges (Algorithm 2 on four
    frictionless contacts; with friction, two to four)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", GeometryWarning)
        if args.tolerance is not None:
            raise UsageError("formclosure: --tolerance searches the whole part; drop --edges")
        if Path(args.part).suffix.lower() in SOLID_SUFFIXES:
            part, notes = _read(args)
            if is_solid(part):
                return _solid_faces(args, part, notes, caught)
        names = _edge_names(args)
        if _options(args).constrained:
            raise UsageError(
                "formclosure: keep-out zones, --allowed-edges and --fix constrain the "
                "whole-part search; drop --edges"
            )
        part, notes = _read(args)
        scale = default_torque_scale(part, args.torque_scale)
        if isinstance(part, Polygon):
            table = part.edge_table(args.margin, scale)
            lam = part.torque_scale(scale)
        else:
            if scale == "radius":
                raise FormClosureError(f"{args.part}: --torque-scale radius needs a part outline")
            table, lam = part, float(scale)
        result = _edge_result(part, table, names, args.margin, scale, args.friction)
    notes = once(notes + [str(w.message) for w in caught if w.category is GeometryWarning])
    return PartSolution(part, result, lam, None, notes)


def _solve(args) -> int:
    from formclosure.readers import SOLID_SUFFIXES

    solid = str(args.part).lower().endswith(SOLID_SUFFIXES)  # (IPOPT checks a solid's grasp)
    if _options(args).frictional and (args.regions is not None or (args.crosscheck and not solid)):
        raise UsageError(
            "formclosure: --regions and --crosscheck need four frictionless contacts (they "
            "rest on the frictionless structure of Q); drop them with --friction or --contacts"
        )
    if args.edges:
        solved = _solve_edges(args)
        if is_solid(solved.part):
            return _solid_output(args, solved)
    else:
        progress = Progress(not args.quiet)
        try:
            solved = solve_file(args.part, _options(args), progress, args.threads)
        finally:
            progress.close()
    if is_solid(solved.part):
        return _solid_output(args, solved)
    part, result, notes = solved.part, solved.result, solved.notes
    regions = None
    if args.regions is not None and result.form_closure:
        from formclosure.tolerance.worst_case import contact_regions

        regions = contact_regions(part, result, args.regions)
    crosscheck = None
    if args.crosscheck and result.form_closure:
        from formclosure.crosscheck import ipopt_contacts

        table, sel = result.table, list(result.table_edges)
        q, _, status = ipopt_contacts(table.angles[sel], table.tau_min[sel], table.tau_max[sel])
        diff = abs(q - result.quality)
        crosscheck = {"quality": q, "status": status, "difference": diff, "agree": diff <= 1e-7}
    doc = solve_document(args.part, result, crosscheck, solved.lam)
    doc["tolerance"] = solved.robust
    doc["regions"] = regions_document(regions)
    if not args.quiet:
        for n in notes:
            print(f"note: {n}", file=sys.stderr)
    if args.plot and result.form_closure:
        from formclosure.app.plot import plot_grasp

        plot_grasp(
            result,
            part if isinstance(part, Polygon) else None,
            args.plot,
            args.margin,
            regions,
            result.worst_case_quality,
        )
    if args.html:
        from formclosure.app.batch import version
        from formclosure.app.report import html_report

        text = html_report(
            doc,
            result,
            part if isinstance(part, Polygon) else None,
            regions,
            notes,
            args.command_line,
            version(),
        )
        Path(args.html).write_text(text, encoding="utf-8")
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        _print_table(doc)
        if args.plot and result.form_closure:
            print(f"picture: {args.plot}")
        if args.html:
            print(f"report: {args.html}")
    if not result.form_closure:
        message = no_grasp_message(result, args.time_limit)
        print(f"formclosure: {args.part}: {message}", file=sys.stderr)
        return 2
    return 0


def _read(args):
    return read(args.part, _options(args))


def _solid_faces(args, part: Polyhedron, notes, caught) -> PartSolution:
    """``--edges F1,F2,...`` on a solid: the optimum on those seven faces (``face_optimal``)."""
    from formclosure.solids.optimal import face_optimal

    faces = [s.strip() for s in args.edges.split(",") if s.strip()]
    if len(faces) != 7:
        raise UsageError(
            f"formclosure: --edges lists {len(faces)} faces: a solid's fixture needs seven "
            "(F1,F2,...; repeat a face for two contacts on it)"
        )
    lam = part.torque_scale("radius" if args.torque_scale is None else args.torque_scale)
    result = face_optimal(part, faces, args.margin, lam, args.time_limit)
    notes = once(notes + [str(w.message) for w in caught if w.category is GeometryWarning])
    return PartSolution(part, result, lam, None, notes + list(result.notes))


def _solid_output(args, solved: PartSolution) -> int:
    """Print, draw and write the fixture of a solid (``solve`` on a mesh or STEP file)."""
    from formclosure.app.document import solid_document

    part, result, notes = solved.part, solved.result, solved.notes
    if args.regions is not None:
        raise UsageError("formclosure: --regions applies to planar parts")
    crosscheck = None
    if args.crosscheck and result.form_closure:
        from formclosure.crosscheck import ipopt_solid, ipopt_solid_friction

        faces = [c.face for c in result.contacts]
        if result.friction:
            q, _ = ipopt_solid_friction(
                part, faces, solved.lam, result.friction, result.cone_edges, result.margin
            )
        else:
            q, _ = ipopt_solid(part, faces, solved.lam, result.margin)
        crosscheck = {
            "quality": q,
            "status": "20 random starts",
            "difference": abs(q - result.quality),
            "agree": q <= result.quality + 1e-9,
        }
    doc = solid_document(args.part, result, crosscheck, solved.lam)
    if not args.quiet:
        for n in notes:
            print(f"note: {n}", file=sys.stderr)
    if args.plot and result.form_closure:
        from formclosure.app.plot import plot_solid

        plot_solid(result, args.plot)
    if args.html:
        from formclosure.app.batch import version
        from formclosure.app.report import solid_html_report

        text = solid_html_report(doc, result, notes, args.command_line, version())
        Path(args.html).write_text(text, encoding="utf-8")
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        _print_solid(doc)
        if args.plot and result.form_closure:
            print(f"picture: {args.plot}")
        if args.html:
            print(f"report: {args.html}")
    if not result.form_closure:
        print(f"formclosure: {args.part}: {no_grasp_line(result.status)}", file=sys.stderr)
        return 2
    return 0


def _print_solid(doc: dict) -> None:
    if not doc["form_closure"]:
        print(no_grasp_line(doc["status"]))
        return
    print(f"quality Q        {doc['quality']:.7f}")
    print(f"status           {doc['status']}")
    print(f"faces            {', '.join(doc['faces'])}")
    if doc["friction"]:
        print(
            f"friction         mu {doc['friction']:g}, {doc['contact_count']} fingers, "
            f"{doc['cone_edges']}-edge pyramids"
        )
    print(f"torque scale     {doc['torque_scale']:.7g}")
    c = doc["center"]
    print(f"centre of mass   ({c[0]:.6g}, {c[1]:.6g}, {c[2]:.6g})")
    print()
    print(f"{'face':<8}{'point':>36}  {'normal':>26}")
    for c in doc["contacts"]:
        pt = "(" + ", ".join(f"{round(x, 5) + 0.0:.5f}" for x in c["point"]) + ")"
        nm = "(" + ", ".join(f"{round(x, 4) + 0.0:.4f}" for x in c["normal"]) + ")"
        print(f"{c['label'] + (' *' if c['fixed'] else ''):<8}{pt:>36}  {nm:>26}")
    if any(c["fixed"] for c in doc["contacts"]):
        print("* fixed contact (--fix)")
    s = doc["stats"]
    print()
    print(
        f"faces {s['faces']} ({s['usable_faces']} usable), nodes {s['nodes']}, climbs "
        f"{s['climbs']}; no placement better than {doc['upper_bound_global']:.7f} "
        f"(certified gap {doc['gap']:.2e})"
    )
    if doc["crosscheck"]:
        cc = doc["crosscheck"]
        verdict = "never above Q" if cc["agree"] else "ABOVE Q"
        print(f"IPOPT cross-check ({cc['status']}): best Q = {cc['quality']:.9f} ({verdict})")


def _tolerance(args) -> int:
    """Worst-case Q against r: the nominal optimum's, and the robust optimum's for each r."""
    from formclosure.tolerance.worst_case import worst_case_quality

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", GeometryWarning)
        part, notes = _read(args)
        scale = default_torque_scale(part, args.torque_scale)
        nominal = optimal_grasp(part, args.margin, scale)
        if not nominal.form_closure:
            raise FormClosureError(f"{args.part}: no form-closure grasp: {nominal.status}")
        if args.steps < 2 or args.steps > 200:
            raise UsageError("formclosure: --steps must be between 2 and 200")
        size = float(np.ptp(part.vertices, axis=0).max()) if isinstance(part, Polygon) else 1.0
        r_max = args.r_max if args.r_max is not None else 0.1 * size
        rs = np.linspace(0.0, r_max, args.steps)
        worst_nominal = [worst_case_quality(part, nominal, r).quality for r in rs]
        worst_robust, worst_inside = [], []
        for r in rs:
            for boxes, out in (("clipped", worst_robust), ("inside", worst_inside)):
                robust = optimal_grasp(part, args.margin, scale, tolerance=float(r), boxes=boxes)
                out.append(robust.worst_case_quality or 0.0)
    notes = once(notes + [str(w.message) for w in caught if w.category is GeometryWarning])
    for n in notes:
        print(f"note: {n}", file=sys.stderr)
    if args.plot:
        from formclosure.app.plot import plot_tolerance_curve

        curves = {
            f"the optimal fixture ({', '.join(c.label for c in nominal.contacts)})": (
                rs,
                worst_nominal,
            ),
            "the robust-optimal fixture for each r, boxes clipped at the edge ends": (
                rs,
                worst_robust,
            ),
            "the robust-optimal fixture, boxes whole inside the usable edges": (rs, worst_inside),
        }
        plot_tolerance_curve(curves, args.plot, Path(args.part).name)
    if args.json:
        doc = {
            "r": rs.tolist(),
            "optimal": worst_nominal,
            "robust": worst_robust,
            "robust_inside": worst_inside,
        }
        print(json.dumps(doc))
    else:
        print(f"{'r':>10}  {'optimal':>12}  {'robust':>12}  {'inside':>12}")
        rows = zip(rs, worst_nominal, worst_robust, worst_inside, strict=True)
        for r, a, b, c in rows:
            print(f"{r:>10.5g}  {a:>12.7f}  {b:>12.7f}  {c:>12.7f}")
        if args.plot:
            print(f"picture: {args.plot}")
    return 0


def _batch(args) -> int:
    """``formclosure batch``: rows as parts finish, a summary line, exit 0 / 1."""

    from formclosure.app.batch import BatchProgress, ResultsFile, connect, solve_many

    if args.scheduler and args.workers:
        raise UsageError("formclosure batch: give --workers or --scheduler, not both")
    kit = (args.pitch, args.pin_radius, args.plate)
    if args.modular and (args.pitch is None or args.pin_radius is None):
        raise UsageError("formclosure batch: --modular needs --pitch D and --pin-radius R")
    if not args.modular and any(x is not None for x in kit):
        raise UsageError("formclosure batch: --pitch, --pin-radius and --plate go with --modular")
    ResultsFile(args.out)  # the output format, before any cluster starts
    client = connect(args.scheduler) if args.scheduler else None
    workers = None if client else (args.workers or os.cpu_count() or 1)
    progress = BatchProgress(not args.quiet)
    start = time.perf_counter()
    info = {"done": 0, "failed": 0, "skipped": 0, "total": 0}

    def track(state: dict) -> None:
        info.update(state)
        progress(state)

    options = _options(args)
    try:
        rows = solve_many(
            args.parts,
            client=client,
            workers=workers,
            out=args.out,
            force=args.force,
            progress=track,
            reports=args.html,
            command=args.command_line,
            threads=args.threads,
            **{f: getattr(options, f) for f in options.__dataclass_fields__},
        )
    except KeyboardInterrupt:
        progress.close()
        print(
            f"formclosure batch: interrupted after {info['done']} parts; {args.out} keeps "
            "them, rerun to finish",
            file=sys.stderr,
        )
        return 130
    finally:
        progress.close()
        if client is not None:
            client.close()
    seconds = time.perf_counter() - start
    failed = [r for r in rows if r["error"]]
    where = f"on {args.scheduler}" if args.scheduler else f"on {workers} workers"
    ran = (
        f"{info['done']} run in {seconds:.1f} s {where}, "
        f"{info['done'] / max(seconds, 1e-9):.2f} parts/s"
        if info["done"]
        else "nothing left to run"
    )
    print(
        f"formclosure batch: {len(rows)} parts, {len(rows) - len(failed)} solved, "
        f"{len(failed)} errors ({info['skipped']} already in {args.out}); {ran}; "
        f"wrote {args.out}",
        file=sys.stderr,
    )
    if not args.quiet:
        for r in failed[:10]:
            print(f"  {r['error']}", file=sys.stderr)
        if len(failed) > 10:
            print(f"  ... and {len(failed) - 10} more (the error column)", file=sys.stderr)
    return 1 if failed else 0


def _modular(args) -> int:
    """``formclosure modular``: the best fixtures of a modular kit for a planar part."""
    from formclosure.app.document import modular_document
    from formclosure.modular.fixtures import modular_fixtures

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", GeometryWarning)
        part, notes = _read(args)
        if not isinstance(part, Polygon):
            kind = "a solid" if is_solid(part) else "an edge table, not an outline"
            raise FormClosureError(
                f"{args.part} is {kind}: modular fixtures need a planar part's outline"
            )
        lam = part.torque_scale(default_torque_scale(part, args.torque_scale))
        result = modular_fixtures(
            part, args.pitch, args.pin_radius, args.margin, args.top, args.plate,
            args.time_limit, lam,
        )  # fmt: skip
    notes = once(notes + [str(w.message) for w in caught if w.category is GeometryWarning])
    if not result.fixtures:
        notes.append(_no_fixture_line(result))
    for n in notes:
        print(f"note: {n}", file=sys.stderr)
    doc = modular_document(args.part, result, lam, notes)
    if args.html:
        from formclosure.app.batch import version
        from formclosure.app.report import modular_html_report

        text = modular_html_report(doc, result, notes, args.command_line, version())
        Path(args.html).write_text(text, encoding="utf-8")
        print(f"report: {args.html}", file=sys.stderr)
    if args.json:
        print(json.dumps(doc))
    else:
        _print_modular(args.part, result)
    if args.plot and result.fixtures:
        from formclosure.app.plot import plot_modular

        print(f"picture: {plot_modular(result, args.plot)}", file=sys.stderr)
    return 0


def _no_fixture_line(result) -> str:
    """Why a kit builds no fixture: the poses found and what ruled each out."""
    reasons = ", ".join(f"{n} {why}" for why, n in result.rejected.items() if n)
    poses = result.stats.get("poses", 0)
    return (
        f"no valid fixture with closure: {poses} poses of three pins touching three edges"
        + (f" ({reasons})" if reasons else "")
        + "; try another pitch or pin radius, or a smaller margin"
    )


def _print_modular(path: str, result) -> None:
    rest = ""
    if result.status != "optimal":
        rest = (
            f", the rest at most Q {result.upper_bound_rest:.7f}"
            if np.isfinite(result.upper_bound_rest)
            else f", the enumeration stopped after {result.stats['edges_done']} of "
            f"{result.stats['usable_edges']} edges"
        )
    print(
        f"{path}: {result.count} valid fixtures with closure (pitch {result.pitch:g}, pin "
        f"radius {result.pin_radius:g}); status {result.status}{rest}"
    )
    if not result.fixtures:
        return
    print()
    print(f"{'#':>3}  {'Q':>10}  {'turn':>8}  locators: hole edge (point)  |  clamp: edge (point)")
    for n, f in enumerate(result.fixtures, 1):
        pins = "; ".join(
            f"({p.hole[0]},{p.hole[1]}) {p.label} ({p.point[0]:.5g}, {p.point[1]:.5g})"
            for p in f.locators
        )
        clamp = f"{f.clamp.label} ({f.clamp.point[0]:.5g}, {f.clamp.point[1]:.5g})"
        print(f"{n:>3}  {f.quality:>10.7f}  {np.degrees(f.angle):>7.2f}°  {pins}  |  {clamp}")


def _table(args) -> int:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", GeometryWarning)
        part, notes = _read(args)
        if is_solid(part):
            notes = once(notes + [str(w.message) for w in caught if w.category is GeometryWarning])
            return _face_table(part, notes, args.margin)
        scale = default_torque_scale(part, args.torque_scale)
        if isinstance(part, Polygon):
            table = part.edge_table(args.margin, scale)
        elif scale == "radius":
            raise FormClosureError(f"{args.part}: --torque-scale radius needs a part outline")
        else:
            table = part
    notes = once(notes + [str(w.message) for w in caught if w.category is GeometryWarning])
    for n in notes:
        print(f"note: {n}", file=sys.stderr)
    print(f"{'edge':<10}{'normal angle':>14}{'tau_min':>12}{'tau_max':>12}")
    for label, a, lo, hi in table.rows():
        print(f"{label:<10}{a:>14.4f}{lo:>12.4f}{hi:>12.4f}")
    return 0


def _face_table(part: Polyhedron, notes, margin: float) -> int:
    """``formclosure table`` on a solid: every planar face's inward normal, area and usable
    area (within the margin)."""
    for n in notes:
        print(f"note: {n}", file=sys.stderr)
    pieces = part.pieces(margin)
    d1 = pieces.corners[:, 1] - pieces.corners[:, 0]
    d2 = pieces.corners[:, 2] - pieces.corners[:, 0]
    usable = np.bincount(
        pieces.face, 0.5 * np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]), len(part.labels)
    )
    c = part.center
    print(f"centre of mass ({c[0]:.6g}, {c[1]:.6g}, {c[2]:.6g}), volume {part.volume:.6g}")
    print(f"{'face':<8}{'inward normal':>30}{'area':>12}{'usable':>12}")
    for k, label in enumerate(part.labels):
        n = "(" + ", ".join(f"{x:.4f}" for x in part.face_normals[k]) + ")"
        print(f"{label:<8}{n:>30}{part.face_areas[k]:>12.6g}{usable[k]:>12.6g}")
    return 0


NUMBER_LISTS = ("--keep-out", "--fix")  # options whose values may start with a minus sign


def _joined(argv: Sequence[str]) -> list[str]:
    """``--keep-out -1,0,2,3`` as ``--keep-out=-1,0,2,3`` (argparse would take the value for
    an option)."""
    out: list[str] = []
    for word in argv:
        if out and out[-1] in NUMBER_LISTS and word[:1] == "-" and word[1:2] in "0123456789.":
            out[-1] = f"{out[-1]}={word}"
        else:
            out.append(word)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    args = None
    try:
        argv = list(sys.argv[1:] if argv is None else argv)
        args = build_parser(argv[0] if argv else None).parse_args(_joined(argv))
        args.command_line = shlex.join(["formclosure", *argv])
        if getattr(args, "plot", None):  # before any work: the name, and the extra it needs
            from formclosure.app.plot import FORMATS

            if not args.plot.lower().endswith(FORMATS):
                raise UsageError(
                    f"formclosure: --plot {args.plot}: use a .png, .svg or .pdf file name"
                )
            require("matplotlib", "plot", "--plot")
        if args.command == "tolerance":
            return _tolerance(args)
        if args.command == "batch":
            return _batch(args)
        if args.command == "solve":
            return _solve(args)
        if args.command == "modular":
            return _modular(args)
        if args.command == "serve":
            return _serve(args)
        return _table(args)
    except UsageError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    except FormClosureError as exc:
        part = getattr(args, "part", None)
        about_the_file = part is not None and not isinstance(exc, MissingExtra)
        message = file_error(part, str(exc)) if about_the_file else str(exc)
        print(f"formclosure: {message}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader of our output went away (| head): stop quietly
        sys.stderr.close()
        return 0
    except OSError as exc:
        print(f"formclosure: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("formclosure: interrupted", file=sys.stderr)
        return 130


def run() -> None:
    """The ``formclosure`` command (and ``python -m formclosure``): :func:`main`, then the
    process ends without the interpreter's teardown, stdout and stderr flushed first (every
    file the command wrote is closed by then).  Freeing NumPy's and the kernels' modules one
    by one and joining OpenBLAS's threads costs ~25 ms, a sixth of a short solve's process.
    ``batch`` exits normally: its Dask cluster closes through the interpreter's exit hooks."""
    code = main()
    if sys.argv[1:2] == ["batch"]:
        sys.exit(code)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (BrokenPipeError, ValueError):  # the reader went away, or the stream is closed
            pass
    os._exit(code)


if __name__ == "__main__":
    run()
