"""SVG part files, as drawing programs write them.

Parsed safely (defusedxml's rules: a standard DOCTYPE is fine; entity declarations, external
entities and XInclude are refused; nothing is ever fetched).  svgelements applies the
transforms and styles; what is not drawn is skipped (``display:none``, ``visibility:hidden``,
opacity 0, neither fill nor stroke).  Every closed subpath of every visible shape is an
outline; the largest is the part unless ``path_id`` names an element.  A page background is
not a part: a rectangle covering the page, or a white rectangle without a stroke (as
matplotlib draws the figure and the axes), is skipped and noted.  Curves are flattened to the
chord tolerance; each edge remembers its element and segment.
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np

from formclosure.polygon import MAX_VERTICES, EdgeSource
from formclosure.readers.common import MAX_ENTITIES, Outline, fail, polygon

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
    fill = el.fill is not None and getattr(el.fill, "value", None) is not None
    stroke = el.stroke is not None and getattr(el.stroke, "value", None) is not None
    if fill and getattr(el.fill, "opacity", 1.0) == 0.0:
        fill = False
    if stroke and getattr(el.stroke, "opacity", 1.0) == 0.0:
        stroke = False
    return fill or stroke


def _white(paint) -> bool:
    value = getattr(paint, "value", None)
    return value is not None and (int(value) & 0xFFFFFF00) == 0xFFFFFF00


def _rectangle(outline: Outline) -> bool:
    """An axis-aligned rectangle (its area fills its bounding box)."""
    v = np.asarray(outline.vertices)
    box = float(np.prod(np.ptp(v, axis=0)))
    return box > 0.0 and outline.area() >= 0.999 * box


def _background(el, outline: Outline, page: float) -> bool:
    """A page background: a rectangle covering the page, or a white one without a stroke."""
    if not _rectangle(outline):
        return False
    unstroked = el.stroke is None or getattr(el.stroke, "value", None) is None
    return (page > 0.0 and outline.area() >= 0.98 * page) or (_white(el.fill) and unstroked)


def _subpaths(el, name: str, chord_tolerance: float) -> list[Outline]:
    """The closed subpaths of a shape as outlines (y up), curves flattened."""
    import svgelements as se

    out = []
    for sub in se.Path(el).as_subpaths():
        segs = [s for s in sub if not isinstance(s, se.Move)]
        closed = bool(segs) and isinstance(segs[-1], se.Close)
        if not closed:
            continue
        kinds = [type(s).__name__.lower() for s in segs]
        counted: dict[str, int] = {}
        totals = {k: kinds.count(k) for k in set(kinds)}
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
                outline.sources[-1] = EdgeSource(f"{name}, {what}")
                outline.add((seg.end.x, -seg.end.y), None)
                continue
            n = max(2, int(math.ceil(math.sqrt(seg.length() / (8.0 * chord_tolerance)) + 1)))
            n = min(n, MAX_VERTICES)
            for j, t in enumerate(np.linspace(0.0, 1.0, n + 1)[1:]):
                outline.sources[-1] = EdgeSource(name, what, j / n, (j + 1) / n)
                q = seg.point(t)
                outline.add((q.x, -q.y), None)
            if len(outline.vertices) > MAX_VERTICES:
                raise ValueError(f"{name} has over {MAX_VERTICES} vertices")
        if len(outline.vertices) > 1 and np.allclose(outline.vertices[-1], outline.vertices[0]):
            outline.vertices.pop()
            outline.sources.pop()
        if len(outline.vertices) >= 3:
            out.append(outline)
    return out


def read_svg(path: Path, text: str, chord_tolerance: float, path_id=None):
    import svgelements as se

    check_xml(path, text)
    try:
        svg = se.SVG.parse(io.StringIO(text))
        page = float(svg.width or 0.0) * float(svg.height or 0.0)
        outlines, hidden, shapes, backgrounds = [], 0, 0, 0
        for el in svg.elements():
            if not isinstance(el, se.Shape):
                continue
            shapes += 1
            ident = el.id
            if path_id is not None and ident != path_id:
                continue
            name = f"{type(el).__name__.lower()} {ident!r}" if ident else f"shape {shapes}"
            if not _visible(el):
                hidden += 1
                continue
            for outline in _subpaths(el, name, chord_tolerance):
                if path_id is None and _background(el, outline, page):
                    backgrounds += 1
                else:
                    outlines.append(outline)
    except RecursionError:
        raise fail(path, "the SVG nests too deeply") from None
    except Exception as exc:  # svgelements raises many kinds on odd documents
        raise fail(path, f"not a readable SVG file ({_reason(exc)})") from None
    if not outlines:
        if path_id is not None:
            raise fail(path, f"no visible closed outline with id {path_id!r}")
        skipped = f"; {hidden} not drawn" if hidden else ""
        skipped += (
            f"; {backgrounds} page background{'s' * (backgrounds > 1)}" if backgrounds else ""
        )
        raise fail(path, f"no visible closed outline{skipped}")
    outlines.sort(key=lambda o: -o.area())
    best = outlines[0]
    part = polygon(path, best.vertices, sources=best.sources)
    if len(outlines) > 1:
        note = f"{best.name}: the largest of {len(outlines)} visible closed outlines"
    else:
        note = f"{best.name}: the only visible closed outline"
    if hidden:
        note += f"; {hidden} shape{'s' if hidden > 1 else ''} not drawn skipped"
    if backgrounds:
        note += f"; {backgrounds} page background{'s' if backgrounds > 1 else ''} skipped"
    return part, [note]
