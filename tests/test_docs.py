"""The documentation: the site builds with no warnings (the tour notebook executed in it),
the command line page comes from the parser, every public name has an example that runs, and
the JSON documents follow their JSON Schema."""

from __future__ import annotations

import ast
import contextlib
import doctest
import io
import json
import re
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import formclosure as fc
from formclosure.app.cli import main

ROOT = Path(__file__).resolve().parent.parent
SCHEMA = ROOT / "src" / "formclosure" / "app" / "schemas" / "solve.schema.json"
PAPER = ROOT / "examples" / "paper_object.json"


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The site built afresh, warnings as errors (as ``make docs``)."""
    pytest.importorskip("sphinx")
    pytest.importorskip("myst_nb")
    out = tmp_path_factory.mktemp("docs")
    done = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-E", "-q", "-b", "html",
         str(ROOT / "docs"), str(out / "html")],
        capture_output=True, text=True, timeout=900, cwd=ROOT,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-4000:]
    return out


def test_the_site_builds_without_warnings_and_has_every_page(site):
    html = site / "html"
    pages = ["index", "getting-started", "part-files", "grasps", "friction", "constraints",
             "tolerance", "modular", "solids", "batches", "results", "serve", "cli", "json",
             "api", "how-it-works", "performance", "limits", "changelog", "tour/tour"]  # fmt: skip
    for page in pages:
        assert (html / f"{page}.html").exists(), page
    cli = (html / "cli.html").read_text()
    for option in ("--keep-out", "--friction", "--max-upload", "--pin-radius"):  # the parser's
        assert option in cli, option
    for name in fc.__all__:  # a reference page for every public name
        assert (html / "api" / "generated" / f"formclosure.{name}.html").exists(), name
    assert (html / "_images" / "edges.svg").exists() or "edges.svg" in (
        html / "performance.html"
    ).read_text()


def test_the_tour_notebook_runs_in_the_docs_with_its_outputs(site):
    nbformat = pytest.importorskip("nbformat")
    (executed,) = (site / "jupyter_execute").rglob("tour.ipynb")
    nb = nbformat.read(executed, as_version=4)
    kinds = [
        {k for o in c.outputs for k in o.get("data", {})} for c in nb.cells if c.cell_type == "code"
    ]
    assert "image/svg+xml" in kinds[0]  # the part
    assert all("text/html" in k for k in kinds[1:])  # grasp, regions, worst case, constraints
    assert "image/png" in kinds[3]  # the tolerance curve
    committed = nbformat.read(ROOT / "examples" / "tour.ipynb", as_version=4)
    assert all(not c.get("outputs") for c in committed.cells if c.cell_type == "code")


@pytest.mark.parametrize("name", fc.__all__)
def test_every_public_name_has_an_example_that_runs(name, monkeypatch):
    obj = getattr(fc, name)
    monkeypatch.chdir(ROOT)  # (the examples read files in examples/)
    finder = doctest.DocTestFinder(recurse=False)
    (test,) = finder.find(obj, name, globs={})
    assert test.examples, f"{name}'s docstring has no example"
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    out = io.StringIO()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        runner.run(test, out=out.write)
    assert runner.failures == 0, out.getvalue()


def _document(*args) -> dict:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        main(["solve", *map(str, args), "--json", "--quiet"])
    return json.loads(out.getvalue())


@pytest.fixture(scope="module")
def validator():
    jsonschema = pytest.importorskip("jsonschema")
    schema = json.loads(SCHEMA.read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


@pytest.mark.parametrize(
    "args",
    [
        (PAPER, "--margin", "0.05"),
        (PAPER, "--tolerance", "0.01", "--regions", "0.5"),
        (PAPER, "--friction", "0.5", "--contacts", "3"),
        (PAPER, "--keep-out=-1,-1,0.5,0.5", "--fix", "0,0.5", "--allowed-edges", "E1,E4,E5,E6,E7"),
        (PAPER, "--edges", "E1,E4,E6,E7", "--crosscheck"),
        (PAPER, "--contacts", "2"),  # no grasp: a proven none
        (PAPER, "--margin", "0.05", "--search", "paper"),
        (ROOT / "examples" / "bracket_3d.stl", "--margin", "1", "--time-limit", "2"),
        (ROOT / "examples" / "bracket_3d.stl", "--friction", "0.5", "--time-limit", "1"),
    ],
    ids=[
        "plain",
        "tolerance",
        "friction",
        "constraints",
        "edges",
        "none",
        "paper",
        "solid",
        "solid-friction",
    ],
)
def test_the_json_documents_follow_their_schema(validator, args):
    doc = _document(*args)
    errors = sorted(validator.iter_errors(doc), key=str)
    assert not errors, [f"{list(e.path)}: {e.message}" for e in errors]


def test_the_schema_refuses_a_document_that_breaks_it(validator):
    doc = _document(PAPER)
    for broken in (
        {k: v for k, v in doc.items() if k != "gap"},
        {**doc, "quality": -1.0},
        {**doc, "colour": "red"},
        {**doc, "contacts": [{**doc["contacts"][0], "point": [1.0]}]},
    ):
        assert list(validator.iter_errors(broken))


# -- the guide's code -------------------------------------------------------------------------
PAGES = ["README.md", *sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "docs").glob("*.md"))]
CLAIM = re.compile(r"(?<![\w.])-?\d+\.\d{4,}")  # a value a comment states: 0.3141075


def _blocks(text: str) -> list[str]:
    """The page's ```python blocks, but those after a ``<!-- not run: why -->`` line."""
    out, lines = [], text.splitlines()
    for k, line in enumerate(lines):
        if line.strip() == "```python" and not (k and lines[k - 1].startswith("<!-- not run")):
            end = lines.index("```", k + 1)
            out.append("\n".join(lines[k + 1 : end]))
    return out


def _numbers(value) -> list[float]:
    if isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool):
        return [float(value)]
    if isinstance(value, (tuple, list, np.ndarray)):
        return [x for v in value for x in _numbers(v)]
    return []


def _run_checking_claims(code: str, scope: dict) -> int:
    """Run a block statement by statement; a bare expression whose comment states values
    (``grasp.quality  # 0.3141075``; of a ``print``, its arguments) must have each of them
    among its numbers, to the digits stated.  Returns how many values were checked."""
    checked = 0
    lines = code.splitlines()
    for node in ast.parse(code).body:
        segment = ast.get_source_segment(code, node)
        if not isinstance(node, ast.Expr):
            exec(compile(ast.Module([node], []), "<docs>", "exec"), scope)  # noqa: S102
            continue
        call = node.value
        printed = isinstance(call, ast.Call) and getattr(call.func, "id", None) == "print"
        shown = ast.Tuple(call.args, ast.Load()) if printed else call  # print(...): its args
        value = eval(
            compile(ast.fix_missing_locations(ast.Expression(shown)), "<docs>", "eval"), scope
        )  # noqa: S307
        comment = lines[node.lineno - 1].partition("  #")[2]
        numbers = _numbers(value)
        for claim in CLAIM.findall(comment):
            digits = len(claim.split(".")[1])
            assert any(round(v, digits) == float(claim) for v in numbers), (segment, claim, value)
            checked += 1
    return checked


@pytest.mark.parametrize("page", [p for p in PAGES if _blocks((ROOT / p).read_text())])
def test_the_code_on_every_page_runs_and_says_what_it_prints(page, tmp_path, monkeypatch):
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    (tmp_path / "parts").mkdir()
    for name in ("paper_object.json", "bracket.dxf"):
        (tmp_path / "parts" / name).symlink_to(ROOT / "examples" / name)
    monkeypatch.chdir(tmp_path)
    scope: dict = {}
    with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
        warnings.simplefilter("ignore")
        for block in _blocks((ROOT / page).read_text()):
            _run_checking_claims(block, scope)
    assert scope, page


def test_a_wrong_value_on_a_page_fails():
    with pytest.raises(AssertionError):
        _run_checking_claims("x = (0.25, 'a')\nx  # 0.2501, 'a'", {})
    assert _run_checking_claims("x = (0.25, 'a')\nx  # 0.2500, 'a'", {}) == 1
