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
import os
from pathlib import Path
from typing import NamedTuple

import numpy as np

from formclosure.base.errors import FormClosureError, PartFileError
from formclosure.geometry.polygon import EdgeSource
from formclosure.readers.common import (
    MAX_ENTITIES,
    LogNotes,
    Outline,
    arc_points,
    bulge_arc,
    fail,
    polygon,
    winding_numbers,
)

UNITS = {1: "in", 2: "ft", 4: "mm", 5: "cm", 6: "m", 8: "µin", 9: "mil", 10: "yd", 13: "µm"}
CURVES = ("LINE", "ARC", "CIRCLE", "LWPOLYLINE", "POLYLINE", "SPLINE", "ELLIPSE")
MAX_BLOCK_DEPTH = 8
LOOP_TIMEOUT = 10.0  # seconds for edgeminer's loop search
JOIN_TOLERANCE = 1e-6  # default joining tolerance, relative to the drawing's extent
OPEN_ENDS = 2000  # loose ends among which an open outline's message finds the nearest two


def read_dxf(
    path: Path, chord_tolerance: float, layer=None, join_tolerance=None, exclude_layer=None
):
    """The part of a DXF file (the loop of largest area; ``exclude_layer``: never from that
    layer, whose closed shapes are keep-out zones)."""

    def part(pieces, units):
        return _read(path, pieces, units, layer, join_tolerance)

    return _either(path, chord_tolerance, layer, exclude_layer, part)


def read_dxf_zones(path: Path, layer: str, chord_tolerance: float, join_tolerance=None):
    """The closed shapes on ``layer`` (LWPOLYLINE, CIRCLE, joined LINE / ARC loops, ...) as
    keep-out zones: ``(shapely geometry, note)``."""

    def zones(pieces, units):
        import shapely

        loops = _loops(path, pieces, layer, join_tolerance)
        polys = [shapely.make_valid(shapely.Polygon(o.vertices)) for o, _ in loops]
        return shapely.union_all(
            polys
        ), f"{len(loops)} keep-out zone{'s' * (len(loops) > 1)} from layer {layer!r}"

    return _either(path, chord_tolerance, layer, None, zones)


def _either(path: Path, chord_tolerance: float, layer, exclude, work):
    """``work(pieces, units)`` on the drawing's flattened curves, read by the light path
    (``dxf_tags``) where it can and by ezdxf, the reference, where it cannot: a file outside
    the light path's entities, an ambiguous or open joint, or a curve it cannot evaluate
    (the reference's message says why)."""
    from formclosure.readers.dxf_tags import scan

    drawing = None if os.environ.get("FORMCLOSURE_DXF") == "ezdxf" else scan(path)
    if drawing is not None:
        try:
            pieces = _light_pieces(path, drawing, chord_tolerance, layer, exclude)
            return work(pieces, drawing.units)
        except FormClosureError:
            raise
        except Exception:  # noqa: BLE001 - (dxf_tags.Heavy, or a failure the reference words)
            pass
    return _guarded(
        path,
        lambda doc: work(
            _reference_pieces(path, doc, chord_tolerance, layer, exclude),
            int(doc.header.get("$INSUNITS", 0) or 0),
        ),
    )


def _guarded(path: Path, work):
    """``work(doc)`` on the file's drawing (ezdxf), ezdxf's failures as the reader's one-line
    error and ezdxf's log records (a repaired handle, an unknown entity) as notes, not
    stderr."""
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


class Piece(NamedTuple):
    """A curve of the drawing, flattened: ``points`` from its start to its end, a source per
    edge, whether it closes by itself, and (the reference's open pieces) its edgeminer edge."""

    name: str
    layer: str
    points: np.ndarray
    sources: list
    closed: bool
    edge: object = None


class _Names:
    """``names(kind, block)``: "LINE 3" (within its block, "LINE 3 (block 'B')"), counted per
    kind in drawing order, at most ``MAX_ENTITIES`` curves."""

    def __init__(self, path: Path) -> None:
        self.path, self.counts, self.total = path, {}, 0

    def __call__(self, kind: str, block: str | None = None) -> str:
        self.counts[kind] = self.counts.get(kind, 0) + 1
        if self.total >= MAX_ENTITIES:
            raise fail(self.path, f"the drawing has over {MAX_ENTITIES} curves")
        self.total += 1
        return f"{kind} {self.counts[kind]}" + (f" (block {block!r})" if block else "")


def _none_found(path: Path, layer) -> PartFileError:
    where = f" on layer {layer!r}" if layer is not None else ""
    return fail(path, f"no lines, arcs, polylines, circles, splines or ellipses{where}")


def _light_pieces(path: Path, drawing, chord_tolerance: float, layer, exclude) -> list[Piece]:
    """The light path's curves (``dxf_tags``), flattened as the reference's."""
    names = _Names(path)
    out = []
    for c in drawing.curves:
        if (layer is not None and c.layer != layer) or (exclude is not None and c.layer == exclude):
            continue
        name = names(c.kind)
        if c.kind in ("LWPOLYLINE", "POLYLINE"):
            points, sources, closed = _polyline_points(c.vertices, c.closed, name, chord_tolerance)
        elif c.kind == "LINE":
            points, sources, closed = _line_points(c.numbers, name)
        else:
            full = c.kind == "CIRCLE"
            cx, cy, r = c.numbers[:3]
            angles = None if full else c.numbers[3:]
            points, sources, closed = _arc_points(cx, cy, r, angles, name, chord_tolerance)
        if len(points) >= 2:
            out.append(Piece(name, c.layer, np.asarray(points, dtype=float), sources, closed))
    if not out:
        raise _none_found(path, layer)
    return out


def _reference_pieces(path: Path, doc, chord_tolerance: float, layer, exclude) -> list[Piece]:
    """Every curve (on ``layer`` when given, never on ``exclude``) of the drawing ezdxf read,
    blocks exploded, in drawing order, flattened; an open one with its edgeminer edge (none:
    a curve edgeminer does not join, left out)."""
    from ezdxf import edgesmith

    names = _Names(path)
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
            out.append((e, names(kind, block), effective))

    visit(doc.modelspace(), None, None, 0)
    if not out:
        raise _none_found(path, layer)
    pieces = []
    for e, name, lay in out:
        points, sources, closed = _pieces(e, name, chord_tolerance)
        edge = None if closed else edgesmith.make_edge_2d(e)
        if len(points) >= 2 and (closed or edge is not None):
            pieces.append(Piece(name, lay, points, sources, closed, edge))
    return pieces


def _to_wcs(entity, points: np.ndarray) -> np.ndarray:
    """Points given in the entity's object coordinate system, in world x, y."""
    extrusion = entity.dxf.get("extrusion", (0.0, 0.0, 1.0))
    if tuple(extrusion) == (0.0, 0.0, 1.0):
        return points
    ocs = entity.ocs()
    return np.array([tuple(ocs.to_wcs((x, y, 0.0)))[:2] for x, y in points])


def _pieces(entity, name: str, chord_tolerance: float):
    """Points (start to end), per-edge sources and closedness of an ezdxf entity."""
    kind = entity.dxftype()
    if kind == "LWPOLYLINE":
        verts = [(x, y, b) for x, y, b in entity.get_points("xyb")]
        pts, sources, closed = _polyline_points(verts, bool(entity.closed), name, chord_tolerance)
    elif kind == "POLYLINE":
        if not entity.is_2d_polyline:
            verts = [(v.dxf.location.x, v.dxf.location.y, 0.0) for v in entity.vertices]
        else:
            verts = [(v.dxf.location.x, v.dxf.location.y, v.dxf.bulge) for v in entity.vertices]
        closed = bool(entity.is_closed)
        pts, sources, closed = _polyline_points(verts, closed, name, chord_tolerance)
    elif kind == "LINE":
        s, e = entity.dxf.start, entity.dxf.end
        return _line_points((s.x, s.y, e.x, e.y), name)
    elif kind in ("ARC", "CIRCLE"):
        c, r = entity.dxf.center, float(entity.dxf.radius)
        angles = None if kind == "CIRCLE" else (entity.dxf.start_angle, entity.dxf.end_angle)
        pts, sources, closed = _arc_points(c.x, c.y, r, angles, name, chord_tolerance)
    else:
        return _flattened(entity, name, chord_tolerance)
    return _to_wcs(entity, np.asarray(pts, dtype=float)), sources, closed


def _polyline_points(verts, closed: bool, name: str, chord_tolerance: float):
    """Points and per-edge sources of a (LW)POLYLINE's ``(x, y, bulge)``, bulges flattened."""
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
    return points, sources, closed


def _line_points(numbers, name: str):
    x1, y1, x2, y2 = numbers
    return np.array([(x1, y1), (x2, y2)]), [EdgeSource(name)], False


def _arc_points(cx: float, cy: float, r: float, angles, name: str, chord_tolerance: float):
    """An ARC's (``angles``: start and end, degrees) or a CIRCLE's (None) points, start to end."""
    if angles is None:
        start, sweep = 0.0, 2.0 * math.pi
    else:
        start = math.radians(angles[0])
        sweep = math.radians((angles[1] - angles[0]) % 360.0) or 2 * math.pi
    first = (cx + r * math.cos(start), cy + r * math.sin(start))
    pts = np.vstack([first, arc_points((cx, cy), r, start, sweep, chord_tolerance)])
    n = len(pts) - 1
    sources = [EdgeSource(name, "", j / n, (j + 1) / n) for j in range(n)]
    return pts, sources, angles is None


def _flattened(entity, name: str, chord_tolerance: float):
    """A SPLINE's or ELLIPSE's points by ezdxf's flattening (the reference path only)."""
    pts = np.array([(p.x, p.y) for p in entity.flattening(chord_tolerance)])
    if len(pts) > MAX_ENTITIES:
        raise ValueError(f"{name} flattens to {len(pts)} points")
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    total = float(steps.sum()) or 1.0
    at = np.concatenate([[0.0], np.cumsum(steps)]) / total
    sources = [EdgeSource(name, "", at[j], at[j + 1]) for j in range(len(pts) - 1)]
    closed = bool(np.allclose(pts[0], pts[-1])) and len(pts) > 3
    return pts, sources, closed


def _outline_from(points, sources, name: str) -> Outline:
    out = Outline(name=name)
    for p, s in zip(points[:-1], sources, strict=True):
        out.add(p, s)
    return out


def _read(path: Path, pieces, units: int, layer, join_tolerance):
    loops = _loops(path, pieces, layer, join_tolerance)
    loops.sort(key=lambda x: -x[0].log_area())
    outer, outer_layers = loops[0]
    part = polygon(path, outer.vertices, sources=outer.sources)
    return part, [_note(outer, outer_layers, loops[1:], units)]


def _loops(path: Path, pieces: list[Piece], layer, join_tolerance):
    """Every closed loop of the drawing's curves (of positive area) with its layers: the
    pieces closed by themselves in drawing order, then the loops of joined open pieces,
    each from its first piece in the drawing, in that piece's direction (``_canonical``)."""
    closed_loops = [
        (_outline_from(p.points, p.sources, p.name), [p.layer]) for p in pieces if p.closed
    ]
    open_ = [p for p in pieces if not p.closed]
    tol = join_tolerance
    if tol is None:
        ends = np.array([p.points[0] for p in open_] or [(0.0, 0.0)])
        extent = float(np.ptp(ends, axis=0).max()) if len(ends) > 1 else 1.0
        tol = max(JOIN_TOLERANCE * extent, 1e-9)
    joined: list[tuple[Outline, list[str]]] = []
    if open_:
        light = all(p.edge is None for p in open_)  # (the reference's open pieces have edges)
        found = _cycles(open_, tol) if light else _mined(path, open_, tol)
        for loop in sorted((_canonical(x) for x in found), key=lambda x: x[0][0]):
            out = Outline(name=f"loop of {len(loop)} curves")
            for k, reverse in loop:
                points, sources = open_[k].points, open_[k].sources
                if reverse:
                    points = points[::-1]
                    sources = [EdgeSource(s.entity, s.curve, s.end, s.start) for s in sources[::-1]]
                for p, s in zip(points[:-1], sources, strict=True):
                    out.add(p, s)
            joined.append((out, [open_[k].layer for k, _ in loop]))
    loops = [x for x in closed_loops + joined if x[0].log_area() > -math.inf]
    if not loops:
        raise fail(path, _open_message(open_, tol, layer))
    return loops


def _mined(path: Path, pieces: list[Piece], tol: float) -> list[list[tuple[int, bool]]]:
    """The reference's loops of open pieces: ezdxf's edgeminer (every simple loop, junctions
    and all), as ``(piece, reversed)`` lists."""
    from ezdxf import edgeminer

    index = {id(p.edge.payload): k for k, p in enumerate(pieces)}
    # a piece with a loose end is in no loop; edgeminer is not given them, as it loses every
    # loop when exactly one chain is left over (``find_all_loops``, ezdxf 1.4)
    keep = np.arange(len(pieces))
    while len(keep):
        ends = _ends([pieces[k] for k in keep])
        i, _, _ = _close_pairs(ends, tol)
        met = np.zeros(len(ends), dtype=bool)
        met[i] = True
        whole = met.reshape(-1, 2).all(axis=1)
        if whole.all():
            break
        keep = keep[whole]
    if len(keep) < 2:
        return []
    deposit = edgeminer.Deposit([pieces[k].edge for k in keep], gap_tol=tol)
    try:
        loops = edgeminer.find_all_loops(deposit, timeout=LOOP_TIMEOUT)
    except edgeminer.TimeoutError:
        raise fail(path, "the curves form too many possible loops to search") from None
    return [[(index[id(e.payload)], bool(e.is_reverse)) for e in loop] for loop in loops]


def _cycles(pieces: list[Piece], tol: float) -> list[list[tuple[int, bool]]]:
    """The light path's loops of open pieces where every end meets one other end (well
    within ``tol``, every other end well beyond it) or none (a loose end, every other end
    well beyond): then the loops are the cycles, as edgeminer finds them.  Anything else (a
    junction, a joint near the tolerance, a piece that ends where it starts) is the
    reference's (``dxf_tags.Heavy``)."""
    from formclosure.readers.dxf_tags import Heavy

    ends = _ends(pieces)
    i, j, dist = _close_pairs(ends, 2.0 * tol)
    count = np.bincount(i, minlength=len(ends))
    partner = np.full(len(ends), -1)
    partner[i] = j
    if np.any(count > 1) or np.any(dist > 0.5 * tol) or np.any(i // 2 == j // 2):
        raise Heavy
    loops, seen = [], np.zeros(len(pieces), dtype=bool)
    for first in range(len(pieces)):
        if seen[first]:
            continue
        loop, k, reverse = [], first, False
        while True:
            seen[k] = True
            loop.append((k, reverse))
            nxt = int(partner[2 * k + (0 if reverse else 1)])  # at the end it leaves by
            if nxt < 0:
                break  # a loose end: no loop
            k, reverse = nxt // 2, bool(nxt % 2)  # entered at its end: traversed reversed
            if seen[k]:
                if k == first:
                    loops.append(loop)
                break
    return loops


def _canonical(loop: list[tuple[int, bool]]) -> list[tuple[int, bool]]:
    """A loop from its first piece in the drawing, in that piece's drawn direction (the
    outline's edge numbers do not depend on how the loop was found)."""
    k = min(range(len(loop)), key=lambda i: loop[i][0])
    if loop[k][1]:
        loop = [(p, not r) for p, r in reversed(loop)]
        k = min(range(len(loop)), key=lambda i: loop[i][0])
    return loop[k:] + loop[:k]


def _ends(pieces: list[Piece]) -> np.ndarray:
    """``(2 n, 2)``: each piece's start (row ``2 k``) and end (``2 k + 1``)."""
    return np.array([(p.points[0], p.points[-1]) for p in pieces], dtype=float).reshape(-1, 2)


def _close_pairs(points: np.ndarray, radius: float):
    """``(i, j, distance)``: every ordered pair of distinct points at most ``radius`` apart,
    from a grid of cells at least ``radius`` wide (each point against its own cell and four of its
    neighbours; no n x n table: drawings of many thousand curves)."""
    n = len(points)
    empty = np.zeros(0, dtype=np.int64)
    if n < 2:
        return empty, empty, np.zeros(0)
    low = points.min(axis=0)
    extent = float(np.max(points.max(axis=0) - low))
    size = max(radius, extent / 2**29)  # (cells at least radius wide: a pair is in neighbours)
    cx, cy = np.floor((points - low) / size).astype(np.int64).T
    key = cx * 2**32 + cy
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    found_i, found_j = [], []
    for dx, dy in ((0, 0), (1, -1), (1, 0), (1, 1), (0, 1)):
        target = (cx + dx) * 2**32 + (cy + dy)
        left = np.searchsorted(sorted_key, target, "left")
        count = np.searchsorted(sorted_key, target, "right") - left
        i = np.repeat(np.arange(n), count)
        start = np.repeat(left - (np.cumsum(count) - count), count)
        j = order[np.arange(len(i)) + start]
        keep = (i < j) if (dx, dy) == (0, 0) else np.ones(len(i), dtype=bool)
        found_i.append(i[keep])
        found_j.append(j[keep])
    a, b = np.concatenate(found_i), np.concatenate(found_j)
    near = np.hypot(*(points[a] - points[b]).T) <= radius
    a, b = a[near], b[near]
    i, j = np.concatenate([a, b]), np.concatenate([b, a])
    return i, j, np.hypot(*(points[i] - points[j]).T)


def _open_message(pieces: list[Piece], tol: float, layer) -> str:
    """Where the outline is open: the two loose ends closest to each other."""
    if not pieces:
        where = f" on layer {layer!r}" if layer is not None else ""
        return f"no closed outline found{where} (closed polylines, circles, or joined curves)"
    ends = _ends(pieces)
    met = np.zeros(len(ends), dtype=bool)
    met[_close_pairs(ends, tol)[0]] = True
    loose = np.flatnonzero(~met)[:OPEN_ENDS]
    if len(loose) < 2:
        return f"the curves do not form a simple closed loop (joining tolerance {tol:.3g})"
    sub = np.linalg.norm(ends[loose][:, None] - ends[loose][None], axis=2)
    np.fill_diagonal(sub, np.inf)
    i, j = np.unravel_index(np.argmin(sub), sub.shape)
    a, b = ends[loose[i]], ends[loose[j]]
    return (
        f"the outline is open: the gap between ({a[0]:.6g}, {a[1]:.6g}) and "
        f"({b[0]:.6g}, {b[1]:.6g}) is {sub[i, j]:.3g}, more than the joining tolerance "
        f"{tol:.3g} (close it, or give a larger --join-tolerance)"
    )


def _note(outer: Outline, outer_layers, others, units: int) -> str:
    ring = np.asarray(outer.vertices, dtype=float)
    firsts = np.array([o.vertices[0] for o, _ in others], dtype=float).reshape(-1, 2)
    holes = int(np.count_nonzero(winding_numbers(ring, firsts))) if len(others) else 0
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
    unit = UNITS.get(int(units or 0))
    text += f"; units {unit}" if unit else "; no units given ($INSUNITS)"
    return text
