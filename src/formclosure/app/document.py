"""Solving one part file as ``formclosure solve`` does, and its JSON document
(schema ``formclosure.solve/1``); the command line and ``formclosure batch`` share both."""

from __future__ import annotations

import math
import sys
import time
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from formclosure.base.errors import FormClosureError
from formclosure.base.status import PROVEN_NONE
from formclosure.friction.cones import check_contacts, check_friction
from formclosure.geometry import is_solid
from formclosure.geometry.polygon import GeometryWarning, Polygon
from formclosure.readers import read_keep_out, read_part
from formclosure.search.object_optimal import (
    SEARCHES,
    ObjectOptimalResult,
    default_torque_scale,
    optimal_grasp,
)
from formclosure.tolerance.options import BOXES, check_length

if TYPE_CHECKING:
    from formclosure.geometry.polyhedron import Polyhedron

SCHEMA = "formclosure.solve/1"
SOLID_CONTACTS = 7  # a solid's fixture


class StatusLine:
    """One line on stderr, rewritten in place, shown only on a terminal (the progress of
    ``formclosure solve`` and ``formclosure batch``)."""

    WIDTH = 30  # characters of a bar

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled and sys.stderr.isatty()
        self.shown = False

    @classmethod
    def bar(cls, done: int, total: int) -> str:
        fill = int(cls.WIDTH * done / max(total, 1))
        return f"[{'#' * fill}{'.' * (cls.WIDTH - fill)}] {done}/{total}"

    def show(self, line: str) -> None:
        sys.stderr.write("\r" + line.ljust(78))
        sys.stderr.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown:
            sys.stderr.write("\n")
            sys.stderr.flush()


@dataclass(frozen=True)
class SolveOptions:
    """The options of ``formclosure solve`` that a whole-part solve depends on."""

    margin: float = 0.0
    torque_scale: float | str | None = None  # None: "radius" for outlines, 1 for edge tables
    chord_tolerance: float = 1e-3
    join_tolerance: float | None = None
    layer: str | None = None
    path_id: str | None = None
    search: str = "best-first"
    time_limit: float | None = None
    tolerance: float | None = None
    boxes: str = "clipped"
    keep_out: tuple[tuple[float, float, float, float], ...] = ()  # boxes
    keep_out_layer: str | None = None  # DXF: the closed shapes on this layer are zones
    keep_out_ids: tuple[str, ...] = ()  # SVG: these elements are zones
    keep_out_meshes: tuple[str, ...] = ()  # a solid: closed meshes (files) as zones
    allowed_edges: tuple[str | int, ...] | None = None  # a solid's faces: allowed faces
    fixed: tuple[tuple[float, ...], ...] = ()  # (x, y) on an outline, (x, y, z) on a solid
    friction: float = 0.0  # the coefficient mu of every contact
    contacts: int | None = None  # how many contacts (None: 4, a solid 7, or 3 with friction)
    cone_edges: int | None = None  # a solid's friction pyramid (None: 8)
    pitch: float | None = None  # a modular kit (batch --modular): the lattice's pitch,
    pin_radius: float | None = None  # the pins' radius
    plate: tuple[float, float] | None = None  # and the plate, (W, H)

    def __post_init__(self) -> None:
        def number(name, value, low, strict, optional=True):
            if value is None and optional:
                return
            ok = isinstance(value, int | float) and not isinstance(value, bool)
            if not ok or not math.isfinite(value) or value < low or (strict and value == low):
                bound = "positive" if strict else "non-negative"
                raise FormClosureError(f"option {name}: expected a {bound} number, got {value!r}")

        number("margin", self.margin, 0.0, False, optional=False)
        number("chord_tolerance", self.chord_tolerance, 0.0, True, optional=False)
        number("join_tolerance", self.join_tolerance, 0.0, True)
        number("time_limit", self.time_limit, 0.0, True)
        number("pitch", self.pitch, 0.0, True)
        number("pin_radius", self.pin_radius, 0.0, True)
        if (self.pitch is None) != (self.pin_radius is None):
            raise FormClosureError("a modular kit needs both its pitch and its pin radius")
        if self.plate is not None:
            if self.pitch is None:
                raise FormClosureError("option plate: a plate needs a modular kit (its pitch)")
            plate = tuple(self.plate)
            if len(plate) != 2:
                raise FormClosureError(f"option plate: (width, height), got {self.plate!r}")
            for value in plate:
                number("plate", value, 0.0, True)
            object.__setattr__(self, "plate", plate)
        if self.tolerance is not None:
            check_length(self.tolerance)
        if self.torque_scale != "radius":
            number("torque_scale", self.torque_scale, 0.0, True)
        for name, value, allowed in (
            ("search", self.search, SEARCHES),
            ("boxes", self.boxes, BOXES),
        ):
            if value not in allowed:
                raise FormClosureError(f"option {name}: one of {allowed}, got {value!r}")
        object.__setattr__(self, "friction", check_friction(self.friction))
        if self.contacts is not None and self.contacts != SOLID_CONTACTS:
            object.__setattr__(self, "contacts", check_contacts(self.contacts))
        if self.cone_edges is not None and not (
            isinstance(self.cone_edges, int) and 3 <= self.cone_edges <= 64
        ):
            raise FormClosureError(
                f"option cone_edges: a whole number from 3 to 64, got {self.cone_edges!r}"
            )
        for name in ("keep_out", "keep_out_ids", "keep_out_meshes", "fixed"):  # (lists: tuples)
            object.__setattr__(self, name, _tuples(getattr(self, name)))
        if self.allowed_edges is not None:
            object.__setattr__(self, "allowed_edges", tuple(self.allowed_edges))

    @property
    def modular(self) -> bool:
        """A modular kit's fixtures (``modular_fixtures``) instead of the optimal grasp."""
        return self.pitch is not None

    @property
    def frictional(self) -> bool:
        """Friction, or other than four contacts: the frictional search."""
        return self.friction > 0.0 or self.contacts not in (None, 4)

    @property
    def constrained(self) -> bool:
        return bool(
            self.keep_out
            or self.keep_out_layer
            or self.keep_out_ids
            or self.keep_out_meshes
            or self.allowed_edges is not None
            or self.fixed
        )


def _tuples(value) -> tuple:
    return tuple(tuple(v) if isinstance(v, list | tuple) else v for v in (value or ()))


@dataclass(frozen=True)
class PartSolution:
    """A part read and solved: the part, its grasp, the lambda used and the notes."""

    part: object  # Polygon or EdgeTable
    result: ObjectOptimalResult
    lam: float
    robust: dict | None  # robust_document with a tolerance
    notes: list[str]
    read_seconds: float = 0.0
    solve_seconds: float = 0.0


def read(path, options: SolveOptions):
    """``(part, notes)`` of a part file with the reader options."""
    return read_part(
        path,
        options.chord_tolerance,
        layer=options.layer,
        path_id=options.path_id,
        join_tolerance=options.join_tolerance,
        keep_out_layer=options.keep_out_layer,
        keep_out_ids=options.keep_out_ids,
    )


def constraints_of(path, options: SolveOptions, solid: bool = False) -> tuple[dict, list[str]]:
    """``optimal_grasp``'s keep-out, allowed-edge and fixed-contact arguments from the
    options (zones drawn in the file read from it), and the notes saying what was read
    (``solid``: the part is a mesh, whose zones ``_solve_solid`` reads)."""
    if not options.constrained:
        return {}, []
    if options.keep_out_meshes and not solid:
        raise FormClosureError("--keep-out-mesh applies to solid parts (a mesh's zones)")
    zones, notes = list(options.keep_out), []
    if options.keep_out_layer is not None or options.keep_out_ids:
        drawn, note = read_keep_out(
            path,
            options.keep_out_layer,
            options.keep_out_ids,
            options.chord_tolerance,
            options.join_tolerance,
        )
        zones.append(drawn)
        notes.append(note)
    return {
        "keep_out": zones or None,
        "allowed_edges": options.allowed_edges,
        "fixed": list(options.fixed) or None,
    }, notes


def solve_file(path, options: SolveOptions, progress=None, threads=None) -> PartSolution:
    """Read a part file and solve it for its optimal (or robust-optimal) grasp (the search
    on ``threads`` threads, ``optimal_grasp``'s default: every core)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", GeometryWarning)
        start = time.perf_counter()
        part, notes = read(path, options)
        limits, zone_notes = constraints_of(path, options, is_solid(part))
        notes += zone_notes
        read_seconds = time.perf_counter() - start
        if is_solid(part):
            result, lam = _solve_solid(part, options, progress)
            notes = once(notes + [str(w.message) for w in caught if w.category is GeometryWarning])
            notes += list(result.notes)
            solve_seconds = time.perf_counter() - start - read_seconds
            return PartSolution(part, result, lam, None, notes, read_seconds, solve_seconds)
        scale = default_torque_scale(part, options.torque_scale)
        if isinstance(part, Polygon):
            lam = part.torque_scale(scale)
        elif scale == "radius":
            raise FormClosureError(f"{path}: --torque-scale radius needs a part outline")
        else:
            lam = float(scale)
        result = optimal_grasp(
            part,
            options.margin,
            scale,
            progress=progress,
            search=options.search,
            time_limit=options.time_limit,
            tolerance=options.tolerance,
            boxes=options.boxes,
            friction=options.friction,
            contacts=options.contacts,
            threads=threads,
            **limits,
        )
        robust = None
        if options.tolerance is not None:
            nominal = optimal_grasp(
                part,
                options.margin,
                scale,
                search=options.search,
                time_limit=options.time_limit,
                threads=threads,
                **limits,
            )
            robust = robust_document(part, result, nominal, options.tolerance)
    notes = once(notes + [str(w.message) for w in caught if w.category is GeometryWarning])
    solve_seconds = time.perf_counter() - start - read_seconds
    return PartSolution(part, result, lam, robust, notes, read_seconds, solve_seconds)


KIT_TOP = 10  # the fixtures a batch's report lists (its row holds the best)


@dataclass(frozen=True)
class KitSolution:
    """A part read and its modular kit's fixtures enumerated (``formclosure batch
    --modular``): the part, the ``ModularResult``, the lambda used and the notes."""

    part: Polygon
    result: object
    lam: float
    notes: list[str]
    read_seconds: float = 0.0
    solve_seconds: float = 0.0


def solve_kit(path, options: SolveOptions) -> KitSolution:
    """Read a part file and enumerate its modular kit's fixtures, the best ``KIT_TOP``."""
    from formclosure.modular.fixtures import modular_fixtures

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", GeometryWarning)
        start = time.perf_counter()
        part, notes = read(path, options)
        read_seconds = time.perf_counter() - start
        if not isinstance(part, Polygon):
            kind = "a solid" if is_solid(part) else "an edge table, not an outline"
            raise FormClosureError(f"{path} is {kind}: modular fixtures need a planar outline")
        lam = part.torque_scale(default_torque_scale(part, options.torque_scale))
        result = modular_fixtures(
            part, options.pitch, options.pin_radius, options.margin, KIT_TOP, options.plate,
            options.time_limit, lam,
        )  # fmt: skip
    notes = once(notes + [str(w.message) for w in caught if w.category is GeometryWarning])
    solve_seconds = time.perf_counter() - start - read_seconds
    return KitSolution(part, result, lam, notes, read_seconds, solve_seconds)


def _solve_solid(part: Polyhedron, options: SolveOptions, progress):
    """A solid part: the options that apply to it, checked, and its seven-locator fixture or
    (``--friction``) its grasp by two to four fingers."""
    from formclosure.solids.optimal import optimal_grasp as solid_grasp

    if options.tolerance is not None or options.search != "best-first":
        raise FormClosureError("--tolerance and --search paper apply to planar parts")
    for box in options.keep_out:
        if len(box) != 6:
            raise FormClosureError(
                f"a solid's keep-out zone is a box XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX, got {box}"
            )
    for point in options.fixed:
        if len(point) != 3:
            raise FormClosureError(f"a fixed contact on a solid is a point X,Y,Z, got {point}")
    zones = list(options.keep_out)
    for name in options.keep_out_meshes:
        zone, _ = read_part(name)
        if not is_solid(zone):
            raise FormClosureError(f"--keep-out-mesh {name}: not a mesh (STL, OBJ, PLY, ...)")
        zones.append(zone)
    lam = part.torque_scale("radius" if options.torque_scale is None else options.torque_scale)
    result = solid_grasp(
        part,
        options.margin,
        lam,
        options.time_limit,
        progress,
        # (4, the planar default that the page and older callers send, means the default)
        contacts=None if options.contacts == 4 and not options.friction else options.contacts,
        allowed_faces=options.allowed_edges,
        fixed=options.fixed or None,
        keep_out=zones or None,
        friction=options.friction,
        cone_edges=options.cone_edges,
    )
    return result, lam


def solid_document(path: str, result, crosscheck: dict | None, lam: float) -> dict:
    """The JSON document of a solid part: the keys of the plane's, with 3-D points and
    normals, faces for edges, and the centre of mass."""
    return {
        "schema": SCHEMA,
        "part": path,
        "kind": "solid",
        "form_closure": result.form_closure,
        "status": result.status,
        "quality": result.quality,
        "upper_bound": result.upper_bound_global,
        "upper_bound_global": result.upper_bound_global,
        "gap": result.gap,
        "torque_scale": lam,
        "friction": result.friction,
        "contact_count": result.contact_count,
        "cone_edges": result.cone_edges or None,
        "center": [float(x) for x in result.part.center],
        "faces": [c.label for c in result.contacts],
        "face_numbers": [c.face for c in result.contacts],
        "contacts": [
            {
                "face": c.face,
                "label": c.label,
                "point": list(c.point),
                "normal": list(c.normal),
                "position": list(c.position),
                "fixed": c.fixed,
                "forces": None if c.forces is None else [list(f) for f in c.forces],
            }
            for c in result.contacts
        ],
        "stats": dict(result.stats),
        "constraints": None,
        "crosscheck": crosscheck,
        "tolerance": None,
        "regions": None,
        "notes": list(result.notes),
    }


MODULAR_SCHEMA = "formclosure.modular/1"


def modular_document(path: str, result, lam: float, notes: list[str]) -> dict:
    """The JSON document of ``formclosure modular``: the best fixtures of a kit, best first
    (pose: plate point = R(angle) part point + translation; points in the part's
    coordinates; edges 0-based), the count of valid fixtures with closure and the status."""
    return {
        "schema": MODULAR_SCHEMA,
        "part": path,
        "status": result.status,
        "count": result.count,
        "pitch": result.pitch,
        "pin_radius": result.pin_radius,
        "margin": result.margin,
        "plate": None if result.plate is None else list(result.plate),
        "torque_scale": lam,
        "upper_bound_rest": (
            result.upper_bound_rest if math.isfinite(result.upper_bound_rest) else None
        ),  # (None: the enumeration did not finish)
        "fixtures": [
            {
                "quality": f.quality,
                "pose": {"angle": f.angle, "translation": list(f.translation)},
                "locators": [
                    {
                        "hole": list(pin.hole),
                        "edge": pin.edge,
                        "label": pin.label,
                        "point": list(pin.point),
                        "centre": list(pin.centre),
                    }
                    for pin in f.locators
                ],
                "clamp": {
                    "edge": f.clamp.edge,
                    "label": f.clamp.label,
                    "point": list(f.clamp.point),
                },
            }
            for f in result.fixtures
        ],
        "rejected": dict(result.rejected),
        "stats": dict(result.stats),
        "notes": list(notes),
    }


def file_error(path, message: str) -> str:
    """The one-line error of a part file: the message, naming the file first."""
    path = str(path)
    return message if message.startswith(path) else f"{path}: {message}"


def once(notes: list[str]) -> list[str]:
    """Each note once, in order."""
    return list(dict.fromkeys(notes))


def no_grasp_message(result: ObjectOptimalResult, time_limit: float | None) -> str:
    """Why there is no grasp, in one line (the command's error and a batch row's)."""
    if result.status.startswith("time limit"):
        within = (
            "its default time limit" if time_limit is None else f"--time-limit {time_limit:g} s"
        )
        return f"no grasp found within {within} (the search had not finished; give it more time)"
    if result.status.startswith("memory limit"):
        return (
            "no grasp found before the search's queue reached its memory limit (the search "
            "had not finished; simplify the outline or coarsen the chord tolerance)"
        )
    if result.status.startswith(PROVEN_NONE):  # (it says why)
        return result.status
    return f"no grasp found: {result.status}"


def solve_document(
    path: str, result: ObjectOptimalResult, crosscheck: dict | None, lam: float
) -> dict:
    """The JSON document of ``formclosure solve --json`` (README, "JSON output")."""
    if is_solid(result.part):
        return solid_document(path, result, crosscheck, lam)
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
        "friction": result.friction,
        "contact_count": result.contact_count,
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
                "fixed": c.fixed,
                "forces": None if c.forces is None else [list(f) for f in c.forces],
            }
            for c in result.contacts
        ],
        "stats": dict(result.stats),
        "constraints": None if result.constraints is None else result.constraints.document(),
        "crosscheck": crosscheck,
    }


def robust_document(part, robust, nominal, r: float) -> dict:
    """The robust grasp against the nominal optimum (JSON and text)."""
    from formclosure.tolerance.worst_case import worst_case_quality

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


def regions_document(regions) -> dict | None:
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
