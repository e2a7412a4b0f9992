"""Part files: JSON (outline or edge table), CSV, DXF, SVG, WKT and GeoJSON for planar parts;
STL, OBJ, PLY, OFF, 3MF, GLB and STEP (the ``step`` extra) for solids (``readers.mesh``).

Each reader returns a :class:`Polygon` (an :class:`EdgeTable`, or a :class:`Polyhedron` for
a solid) and a list of notes saying
what it took; every failure is one :class:`PartFileError` naming the file and the problem,
also on files crafted to exhaust a reader (deep nesting, huge counts, damaged structure).
Limits: files up to ``MAX_BYTES``, outlines up to ``MAX_VERTICES`` vertices, ``MAX_ENTITIES``
entities, segments or items.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from formclosure.base.errors import PartFileError
from formclosure.readers.common import MAX_BYTES, MAX_ENTITIES, fail

FORMATS = {
    ".json": "json",
    ".geojson": "geojson",
    ".csv": "csv",
    ".txt": "csv",
    ".dxf": "dxf",
    ".svg": "svg",
    ".wkt": "wkt",
    ".stl": "stl",
    ".obj": "obj",
    ".ply": "ply",
    ".off": "off",
    ".3mf": "3mf",
    ".glb": "glb",
    ".step": "step",
    ".stp": "step",
}
SOLID_FORMATS = ("stl", "obj", "ply", "off", "3mf", "glb", "step")
SOLID_SUFFIXES = tuple(k for k, v in FORMATS.items() if v in SOLID_FORMATS)  # (".stl", ...)

__all__ = ["FORMATS", "MAX_BYTES", "MAX_ENTITIES", "read_keep_out", "read_part"]


def _text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise fail(path, f"cannot read the file as UTF-8 text ({exc})") from None


def read_part(
    path: str | os.PathLike,
    chord_tolerance: float = 1e-3,
    *,
    layer: str | None = None,
    path_id: str | None = None,
    join_tolerance: float | None = None,
    keep_out_layer: str | None = None,
    keep_out_ids=(),
):
    """Read a part file; returns ``(part, notes)``: a :class:`Polygon` (or an
    :class:`EdgeTable`) for a planar part, a :class:`Polyhedron` for a mesh or STEP file.

    Args:
        path: the file; its extension selects the format.
        chord_tolerance: largest distance between a curve (DXF arcs, bulges, splines and
            ellipses, SVG curves; STEP surfaces) and the chords that replace it.
        layer: DXF: only entities on this layer.
        path_id: SVG: the element with this id instead of the largest visible outline.
        join_tolerance: DXF: largest gap between curve ends that still joins them (default
            1e-6 of the drawing's extent); SVG: points this close are merged (default 1.5
            units of the coordinates' last written digit, at most 2e-3 of the extent).
        keep_out_layer: DXF: the closed shapes on this layer are keep-out zones
            (``read_keep_out``), never the part.
        keep_out_ids: SVG: these elements are keep-out zones, never the part.

    Returns:
        ``(part, notes)``: the part and the reader's notes (what it took: units, layers,
        entities, repairs), one sentence each.

    Raises:
        PartFileError: the file is missing, unreadable, of an unknown type, crafted to
            exhaust a reader, or has no usable outline or solid; one line naming the file.
        LimitExceeded: more than ``MAX_BYTES`` bytes, ``MAX_VERTICES`` vertices or
            ``MAX_ENTITIES`` entities.
        MissingExtra: a STEP file without the ``step`` extra.

    Examples:
        >>> import formclosure as fc
        >>> part, notes = fc.read_part('examples/bracket.dxf')
        >>> type(part).__name__, len(part.edges)
        ('Polygon', 208)
        >>> notes
        ['outer loop of 1 entity on layer 0; units mm']
    """
    path, fmt = _checked(path, chord_tolerance, join_tolerance, layer, path_id)
    if keep_out_layer is not None and fmt != "dxf":
        raise fail(path, "--keep-out-layer applies to DXF files only")
    if keep_out_ids and fmt != "svg":
        raise fail(path, "--keep-out-id applies to SVG files only")
    if fmt in SOLID_FORMATS:
        if layer is not None or path_id is not None or keep_out_layer or keep_out_ids:
            raise fail(path, "--layer, --path and keep-out layers or ids apply to DXF and SVG")
        from formclosure.readers.mesh import read_mesh

        return read_mesh(path, fmt, chord_tolerance)
    if fmt == "dxf":
        from formclosure.readers.dxf import read_dxf

        return read_dxf(path, chord_tolerance, layer, join_tolerance, keep_out_layer)
    text = _text(path)
    if fmt in ("json", "geojson"):
        from formclosure.readers.tabular import read_json

        return read_json(path, text, chord_tolerance)
    if fmt == "csv":
        from formclosure.readers.tabular import read_csv

        return read_csv(path, text, chord_tolerance)
    if fmt == "svg":
        from formclosure.readers.svg import read_svg

        return read_svg(path, text, chord_tolerance, path_id, join_tolerance, tuple(keep_out_ids))
    from formclosure.readers.shapes import read_wkt

    return read_wkt(path, text, chord_tolerance)


def read_keep_out(
    path: str | os.PathLike,
    layer: str | None = None,
    ids=(),
    chord_tolerance: float = 1e-3,
    join_tolerance: float | None = None,
):
    """Keep-out zones drawn in a part file: the closed shapes on a DXF ``layer``, or the SVG
    elements ``ids`` (their filled regions); returns ``(shapely geometry, note)``."""
    path, fmt = _checked(path, chord_tolerance, join_tolerance, None, None)
    if fmt == "dxf" and layer is not None:
        from formclosure.readers.dxf import read_dxf_zones

        return read_dxf_zones(path, layer, chord_tolerance, join_tolerance)
    if fmt == "svg" and ids:
        from formclosure.readers.svg import read_svg_zones

        return read_svg_zones(path, _text(path), tuple(ids), chord_tolerance, join_tolerance)
    raise fail(path, "keep-out zones come from a DXF layer or from SVG element ids")


def _checked(path, chord_tolerance, join_tolerance, layer, path_id) -> tuple[Path, str]:
    """The path and its format, after the checks every reader shares."""
    path = Path(path)
    fmt = FORMATS.get(path.suffix.lower())
    if fmt is None:
        known = ", ".join(sorted(FORMATS))
        raise fail(path, f"unknown format {path.suffix!r}; use one of {known}")
    if not (chord_tolerance > 0 and math.isfinite(chord_tolerance)):
        raise PartFileError(f"the chord tolerance must be a positive number, got {chord_tolerance}")
    if join_tolerance is not None and not (join_tolerance > 0 and math.isfinite(join_tolerance)):
        raise PartFileError(
            f"the joining tolerance must be a positive number, got {join_tolerance}"
        )
    if layer is not None and fmt != "dxf":
        raise fail(path, "--layer applies to DXF files only")
    if path_id is not None and fmt != "svg":
        raise fail(path, "--path applies to SVG files only")
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise fail(path, f"cannot read the file ({exc.strerror or exc})") from None
    if not path.is_file():
        raise fail(path, "is not a file")
    if size > MAX_BYTES:
        raise fail(path, f"the file has {size} bytes; the limit is {MAX_BYTES}")
    return path, fmt
