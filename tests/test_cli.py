"""The formclosure command end to end, through a subprocess, for every part format."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import formclosure as fc
from conftest import run, write_formats
from formclosure.app.cli import COMMANDS, build_parser
from formclosure.base.backend import backend_in_use

ROOT = Path(__file__).resolve().parent.parent
PAPER = json.loads((ROOT / "examples" / "paper_object.json").read_text())["vertices"]
SQUAREISH = [(0, 0), (3, 0), (3.5, 1.5), (1.5, 2.5), (-0.5, 1.5)]


@pytest.fixture(scope="module")
def api_result():
    return fc.optimal_grasp(fc.Polygon(SQUAREISH), margin=0.05)


@pytest.mark.parametrize("fmt", ["json", "csv", "dxf", "svg", "wkt", "geojson"])
def test_every_format_end_to_end(tmp_path, fmt, api_result):
    path = write_formats(tmp_path, SQUAREISH)[fmt]
    done = run("solve", path, "--margin", "0.05", "--json", "--quiet")
    assert done.returncode == 0, done.stderr
    doc = json.loads(done.stdout)
    check_schema(doc)
    assert doc["quality"] == pytest.approx(api_result.quality, abs=1e-9)
    assert doc["edges"] == [c.label for c in api_result.contacts]
    for c, want in zip(doc["contacts"], api_result.contacts, strict=True):
        np.testing.assert_allclose(c["point"], want.point, atol=1e-9)


def check_schema(doc):
    assert doc["schema"] == "formclosure.solve/1"
    assert set(doc) == {
        "schema",
        "part",
        "form_closure",
        "status",
        "quality",
        "upper_bound",
        "upper_bound_global",
        "gap",
        "torque_scale",
        "friction",
        "contact_count",
        "edges",
        "edge_numbers",
        "contacts",
        "stats",
        "constraints",
        "crosscheck",
        "tolerance",
        "regions",
    }
    assert doc["tolerance"] is None and doc["regions"] is None and doc["constraints"] is None
    assert isinstance(doc["quality"], float) and isinstance(doc["form_closure"], bool)
    assert len(doc["contacts"]) == 4 and len(doc["edges"]) == 4
    assert doc["friction"] == 0.0 and doc["contact_count"] == 4
    assert all(c["forces"] is None for c in doc["contacts"])
    for c in doc["contacts"]:
        assert set(c) == {
            "edge",
            "point",
            "normal",
            "angle",
            "torque",
            "source",
            "outline_position",
            "fixed",
            "forces",
        }
        assert c["fixed"] is False
        assert abs(np.hypot(*c["normal"]) - 1) < 1e-12
    assert doc["stats"]["search"] in ("best-first", "edges")
    assert {"edge_sets", "solved"} <= set(doc["stats"])
    assert 0.0 <= doc["gap"] <= 1e-9 and doc["upper_bound_global"] >= doc["quality"]


def test_notes_for_dxf_and_holes(tmp_path):
    files = write_formats(tmp_path, SQUAREISH)
    done = run("solve", files["dxf"])
    assert done.returncode == 0 and "1 other closed outline ignored" in done.stderr
    done = run("solve", files["geojson"])
    assert done.returncode == 0 and "holes ignored" in done.stderr


def test_paper_object_with_edges_and_crosscheck():
    done = run(
        "solve",
        ROOT / "examples" / "paper_object.json",
        "--margin",
        "0.05",
        "--edges",
        "E2,E8,E5,E6",
        "--torque-scale",
        "1",
        "--json",
        "--crosscheck",
    )
    assert done.returncode == 0, done.stderr
    doc = json.loads(done.stdout)
    assert doc["quality"] == pytest.approx(0.3999208, abs=1e-6)
    assert doc["crosscheck"]["agree"] is True
    assert doc["edges"] == ["E2", "E8", "E5", "E6"]


def test_edge_table_file_and_table_command(tmp_path):
    from conftest import FIG6

    path = tmp_path / "table.json"
    path.write_text(
        json.dumps(
            {
                "edges": [
                    {"angle": a, "torque": [lo, hi]}
                    for a, lo, hi in zip(
                        FIG6["angles"], FIG6["tau_min"], FIG6["tau_max"], strict=True
                    )
                ]
            }
        )
    )
    done = run("solve", path, "--json")
    doc = json.loads(done.stdout)
    assert doc["edges"] == ["E1", "E4", "E6", "E7"]
    assert doc["contacts"][0]["point"] is None
    done = run(
        "table", ROOT / "examples" / "paper_object.json", "--margin", "0.05", "--torque-scale", "1"
    )
    assert done.returncode == 0
    assert "E6" in done.stdout and "-2.4130" in done.stdout


@pytest.mark.parametrize("ext", ["png", "svg", "pdf"])
def test_plot_formats(tmp_path, ext):
    out = tmp_path / f"grasp.{ext}"
    done = run("solve", ROOT / "examples" / "paper_object.json", "--margin", "0.05", "--plot", out)
    assert done.returncode == 0, done.stderr
    data = out.read_bytes()
    assert len(data) > 10_000
    if ext == "png":
        from PIL import Image

        with Image.open(out) as im:
            assert im.size == (1500, 500)
    elif ext == "svg":
        import xml.etree.ElementTree as ET

        root = ET.fromstring(data)
        assert root.get("width") == "1080pt" and root.get("height") == "360pt"
    else:
        assert data.startswith(b"%PDF") and b"/MediaBox [ 0 0 1080 360 ]" in data


ERRORS = [
    ("missing file", ["solve", "nope.json"], "nope.json"),
    ("unknown format", ["solve", "part.xyz"], "unknown format"),
    ("bad json", ["solve", "bad.json"], "invalid JSON"),
    ("no outline", ["solve", "empty.json"], "no outline"),
    ("self-intersection", ["solve", "bowtie.csv"], "intersects itself"),
    ("two edges", ["solve", "two.csv"], "three"),
    ("non-finite", ["solve", "nan.json"], "finite"),
    ("no closure", ["solve", "table.json"], "no form-closure grasp"),
    ("bad option", ["solve", "bowtie.csv", "--margin", "-1"], "margin"),
    ("bad plot name", ["solve", "bowtie.csv", "--plot", "x.gif"], ".png"),
    ("no closed svg", ["solve", "open.svg"], "no visible closed outline"),
]


@pytest.mark.parametrize("name, args, words", ERRORS, ids=[e[0] for e in ERRORS])
def test_errors_are_one_line_exit_2(tmp_path, name, args, words):
    (tmp_path / "part.xyz").write_text("1 2")
    (tmp_path / "bad.json").write_text('{"vertices": [[0, 0], [1, 0]')
    (tmp_path / "empty.json").write_text("{}")
    (tmp_path / "bowtie.csv").write_text("0,0\n2,2\n2,0\n0,2\n")
    (tmp_path / "two.csv").write_text("0,0\n1,0\n")
    (tmp_path / "nan.json").write_text('{"vertices": [[0, 0], [1, NaN], [1, 1]]}')
    (tmp_path / "table.json").write_text(
        json.dumps({"edges": [{"angle": a, "torque": [-1, 1]} for a in (0.0, 0.5, 1.0)]})
    )
    (tmp_path / "open.svg").write_text(
        '<svg xmlns="http://www.w3.org/2000/svg">'
        '<path d="M 0 0 L 1 0 L 1 1" fill="none" stroke="black"/></svg>'  # a stroked line
    )
    done = run(*args, cwd=tmp_path)
    assert done.returncode == 2, (done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert words in lines[0]
    assert "Traceback" not in done.stderr


def test_help_explains_options():
    done = run("solve", "--help")
    assert done.returncode == 0
    for word in ("--margin", "--torque-scale", "lambda", "--edges", "--crosscheck", "--plot"):
        assert word in done.stdout


def test_a_frictionless_solve_imports_only_what_it_runs():
    """``formclosure solve`` without friction or a tolerance does not import the frictional
    search nor the tolerance analysis (each costs a process milliseconds: the shell loop)."""
    code = (
        "import sys, contextlib, io; from formclosure.app.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()): code = main(sys.argv[1:])\n"
        "print(code, ','.join(sorted(sys.modules)))"
    )
    part = ROOT / "examples" / "paper_object.json"
    done = subprocess.run(
        [sys.executable, "-c", code, "solve", str(part), "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    code, mods = done.stdout.split()
    assert code == "0"
    mods = set(mods.split(","))
    assert "formclosure.search.object_optimal" in mods  # (the probe ran a solve)
    for later in (
        "formclosure.friction.search",
        "formclosure.friction.certificate",
        "formclosure.tolerance.robust",
        "formclosure.tolerance.worst_case",
        "scipy.optimize",
        "shapely",  # (a small outline whose edges are certainly apart: no GEOS)
        "shutil",  # (argparse's formatter imports it for the terminal's width: ours does not)
    ):
        assert later not in mods, later
    if backend_in_use() == "compiled":  # Algorithm 2 in one kernel call: no staged steps
        for staged in (
            "formclosure.edge.class_optimum",
            "formclosure.edge.interior_point",
            "formclosure.edge.structure_newton",
            "formclosure.model.face_affine",
            "formclosure.geometry.fixture",
        ):
            assert staged not in mods, staged


def test_the_command_ends_without_teardown_but_with_its_output_and_exit_code(tmp_path):
    """The ``formclosure`` script and ``python -m formclosure`` end by ``os._exit`` after
    flushing: block-buffered output into a pipe (no ``PYTHONUNBUFFERED``) arrives whole, the
    exit codes are kept, and a reader that goes away early is no error."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    part = ROOT / "examples" / "paper_object.json"
    script = str(Path(sys.executable).with_name("formclosure"))
    for command in ([script], [sys.executable, "-m", "formclosure"]):
        done = subprocess.run(
            [*command, "solve", str(part), "--json"], capture_output=True, text=True, env=env
        )
        assert done.returncode == 0, done.stderr
        assert json.loads(done.stdout)["status"] == "optimal"
        done = subprocess.run(
            [*command, "solve", str(tmp_path / "none.json")],
            capture_output=True,
            text=True,
            env=env,
        )
        assert done.returncode == 2 and done.stdout == ""
        assert len(done.stderr.splitlines()) == 1 and "none.json" in done.stderr
    star = tmp_path / "star.json"  # a table longer than a pipe's buffer
    t = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    r = np.where(np.arange(2000) % 2, 1.0, 2.0)
    star.write_text(json.dumps({"vertices": np.c_[r * np.cos(t), r * np.sin(t)].tolist()}))
    reader = subprocess.Popen(
        [script, "table", str(star)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env
    )
    reader.stdout.read(10)
    reader.stdout.close()  # the reader goes away (| head)
    assert reader.wait(timeout=120) == 0
    assert reader.stderr.read() == b""


def test_help_takes_the_terminal_width_from_columns():
    """The help's formatter reads ``COLUMNS`` as ``shutil.get_terminal_size`` does."""
    for columns, widest in ((60, 58), (120, 118)):
        done = subprocess.run(
            [sys.executable, "-m", "formclosure", "solve", "--help"],
            capture_output=True,
            text=True,
            env={**os.environ, "COLUMNS": str(columns)},
        )
        assert done.returncode == 0, done.stderr
        width = max(len(line) for line in done.stdout.splitlines())
        assert widest - 15 <= width <= widest, (columns, width)


@pytest.mark.parametrize("command", COMMANDS)
def test_a_command_parsed_alone_takes_every_option_it_lists_in_full(command):
    """``build_parser(command)`` builds only that command's options: the same ones, with the
    same defaults, as the parser of every command (which ``--help`` and errors use)."""

    def options(parser):
        sub = next(a for a in parser._actions if a.dest == "command").choices[command]
        return {(tuple(a.option_strings), a.dest, repr(a.default)) for a in sub._actions}

    alone, full = options(build_parser(command)), options(build_parser())
    assert alone == full
    assert len(full) > 5
