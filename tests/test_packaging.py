"""The package as a user installs it: a wheel built from the source tree, installed with its
dependencies into a brand-new venv (nothing editable, the source tree not on ``sys.path``, the
working directory outside it), then the API, ``python -m formclosure`` and ``formclosure solve
--json`` on every example file; without extras, the features that need one say so in one line."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

pytestmark = pytest.mark.packaging
ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = sorted(p for p in (ROOT / "examples").iterdir() if p.suffix in (".json", ".dxf", ".svg"))

PROBE = """
import json, sys
import formclosure as fc
from formclosure.generated.numpy import faces
from formclosure.base.backend import backend_in_use
from formclosure.readers import read_part
import numpy as np
from formclosure.edge.kernels import _front
from formclosure.model.force_space import bounds_and_case
from formclosure.edge.kernels import _edge_optimal
calls = []
kernel = _edge_optimal.edge_optima
_edge_optimal.edge_optima = lambda *a: calls.append(1) or kernel(*a)
part, notes = read_part("paper_object.json")
angles = np.random.default_rng(0).uniform(-7, 7, (50, 4))
front = max(float(np.abs(a - b).max()) for a, b in zip(
    bounds_and_case(angles), _front.bounds_and_case(angles)))
grasp = fc.optimal_grasp(part, margin=0.05, torque_scale=1.0)
paper = fc.optimal_grasp(part, margin=0.05, torque_scale=1.0, search="paper")
compiled_edge = len(calls) > 0
try:
    fc.solve_many(["paper_object.json"], workers=2)
    extra = None
except fc.MissingExtra as exc:
    extra = str(exc)
print(json.dumps({
    "pkg": fc.__file__, "faces": faces.__file__, "typed": __import__("pathlib").Path(
        fc.__file__).with_name("py.typed").is_file(),
    "q": grasp.quality, "status": grasp.status, "paper_q": paper.quality,
    "evaluated": paper.stats["evaluated"], "backend": backend_in_use(),
    "compiled_edge": compiled_edge, "numba": "numba" in sys.modules,
    "derivation": any(m.split(".")[0] in ("sympy", "jinja2", "derivation") for m in sys.modules),
    "batch_extra": extra, "front": front, "front_file": _front.__file__,
}))
"""


def _env() -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "VIRTUAL_ENV"))}
    env["PATH"] = os.pathsep.join(
        p for p in env.get("PATH", "").split(os.pathsep) if not p.startswith(str(ROOT))
    )
    return env


def _run(args, cwd, check=True, timeout=600) -> subprocess.CompletedProcess:
    done = subprocess.run(
        [str(a) for a in args],
        cwd=cwd,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    if check and done.returncode != 0:
        raise AssertionError(f"{args}: exit {done.returncode}\n{done.stdout}\n{done.stderr}")
    return done


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """A new venv holding the wheel and its base dependencies, and a folder outside the
    source tree with copies of the example files."""
    tmp = tmp_path_factory.mktemp("wheel")
    _run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", tmp / "dist", ROOT], tmp)
    (wheel,) = (tmp / "dist").glob("formclosure-*.whl")
    venv = tmp / "venv"
    _run([sys.executable, "-m", "venv", venv], tmp)
    python = venv / "bin" / "python"
    _run([python, "-m", "pip", "install", "-q", wheel], tmp)
    work = tmp / "work"
    work.mkdir()
    for p in EXAMPLES:
        shutil.copy(p, work / p.name)
    return {"python": python, "bin": venv / "bin", "work": work, "wheel": wheel}


def test_the_wheel_holds_every_package_of_the_source_tree(installed):
    names = zipfile.ZipFile(installed["wheel"]).namelist()
    packages = {str(Path(n).parent) for n in names if n.endswith("__init__.py")}
    want = {
        "formclosure/" + str(p.parent.relative_to(ROOT / "src" / "formclosure"))
        for p in (ROOT / "src" / "formclosure").rglob("__init__.py")
    }
    want = {w.rstrip("/.") for w in want}
    want |= {
        "formclosure/generated/" + str(p.parent.relative_to(ROOT / "generated"))
        for p in (ROOT / "generated").rglob("__init__.py")
    }
    want = {w.rstrip("/.") for w in want}
    assert want <= packages, sorted(want - packages)
    assert "formclosure/py.typed" in names
    for page in ("index.html", "app.js", "style.css"):  # formclosure serve's page
        assert f"formclosure/app/static/{page}" in names
    # the compiled core, built by pip (Cython from the build requirements, a C compiler)
    assert any(
        n.startswith("formclosure/edge/kernels/_front.") and n.endswith(".so") for n in names
    )
    assert not any(n.endswith((".pyx", ".c")) for n in names), "sources in the wheel"


def test_the_api_in_a_new_venv(installed):
    done = _run([installed["python"], "-I", "-c", PROBE], installed["work"])
    info = json.loads(done.stdout.strip().splitlines()[-1])
    site = str(installed["python"].parent.parent)
    assert info["pkg"].startswith(site) and info["faces"].startswith(site), info
    assert info["typed"], "py.typed is not installed"
    assert not info["derivation"], "the runtime imported the derivation tools"
    assert info["front_file"].startswith(site) and info["front"] <= 1e-15, info
    # the compiled core, built with the wheel, with no JIT compiler: the solve used it
    assert info["backend"] == "compiled" and info["compiled_edge"] and not info["numba"], info
    assert abs(info["paper_q"] - 0.4040015) < 1e-6 and info["evaluated"] == 26
    assert info["status"] == "optimal" and info["q"] >= info["paper_q"] - 1e-12
    assert "'batch' extra" in info["batch_extra"] and "formclosure[batch]" in info["batch_extra"]


@pytest.mark.parametrize("example", [p.name for p in EXAMPLES])
def test_solve_json_on_every_example_file(installed, example):
    # the NumPy backend takes 20-60 s to prove the 200-edge DXF parts optimal: a time limit
    # still gives a certified answer
    done = _run(
        [installed["bin"] / "formclosure", "solve", example, "--json", "--time-limit", "5"],
        installed["work"],
    )
    doc = json.loads(done.stdout)
    assert doc["schema"] == "formclosure.solve/1" and doc["form_closure"], doc
    assert doc["status"] in ("optimal", "time limit"), doc["status"]
    assert doc["upper_bound_global"] >= doc["quality"] > 0


def test_frictional_grasps_from_the_installed_wheel(installed):
    """The frictional search's compiled kernels are in the wheel and run: three fingers on
    the paper's part proven, and one set of two edges (``--edges``), with SciPy's optimisers
    never imported (the climb and the certificate are compiled)."""
    names = zipfile.ZipFile(installed["wheel"]).namelist()
    for kernel in ("_cones", "_programme"):
        assert any(n.startswith(f"formclosure/friction/kernels/{kernel}.") for n in names)
    fc_bin = installed["bin"] / "formclosure"
    for extra in (("--contacts", "3"), ("--edges", "E4,E8")):
        done = _run(
            [fc_bin, "solve", "paper_object.json", "--friction", "0.5", *extra, "--json"],
            installed["work"],
        )
        doc = json.loads(done.stdout)
        assert doc["status"] == "optimal" and doc["friction"] == 0.5, doc["status"]
        assert all(len(c["forces"]) == 2 for c in doc["contacts"])
    assert abs(doc["quality"] - 0.1806358) < 1e-6  # (the two-finger set E4, E8)
    probe = (
        "import sys, formclosure as fc\n"
        "p = fc.Polygon([(0, 0), (0, 1), (1.2, 1.3), (1.7, 2.6), (2.2, 1.8), (1.7, 0.5), "
        "(3.6, -0.8), (0.8, -0.8)])\n"
        "g = fc.optimal_grasp(p, friction=0.5, contacts=3)\n"
        "print(g.status, round(g.quality, 7), 'scipy.optimize' in sys.modules)"
    )
    done = _run([installed["python"], "-I", "-c", probe], installed["work"])
    assert done.stdout.split() == ["optimal", "0.4762763", "False"], done.stdout


def test_python_dash_m_formclosure(installed):
    done = _run(
        [installed["python"], "-m", "formclosure", "table", "paper_object.json"], installed["work"]
    )
    assert "E8" in done.stdout


def _one_line_error(done, extra: str):
    assert done.returncode == 2, (done.returncode, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert f"'{extra}' extra" in lines[0] and f"formclosure[{extra}]" in lines[0], lines[0]
    assert "Traceback" not in done.stderr


def test_without_extras_the_features_that_need_one_say_which(installed, tmp_path):
    work, fc = installed["work"], installed["bin"] / "formclosure"
    _one_line_error(
        _run([fc, "solve", "paper_object.json", "--plot", "x.png"], work, False), "plot"
    )
    assert not (work / "x.png").exists()
    curve = [
        fc,
        "tolerance",
        "paper_object.json",
        "--max",
        "0.1",
        "--steps",
        "2",
        "--plot",
        "c.png",
    ]
    _one_line_error(_run(curve, work, False), "plot")
    parts = tmp_path / "parts"
    parts.mkdir()
    shutil.copy(work / "paper_object.json", parts)
    _one_line_error(_run([fc, "batch", parts, "--out", tmp_path / "r.csv"], work, False), "batch")
    _one_line_error(_run([fc, "serve", "--port", "0"], work, False), "serve")
    # the compiled backend needs no extra any more (the core is built with the wheel)
    env = ["env", "FORMCLOSURE_BACKEND=compiled"]
    assert _run(env + [fc, "solve", "paper_object.json"], work).returncode == 0


def test_an_extra_installed_gives_its_feature(installed):
    wheel = installed["wheel"]
    _run(
        [
            installed["python"],
            "-m",
            "pip",
            "install",
            "-q",
            f"formclosure[plot] @ {wheel.as_uri()}",
        ],
        installed["work"],
    )
    done = _run(
        [installed["bin"] / "formclosure", "solve", "paper_object.json", "--plot", "g.png"],
        installed["work"],
    )
    assert (installed["work"] / "g.png").stat().st_size > 10_000, done.stdout
