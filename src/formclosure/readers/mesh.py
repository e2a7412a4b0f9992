"""Solid parts: triangle meshes (STL, OBJ, PLY, OFF, 3MF, GLB) through trimesh, and STEP
through the ``step`` extra (trimesh's cascadio: OpenCASCADE meshes the B-rep).

Each file becomes a :class:`Polyhedron` and notes: the units the file states, what the mesh
checks repaired (``geometry.mesh``).  Every failure is one :class:`PartFileError` line,
including a binary STL whose header claims more triangles than the file holds.
"""

from __future__ import annotations

import io
import re
import struct
import warnings
from pathlib import Path

import numpy as np

from formclosure.base.errors import FormClosureError, MissingExtra
from formclosure.geometry.mesh import MAX_TRIANGLES
from formclosure.geometry.polygon import GeometryWarning
from formclosure.geometry.polyhedron import Polyhedron
from formclosure.readers.common import fail

STEP_UNITS = (  # a STEP file's length unit: its name and metres per unit
    (re.compile(rb"SI_UNIT\s*\(\s*\.MILLI\.\s*,\s*\.METRE\.\s*\)"), "millimetres", 1e-3),
    (re.compile(rb"SI_UNIT\s*\(\s*\.CENTI\.\s*,\s*\.METRE\.\s*\)"), "centimetres", 1e-2),
    (re.compile(rb"CONVERSION_BASED_UNIT\s*\(\s*'INCH'"), "inches", 0.0254),
    (re.compile(rb"CONVERSION_BASED_UNIT\s*\(\s*'FOOT'"), "feet", 0.3048),
    (re.compile(rb"SI_UNIT\s*\(\s*\$\s*,\s*\.METRE\.\s*\)"), "metres", 1.0),
)


def step_unit(data: bytes) -> tuple[str, float]:
    """The length unit a STEP file declares (its first), and metres per unit; millimetres
    when it declares none (what CAD programs write)."""
    found = [(m.start(), name, scale) for rx, name, scale in STEP_UNITS if (m := rx.search(data))]
    if not found:
        return "millimetres (none declared)", 1e-3
    _, name, scale = min(found)
    return name, scale


STL_TRIANGLE = np.dtype(
    [("normal", "<f4", 3), ("corners", "<f4", (3, 3)), ("attribute", "<u2")]
)  # 50 bytes


def _binary_stl(path: Path, data: bytes):
    """A binary STL's corners ``(3 n, 3)`` and triangles, read with NumPy (the format is a
    count and fixed 50-byte records; trimesh's import alone costs more than a part's solve);
    None for an ASCII STL.  Its triangle count must fit the file."""
    if data[:5].lower() == b"solid" and b"facet" in data[:4096]:
        return None  # ASCII
    if len(data) < 84:
        raise fail(path, f"the STL file has {len(data)} bytes: too short for a binary STL")
    (count,) = struct.unpack("<I", data[80:84])
    room = (len(data) - 84) // 50
    if count > room:
        raise fail(
            path,
            f"the binary STL header claims {count:,} triangles; the file holds room for {room:,}",
        )
    if count > MAX_TRIANGLES:
        raise fail(path, f"the STL has {count:,} triangles; the limit is {MAX_TRIANGLES:,}")
    records = np.frombuffer(data, dtype=STL_TRIANGLE, count=count, offset=84)
    vertices = records["corners"].reshape(-1, 3).astype(np.float64)
    return vertices, np.arange(3 * count, dtype=np.int64).reshape(-1, 3)


def _load(path: Path, fmt: str, data: bytes, chord_tolerance: float):
    import trimesh

    if fmt == "step":
        try:
            import cascadio  # noqa: F401 (trimesh's STEP loader)
        except ImportError:
            raise MissingExtra(
                "reading STEP files needs the 'step' extra: pip install 'formclosure[step]'"
            ) from None
        unit, metres = step_unit(data)
        loaded = trimesh.load(
            io.BytesIO(data), file_type="step", tol_linear=chord_tolerance, tol_angular=0.5
        )
        # trimesh's STEP path (a glTF) is in metres: back to the file's own unit
        if getattr(loaded, "units", None) in ("meters", "m"):
            loaded.apply_scale(1.0 / metres)
            loaded.units = unit
    else:
        loaded = trimesh.load(io.BytesIO(data), file_type=fmt, process=False)
    units = getattr(loaded, "units", None)
    if isinstance(loaded, trimesh.Scene):
        if not loaded.geometry:
            raise fail(path, "the file holds no mesh")
        meshes = [g for g in loaded.dump() if isinstance(g, trimesh.Trimesh)]
        if not meshes:
            raise fail(path, "the file holds no triangle mesh")
        loaded = trimesh.util.concatenate(meshes)
    if not isinstance(loaded, trimesh.Trimesh):
        raise fail(path, f"the file holds a {type(loaded).__name__}, not a triangle mesh")
    return np.asarray(loaded.vertices, dtype=float), np.asarray(loaded.faces), units


def read_mesh(path: Path, fmt: str, chord_tolerance: float):
    """``(Polyhedron, notes)`` of a mesh or STEP file."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise fail(path, f"cannot read the file ({exc.strerror or exc})") from None
    binary = _binary_stl(path, data) if fmt == "stl" else None
    try:
        if binary is not None:
            (vertices, triangles), units = binary, None
        else:
            vertices, triangles, units = _load(path, fmt, data, chord_tolerance)
    except FormClosureError:
        raise
    except Exception as exc:  # trimesh's loaders raise many kinds on damaged files
        message = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise fail(path, f"cannot read the {fmt.upper()} mesh ({message[:200]})") from None
    notes = []
    if units:
        notes.append(f"units: {units} (from the file)")
    if len(triangles) > MAX_TRIANGLES:
        limit = f"{MAX_TRIANGLES:,}"
        raise fail(path, f"the mesh has {len(triangles):,} triangles; the limit is {limit}")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", GeometryWarning)
        try:
            part = Polyhedron(vertices, triangles)
        except FormClosureError as exc:
            raise fail(path, str(exc)) from None
    for w in caught:
        text = str(w.message)
        if text.startswith("merged") and "repeated vertices" in text:
            continue  # STL stores every triangle's corners apart, OBJ and PLY split them by
            # texture coordinates: merging them back is the format, not a repair
        notes.append(text)
    notes.append(
        f"{len(part.triangles):,} triangles, {len(part.labels):,} planar faces, volume "
        f"{part.volume:.6g}"
    )
    return part, notes
