"""Solid part files: every mesh format, files written by other programs, bad files (one line,
exit code 2), and ``formclosure solve`` on a mesh end to end (table, JSON, picture, report)."""

from __future__ import annotations

import io
import json
import struct
from pathlib import Path

import numpy as np
import pytest
import trimesh

import formclosure as fc
from conftest import run
from formclosure.base.errors import PartFileError
from solid_parts import box, l_bracket

DATA = Path(__file__).resolve().parent / "data" / "solids"


def _mesh():
    v, t = l_bracket()
    return trimesh.Trimesh(v, t, process=False)


@pytest.mark.parametrize("ext", ["stl", "stl-ascii", "obj", "ply", "off", "3mf", "glb"])
def test_every_mesh_format(tmp_path, ext):
    mesh = _mesh()
    kind = "stl_ascii" if ext == "stl-ascii" else ext
    path = tmp_path / f"bracket.{ext.split('-')[0]}"
    data = mesh.export(file_type=kind)
    path.write_bytes(data if isinstance(data, bytes) else data.encode())
    part, notes = fc.read_part(path)
    assert isinstance(part, fc.Polyhedron)
    assert len(part.labels) == 8
    assert part.volume == pytest.approx(12.0)
    assert np.allclose(part.center, (1.5, 1.0, 1.0))
    assert any("8 planar faces" in n for n in notes)
    if ext == "3mf":
        assert any(n.startswith("units: millimeter") for n in notes)


@pytest.mark.parametrize(
    "name, faces, note",
    [
        ("jenga.obj", 6, None),
        ("random_009.obj", 75, None),
        ("finger_tip_left.stl", 138, None),
        ("shape_sorter.obj", 55, None),
        ("cylinder.obj", 38, None),
    ],
)
def test_files_written_by_other_programs(name, faces, note):
    part, notes = fc.read_part(DATA / name)
    assert len(part.labels) == faces
    assert part.volume > 0
    r = fc.optimal_grasp(part, time_limit=1.0)
    assert r.form_closure
    assert abs(fc.solids.optimal.recomputed_quality(r) - r.quality) < 1e-9
    assert r.quality <= r.upper_bound_global


def test_binary_stl_that_claims_too_many_triangles(tmp_path):
    path = tmp_path / "lie.stl"
    path.write_bytes(b"\0" * 80 + struct.pack("<I", 100_000_000) + b"\0" * 940)
    claim = "claims 100,000,000 triangles; the file holds room for 18"
    with pytest.raises(PartFileError, match=claim):
        fc.read_part(path)
    done = run("solve", path)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "claims 100,000,000" in done.stderr


@pytest.mark.parametrize(
    "content, words",
    [
        ("open", "not closed"),
        ("garbage", "cannot read the OBJ mesh"),
        ("empty", "holds no"),
    ],
)
def test_bad_mesh_files_one_line(tmp_path, content, words):
    path = tmp_path / "bad.obj"
    if content == "open":
        v, t = box()
        buf = io.StringIO()
        for p in v:
            buf.write(f"v {p[0]} {p[1]} {p[2]}\n")
        for tri in t[:-2]:
            buf.write(f"f {tri[0] + 1} {tri[1] + 1} {tri[2] + 1}\n")
        path.write_text(buf.getvalue())
    elif content == "garbage":
        path.write_bytes(b"v 1 2\nf 1 2 x\n\x00\xff")
    else:
        path.write_text("# nothing here\n")
    done = run("solve", path)
    assert done.returncode == 2, done.stdout
    assert done.stderr.count("\n") == 1, done.stderr
    assert words in done.stderr and "Traceback" not in done.stderr


def test_solve_a_mesh_end_to_end(tmp_path):
    path = tmp_path / "bracket.stl"
    path.write_bytes(_mesh().export(file_type="stl"))
    picture, report = tmp_path / "b.png", tmp_path / "b.html"
    done = run(
        "solve", path, "--time-limit", "1", "--json", "--quiet", "--plot", picture, "--html", report
    )
    assert done.returncode == 0, done.stderr
    doc = json.loads(done.stdout)
    assert doc["kind"] == "solid" and doc["form_closure"]
    assert len(doc["contacts"]) == 7 and doc["contact_count"] == 7
    for c in doc["contacts"]:
        assert len(c["point"]) == 3 and len(c["normal"]) == 3
        assert c["label"] == f"F{c['face'] + 1}"
    assert doc["quality"] <= doc["upper_bound_global"]
    assert doc["gap"] == pytest.approx(doc["upper_bound_global"] - doc["quality"])
    assert len(doc["center"]) == 3
    assert picture.stat().st_size > 10_000
    text = report.read_text()
    assert text.count("<svg") == 4 and "F1" in text
    table = run("solve", path, "--time-limit", "1", "--quiet")
    assert table.returncode == 0 and "quality Q" in table.stdout and "certified gap" in table.stdout


def test_solid_options_that_do_not_apply(tmp_path):
    path = tmp_path / "bracket.stl"
    path.write_bytes(_mesh().export(file_type="stl"))
    for extra, words in (
        (["--friction", "0.5", "--contacts", "7"], "2, 3 or 4 fingers"),
        (["--friction", "0.5", "--cone-edges", "2"], "3 to 64 pyramid edges"),
        (["--keep-out", "0,0,1,1"], "XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX"),
        (["--fix", "0,0"], "X,Y,Z"),
        (["--tolerance", "0.1"], "planar parts"),
    ):
        done = run("solve", path, "--time-limit", "1", *extra)
        assert done.returncode == 2, extra
        assert words in done.stderr and done.stderr.count("\n") == 1, done.stderr


def test_faces_given_on_the_command_line(tmp_path):
    path = tmp_path / "box.obj"
    v, t = box()
    path.write_text(trimesh.Trimesh(v, t, process=False).export(file_type="obj"))
    done = run(
        "solve",
        path,
        "--edges",
        "F1,F2,F3,F4,F4,F5,F6",
        "--json",
        "--quiet",
        "--time-limit",
        "1",
        "--crosscheck",
    )
    assert done.returncode == 0, done.stderr
    doc = json.loads(done.stdout)
    assert sorted(doc["faces"]) == ["F1", "F2", "F3", "F4", "F4", "F5", "F6"]
    assert doc["crosscheck"]["agree"]


def test_jupyter_shows_a_solid():
    part = fc.Polyhedron(*box())
    assert part._repr_svg_().count("<svg") == 4
    r = fc.optimal_grasp(part, time_limit=0.5)
    html = r._repr_html_()
    assert "<table" in html and "F1" in html and html.count("<svg") == 4


def test_the_face_table_of_a_solid():
    done = run("table", DATA / "jenga.obj", "--margin", "0.05")
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0].startswith("centre of mass (0, 0, 0), volume 1")
    assert len(lines) == 2 + 6 and lines[2].startswith("F1")


CAD = Path(__file__).resolve().parent.parent / "benchmarks" / "data" / "cad"


def test_step_through_the_extra():
    pytest.importorskip("cascadio", reason="the 'step' extra (make install installs it)")
    part, notes = fc.read_part(CAD / "fixture_block.step")
    assert "units: millimetres (from the file)" in notes
    stl, _ = fc.read_part(CAD / "fixture_block.stl")
    # the same solid, meshed twice: volume and centre agree to the meshes' chords
    assert part.volume == pytest.approx(stl.volume, rel=2e-3)
    assert np.allclose(part.center, stl.center, atol=0.05)
    assert np.ptp(part.vertices, axis=0) == pytest.approx([80.0, 50.0, 30.0])


def test_cad_exports_solve_with_a_margin():
    part, _ = fc.read_part(CAD / "l_bracket.stl")
    r = fc.optimal_grasp(part, margin=1.0, time_limit=2.0)
    assert r.form_closure and r.quality <= r.upper_bound_global
    pieces = part.pieces(1.0)
    for c in r.contacts:  # every contact at least the margin inside its face
        outline = part.face_polygon(c.face)
        gap = outline.boundary.distance(shapely_point(c.position))
        assert gap >= 1.0 - 1e-9
    assert len(pieces.unusable) > 0  # the fillets' narrow strips


def shapely_point(st):
    import shapely

    return shapely.Point(st)


def test_a_batch_of_solids_and_outlines(tmp_path):
    pytest.importorskip("dask")
    folder = tmp_path / "parts"
    folder.mkdir()
    (folder / "jenga.obj").write_bytes((DATA / "jenga.obj").read_bytes())
    (folder / "bracket.stl").write_bytes((CAD / "l_bracket.stl").read_bytes())
    (folder / "square.json").write_text('{"vertices": [[0, 0], [2, 0], [2, 1], [0, 1.5]]}')
    out = tmp_path / "rows.csv"
    done = run(
        "batch",
        folder,
        "--out",
        out,
        "--time-limit",
        "1",
        "--workers",
        "1",
        "--html",
        tmp_path / "reports",
        "--quiet",
    )
    assert done.returncode == 0, done.stderr
    import csv

    rows = {Path(r["file"]).name: r for r in csv.DictReader(out.open())}
    assert rows["jenga.obj"]["stats_search"] == "best-first, solid"
    assert rows["jenga.obj"]["c7_edge"].startswith("F") and rows["jenga.obj"]["c7_z"]
    assert rows["square.json"]["c5_edge"] == "" and rows["square.json"]["c1_z"] == ""
    assert (tmp_path / "reports" / "index.html").exists()
    assert len(list((tmp_path / "reports").glob("*.html"))) == 4


def test_a_mesh_crossing_itself_on_the_command_line(tmp_path):
    v, t = box()
    v = v.copy()
    v[7] = (-2.0, 0.2, 0.1)
    path = tmp_path / "crossed.stl"
    path.write_bytes(trimesh.Trimesh(v, t, process=False).export(file_type="stl"))
    done = run("solve", path)
    assert done.returncode == 2
    assert "intersects itself" in done.stderr and done.stderr.count("\n") == 1


def test_fixed_contacts_and_zones_on_the_command_line():
    bracket = Path(__file__).resolve().parent.parent / "examples" / "bracket_3d.stl"
    done = run(
        "solve",
        bracket,
        "--margin",
        "1",
        "--time-limit",
        "1",
        "--fix",
        "0,20,10",
        "--keep-out",
        "30,-1,-1,61,16,21",
        "--json",
        "--quiet",
    )
    assert done.returncode == 0, done.stderr
    doc = json.loads(done.stdout)
    fixed = [c for c in doc["contacts"] if c["fixed"]]
    assert len(fixed) == 1 and np.allclose(fixed[0]["point"], (0, 20, 10))
    for c in doc["contacts"]:
        x, y, z = c["point"]
        assert not (30 < x < 61 and -1 < y < 16 and -1 < z < 21)
