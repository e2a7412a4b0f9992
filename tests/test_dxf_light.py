"""The light DXF path (``readers.dxf_tags``) against ezdxf, the reference: the same outlines,
sources, notes and errors on every DXF the tests and benchmarks have, the files it cannot
read left to the reference, and a DXF command that imports neither ezdxf nor shapely."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from formclosure.base.errors import PartFileError
from formclosure.readers import dxf, read_part
from formclosure.readers.dxf_tags import scan

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.dxf"))


def reference(monkeypatch, path, **kw):
    """The part as ezdxf reads it (the light path turned off)."""
    with monkeypatch.context() as m:
        m.setenv("FORMCLOSURE_DXF", "ezdxf")
        return read_part(path, **kw)


def light(monkeypatch, path, **kw):
    """The part as the light path reads it alone (the reference made to fail)."""

    def refused(*_):
        raise AssertionError(f"{path} went to the reference reader")

    with monkeypatch.context() as m:
        m.delenv("FORMCLOSURE_DXF", raising=False)
        m.setattr(dxf, "_guarded", refused)
        return read_part(path, **kw)


def same(a, b) -> None:
    (pa, na), (pb, nb) = a, b
    assert na == nb
    assert np.array_equal(pa.vertices, pb.vertices)
    assert pa.labels == pb.labels
    assert pa._sources == pb._sources


def drawings(folder: Path) -> dict[str, tuple[Path, dict]]:
    """DXF files written by ezdxf, each with the reader's options: what CAD programs write
    for outlines (closed polylines with bulges, lines and arcs in any order and direction,
    circles for holes, layers, annotations, the R12 format, CRLF line ends)."""
    import ezdxf

    out = {}
    rng = np.random.default_rng(3)

    doc = ezdxf.new("R2010", units=4)
    msp = doc.modelspace()
    msp.add_lwpolyline(
        [(0, 0, 0), (80, 0, 0.4), (80, 30, 0), (50, 30, -0.3), (20, 45, 0), (0, 30, 0)],
        format="xyb",
        close=True,
    )
    msp.add_circle((20, 15), 4)
    msp.add_circle((300, 15), 4)  # outside: another outline
    msp.add_text("PART 7", dxfattribs={"height": 3}).set_placement((5, 5))
    out["bulges"] = (doc, {})

    doc = ezdxf.new("R12")
    msp = doc.modelspace()
    msp.add_polyline2d([(0, 0), (40, 0), (40, 10), (25, 25), (0, 10)], close=True)
    msp.add_polyline3d([(100, 0, 1), (130, 0, 2), (120, 20, 3)], close=True)
    out["r12 polylines"] = (doc, {})

    # a square with a notch from lines and an arc, shuffled, some drawn backwards
    corners = [(0, 0), (30, 0), (30, 10), (20, 10), (10, 10), (0, 10)]
    doc = ezdxf.new(units=1)
    msp = doc.modelspace()
    items = []
    for k in range(len(corners)):
        a, b = corners[k], corners[(k + 1) % len(corners)]
        if k == 3:  # the notch: a half circle below the top between (20, 10) and (10, 10)
            items.append(("arc", (15, 10), 5, 180.0, 360.0))
        elif rng.random() < 0.5:
            items.append(("line", b, a))
        else:
            items.append(("line", a, b))
    for k in rng.permutation(len(items)).tolist():
        item = items[k]
        if item[0] == "line":
            msp.add_line(item[1], item[2], dxfattribs={"layer": "outline"})
        else:
            msp.add_arc(item[1], item[2], item[3], item[4], dxfattribs={"layer": "outline"})
    msp.add_line((-50, -50), (-40, -40), dxfattribs={"layer": "construction"})
    msp.add_circle((5, 5), 2, dxfattribs={"layer": "holes"})
    out["joined"] = (doc, {"layer": "outline"})
    out["joined, holes"] = (doc, {"chord_tolerance": 0.01, "layer": None})

    doc = ezdxf.new()
    msp = doc.modelspace()
    msp.add_lwpolyline([(0, 0), (50, 0), (50, 40), (0, 40)], close=True)
    msp.add_lwpolyline([(10, 10), (20, 10), (20, 20), (10, 20)], dxfattribs={"layer": "clamp"})
    out["keep-out layer"] = (doc, {"keep_out_layer": "clamp"})

    paths = {}
    for name, (doc, kw) in out.items():
        path = folder / (name.replace(" ", "_").replace(",", "") + ".dxf")
        doc.saveas(path)
        paths[name] = (path, kw)
    crlf = folder / "crlf.dxf"
    crlf.write_bytes(paths["bulges"][0].read_bytes().replace(b"\n", b"\r\n"))
    paths["CRLF"] = (crlf, {})
    return paths


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_the_examples_read_alike_without_ezdxf(monkeypatch, path):
    same(light(monkeypatch, path), reference(monkeypatch, path))


def test_what_cad_programs_write_reads_alike_without_ezdxf(monkeypatch, tmp_path):
    for name, (path, kw) in drawings(tmp_path).items():
        assert scan(path) is not None, name
        got = light(monkeypatch, path, **kw)
        same(got, reference(monkeypatch, path, **kw))
        if name == "bulges":  # a circle inside the outline, one outside it, the units
            assert got[1] == [
                "outer loop of 1 entity on layer 0, 1 hole ignored, 1 other closed outline "
                "ignored; units mm"
            ]


def test_the_light_path_leaves_what_it_does_not_read_to_ezdxf(monkeypatch, tmp_path):
    """Blocks, splines, a mirrored arc (extrusion -z), curves meeting three at a point, a
    binary DXF: the reference reads them; an open outline and a loose construction line:
    the light path, with the reference's message and outline."""
    import ezdxf

    def build(name, fill):
        doc = ezdxf.new()
        fill(doc, doc.modelspace())
        path = tmp_path / f"{name}.dxf"
        doc.saveas(path)
        return path

    def block(doc, msp):
        b = doc.blocks.new("P")
        b.add_lwpolyline([(0, 0), (9, 0), (9, 4), (0, 4)], close=True)
        msp.add_blockref("P", (5, 5))

    def spline(doc, msp):
        msp.add_line((0, 0), (10, 0))
        msp.add_spline([(10, 0), (12, 3), (10, 6)])
        msp.add_line((10, 6), (0, 6))
        msp.add_line((0, 6), (0, 0))

    def mirrored(doc, msp):
        msp.add_line((0, 0), (10, 0))
        msp.add_line((10, 0), (10, 6))
        msp.add_line((0, 6), (0, 0))
        msp.add_arc((-5, 6), 5, 0, 180, dxfattribs={"extrusion": (0, 0, -1)})

    def junction(doc, msp):  # three curves meet at two corners
        for a, b in [((0, 0), (10, 0)), ((10, 0), (10, 6)), ((10, 6), (0, 6)), ((0, 6), (0, 0))]:
            msp.add_line(a, b)
        msp.add_line((0, 0), (10, 6))

    def opened(doc, msp):
        for a, b in [((0, 0), (10, 0)), ((10, 0), (10, 6)), ((10, 6), (0, 6)), ((0, 6), (0, 1))]:
            msp.add_line(a, b)

    def loose(doc, msp):  # a construction line beside the outline
        for a, b in [((0, 0), (10, 0)), ((10, 0), (10, 6)), ((10, 6), (0, 6)), ((0, 6), (0, 0))]:
            msp.add_line(a, b)
        msp.add_line((5, 0), (5, 6))

    for name, fill, deferred in [
        ("block", block, True),
        ("spline", spline, True),
        ("mirrored", mirrored, True),
        ("junction", junction, True),
        ("open", opened, False),  # (the light path's message is the reference's)
        ("loose", loose, False),
    ]:
        path = build(name, fill)
        heard = []
        real = dxf._guarded

        def counted(*args, _real=real, _heard=heard):
            _heard.append(1)
            return _real(*args)

        with monkeypatch.context() as m:
            m.setattr(dxf, "_guarded", counted)
            try:
                got = read_part(path)
            except PartFileError as exc:
                got = str(exc)
        assert bool(heard) == deferred, name
        try:
            want = reference(monkeypatch, path)
        except PartFileError as exc:
            want = str(exc)
        if isinstance(want, str):
            assert got == want, name
        else:
            same(got, want)
    binary = tmp_path / "binary.dxf"
    binary.write_bytes(b"AutoCAD Binary DXF\r\n\x1a\x00" + bytes(range(256)))
    assert scan(binary) is None


def test_a_loop_is_numbered_from_its_first_curve_in_the_drawing(monkeypatch, tmp_path):
    """Joined curves start the outline at the first of them in the drawing, in its drawn
    direction, whichever way the loop was found (edgeminer's order depends on the process's
    earlier edges)."""
    import ezdxf

    doc = ezdxf.new()
    msp = doc.modelspace()
    msp.add_line((10, 6), (10, 0))  # drawn first, downwards
    msp.add_line((0, 0), (10, 0))
    msp.add_line((0, 6), (0, 0))
    msp.add_line((10, 6), (0, 6))
    path = tmp_path / "square.dxf"
    doc.saveas(path)
    for read in (light, reference):
        part, _ = read(monkeypatch, path)
        assert part._sources[0].entity == "LINE 1"
        assert np.array_equal(part.vertices[:2], [(10, 6), (10, 0)])


def test_a_dxf_command_imports_neither_ezdxf_nor_shapely():
    """Nor the solid model, nor NumPy's masked arrays (``np.unique`` imports them)."""
    heavy = ("ezdxf", "shapely", "formclosure.geometry.polyhedron", "numpy.ma")
    code = (
        "import sys, formclosure as fc; part, _ = fc.read_part(sys.argv[1]); "
        "r = fc.optimal_grasp(part); assert r.form_closure; "
        f"print(','.join(m for m in {heavy!r} if m in sys.modules))"
    )
    for path in EXAMPLES:
        done = subprocess.run(
            [sys.executable, "-c", code, str(path)], capture_output=True, text=True, check=True
        )
        assert done.stdout.strip() == "", (path.name, done.stdout)


def test_close_pairs_are_every_pair_within_the_radius():
    """The joints' grid search against every pair, also far from the origin and with many
    ends on one line (where a sweep along x would be quadratic)."""
    rng = np.random.default_rng(5)
    for trial in range(200):
        n = int(rng.integers(2, 50))
        p = rng.integers(0, 6, (n, 2)).astype(float) * 0.5 + rng.normal(0, 0.01, (n, 2))
        if trial % 3 == 0:
            p = p * 1e9 + rng.normal(0, 1e-3, (n, 2))
        radius = float(rng.choice([1e-3, 1e-2, 0.3, 0.5, 0.7]))
        i, j, d = dxf._close_pairs(p, radius)
        full = np.linalg.norm(p[:, None] - p[None], axis=2)
        np.fill_diagonal(full, np.inf)
        assert set(zip(i.tolist(), j.tolist(), strict=True)) == set(
            zip(*np.nonzero(full <= radius), strict=True)
        )
        assert np.allclose(d, full[i, j])
    line = np.column_stack([np.zeros(20_000), np.arange(20_000.0)])
    assert len(dxf._close_pairs(line, 1e-3)[0]) == 0
