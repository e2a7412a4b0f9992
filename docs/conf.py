"""Sphinx configuration of formclosure's documentation (``make docs``: warnings are errors).

MyST Markdown pages (the user guide, moved from the README), the API reference generated from
the docstrings (autodoc, autosummary, napoleon for their Google style), the command line
from its own argparse parser (sphinx-argparse), and the tour notebook executed at build time
(myst-nb) with the example files beside it."""

from __future__ import annotations

import shutil
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

project = "formclosure"
author = "the formclosure developers"
copyright = "2026, the formclosure developers"  # noqa: A001
extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.doctest",
    "sphinx.ext.mathjax",
    "sphinxarg.ext",
]
html_theme = "furo"
html_title = "formclosure"
html_static_path = ["_static"]
exclude_patterns = ["_build", "tour/*.md", "performance_figures.md"]  # (an included fragment)
source_suffix = {".md": "myst-nb", ".ipynb": "myst-nb"}
myst_enable_extensions = ["colon_fence", "dollarmath"]
myst_heading_anchors = 3
autosummary_generate = True
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_typehints = "description"
autodoc_member_order = "bysource"
napoleon_google_docstring = True
napoleon_numpy_docstring = False
# the tour: executed once at build time, in a folder holding the example files it reads
nb_execution_mode = "force"
nb_execution_timeout = 600
nb_execution_raise_on_error = True
nb_execution_show_tb = True
TOUR_FILES = ("tour.ipynb", "bracket.dxf", "bracket_lines.dxf", "paper_object.json", "plate.svg")


def _stage_tour(app) -> None:
    target = HERE / "tour"
    target.mkdir(exist_ok=True)
    for name in TOUR_FILES:
        shutil.copy(ROOT / "examples" / name, target / name)


def setup(app):
    app.connect("builder-inited", _stage_tour)
