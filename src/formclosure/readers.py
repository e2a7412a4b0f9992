"""Part files: JSON (outline or edge table), CSV, DXF, SVG, WKT and GeoJSON.

Each reader returns a :class:`Polygon` or an :class:`EdgeTable` and a list of notes (what was
chosen or ignored).  Every failure is a :class:`PartFileError` naming the file and the problem.
Limits: files up to ``MAX_BYTES`` and outlines up to ``MAX_VERTICES`` vertices.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path

import numpy as np

from formclosure.edge_table import EdgeTable
from formclosure.errors import FormClosureError, PartFileError
from formclosure.polygon import MAX_VERTICES, Polygon

MAX_BYTES = 64 * 1024 * 1024
FORMATS = {
    ".json": "json",
    ".geojson": "geojson",
    ".csv": "csv",
    ".txt": "csv",
    ".dxf": "dxf",
    ".svg": "svg",
    ".wkt": "wkt",
}


def _fail(path: Path, message: str) -> PartFileError:
    return PartFileError(f"{path}: {message}")


def _polygon(path: Path, vertices, center=None) -> Polygon:
    v = list(vertices)
    if len(v) > MAX_VERTICES:
        raise _fail(path, f"the outline has {len(v)} vertices; the limit is {MAX_VERTICES}")
    try:
        return Polygon(v, center)
    except FormClosureError as exc:
        raise _fail(path, str(exc)) from None


def read_part(path: str | os.PathLike, chord_tolerance: float = 1e-3):
    """Read a part file; returns ``(part, notes)``.

    Args:
        path: the file; its extension selects the format.
        chord_tolerance: largest distance between a curve (DXF arcs and bulges, SVG curves)
            and the chords that replace it.
    """
    path = Path(path)
    fmt = FORMATS.get(path.suffix.lower())
    if fmt is None:
        known = ", ".join(sorted(FORMATS))
        raise _fail(path, f"unknown format {path.suffix!r}; use one of {known}")
    if not (chord_tolerance > 0 and math.isfinite(chord_tolerance)):
        raise PartFileError(f"the chord tolerance must be a positive number, got {chord_tolerance}")
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise _fail(path, f"cannot read the file ({exc.strerror or exc})") from None
    if not path.is_file():
        raise _fail(path, "is not a file")
    if size > MAX_BYTES:
        raise _fail(path, f"the file has {size} bytes; the limit is {MAX_BYTES}")
    reader = {
        "json": _read_json,
        "geojson": _read_json,
        "csv": _read_csv,
        "dxf": _read_dxf,
        "svg": _read_svg,
        "wkt": _read_wkt,
    }[fmt]
    return reader(path, chord_tolerance)


def _text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise _fail(path, f"cannot read the file as UTF-8 text ({exc})") from None


def _numbers(path: Path, values, what: str) -> list[float]:
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise _fail(path, f"{what} must hold numbers, found {v!r}")
        if not math.isfinite(v):
            raise _fail(path, f"{what} holds {v}; numbers must be finite")
        out.append(float(v))
    return out


def _read_json(path: Path, chord_tolerance: float):
    try:
        data = json.loads(_text(path), parse_constant=lambda c: float(c))
    except json.JSONDecodeError as exc:
        raise _fail(
            path, f"invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}"
        ) from None
    if not isinstance(data, dict):
        raise _fail(path, "the JSON document must be an object")
    if "type" in data and "vertices" not in data and "edges" not in data:
        return _from_shapely(path, _geojson_geometry(path, data))
    if "edges" in data:
        edges = data["edges"]
        if not isinstance(edges, list) or not edges:
            raise _fail(path, '"edges" must be a non-empty list')
        angles, lo, hi, labels = [], [], [], []
        for k, e in enumerate(edges):
            if not isinstance(e, dict) or "angle" not in e or "torque" not in e:
                raise _fail(path, f'edge {k + 1} needs "angle" and "torque": [min, max]')
            (a,) = _numbers(path, [e["angle"]], f"edge {k + 1} angle")
            t = e["torque"]
            if not isinstance(t, list) or len(t) != 2:
                raise _fail(path, f'edge {k + 1} "torque" must be [tau_min, tau_max]')
            t0, t1 = _numbers(path, t, f"edge {k + 1} torque")
            angles.append(a)
            lo.append(t0)
            hi.append(t1)
            labels.append(str(e.get("label", f"E{k + 1}")))
        try:
            return EdgeTable(angles, lo, hi, labels), []
        except FormClosureError as exc:
            raise _fail(path, str(exc)) from None
    if "vertices" not in data:
        raise _fail(path, 'no outline: expected "vertices", "edges" or a GeoJSON geometry')
    verts = data["vertices"]
    if not isinstance(verts, list):
        raise _fail(path, '"vertices" must be a list of [x, y] pairs')
    pts = []
    for k, v in enumerate(verts):
        if not isinstance(v, list) or len(v) != 2:
            raise _fail(path, f"vertex {k + 1} must be [x, y], found {v!r}")
        pts.append(_numbers(path, v, f"vertex {k + 1}"))
    center = data.get("center")
    if center is not None:
        if not isinstance(center, list) or len(center) != 2:
            raise _fail(path, '"center" must be [x, y]')
        center = _numbers(path, center, "center")
    return _polygon(path, pts, center), []


def _read_csv(path: Path, chord_tolerance: float):
    rows = list(csv.reader(io.StringIO(_text(path))))
    pts = []
    for k, row in enumerate(rows):
        cells = [c.strip() for c in row if c.strip()]
        if not cells:
            continue
        try:
            x, y = (float(c) for c in cells[:2]) if len(cells) >= 2 else (None, None)
        except ValueError:
            x = y = None
        if x is None:
            if not pts and k == 0:
                continue  # a header line
            raise _fail(path, f"line {k + 1}: expected x,y numbers, found {','.join(row)!r}")
        if not (math.isfinite(x) and math.isfinite(y)):
            raise _fail(path, f"line {k + 1}: coordinates must be finite")
        pts.append((x, y))
    return _polygon(path, pts), []


def _largest(path: Path, outlines: list[np.ndarray], what: str):
    if not outlines:
        raise _fail(path, f"no closed outline found ({what})")
    notes = []

    def area(v):
        return abs(0.5 * np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1]))

    best = max(outlines, key=area)
    if len(outlines) > 1:
        notes.append(f"{len(outlines)} closed outlines; using the one with the largest area")
    return _polygon(path, best.tolist()), notes


def _read_dxf(path: Path, chord_tolerance: float):
    import ezdxf
    from ezdxf import path as ezpath

    try:
        doc = ezdxf.readfile(str(path))
    except (OSError, ezdxf.DXFError, UnicodeDecodeError, ValueError) as exc:
        raise _fail(path, f"not a readable DXF file ({exc})") from None
    outlines = []
    for e in doc.modelspace().query("LWPOLYLINE POLYLINE"):
        closed = bool(getattr(e, "closed", False) or getattr(e, "is_closed", False))
        if not closed:
            continue
        p = ezpath.make_path(e)
        v = np.array([(q.x, q.y) for q in p.flattening(distance=chord_tolerance)])
        if len(v) > MAX_VERTICES:
            raise _fail(path, f"an outline has {len(v)} vertices; the limit is {MAX_VERTICES}")
        if len(v) >= 3:
            outlines.append(v)
    return _largest(path, outlines, "closed LWPOLYLINE or POLYLINE")


def _read_svg(path: Path, chord_tolerance: float):
    import svgelements as se

    text = _text(path)
    if "<!ENTITY" in text or "<!DOCTYPE" in text:
        raise _fail(path, "SVG with a DOCTYPE or entities is refused (nothing is expanded)")
    try:
        svg = se.SVG.parse(io.StringIO(text))
    except Exception as exc:  # svgelements raises many kinds on bad XML
        raise _fail(path, f"not a readable SVG file ({type(exc).__name__}: {exc})") from None
    for el in svg.elements():
        if isinstance(el, se.Shape) and not isinstance(el, se.Path):
            el = se.Path(el)
        if not isinstance(el, se.Path):
            continue
        pts = []
        closed = False
        for seg in el.segments():
            if isinstance(seg, se.Move):
                if pts:
                    break
                pts.append((seg.end.x, -seg.end.y))  # SVG's y axis points down
                continue
            if isinstance(seg, se.Close):
                closed = True
                break
            n = 1
            if not isinstance(seg, se.Line):
                n = max(2, int(math.ceil(math.sqrt(seg.length() / (8 * chord_tolerance)) + 1)))
                n = min(n, MAX_VERTICES)
            for t in np.linspace(0, 1, n + 1)[1:]:
                q = seg.point(t)
                pts.append((q.x, -q.y))  # SVG's y axis points down
            if len(pts) > MAX_VERTICES:
                raise _fail(path, f"the outline has over {MAX_VERTICES} vertices")
        if closed and len(pts) >= 3:
            if np.allclose(pts[-1], pts[0]):
                pts = pts[:-1]
            return _polygon(path, pts), []
    raise _fail(path, "no closed path found")


def _geojson_geometry(path: Path, data: dict):
    kind = data.get("type")
    if kind == "FeatureCollection":
        feats = data.get("features") or []
        if not feats:
            raise _fail(path, "the FeatureCollection has no features")
        data = feats[0]
        kind = data.get("type")
    if kind == "Feature":
        data = data.get("geometry") or {}
    from shapely.geometry import shape

    try:
        return shape(data)
    except Exception as exc:  # shapely raises several types on malformed geometry
        raise _fail(path, f"not a usable GeoJSON geometry ({exc})") from None


def _from_shapely(path: Path, geom):
    notes = []
    if geom.geom_type == "MultiPolygon":
        geom = max(geom.geoms, key=lambda g: g.area)
        notes.append("several polygons; using the one with the largest area")
    if geom.geom_type != "Polygon":
        raise _fail(path, f"expected a Polygon, found a {geom.geom_type}")
    if len(geom.interiors):
        notes.append(f"{len(geom.interiors)} holes ignored: contacts go on the exterior ring")
    coords = list(geom.exterior.coords)[:-1]
    return _polygon(path, coords), notes


def _read_wkt(path: Path, chord_tolerance: float):
    from shapely import wkt
    from shapely.errors import ShapelyError

    try:
        geom = wkt.loads(_text(path))
    except (ShapelyError, ValueError) as exc:
        raise _fail(path, f"not valid WKT ({exc})") from None
    return _from_shapely(path, geom)
