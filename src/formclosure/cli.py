"""The ``formclosure`` command: part files in, optimal contacts and pictures out."""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from formclosure.edge_optimal import edge_optimal
from formclosure.edge_table import EdgeTable
from formclosure.errors import FormClosureError
from formclosure.object_optimal import (
    ObjectOptimalResult,
    default_torque_scale,
    grasp_contacts,
    optimal_grasp,
)
from formclosure.polygon import GeometryWarning, Polygon
from formclosure.readers import read_part

SCHEMA = "formclosure.solve/1"


class UsageError(Exception):
    pass


class Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit code 2 (argparse prints usage otherwise)
        raise UsageError(f"{self.prog}: {message} (see --help)")


def _scale(text: str) -> float | str:
    if text == "radius":
        return text
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number or 'radius', got {text!r}") from None
    if not (value > 0 and np.isfinite(value)):
        raise argparse.ArgumentTypeError(f"the torque scale must be positive, got {text!r}")
    return value


def _length(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (value >= 0 and np.isfinite(value)):
        raise argparse.ArgumentTypeError(
            f"expected a non-negative length in part units, got {text!r}"
        )
    return value


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (value > 0 and np.isfinite(value)):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def _fraction(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(f"the fraction must be between 0 and 1, got {text!r}")
    return value


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not (value > 0 and np.isfinite(value)):
        raise argparse.ArgumentTypeError(f"the time limit must be positive, got {text!r}")
    return value


def build_parser() -> Parser:
    parser = Parser(
        prog="formclosure",
        description="Optimal four-point form-closure grasps and fixtures of polygonal parts "
        "(Cornella & Suarez): the four frictionless contacts that resist the largest wrench in "
        "every direction (the maximum-ball quality Q).",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    common = Parser(add_help=False)
    common.add_argument(
        "part",
        help="part file: .json (vertices or edge table), .csv (x,y per line), .dxf, .svg, "
        ".wkt or .geojson",
    )
    common.add_argument(
        "--margin",
        type=_length,
        default=0.0,
        metavar="M",
        help="security distance excluded at both ends of every edge (the paper's margin; "
        "default 0)",
    )
    common.add_argument(
        "--torque-scale",
        type=_scale,
        default=None,
        metavar="L|radius",
        help="the metric constant lambda of the wrench space w = (f, lambda tau). Default for "
        "outlines: 'radius' = 1 / (largest distance from the centre of mass to the outline), "
        "so Q and the contacts do not depend on the drawing's unit; 1 is the paper's lambda "
        "(and the default for edge tables)",
    )
    common.add_argument("--layer", metavar="NAME", help="DXF: use only the entities on this layer")
    common.add_argument(
        "--path",
        dest="path_id",
        metavar="ID",
        help="SVG: the element with this id instead of the largest visible closed outline",
    )
    common.add_argument(
        "--join-tolerance",
        type=_positive,
        default=None,
        metavar="T",
        help="DXF: largest gap between curve ends that still joins them into one outline "
        "(default 1e-6 of the drawing's extent)",
    )
    common.add_argument(
        "--chord-tolerance",
        type=_length,
        default=1e-3,
        metavar="T",
        help="largest distance between an arc or curve and the chords that replace it "
        "(DXF, SVG; default 0.001)",
    )
    solve = sub.add_parser(
        "solve",
        parents=[common],
        help="the object-optimal grasp (Algorithm 1), or the edge-optimal grasp on --edges",
        description="Find the object-optimal grasp G_o (Algorithm 1) or, with --edges, the "
        "edge-optimal grasp G_e on four given edges (Algorithm 2).",
    )

    solve.add_argument(
        "--edges",
        metavar="E6,E1,E7,E4",
        help="four edge labels as in the edge table (repeat one for two contacts on an edge)",
    )
    solve.add_argument(
        "--search",
        choices=("best-first", "paper"),
        default="best-first",
        help="whole-part search: best-first branch and bound with a proof (default), or the "
        "paper's Algorithm 1 (Q_f order, for reproduction)",
    )
    solve.add_argument(
        "--time-limit",
        type=_seconds,
        default=None,
        metavar="S",
        help="stop after about S seconds with the best grasp found and its certified gap",
    )
    solve.add_argument(
        "--tolerance",
        type=_length,
        default=None,
        metavar="R",
        help="the robust-optimal grasp for locators within +-R (length) of their places: the "
        "best worst-case Q; also reports the nominal optimum and what it gives up",
    )
    solve.add_argument(
        "--boxes",
        choices=("clipped", "inside"),
        default="clipped",
        help="with --tolerance: a box of placements is clipped where it meets the end of the "
        "usable edge (default; what the worst case of a given grasp measures), or kept whole "
        "inside it (the margin as a hard limit)",
    )
    solve.add_argument(
        "--regions",
        type=_fraction,
        default=None,
        metavar="F",
        help="contact regions around the grasp: the largest tolerance keeping Q >= F Q, each "
        "contact's interval on its own (0 < F < 1)",
    )
    solve.add_argument("--json", action="store_true", help="print one JSON document")
    solve.add_argument("--plot", metavar="FILE", help="write a picture (.png, .svg or .pdf)")
    solve.add_argument(
        "--crosscheck",
        action="store_true",
        help="also solve the winning edge set with IPOPT (per orientation class) and compare",
    )
    solve.add_argument("--quiet", action="store_true", help="no notes or progress bar")
    tol = sub.add_parser(
        "tolerance",
        parents=[common],
        help="worst-case Q against locator tolerance r, for the optimal and the robust-optimal "
        "fixtures",
        description="Worst-case quality of the optimal fixture and of the robust-optimal "
        "fixture for each r (boxes clipped at the usable edge ends, and whole inside them) "
        "against the locator tolerance r (a curve to read at a glance).",
    )
    tol.add_argument("--plot", metavar="FILE", help="write the curve (.png, .svg or .pdf)")
    tol.add_argument(
        "--max",
        dest="r_max",
        type=_positive,
        default=None,
        metavar="R",
        help="largest tolerance (default: a tenth of the part's size)",
    )
    tol.add_argument("--steps", type=int, default=8, metavar="N", help="tolerances (default 8)")
    tol.add_argument("--json", action="store_true", help="print the curves as JSON")
    sub.add_parser(
        "table",
        parents=[common],
        help="print the edge table (Fig. 6): normal angle and real torque range per edge",
        description="Print the Fig. 6-style edge table of a part: inward normal angle and the "
        "real torque range R_i = [tau_min, tau_max] of every usable edge.",
    )
    return parser


class Progress:
    """A progress line on stderr, shown only after about a second and only on a terminal:
    the incumbent Q and the certified gap (best-first), or sets done (the paper's search)."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled and sys.stderr.isatty()
        self.start = time.perf_counter()
        self.shown = False

    def __call__(self, info: dict) -> None:
        if not self.enabled or time.perf_counter() - self.start < 1.0:
            return
        if "total" in info:
            width = 30
            fill = int(width * info["done"] / max(info["total"], 1))
            line = (
                f"searching edge sets [{'#' * fill}{'.' * (width - fill)}] "
                f"{info['done']}/{info['total']}  Q {info['quality']:.6f}"
            )
        else:
            gap = info["upper_bound"] - info["quality"]
            line = (
                f"searching: Q {info['quality']:.6f}, gap {gap:.2e}, "
                f"{info['solved']} sets solved, {info['bounded']} bounded"
            )
        sys.stderr.write("\r" + line.ljust(78))
        sys.stderr.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown:
            sys.stderr.write("\n")


def _edge_result(part, table: EdgeTable, labels: str, margin, torque_scale) -> ObjectOptimalResult:
    names = [s.strip() for s in labels.split(",") if s.strip()]
    r = edge_optimal(table, names)
    contacts = (
        grasp_contacts(part, table, r.edges, r.torques, margin, torque_scale)
        if r.quality > 0
        else ()
    )
    stats = {"search": "edges", "edge_sets": 1, "solved": 1}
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
        r.quality + (r.diagnostics.gap if r.diagnostics else 0.0),
        tuple(r.edges),
    )


def _document(path: str, result: ObjectOptimalResult, crosscheck: dict | None, lam: float) -> dict:
    return {
        "schema": SCHEMA,
        "part": path,
        "form_closure": result.form_closure,
        "status": result.status,
        "quality": result.quality,
        "upper_bound": result.upper_bound,
        "upper_bound_global": result.upper_bound_global,
        "gap": result.gap,
        "torque_scale": lam,
        "edges": [c.label for c in result.contacts],
        "edge_numbers": [c.edge for c in result.contacts],
        "contacts": [
            {
                "edge": c.label,
                "point": list(c.point) if c.point is not None else None,
                "normal": [float(np.cos(c.angle)), float(np.sin(c.angle))],
                "angle": c.angle,
                "torque": c.torque,
                "source": c.source,
                "outline_position": c.outline_position,
            }
            for c in result.contacts
        ],
        "stats": dict(result.stats),
        "crosscheck": crosscheck,
    }


def _print_table(doc: dict) -> None:
    if not doc["form_closure"]:
        print(f"no form-closure grasp: {doc['status']}")
    else:
        print(f"quality Q        {doc['quality']:.7f}")
        print(f"upper bound Q_f  {doc['upper_bound']:.7f}")
        print(f"edges            {', '.join(doc['edges'])}")
        print()
        print(f"torque scale     {doc['torque_scale']:.7g}")
        print()
        head = f"{'edge':<8}{'point':>24}  {'normal':>18}  {'torque':>10}  {'along':>10}  source"
        print(head)
        for c in doc["contacts"]:
            pt = "-" if c["point"] is None else f"({c['point'][0]:.5f}, {c['point'][1]:.5f})"
            nm = f"({c['normal'][0]:.4f}, {c['normal'][1]:.4f})"
            at = "-" if c["outline_position"] is None else f"{c['outline_position']:.5g}"
            print(
                f"{c['edge']:<8}{pt:>24}  {nm:>18}  {c['torque']:>10.5f}  {at:>10}  "
                f"{c['source'] or '-'}"
            )
    s = doc["stats"]
    print()
    if s["search"] == "paper":
        print(
            f"edge sets {s['edge_sets']}, with the origin inside P_f {s['closure_sets']}, "
            f"evaluated {s['evaluated']} (Algorithm 1), solved {s['solved']}"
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


def _solve(args) -> int:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", GeometryWarning)
        part, notes = _read(args)
        scale = default_torque_scale(part, args.torque_scale)
        if isinstance(part, Polygon):
            table = part.edge_table(args.margin, scale)
            lam = part.torque_scale(scale)
        else:
            if scale == "radius":
                raise FormClosureError(f"{args.part}: --torque-scale radius needs a part outline")
            table, lam = part, float(scale)
        robust_doc = None
        if args.edges:
            if args.tolerance is not None:
                raise UsageError("formclosure: --tolerance searches the whole part; drop --edges")
            result = _edge_result(part, table, args.edges, args.margin, scale)
        else:
            progress = Progress(not args.quiet)
            try:
                result = optimal_grasp(
                    part,
                    args.margin,
                    scale,
                    progress=progress,
                    search=args.search,
                    time_limit=args.time_limit,
                    tolerance=args.tolerance,
                    boxes=args.boxes,
                )
                if args.tolerance is not None:
                    nominal = optimal_grasp(
                        part, args.margin, scale, search=args.search, time_limit=args.time_limit
                    )
                    robust_doc = _robust_doc(part, result, nominal, args.tolerance)
            finally:
                progress.close()
        regions = None
        if args.regions is not None and result.form_closure:
            from formclosure.tolerance import contact_regions

            regions = contact_regions(part, result, args.regions)
    notes = _once(notes + [str(w.message) for w in caught if w.category is GeometryWarning])
    crosscheck = None
    if args.crosscheck and result.form_closure:
        from formclosure.crosscheck import ipopt_contacts

        sel = list(result.table_edges)
        q, _, status = ipopt_contacts(table.angles[sel], table.tau_min[sel], table.tau_max[sel])
        diff = abs(q - result.quality)
        crosscheck = {"quality": q, "status": status, "difference": diff, "agree": diff <= 1e-7}
    doc = _document(args.part, result, crosscheck, lam)
    doc["tolerance"] = robust_doc
    doc["regions"] = _regions_doc(regions)
    if not args.quiet:
        for n in notes:
            print(f"note: {n}", file=sys.stderr)
    if args.plot and result.form_closure:
        from formclosure.plot import plot_grasp

        plot_grasp(
            result,
            part if isinstance(part, Polygon) else None,
            args.plot,
            args.margin,
            regions,
            result.worst_case_quality,
        )
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        _print_table(doc)
        if args.plot and result.form_closure:
            print(f"picture: {args.plot}")
    if not result.form_closure:
        if result.status.startswith("time limit"):
            message = (
                f"no grasp found within --time-limit {args.time_limit:g} s (the search had not "
                "finished; give it more time)"
            )
        else:
            message = f"no form-closure grasp is possible: {result.status}"
        print(f"formclosure: {args.part}: {message}", file=sys.stderr)
        return 2
    return 0


def _robust_doc(part, robust, nominal, r: float) -> dict:
    """The robust grasp against the nominal optimum (JSON and text)."""
    from formclosure.tolerance import worst_case_quality

    doc = {
        "r": r,
        "boxes": robust.boxes,
        "worst_case_quality": robust.worst_case_quality,
        "nominal_quality": robust.quality,
        "nominal_optimum": nominal.quality,
        "nominal_given_up": nominal.quality - robust.quality,
        "nominal_optimum_worst_case": None,
    }
    if nominal.form_closure:
        doc["nominal_optimum_worst_case"] = worst_case_quality(part, nominal, r).quality
    return doc


def _regions_doc(regions) -> dict | None:
    if regions is None:
        return None
    return {
        "fraction": regions.fraction,
        "level": regions.level,
        "tolerance": regions.tolerance,
        "torques": regions.torques.tolist(),
        "segments": None if regions.segments is None else regions.segments.tolist(),
        "alone": regions.alone.tolist(),
    }


def _read(args):
    return read_part(
        args.part,
        args.chord_tolerance,
        layer=args.layer,
        path_id=args.path_id,
        join_tolerance=args.join_tolerance,
    )


def _tolerance(args) -> int:
    """Worst-case Q against r: the nominal optimum's, and the robust optimum's for each r."""
    from formclosure.tolerance import worst_case_quality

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
    notes = _once(notes + [str(w.message) for w in caught if w.category is GeometryWarning])
    for n in notes:
        print(f"note: {n}", file=sys.stderr)
    if args.plot:
        from formclosure.plot import plot_tolerance_curve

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


def _once(notes: list[str]) -> list[str]:
    """Each note once, in order."""
    return list(dict.fromkeys(notes))


def _table(args) -> int:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", GeometryWarning)
        part, notes = _read(args)
        scale = default_torque_scale(part, args.torque_scale)
        if isinstance(part, Polygon):
            table = part.edge_table(args.margin, scale)
        elif scale == "radius":
            raise FormClosureError(f"{args.part}: --torque-scale radius needs a part outline")
        else:
            table = part
    notes = _once(notes + [str(w.message) for w in caught if w.category is GeometryWarning])
    for n in notes:
        print(f"note: {n}", file=sys.stderr)
    print(f"{'edge':<10}{'normal angle':>14}{'tau_min':>12}{'tau_max':>12}")
    for label, a, lo, hi in table.rows():
        print(f"{label:<10}{a:>14.4f}{lo:>12.4f}{hi:>12.4f}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        if args.command == "tolerance":
            return _tolerance(args)
        if args.command == "solve":
            if args.plot:
                from formclosure.plot import FORMATS

                if not args.plot.lower().endswith(FORMATS):
                    raise UsageError(
                        f"formclosure: --plot {args.plot}: use a .png, .svg or .pdf file name"
                    )
            return _solve(args)
        return _table(args)
    except UsageError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    except FormClosureError as exc:
        print(f"formclosure: {exc}", file=sys.stderr)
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


if __name__ == "__main__":
    sys.exit(main())
