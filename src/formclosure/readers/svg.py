"""SVG part files, as drawing programs and icon sets write them.

Parsed safely (defusedxml's rules: a standard DOCTYPE is fine; entity declarations, external
entities and XInclude are refused; nothing is ever fetched).  svgelements applies the
transforms and styles; what is not drawn is skipped (``display:none``, ``visibility:hidden``,
opacity 0, neither fill nor stroke).  The part is a **filled region** as the drawing renders
it (``fill``): a filled shape's subpaths, closed as the fill closes them (``z`` or not), with
vertices within the snap tolerance merged, under its fill rule, made valid; a shape drawn only
by its stroke gives its closed subpaths.  The largest polygon of every visible shape is the
part (its holes noted), unless ``path_id`` names an element.  A page background is not a
part: a rectangle without holes covering the page, or a white one without a stroke (as
matplotlib draws the figure and the axes), is skipped and noted.  Curves are flattened to the
chord tolerance; each edge remembers its element and segment.
"""

from __future__ import annotations

import io
import math
import re
from dataclasses import dataclass
from decimal import Decimal
from pathlib import Path

import numpy as np

from formclosure.base.errors import FormClosureError
from formclosure.geometry.polygon import MAX_VERTICES, EdgeSource
from formclosure.readers.common import MAX_ENTITIES, Outline, fail, polygon
from formclosure.readers.fill import filled_region, region_outline, snap_ring

XINCLUDE = "http://www.w3.org/2001/XInclude"


def check_xml(path: Path, text: str) -> None:
    """Refuse entity declarations, external references and XInclude (defusedxml's rules)."""
    import defusedxml
    from defusedxml import ElementTree

    try:
        root = ElementTree.fromstring(
            text.encode("utf-8"), forbid_dtd=False, forbid_entities=True, forbid_external=True
        )
    except defusedxml.EntitiesForbidden:
        raise fail(path, "SVG with entity declarations is refused (nothing is expanded)") from None
    except defusedxml.ExternalReferenceForbidden:
        raise fail(path, "SVG with external references is refused (nothing is fetched)") from None
    except defusedxml.DefusedXmlException as exc:
        raise fail(path, f"unsafe XML refused ({exc})") from None
    except RecursionError:
        raise fail(path, "the SVG nests too deeply") from None
    except Exception as exc:  # ParseError and friends
        raise fail(path, f"not a well-formed SVG (XML) file ({_reason(exc)})") from None
    count = 0
    for el in root.iter():
        count += 1
        if count > MAX_ENTITIES:
            raise fail(path, f"the SVG has over {MAX_ENTITIES} elements")
        if isinstance(el.tag, str) and el.tag.startswith("{" + XINCLUDE + "}"):
            raise fail(path, "SVG with XInclude is refused (nothing is fetched)")


def _reason(exc: Exception) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 120 else text[:117] + "..."


def _visible(el) -> bool:
    values = el.values
    if str(values.get("visibility", "visible")).strip() in ("hidden", "collapse"):
        return False
    try:
        if float(values.get("opacity", 1.0)) <= 0.0:
            return False
    except (TypeError, ValueError):
        pass
    return _painted(el.fill) or _painted(el.stroke)


def _white(paint) -> bool:
    value = getattr(paint, "value", None)
    return value is not None and (int(value) & 0xFFFFFF00) == 0xFFFFFF00


def _painted(paint) -> bool:
    return (
        paint is not None
        and getattr(paint, "value", None) is not None
        and (getattr(paint, "opacity", 1.0) != 0.0)
    )


def _background(el, poly, page: float) -> bool:
    """A page background: a rectangle without holes covering the page, or a white one
    without a stroke (matplotlib's figure and axes patches)."""
    if len(poly.interiors) or poly.area < 0.999 * poly.envelope.area:
        return False
    return (page > 0.0 and poly.area >= 0.98 * page) or (
        _white(el.fill) and not _painted(el.stroke)
    )


NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
GEOMETRY = ("d", "points", "x", "y", "width", "height", "rx", "ry", "cx", "cy", "r")
SNAP_UNITS = 1.5  # merge points this many units of the last written digit apart
SNAP_MAX = 2e-3  # ... but never more than this fraction of the drawing's extent


def coordinate_unit(el) -> float:
    """The unit of the last digit the shape's coordinates are written with, in page units
    (``10**-decimals`` scaled by the shape's transform)."""
    decimals = 0
    for key in GEOMETRY:
        for token in NUMBER.findall(str(el.values.get(key) or "")):
            exponent = Decimal(token).as_tuple().exponent
            if isinstance(exponent, int):
                decimals = max(decimals, -exponent)
    scale = math.sqrt(abs(float(el.transform.determinant)))
    return 10.0 ** -min(decimals, 15) * scale


def default_snap(el, extent: float, factor: float = 1.0) -> float:
    """Points this close are one (SVG's ``--join-tolerance`` default): one and a half units of
    the coordinates' last digit (a designer's rounding leaves 0.001 gaps at 3 decimals),
    between 1e-9 and ``SNAP_MAX`` of the drawing's extent (both in the page's units times
    ``factor``, ``_exact_factor``)."""
    unit = coordinate_unit(el) * factor
    return min(max(SNAP_UNITS * unit, 1e-9 * extent), SNAP_MAX * extent)


def _exact_factor(points) -> float:
    """A power of two that brings coordinates so large or small that GEOS's areas and
    distances would overflow or underflow (beyond 1e±100) to about 1, else 1: multiplying by
    it is exact, so the outline read is the one in the file."""
    m = float(np.abs(np.asarray(points, dtype=float)).max(initial=0.0))
    if m == 0.0 or 1e-100 <= m <= 1e100:
        return 1.0
    return math.ldexp(1.0, -math.frexp(m)[1])


def _subpaths(el, name: str, chord_tolerance: float) -> list[tuple[Outline, bool]]:
    """Every subpath of a shape as an outline (y up, curves flattened) and whether it ends in
    ``z``; the edge from an open subpath's end back to its start is the fill's."""
    import svgelements as se

    path = se.Path(el)
    path.reify()  # the shape's transform (groups, viewBox) applied to its points
    subpaths = list(path.as_subpaths())
    out = []
    for number, sub in enumerate(subpaths, start=1):
        segs = [s for s in sub if not isinstance(s, se.Move)]
        closed = bool(segs) and isinstance(segs[-1], se.Close)
        kinds = [type(s).__name__.lower() for s in segs]
        counted: dict[str, int] = {}
        totals = {k: kinds.count(k) for k in set(kinds)}
        where = f"{name}, subpath {number}" if len(subpaths) > 1 else name
        outline = Outline(name=name)
        start = None
        for seg, kind in zip(segs, kinds, strict=True):
            if seg.start is None or seg.end is None:
                continue
            if start is None:
                start = (seg.start.x, -seg.start.y)
                outline.add(start, None)
            counted[kind] = counted.get(kind, 0) + 1
            what = f"{kind} {counted[kind]} of {totals[kind]}"
            if isinstance(seg, se.Line | se.Close):
                outline.sources[-1] = EdgeSource(f"{where}, {what}")
                outline.add((seg.end.x, -seg.end.y), None)
                continue
            n = max(2, int(math.ceil(math.sqrt(seg.length() / (8.0 * chord_tolerance)) + 1)))
            n = min(n, MAX_VERTICES)
            for j, t in enumerate(np.linspace(0.0, 1.0, n + 1)[1:]):
                outline.sources[-1] = EdgeSource(where, what, j / n, (j + 1) / n)
                q = seg.point(t)
                outline.add((q.x, -q.y), None)
            if len(outline.vertices) > MAX_VERTICES:
                raise ValueError(f"{name} has over {MAX_VERTICES} vertices")
        if outline.vertices:
            outline.sources[-1] = EdgeSource(f"{where}, closing line (the fill's)")
            out.append((outline, closed))
    return out


@dataclass
class _Shape:
    """A visible shape's subpaths, before they are snapped and filled."""

    el: object
    name: str
    subpaths: list[tuple[Outline, bool]]
    filled: bool


@dataclass
class Region:
    """What a visible shape fills: its pieces (shapely polygons, each with the rings it was
    built from) and what was decided on the way."""

    name: str
    pieces: list[tuple[object, list[Outline]]]
    filled_from: str = ""  # "filled region (evenodd) of 3 subpaths"
    merged: str = ""  # "2 points merged, 1 at the start (up to 0.001 apart; snap 0.0015)"

    @property
    def geometry(self):
        import shapely

        return shapely.union_all([poly for poly, _ in self.pieces])


def _region(shape: _Shape, snap: float, factor: float = 1.0) -> Region:
    """The shape's subpaths snapped and closed, and the region they fill: under the shape's
    fill rule when it is filled; each closed subpath alone when it is only stroked."""
    import shapely

    rings, merged, largest, at_start = [], 0, 0.0, 0
    for outline, closed in shape.subpaths:
        done = snap_ring(outline, snap)
        merged, largest = merged + done.merged, max(largest, done.largest)
        at_start += done.at_start
        # a stroke draws an open subpath as a line: only the fill closes it
        ends_at_start = closed or done.at_start or outline.vertices[0] == outline.vertices[-1]
        if len(done.outline.vertices) >= 3 and (shape.filled or ends_at_start):
            rings.append(done.outline)
    rule = str(shape.el.values.get("fill-rule") or "nonzero").strip()
    if shape.filled:
        groups = [rings] if rings else []
    else:  # each closed stroke is an outline of its own
        groups = [[r] for r in rings]
    pieces = []
    for used in groups:
        region = filled_region(used, rule if shape.filled else "nonzero")
        pieces += [(poly, used) for poly in shapely.get_parts(region)]
    filled_from = merges = ""
    if shape.filled and len(shape.subpaths) > 1:
        filled_from = f"filled region ({rule}) of {len(shape.subpaths)} subpaths"
    if merged:
        first = f", {at_start} at the start" if at_start else ""
        merges = (
            f"{merged} point{'s' * (merged > 1)} merged{first} (up to {largest / factor:.3g} "
            f"apart; snap {snap / factor:.3g})"
        )
    return Region(shape.name, pieces, filled_from, merges)


def _enclosed(poly) -> float:
    """The area a polygon's outline encloses, its holes included (what ranks the pieces, as
    the DXF reader ranks loops)."""
    import shapely

    return float(shapely.Polygon(poly.exterior).area)


def _shapes(path: Path, text: str, chord_tolerance: float, path_id):
    """The visible shapes (with ``path_id``: that element only), the number not drawn, the
    page's area, the drawing's extent and the exact factor its coordinates were multiplied
    by (``_exact_factor``; the area and the extent are in those units)."""
    import svgelements as se

    check_xml(path, text)
    svg = se.SVG.parse(io.StringIO(text), reify=False)
    page = float(svg.width or 0.0) * float(svg.height or 0.0)
    found, hidden, count = [], 0, 0
    for el in svg.elements():
        if not isinstance(el, se.Shape):
            continue
        count += 1
        ident = el.id
        if path_id is not None and ident != path_id:
            continue
        name = f"{type(el).__name__.lower()} {ident!r}" if ident else f"shape {count}"
        if not _visible(el):
            hidden += 1
            continue
        subpaths = _subpaths(el, name, chord_tolerance)
        if subpaths:
            found.append(_Shape(el, name, subpaths, _painted(el.fill)))
    points = [v for s in found for o, _ in s.subpaths for v in o.vertices]
    factor = _exact_factor(points)
    if factor != 1.0:
        for s in found:
            for outline, _ in s.subpaths:
                outline.vertices = [(x * factor, y * factor) for x, y in outline.vertices]
        points = [(x * factor, y * factor) for x, y in points]
    extent = float(np.ptp(np.asarray(points), axis=0).max()) if points else 0.0
    return found, hidden, page * factor * factor, extent, factor


def _snap(shape: _Shape, snap, extent: float, factor: float) -> float:
    """The given snap distance, or the default, in the units ``_shapes`` works in."""
    return snap * factor if snap is not None else default_snap(shape.el, extent, factor)


def _unscaled(geometry, factor: float):
    import shapely

    return geometry if factor == 1.0 else shapely.transform(geometry, lambda c: c / factor)


def _guarded(path: Path, work):
    """``work()``, its failures as the reader's one-line error."""
    try:
        return work()
    except FormClosureError:
        raise
    except RecursionError:
        raise fail(path, "the SVG nests too deeply") from None
    except Exception as exc:  # svgelements and GEOS raise many kinds on odd documents
        raise fail(path, f"not a readable SVG file ({_reason(exc)})") from None


def regions(path, chord_tolerance: float = 1e-3, snap: float | None = None) -> list[Region]:
    """The region every visible shape of an SVG file fills (page backgrounds included), as
    the reader sees them before it chooses the part."""
    path = Path(path)
    text = path.read_text(encoding="utf-8")

    def work():
        found, _, _, extent, factor = _shapes(path, text, chord_tolerance, None)
        out = []
        for s in found:
            region = _region(s, _snap(s, snap, extent, factor), factor)
            if factor != 1.0:
                for _, rings in region.pieces:
                    for ring in rings:
                        ring.vertices = [(x / factor, y / factor) for x, y in ring.vertices]
                region.pieces = [(_unscaled(p, factor), rings) for p, rings in region.pieces]
            out.append(region)
        return out

    return _guarded(path, work)


def read_svg_zones(path: Path, text: str, ids, chord_tolerance: float, snap=None):
    """The regions of the elements ``ids`` as keep-out zones: ``(shapely geometry, note)``."""
    import shapely

    def work():
        found, _, _, extent, factor = _shapes(path, text, chord_tolerance, None)
        chosen = [s for s in found if s.el.id in ids]
        missing = sorted(set(ids) - {s.el.id for s in chosen})
        if missing:
            raise fail(path, f"no visible shape with id {missing[0]!r} for a keep-out zone")
        geometry = shapely.union_all(
            [_region(s, _snap(s, snap, extent, factor), factor).geometry for s in chosen]
        )
        if geometry.is_empty:
            raise fail(path, f"the keep-out shapes {', '.join(ids)} enclose no area")
        geometry = _unscaled(geometry, factor)
        return geometry, f"keep-out zones from {', '.join(repr(i) for i in ids)}"

    return _guarded(path, work)


def read_svg(
    path: Path, text: str, chord_tolerance: float, path_id=None, snap=None, exclude_ids=()
):
    def work():
        found, hidden, page, extent, factor = _shapes(path, text, chord_tolerance, path_id)
        found = [s for s in found if s.el.id is None or s.el.id not in exclude_ids]
        candidates, backgrounds, collapsed = [], 0, []
        for shape in found:
            region = _region(shape, _snap(shape, snap, extent, factor), factor)
            if not region.pieces:
                collapsed.append(_snap(shape, snap, extent, factor) / factor)
            for poly, rings in region.pieces:
                if path_id is None and _background(shape.el, poly, page):
                    backgrounds += 1
                else:
                    candidates.append((_enclosed(poly), poly, rings, region))
        if not candidates:
            if path_id is not None:
                raise fail(path, f"no visible closed outline with id {path_id!r}")
            skipped = f"; {hidden} not drawn" if hidden else ""
            skipped += (
                f"; {backgrounds} page background{'s' * (backgrounds > 1)}" if backgrounds else ""
            )
            if collapsed:
                skipped += (
                    f"; {len(collapsed)} shape{'s' * (len(collapsed) > 1)} enclose no area once "
                    f"points closer than the join tolerance ({max(collapsed):.3g}) are merged "
                    "(give a smaller --join-tolerance)"
                )
            raise fail(path, f"no visible closed outline{skipped}")
        candidates.sort(key=lambda c: -c[0])
        _, poly, rings, region = candidates[0]
        outline = region_outline(poly, rings, region.name)
        vertices = [(x / factor, y / factor) for x, y in outline.vertices]
        part = polygon(path, vertices, sources=outline.sources)
        if len(candidates) > 1:
            note = f"{region.name}: the largest of {len(candidates)} visible closed outlines"
        else:
            note = f"{region.name}: the only visible closed outline"
        holes = len(poly.interiors)
        holes = f"{holes} hole{'s' * (holes > 1)} ignored" if holes else ""
        details = [d for d in (region.filled_from, holes, region.merged) if d]
        for detail in details:
            note += f"; {detail}"
        if hidden:
            note += f"; {hidden} shape{'s' if hidden > 1 else ''} not drawn skipped"
        if backgrounds:
            note += f"; {backgrounds} page background{'s' if backgrounds > 1 else ''} skipped"
        return part, [note]

    return _guarded(path, work)
