"""Part files as other programs write them (matplotlib, ezdxf, shapely), refused files, files
crafted to exhaust a reader, and what contacts say about where they are."""

from __future__ import annotations

import http.server
import json
import math
import re
import subprocess
import sys
import threading
import warnings
from pathlib import Path

import numpy as np
import pytest

import formclosure as fc
from conftest import run as cli
from formclosure.base.errors import PartFileError
from formclosure.readers import read_part

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


# --- SVG written by matplotlib ---------------------------------------------------------------


def matplotlib_images() -> list[Path]:
    import matplotlib

    folder = Path(matplotlib.get_data_path()) / "images"
    return sorted(folder.glob("*.svg"))


def test_matplotlib_ships_nineteen_svg_images():
    assert len(matplotlib_images()) == 19


@pytest.mark.filterwarnings("ignore::formclosure.GeometryWarning")
@pytest.mark.parametrize("image", matplotlib_images(), ids=lambda p: p.name)
def test_every_matplotlib_svg_solves_or_says_why(image):
    """The DOCTYPE is accepted; never the page frame; a failure is one line of reason."""
    import svgelements

    try:
        part, notes = read_part(image)
    except PartFileError as exc:
        assert "\n" not in str(exc) and image.name in str(exc)
        return
    page = svgelements.SVG.parse(str(image))
    assert part.area < 0.9 * page.width * page.height, "the page frame was taken for the part"
    assert "visible closed outline" in notes[0]
    # a flattened circle (the logo) has no quick proof: the time limit gives a certified gap
    r = fc.optimal_grasp(part, time_limit=5.0)
    assert r.form_closure and r.status in ("optimal", "time limit")
    assert r.upper_bound_global >= r.quality and (r.status == "time limit" or r.gap <= 1e-9)
    angles = [c.angle for c in r.contacts]
    assert fc.quality(angles, r.torques) == pytest.approx(r.quality, abs=1e-12)


def test_a_matplotlib_svg_through_the_command():
    image = next(p for p in matplotlib_images() if p.name == "home.svg")
    done = cli("solve", image, "--json")
    assert done.returncode == 0 and "Traceback" not in done.stderr
    doc = json.loads(done.stdout)
    assert doc["status"] == "optimal"
    assert all(c["source"].startswith("shape 2, ") for c in doc["contacts"])


def test_savefig_svg_of_a_known_polygon_gives_its_grasp(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon as Patch

    vertices = [(0, 0), (5, 0), (6, 2), (3, 4), (-1, 3)]
    fig, ax = plt.subplots()
    ax.add_patch(Patch(vertices, closed=True, facecolor="0.6"))
    ax.set_xlim(-2, 7)
    ax.set_ylim(-1, 5)
    ax.set_aspect("equal")  # the axes stay on: their white rectangle is not the part either
    path = tmp_path / "patch.svg"
    fig.savefig(path)
    plt.close(fig)
    assert b"<!DOCTYPE svg" in path.read_bytes()
    part, notes = read_part(path)
    assert "page background" in notes[0]
    want = fc.optimal_grasp(fc.Polygon(vertices))
    got = fc.optimal_grasp(part)
    assert got.quality == pytest.approx(want.quality, abs=1e-6)


def test_the_example_svg_is_the_plate():
    part, notes = read_part(EXAMPLES / "plate.svg")
    plate = fc.Polygon([(0, 0), (60, 0), (60, 25), (42, 25), (42, 40), (0, 40)])
    assert len(part.edges) == 6
    assert fc.optimal_grasp(part).quality == pytest.approx(
        fc.optimal_grasp(plate).quality, abs=1e-6
    )
    assert "1 page background skipped" in notes[0]


def write_svg(tmp_path, body: str, name="x.svg", head="") -> Path:
    path = tmp_path / name
    path.write_text(f'{head}<svg xmlns="http://www.w3.org/2000/svg" {body}</svg>')
    return path


def test_svg_skips_what_is_not_drawn_and_applies_transforms(tmp_path):
    big = "M 0 0 L 100 0 L 100 100 L 0 100 Z"
    small = "M 10 10 L 30 10 L 20 25 Z"
    for hidden in (
        'style="display:none"',
        'visibility="hidden"',
        'opacity="0"',
        'fill="none" stroke="none"',
    ):
        path = write_svg(tmp_path, f'><path d="{big}" {hidden}/><path id="t" d="{small}"/>')
        part, notes = read_part(path)
        assert part.area == pytest.approx(150.0)
    # a transform on a group scales the chosen outline
    path = write_svg(tmp_path, f'><g transform="scale(2)"><path id="t" d="{small}"/></g>')
    part, _ = read_part(path)
    assert part.area == pytest.approx(600.0)
    # --path chooses by id, even a smaller outline
    path = write_svg(tmp_path, f'><path d="{big}"/><path id="tri" d="{small}"/>')
    part, notes = read_part(path, path_id="tri")
    assert part.area == pytest.approx(150.0) and "'tri'" in notes[0]
    with pytest.raises(PartFileError, match="no visible closed outline with id 'nope'"):
        read_part(path, path_id="nope")


class Counter(http.server.BaseHTTPRequestHandler):
    hits = 0

    def do_GET(self):  # noqa: N802 (the http.server protocol)
        type(self).hits += 1
        self.send_response(200)
        self.end_headers()
        self.wfile.write(b'<!ENTITY x "fetched">')

    def log_message(self, *args):
        pass


@pytest.fixture
def server():
    httpd = http.server.HTTPServer(("127.0.0.1", 0), Counter)
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    Counter.hits = 0
    yield f"http://127.0.0.1:{httpd.server_port}"
    httpd.shutdown()


def test_svg_refusals_fetch_nothing(tmp_path, server):
    tri = '<path d="M 0 0 L 1 0 L 1 1 Z"/>'
    cases = {
        "entity.svg": ('<!DOCTYPE svg [<!ENTITY e "x">]>', f">{tri}&e;", "entity"),
        "external.svg": (
            f'<!DOCTYPE svg [<!ENTITY e SYSTEM "{server}/e">]>',
            f">{tri}&e;",
            "refused",
        ),
        "dtd.svg": (f'<!DOCTYPE svg SYSTEM "{server}/dtd">', f">{tri}", None),
        "xinclude.svg": (
            "",
            f'xmlns:xi="http://www.w3.org/2001/XInclude">{tri}<xi:include href="{server}/x"/>',
            "XInclude",
        ),
    }
    for name, (head, body, words) in cases.items():
        path = write_svg(tmp_path, body, name, head)
        if words is None:  # a DOCTYPE with an external identifier is read, never fetched
            part, _ = read_part(path)
            assert part.area == pytest.approx(0.5)
            continue
        done = cli("solve", path)
        assert done.returncode == 2 and words in done.stderr, (name, done.stderr)
        assert len(done.stderr.strip().splitlines()) == 1
    assert Counter.hits == 0


# --- DXF written by ezdxf: lines and arcs, blocks, layers, splines ---------------------------


def test_lines_and_arcs_equal_one_polyline_with_bulges():
    lines, notes = read_part(EXAMPLES / "bracket_lines.dxf")
    poly, _ = read_part(EXAMPLES / "bracket.dxf")
    assert "outer loop of 12 entities on layer 0" in notes[0]
    assert "1 hole ignored" in notes[0] and "units mm" in notes[0]
    assert lines.area == pytest.approx(poly.area, rel=1e-12)
    q_lines, q_poly = fc.optimal_grasp(lines).quality, fc.optimal_grasp(poly).quality
    assert q_lines == pytest.approx(q_poly, abs=1e-6)


def test_a_d_cut_shaft_arc_and_line_is_flattened_and_proven():
    """One ARC (the long way round, start angle above the end angle) and one LINE; the optimum
    holds two contacts on the flat, and the search proves it."""
    part, notes = read_part(EXAMPLES / "d_shaft.dxf")
    assert "outer loop of 2 entities on layer 0" in notes[0]
    half = math.sqrt(20.0**2 - 16.0**2)
    segment = math.acos(16.0 / 20.0)  # half the angle the flat cuts off
    area = 20.0**2 * (math.pi - segment) + half * 16.0
    # chords of sagitta <= the 0.001 mm chord tolerance cut off about 2/3 x arc x 0.001
    assert 0.0 < area - part.area <= 2.0 / 3.0 * 40.0 * (math.pi - segment) * 0.001
    r = fc.optimal_grasp(part)
    assert r.status == "optimal" and r.gap <= 1e-9
    flat = [c for c in r.contacts if c.source == "LINE 1"]
    assert len(flat) == 2 and all(c.point[1] == pytest.approx(16.0) for c in flat)
    # the others on the arc, named by the entity and the fraction along it
    assert all(re.fullmatch(r"ARC 1, \d+ %", c.source) for c in r.contacts if c not in flat)


@pytest.mark.filterwarnings("ignore::formclosure.GeometryWarning")
def test_the_margin_applies_at_corners_not_at_the_chord_breaks_of_a_curve():
    """0.5 mm on a shaft whose arc is flattened into 0.4 mm chords: the arc stays usable
    (only the chords at the flat's two corners lose it), the contacts keep 0.5 mm from the
    corners; the bracket drawn as one LWPOLYLINE with bulges and as LINEs and ARCs has the
    same corners and the same grasp."""
    part, _ = read_part(EXAMPLES / "d_shaft.dxf")
    assert part.corners.sum() == 2  # the ends of the flat
    corners = part.vertices[part.corners]
    with pytest.warns(fc.GeometryWarning, match="margin .* at each end that is a corner"):
        table = part.edge_table(0.5)
    assert len(table) >= len(part.vertices) - 4  # every chord but those at the corners
    r = fc.optimal_grasp(part, 0.5)
    assert r.status == "optimal"
    for c in r.contacts:
        assert np.linalg.norm(corners - np.array(c.point), axis=1).min() >= 0.5 - 1e-9
    assert sum(c.source == "LINE 1" for c in r.contacts) == 2
    # vertices alone: every vertex is a corner, and the margin applies at each
    plain = fc.Polygon(part.vertices)
    assert plain.corners.all()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fc.GeometryWarning)
        with pytest.raises(fc.InvalidPolygon, match="usable with margin 0.5"):
            plain.edge_table(0.5)
    lines, _ = read_part(EXAMPLES / "bracket_lines.dxf")
    poly, _ = read_part(EXAMPLES / "bracket.dxf")
    assert lines.corners.sum() == poly.corners.sum() == 12  # 8 fillet ends, 4 notch corners
    q_lines, q_poly = fc.optimal_grasp(lines, 1.0).quality, fc.optimal_grasp(poly, 1.0).quality
    assert q_lines == pytest.approx(q_poly, abs=1e-6)


def square_dxf(path: Path, gap: float = 0.0, layer: str = "0", block: bool = False):
    import ezdxf

    doc = ezdxf.new()
    target = doc.blocks.new("PART") if block else doc.modelspace()
    pts = [(0, 0), (10, 0), (10, 6), (0, 6)]
    for k in range(4):
        a, b = pts[k], pts[(k + 1) % 4]
        if k == 3:
            b = (b[0], b[1] + gap)
        target.add_line(a, b, dxfattribs={"layer": layer})
    doc.modelspace().add_circle((50, 50), 1.0, dxfattribs={"layer": "holes"})
    if block:
        doc.modelspace().add_blockref("PART", (5, 5), dxfattribs={"layer": "parts"})
    doc.saveas(path)
    return path


def test_dxf_blocks_layers_gaps(tmp_path):
    part, notes = read_part(square_dxf(tmp_path / "sq.dxf"))
    assert part.area == pytest.approx(60.0) and "1 other closed outline ignored" in notes[0]
    part, notes = read_part(square_dxf(tmp_path / "b.dxf", block=True))
    assert part.area == pytest.approx(60.0) and "(block 'PART')" in part.pieces[0][0][1].entity
    assert np.allclose(part.vertices.min(axis=0), (5, 5))  # the insert point
    part, notes = read_part(square_dxf(tmp_path / "l.dxf", layer="outline"), layer="outline")
    assert "layer outline" in notes[0] and "ignored" not in notes[0]
    with pytest.raises(PartFileError, match="on layer 'nope'"):
        read_part(tmp_path / "l.dxf", layer="nope")
    path = square_dxf(tmp_path / "gap.dxf", gap=0.3)
    with pytest.raises(PartFileError, match=r"open: the gap between \(0, 0\) and \(0, 0\.3\)"):
        read_part(path, layer="0")
    part, _ = read_part(path, join_tolerance=0.5)  # a looser joining tolerance closes it
    assert part.area == pytest.approx(60.0, abs=1.0)


def test_dxf_splines_and_ellipse_pieces_join(tmp_path):
    import ezdxf

    doc = ezdxf.new()
    msp = doc.modelspace()
    msp.add_line((0, 0), (10, 0))
    msp.add_spline([(10, 0), (12, 3), (10, 6)])
    msp.add_line((10, 6), (0, 6))
    msp.add_ellipse((0, 3), major_axis=(0, 3), ratio=0.5, start_param=0, end_param=math.pi)
    path = tmp_path / "curvy.dxf"
    doc.saveas(path)
    part, notes = read_part(path, chord_tolerance=0.01)
    assert "outer loop of 4 entities" in notes[0]
    sources = {p[1].entity.split(",")[0] for piece in part.pieces for p in piece}
    assert {"LINE 1", "LINE 2", "SPLINE 1", "ELLIPSE 1"} <= sources
    assert fc.optimal_grasp(part).form_closure


# --- what contacts say: sources, positions, the part's own edge numbers ----------------------


def test_bracket_contacts_name_their_entity_and_notes_come_once():
    done = cli("solve", EXAMPLES / "bracket.dxf", "--margin", "1", "--json")
    assert done.returncode == 0, done.stderr
    notes = [n for n in done.stderr.splitlines() if n.startswith("note:")]
    assert len(notes) == len(set(notes)) == 2
    assert any("on flattened curves" in n and "..." in n for n in notes)
    doc = json.loads(done.stdout)
    for c in doc["contacts"]:
        assert c["source"].startswith("LWPOLYLINE 1, segment")
        assert 0.0 <= c["outline_position"] <= 2 * (100 + 60) + 2 * 15
    part, _ = read_part(EXAMPLES / "bracket.dxf")
    arc_edge = next(k for k, p in enumerate(part.pieces) if p[0][1].curve)
    e = part.edges[arc_edge]
    source, _ = part.locate(e.label, 0.5 * (e.start + e.end))
    assert "arc 1 of 4" in source and source.endswith("%")


def test_edges_are_the_parts_numbers_for_every_margin():
    # E3 is short; E5 and E6 are collinear (merged into E5+E6, number 4)
    v = [(0, 0), (4, 0), (4.05, 0.05), (4.1, 2), (3, 3), (2, 3), (0, 3)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fc.GeometryWarning)
        part = fc.Polygon(v)
        assert "E5+E6" in part.labels
        for margin in (0.0, 0.05, 0.2):
            r = fc.optimal_grasp(part, margin)
            by_label = {lab: int(lab.split("+")[0][1:]) - 1 for lab in part.labels}
            assert r.edges == tuple(by_label[c.label] for c in r.contacts)
            assert all(c.edge == by_label[c.label] for c in r.contacts)
            assert [r.table.labels[e] for e in r.table_edges] == [c.label for c in r.contacts]
    assert all(c.source is None for c in r.contacts)  # given as vertices


def test_import_is_light():
    """Heavy libraries are imported where they are used (the benchmark measures the time)."""
    code = "import sys, formclosure; print(','.join(sorted(sys.modules)))"
    mods = set(
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
        .stdout.strip()
        .split(",")
    )
    heavy_modules = ("casadi", "scipy", "numba", "matplotlib", "ezdxf", "shapely", "svgelements")
    for heavy in heavy_modules + ("dask", "distributed", "pyarrow"):
        assert heavy not in mods, heavy
    # nor what a solve does not need: the batch runner, the tolerance analysis (imported when
    # first named; its options, ``tolerance.options``, are checked by every solve), the
    # frictional search, importlib's abstract classes
    later_modules = (
        "formclosure.app.batch",
        "formclosure.tolerance.worst_case",
        "formclosure.tolerance.robust",
        "formclosure.friction.search",
        "socket",
        "importlib.abc",
    )
    for later in later_modules:
        assert later not in mods, later


def test_what_the_top_imports_when_named_is_there():
    code = (
        "import formclosure as fc; from formclosure import solve_many, WorstCase; "
        "print(solve_many.__module__, WorstCase.__module__, fc.contact_regions.__module__, "
        "'solve_many' in dir(fc), hasattr(fc, 'no_such_name'))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == [
        "formclosure.app.batch",
        "formclosure.tolerance.worst_case",
        "formclosure.tolerance.worst_case",
        "True",
        "False",
    ]


# --- files crafted to exhaust a reader -----------------------------------------------------


CRAFTED = {
    "deep.json": "[" * 100_000 + "]" * 100_000,
    "deepvalue.json": '{"vertices": ' + "[" * 50_000 + "]" * 50_000 + "}",
    "deep.geojson": '{"type": "GeometryCollection", "geometries": ['
    + '{"type": "GeometryCollection", "geometries": [' * 3000
    + "]}" * 3000
    + "]}",
    "field.csv": "x,y\n" + "1" * 200_000 + ",2\n",
    "deep.svg": '<svg xmlns="http://www.w3.org/2000/svg">'
    + "<g>" * 50_000
    + "</g>" * 50_000
    + "</svg>",
    "manyelements.svg": '<svg xmlns="http://www.w3.org/2000/svg">' + "<g/>" * 300_000 + "</svg>",
    "deep.wkt": "GEOMETRYCOLLECTION (" * 5000 + "POINT (0 0)" + ")" * 5000,
    "label.json": json.dumps(
        {"edges": [{"angle": 0.1 * k, "torque": [0, 1], "label": "x" * 10_000} for k in range(3)]}
    ),
}


def recursive_block_dxf(path: Path) -> Path:
    import ezdxf

    doc = ezdxf.new()
    block = doc.blocks.new("LOOP")
    block.add_line((0, 0), (1, 0))
    block.add_blockref("LOOP", (1, 1))  # a block that inserts itself
    doc.modelspace().add_blockref("LOOP", (0, 0))
    doc.saveas(path)
    return path


@pytest.mark.parametrize("name", [*sorted(CRAFTED), "recursive.dxf"])
def test_crafted_files_give_one_line(tmp_path, name):
    path = tmp_path / name
    if name == "recursive.dxf":
        recursive_block_dxf(path)
    else:
        path.write_text(CRAFTED[name])
    done = cli("solve", path)
    assert done.returncode == 2, (done.stdout[-300:], done.stderr[-300:])
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr[-2000:]
    assert name in lines[0]
