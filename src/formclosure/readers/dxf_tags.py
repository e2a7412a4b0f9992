"""The light DXF path: the group codes a part outline uses, read without ezdxf.

``import ezdxf`` and ``ezdxf.readfile`` are most of a DXF command's time (0.4 s of 1 s), and a
part outline needs little of what they build: the HEADER's ``$INSUNITS`` and, in the ENTITIES
section, LINE, ARC, CIRCLE, LWPOLYLINE and 2-D or 3-D POLYLINE entities (with their VERTEX
records).  ``scan`` reads exactly that from an ASCII file and returns the curves in drawing
order.  Anything else — binary DXF, bytes beyond ASCII, blocks (INSERT), splines, ellipses,
an object coordinate system other than the world's, paper space, meshes, curve-fit
polylines, an entity kind it does not know, a value that does not parse, a structure out of
order — returns None, and the reader reads the file with ezdxf, the reference (``dxf``).
The tests read every DXF of the tests and benchmarks both ways: the same outlines, sources,
notes and errors.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

# entity kinds the outline ignores, as the reference does (any other kind: the reference)
SKIPPED = frozenset(
    ("TEXT", "MTEXT", "POINT", "DIMENSION", "HATCH", "SOLID", "LEADER", "MLEADER", "ATTDEF")
)
WANTED = {  # the group codes read of each kind (each at most once)
    "LINE": {10, 20, 11, 21},
    "ARC": {10, 20, 40, 50, 51},
    "CIRCLE": {10, 20, 40},
    "LWPOLYLINE": {70, 90},  # (its vertices: ``_lw_vertices``)
    "POLYLINE": {70},
}
KINDS = frozenset(WANTED)
WORLD_Z = (0.0, 0.0, 1.0)  # the extrusion of an entity drawn in the world's x, y plane
# POLYLINE flags the light path leaves to the reference: curve-fit (2), spline-fit (4), 3-D
# mesh (16), mesh closed in n (32), polyface (64); a 3-D polyline (8) is read as the reference
NOT_PLANAR = 2 | 4 | 16 | 32 | 64
VERTEX_SPLINE_FRAME = 16  # a VERTEX flag: a spline's control point, not on the curve


class Heavy(Exception):
    """The file needs the reference reader (ezdxf)."""


class Curve(NamedTuple):
    """One curve of the drawing: ``kind`` (LINE, ARC, CIRCLE, LWPOLYLINE, POLYLINE), its
    ``layer`` and its numbers: LINE ``(x1, y1, x2, y2)``; ARC ``(cx, cy, r, start, end)``
    (degrees); CIRCLE ``(cx, cy, r)``; polylines ``vertices`` ``(x, y, bulge)`` and
    ``closed``.  (Named tuples, not dataclasses: a class made at import costs a command
    ~1.5 ms as a dataclass.)"""

    kind: str
    layer: str
    numbers: tuple = ()
    vertices: list = []  # noqa: RUF012 - (never mutated: each polyline passes its own list)
    closed: bool = False


class Drawing(NamedTuple):
    """What the light path read: the curves in drawing order and ``$INSUNITS`` (0: none)."""

    curves: list
    units: int


def scan(path: Path) -> Drawing | None:
    """The drawing's curves and units, or None where the reference reader must read it."""
    try:
        raw = path.read_bytes()
    except OSError:
        return None
    if not raw.isascii() or b"\0" in raw:
        return None
    lines = raw.decode("ascii").splitlines()
    while lines and not lines[-1].strip():
        lines.pop()
    if len(lines) % 2:
        return None
    try:
        codes = [int(c) for c in lines[0::2]]
        return _drawing(codes, lines[1::2])
    except (Heavy, ValueError, IndexError):
        return None


def _drawing(codes: list[int], values: list[str]) -> Drawing:
    """The sections in order (SECTION, its name, ..., ENDSEC; EOF last)."""
    n = len(codes)
    if n < 2 or (codes[-1], values[-1].strip()) != (0, "EOF"):
        raise Heavy
    units, curves, seen = 0, None, set()
    i = 0
    while i < n - 1:
        if (codes[i], values[i].strip()) != (0, "SECTION") or codes[i + 1] != 2:
            raise Heavy
        name = values[i + 1].strip()
        if name in seen:
            raise Heavy
        seen.add(name)
        end = i + 2
        while end < n and (codes[end], values[end].strip()) != (0, "ENDSEC"):
            end += 1
        if end >= n:
            raise Heavy
        if name == "HEADER":
            units = _units(codes, values, i + 2, end)
        elif name == "ENTITIES":
            curves = _curves(codes, values, i + 2, end)
        i = end + 1
    if curves is None:
        raise Heavy
    return Drawing(curves, units)


def _units(codes, values, start: int, end: int) -> int:
    for k in range(start, end - 1):
        if codes[k] == 9 and values[k].strip() == "$INSUNITS":
            if codes[k + 1] != 70:
                raise Heavy
            return int(values[k + 1])
    return 0


def _curves(codes, values, start: int, end: int) -> list[Curve]:
    """The curves of the ENTITIES section (see the module)."""
    entities = []  # (kind, {code: value}, [(code, value), ...])
    k = start
    while k < end:
        if codes[k] != 0:
            raise Heavy
        kind = values[k].strip()
        j = k + 1
        while j < end and codes[j] != 0:
            j += 1
        entities.append((kind, list(zip(codes[k + 1 : j], values[k + 1 : j], strict=True))))
        k = j
    curves: list[Curve] = []
    e = 0
    while e < len(entities):
        kind, pairs = entities[e]
        e += 1
        if kind in SKIPPED:
            _fields(pairs, {})
            continue
        if kind not in KINDS:
            raise Heavy
        f = _fields(pairs, WANTED[kind])
        layer = f.get(8, "0")
        if kind == "LINE":
            curves.append(Curve(kind, layer, _numbers(f, (10, 20, 11, 21))))
        elif kind == "ARC":
            curves.append(Curve(kind, layer, _numbers(f, (10, 20, 40, 50, 51))))
        elif kind == "CIRCLE":
            curves.append(Curve(kind, layer, _numbers(f, (10, 20, 40))))
        elif kind == "LWPOLYLINE":
            flags = int(f.get(70, "0"))
            vertices = _lw_vertices(pairs)
            if int(f.get(90, "-1")) != len(vertices):
                raise Heavy
            curves.append(Curve(kind, layer, (), vertices, bool(flags & 1)))
        else:  # POLYLINE, then its VERTEX records to SEQEND
            flags = int(f.get(70, "0"))
            if flags & NOT_PLANAR:
                raise Heavy
            vertices = []
            while e < len(entities) and entities[e][0] == "VERTEX":
                v = _fields(entities[e][1], {10, 20, 42, 70})
                if int(v.get(70, "0")) & VERTEX_SPLINE_FRAME:
                    raise Heavy
                x, y = _numbers(v, (10, 20))
                vertices.append((x, y, 0.0 if flags & 8 else float(v.get(42, "0"))))
                e += 1
            if e >= len(entities) or entities[e][0] != "SEQEND":
                raise Heavy
            _fields(entities[e][1], {})
            e += 1
            curves.append(Curve(kind, layer, (), vertices, bool(flags & 1)))
    return curves


def _fields(pairs, wanted: set[int]) -> dict[int, str]:
    """The entity's values by group code: its layer (8) and the ``wanted`` ones, each at most
    once; paper space (67) and an extrusion other than the world's z axis: the reference."""
    out: dict[int, str] = {}
    extrusion = list(WORLD_Z)
    for code, value in pairs:
        if code in (210, 220, 230):
            extrusion[(code - 210) // 10] = float(value)
        elif code == 67 and int(value) != 0:
            raise Heavy
        elif code == 8 or code in wanted:
            if code in out:
                raise Heavy
            if code == 8 and (not value or value != value.strip()):
                raise Heavy  # (a layer name the reference may read otherwise)
            out[code] = value
    if tuple(extrusion) != WORLD_Z:
        raise Heavy
    return out


def _numbers(f: dict[int, str], wanted) -> tuple[float, ...]:
    if any(c not in f for c in wanted):
        raise Heavy  # (the reference's defaults)
    return tuple(float(f[c]) for c in wanted)


def _lw_vertices(pairs) -> list[tuple[float, float, float]]:
    """An LWPOLYLINE's ``(x, y, bulge)``: each 10 starts a vertex; its 20 and 42 follow."""
    out: list[list[float]] = []
    for code, value in pairs:
        if code == 10:
            out.append([float(value), None, 0.0])
        elif code == 20:
            if not out or out[-1][1] is not None:
                raise Heavy
            out[-1][1] = float(value)
        elif code == 42:
            if not out:
                raise Heavy
            out[-1][2] = float(value)
    if any(v[1] is None for v in out):
        raise Heavy
    return [tuple(v) for v in out]
