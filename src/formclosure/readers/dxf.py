"""DXF part files, as CAD programs write them.

Closed LWPOLYLINE / POLYLINE, CIRCLE and closed SPLINE / ELLIPSE entities are loops by
themselves; LINE, ARC, open polylines, SPLINE and ELLIPSE pieces are joined into loops within
a joining tolerance by ezdxf's ``edgeminer`` (edges from ``edgesmith``).  INSERTed blocks are
exploded (``virtual_entities``).  The loop of largest area is the part; the loops inside it
(holes, bolt circles) and any others are noted and ignored.  Curves are flattened to the
chord tolerance, and every edge remembers its entity ("LWPOLYLINE 1, arc 2 of 4") for the
contacts' ``source``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from formclosure.base.errors import FormClosureError
from formclosure.geometry.polygon import EdgeSource
from formclosure.readers.common import (
    MAX_ENTITIES,
    LogNotes,
    Outline,
    arc_points,
    bulge_arc,
    fail,
    polygon,
)

UNITS = {1: "in", 2: "ft", 4: "mm", 5: "cm", 6: "m", 8: "µin", 9: "mil", 10: "yd", 13: "µm"}
CURVES = ("LINE", "ARC", "CIRCLE", "LWPOLYLINE", "POLYLINE", "SPLINE", "ELLIPSE")
MAX_BLOCK_DEPTH = 8
LOOP_TIMEOUT = 10.0  # seconds for edgeminer's loop search
JOIN_TOLERANCE = 1e-6  # default joining tolerance, relative to the drawing's extent


def read_dxf(
    path: Path, chord_tolerance: float, layer=None, join_tolerance=None, exclude_layer=None
):
    """The part of a DXF file (the loop of largest area; ``exclude_layer``: never from that
    layer, whose closed shapes are keep-out zones)."""
    return _guarded(
        path, lambda doc: _read(path, doc, chord_tolerance, layer, join_tolerance, exclude_layer)
    )


def read_dxf_zones(path: Path, layer: str, chord_tolerance: float, join_tolerance=None):
    """The closed shapes on ``layer`` (LWPOLYLINE, CIRCLE, joined LINE / ARC loops, ...) as
    keep-out zones: ``(shapely geometry, note)``."""

    def zones(doc):
        import shapely

        loops = _loops(path, doc, chord_tolerance, layer, join_tolerance, None)
        polys = [shapely.make_valid(shapely.Polygon(o.vertices)) for o, _ in loops]
        return shapely.union_all(
            polys
        ), f"{len(loops)} keep-out zone{'s' * (len(loops) > 1)} from layer {layer!r}"

    return _guarded(path, zones)


def _guarded(path: Path, work):
    """``work(doc)`` on the file's drawing, ezdxf's failures as the reader's one-line error
    and ezdxf's log records (a repaired handle, an unknown entity) as notes, not stderr."""
    import ezdxf

    with LogNotes("ezdxf") as heard:
        try:
            doc = ezdxf.readfile(str(path))
        except Exception as exc:  # ezdxf raises many kinds on damaged files
            raise fail(path, f"not a readable DXF file ({_reason(exc)})") from None
        try:
            out = work(doc)
        except FormClosureError:
            raise
        except RecursionError:
            raise fail(path, "the drawing nests too deeply") from None
        except Exception as exc:  # crafted entities that ezdxf cannot evaluate
            raise fail(path, f"cannot evaluate the drawing's geometry ({_reason(exc)})") from None
    if heard.notes and isinstance(out, tuple) and isinstance(out[1], list):
        out[1].extend(heard.notes)
    return out


def _reason(exc: Exception) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 120 else text[:117] + "..."


def _entities(path: Path, msp, layer, exclude=None):
    """``(entity, name, layer)`` of every curve (on ``layer`` when given, never on
    ``exclude``), blocks exploded, in drawing order."""
    counts: dict[str, int] = {}
    out = []

    def visit(entities, block: str | None, outer_layer: str | None, depth: int):
        for e in entities:
            kind = e.dxftype()
            own = e.dxf.get("layer", "0")
            effective = outer_layer if (own == "0" and outer_layer is not None) else own
            if kind == "INSERT":
                if depth >= MAX_BLOCK_DEPTH:
                    raise fail(path, f"blocks nest deeper than {MAX_BLOCK_DEPTH} levels")
                visit(e.virtual_entities(), e.dxf.get("name", "?"), effective, depth + 1)
                continue
            if kind not in CURVES or (layer is not None and effective != layer):
                continue
            if exclude is not None and effective == exclude:
                continue
            counts[kind] = counts.get(kind, 0) + 1
            if len(out) >= MAX_ENTITIES:
                raise fail(path, f"the drawing has over {MAX_ENTITIES} curves")
            name = f"{kind} {counts[kind]}" + (f" (block {block!r})" if block else "")
            out.append((e, name, effective))

    visit(msp, None, None, 0)
    return out


def _to_wcs(entity, points: np.ndarray) -> np.ndarray:
    """Points given in the entity's object coordinate system, in world x, y."""
    extrusion = entity.dxf.get("extrusion", (0.0, 0.0, 1.0))
    if tuple(extrusion) == (0.0, 0.0, 1.0):
        return points
    ocs = entity.ocs()
    return np.array([tuple(ocs.to_wcs((x, y, 0.0)))[:2] for x, y in points])


def _polyline_pieces(entity, name: str, chord_tolerance: float):
    """Points and per-edge sources of a (LW)POLYLINE, bulges flattened."""
    if entity.dxftype() == "LWPOLYLINE":
        verts = [(x, y, b) for x, y, b in entity.get_points("xyb")]
        closed = bool(entity.closed)
    else:
        if not entity.is_2d_polyline:
            verts = [(v.dxf.location.x, v.dxf.location.y, 0.0) for v in entity.vertices]
        else:
            verts = [(v.dxf.location.x, v.dxf.location.y, v.dxf.bulge) for v in entity.vertices]
        closed = bool(entity.is_closed)
    if len(verts) > MAX_ENTITIES:
        raise ValueError(f"{name} has {len(verts)} vertices")
    segments = len(verts) if closed else len(verts) - 1
    arcs = sum(1 for k in range(segments) if verts[k][2] != 0.0)
    points, sources = [verts[0][:2]], []
    arc_no = 0
    for k in range(segments):
        p0, p1, bulge = verts[k][:2], verts[(k + 1) % len(verts)][:2], verts[k][2]
        if bulge == 0.0 or np.allclose(p0, p1):
            points.append(p1)
            sources.append(EdgeSource(f"{name}, segment {k + 1} of {segments}"))
            continue
        arc_no += 1
        center, radius, start, sweep = bulge_arc(p0, p1, bulge)
        pts = arc_points(center, radius, start, sweep, chord_tolerance)
        pts[-1] = p1  # exactly the next vertex
        n = len(pts)
        for j in range(n):
            points.append(tuple(pts[j]))
            sources.append(EdgeSource(name, f"arc {arc_no} of {arcs}", j / n, (j + 1) / n))
    pts = _to_wcs(entity, np.asarray(points, dtype=float))
    return pts, sources, closed


def _curve_pieces(entity, name: str, chord_tolerance: float):
    """Points (start to end) and per-edge sources of a LINE, ARC, CIRCLE, SPLINE or ELLIPSE."""
    kind = entity.dxftype()
    if kind == "LINE":
        s, e = entity.dxf.start, entity.dxf.end
        return np.array([(s.x, s.y), (e.x, e.y)]), [EdgeSource(name)], False
    if kind in ("ARC", "CIRCLE"):
        c, r = entity.dxf.center, float(entity.dxf.radius)
        if kind == "CIRCLE":
            start, sweep = 0.0, 2.0 * math.pi
        else:
            start = math.radians(entity.dxf.start_angle)
            sweep = (
                math.radians((entity.dxf.end_angle - entity.dxf.start_angle) % 360.0) or 2 * math.pi
            )
        first = (c.x + r * math.cos(start), c.y + r * math.sin(start))
        pts = np.vstack([first, arc_points((c.x, c.y), r, start, sweep, chord_tolerance)])
        n = len(pts) - 1
        sources = [EdgeSource(name, "", j / n, (j + 1) / n) for j in range(n)]
        return _to_wcs(entity, pts), sources, kind == "CIRCLE"
    pts = np.array([(p.x, p.y) for p in entity.flattening(chord_tolerance)])
    if len(pts) > MAX_ENTITIES:
        raise ValueError(f"{name} flattens to {len(pts)} points")
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    total = float(steps.sum()) or 1.0
    at = np.concatenate([[0.0], np.cumsum(steps)]) / total
    sources = [EdgeSource(name, "", at[j], at[j + 1]) for j in range(len(pts) - 1)]
    closed = bool(np.allclose(pts[0], pts[-1])) and len(pts) > 3
    return pts, sources, closed


def _pieces(entity, name, chord_tolerance):
    if entity.dxftype() in ("LWPOLYLINE", "POLYLINE"):
        return _polyline_pieces(entity, name, chord_tolerance)
    return _curve_pieces(entity, name, chord_tolerance)


def _outline_from(points, sources, name: str) -> Outline:
    out = Outline(name=name)
    for p, s in zip(points[:-1], sources, strict=True):
        out.add(p, s)
    return out


def _read(path: Path, doc, chord_tolerance: float, layer, join_tolerance, exclude=None):
    loops = _loops(path, doc, chord_tolerance, layer, join_tolerance, exclude)
    loops.sort(key=lambda x: -x[0].log_area())
    outer, outer_layers = loops[0]
    part = polygon(path, outer.vertices, sources=outer.sources)
    return part, [_note(outer, outer_layers, loops[1:], part, doc)]


def _loops(path: Path, doc, chord_tolerance: float, layer, join_tolerance, exclude):
    """Every closed loop of the drawing's curves (of positive area) with its layers."""
    from ezdxf import edgeminer, edgesmith

    entities = _entities(path, doc.modelspace(), layer, exclude)
    if not entities:
        where = f" on layer {layer!r}" if layer is not None else ""
        raise fail(path, f"no lines, arcs, polylines, circles, splines or ellipses{where}")
    closed_loops: list[tuple[Outline, list[str]]] = []
    open_edges, names, layers = [], {}, {}
    for entity, name, lay in entities:
        points, sources, closed = _pieces(entity, name, chord_tolerance)
        if len(points) < 2:
            continue
        if closed:  # its flattening ends where it starts
            closed_loops.append((_outline_from(points, sources, name), [lay]))
            continue
        edge = edgesmith.make_edge_2d(entity)
        if edge is None:
            continue
        names[id(entity)] = (name, points, sources)
        layers[id(entity)] = lay
        open_edges.append(edge)
    tol = join_tolerance
    if tol is None:
        ends = np.array([(e.start.x, e.start.y) for e in open_edges] or [(0.0, 0.0)])
        extent = float(np.ptp(ends, axis=0).max()) if len(ends) > 1 else 1.0
        tol = max(JOIN_TOLERANCE * extent, 1e-9)
    joined: list[tuple[Outline, list[str]]] = []
    if open_edges:
        deposit = edgeminer.Deposit(open_edges, gap_tol=tol)
        try:
            loops = edgeminer.find_all_loops(deposit, timeout=LOOP_TIMEOUT)
        except edgeminer.TimeoutError:
            raise fail(path, "the curves form too many possible loops to search") from None
        for loop in loops:
            out = Outline(name=f"loop of {len(loop)} curves")
            loop_layers = []
            for edge in loop:
                name, points, sources = names[id(edge.payload)]
                loop_layers.append(layers[id(edge.payload)])
                if edge.is_reverse:
                    points = points[::-1]
                    sources = [EdgeSource(s.entity, s.curve, s.end, s.start) for s in sources[::-1]]
                for p, s in zip(points[:-1], sources, strict=True):
                    out.add(p, s)
            joined.append((out, loop_layers))
    loops = [x for x in closed_loops + joined if x[0].log_area() > -math.inf]
    if not loops:
        raise fail(path, _open_message(open_edges, tol, layer))
    return loops


def _open_message(edges, tol: float, layer) -> str:
    """Where the outline is open: the two loose ends closest to each other."""
    if not edges:
        where = f" on layer {layer!r}" if layer is not None else ""
        return f"no closed outline found{where} (closed polylines, circles, or joined curves)"
    ends = []
    for e in edges:
        ends += [(e.start.x, e.start.y), (e.end.x, e.end.y)]
    ends = np.array(ends)
    d = np.linalg.norm(ends[:, None] - ends[None], axis=2)
    np.fill_diagonal(d, np.inf)
    loose = [k for k in range(len(ends)) if not np.any(d[k] <= tol)]
    if len(loose) < 2:
        return f"the curves do not form a simple closed loop (joining tolerance {tol:.3g})"
    sub = d[np.ix_(loose, loose)]
    i, j = np.unravel_index(np.argmin(sub), sub.shape)
    a, b = ends[loose[i]], ends[loose[j]]
    return (
        f"the outline is open: the gap between ({a[0]:.6g}, {a[1]:.6g}) and "
        f"({b[0]:.6g}, {b[1]:.6g}) is {sub[i, j]:.3g}, more than the joining tolerance "
        f"{tol:.3g} (close it, or give a larger --join-tolerance)"
    )


def _note(outer: Outline, outer_layers, others, part, doc) -> str:
    from shapely.geometry import Point
    from shapely.geometry import Polygon as ShapelyPolygon

    region = ShapelyPolygon(outer.vertices)
    holes = sum(1 for o, _ in others if region.contains(Point(o.vertices[0])))
    rest = len(others) - holes
    entities = {s.entity.split(",")[0] for s in outer.sources if s is not None}
    layer_names = sorted(set(outer_layers))
    text = (
        f"outer loop of {len(entities)} entit{'y' if len(entities) == 1 else 'ies'} on layer"
        f"{'s' if len(layer_names) > 1 else ''} {', '.join(layer_names)}"
    )
    if holes:
        text += f", {holes} hole{'s' if holes > 1 else ''} ignored"
    if rest:
        text += f", {rest} other closed outline{'s' if rest > 1 else ''} ignored"
    unit = UNITS.get(int(doc.header.get("$INSUNITS", 0) or 0))
    text += f"; units {unit}" if unit else "; no units given ($INSUNITS)"
    return text
