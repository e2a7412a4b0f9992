"""The package's layers (README, "Layout"): import-linter's contracts hold, an upward import
breaks them, nothing imports the package's top, and the paths of version 0.1 still import."""

from __future__ import annotations

import ast
import importlib
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

import formclosure as fc

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "src" / "formclosure"
LINT = Path(sys.executable).with_name("lint-imports")


def _lint(extra_path: Path | None = None) -> subprocess.CompletedProcess:
    env = None
    if extra_path is not None:
        import os

        env = dict(os.environ, PYTHONPATH=str(extra_path))
    return subprocess.run(
        [str(LINT), "--config", str(ROOT / "pyproject.toml"), "--no-cache"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=env,
        timeout=300,
    )


def test_contracts_are_kept():
    run = _lint()
    assert run.returncode == 0, run.stdout + run.stderr
    assert "0 broken" in run.stdout


@pytest.mark.parametrize(
    ("module", "line", "broken"),
    [
        # a function-level import upwards (the warm-up once sat in a kernel module)
        (
            "edge/certificate.py",
            "\n\ndef _warm():\n    from formclosure.search import object_optimal  # noqa\n",
            "formclosure.edge.certificate -> formclosure.search.object_optimal",
        ),
        # a reference's constants read by its kernel and the kernel by the reference
        (
            "search/constants.py",
            "\nfrom formclosure.search import bounds  # noqa\n",
            "formclosure.search.constants -> formclosure.search.bounds",
        ),
        # the independent optimiser reaching into the analytic solver
        (
            "crosscheck.py",
            "\nfrom formclosure.edge.interior_point import interior_point  # noqa\n",
            "formclosure.crosscheck -> formclosure.edge.interior_point",
        ),
    ],
)
def test_an_import_against_the_layers_breaks_them(tmp_path, module, line, broken):
    copy = tmp_path / "formclosure"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    with open(copy / module, "a") as f:
        f.write(line)
    run = _lint(tmp_path)
    assert run.returncode != 0, run.stdout
    assert broken in run.stdout, run.stdout


def _imports_of_the_top(path: Path) -> list[int]:
    """Lines of ``import formclosure`` / ``from formclosure import x`` (x not a subpackage)."""
    lines = []
    subpackages = {p.name for p in PACKAGE.iterdir() if p.is_dir()} | {"generated"}
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            lines += [node.lineno for a in node.names if a.name == "formclosure"]
        elif isinstance(node, ast.ImportFrom) and node.module == "formclosure" and not node.level:
            names = {a.name for a in node.names}
            modules = {p.stem for p in PACKAGE.glob("*.py")} | subpackages
            if not names <= modules:
                lines.append(node.lineno)
    return lines


def test_no_layer_imports_the_top_of_the_package():
    """The contracts ignore imports of ``formclosure`` itself (grimp counts the generated
    kernels' imports so), so this checks them: only the package's own __init__ and __main__ do."""
    found = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        if rel in ("__init__.py", "__main__.py"):
            continue
        if lines := _imports_of_the_top(path):
            found[rel] = lines
    assert not found, found


def test_the_checker_sees_an_import_of_the_top(tmp_path):
    path = tmp_path / "m.py"
    path.write_text("def f():\n    import formclosure as fc\n    from formclosure import Polygon\n")
    assert _imports_of_the_top(path) == [2, 3]


def test_old_module_paths_import_with_a_warning():
    from formclosure.edge import edge_optimal
    from formclosure.geometry import polygon

    for old, new in (("formclosure.edge_optimal", edge_optimal), ("formclosure.polygon", polygon)):
        sys.modules.pop(old, None)
        with pytest.warns(DeprecationWarning, match=f"{old} moved to {new.__name__}"):
            module = importlib.import_module(old)
        assert module is new
        assert module.__spec__.name == new.__name__  # the module keeps its own spec
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        from formclosure.object_optimal import optimal_grasp
        from formclosure.samples import random_polygon
    assert optimal_grasp is fc.optimal_grasp and callable(random_polygon)
    # the packages that kept their names re-export what their modules offered
    from formclosure.search import best_first
    from formclosure.tolerance import worst_case_quality

    assert worst_case_quality is fc.worst_case_quality and callable(best_first)
    # the names at the top stay the functions when their old module paths are imported
    for name in ("edge_optimal", "force_space"):
        sys.modules.pop(f"formclosure.{name}", None)
        with pytest.warns(DeprecationWarning):
            module = importlib.import_module(f"formclosure.{name}")
        function = getattr(fc, name)
        assert callable(function) and function is getattr(module, name), name
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module("formclosure.no_such_module")
