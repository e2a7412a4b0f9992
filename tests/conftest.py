"""Shared fixtures: the paper's Fig. 6 table and seeded random edge sets."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

import formclosure as fc
from formclosure.geometry.samples import random_edge_sets  # noqa: F401 (re-exported for the tests)

# the property tests draw the same examples on every run (CI passes or fails reproducibly);
# HYPOTHESIS_PROFILE=explore draws new ones each run, to look for more
settings.register_profile("ci", derandomize=True, database=None)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

FIG6 = {
    "angles": [0.0, 4.9574, 5.9160, 3.7002, 2.7744, 4.1123, 1.5708, 0.7854],
    "tau_min": [-0.5979, 0.0179, -2.1544, 0.8559, 0.2943, -2.4130, -0.5539, -0.6937],
    "tau_max": [0.3021, 1.1548, -0.8615, 1.6993, 1.5872, -0.2108, 2.1461, 0.3376],
}


@pytest.fixture(scope="session")
def fig6() -> fc.EdgeTable:
    return fc.EdgeTable(FIG6["angles"], FIG6["tau_min"], FIG6["tau_max"])


def describe(kind, a, lo, hi) -> str:
    """A reproducible description of one edge set for failure reports."""
    fmt = np.array2string
    return (
        f"[{kind}] angles={fmt(a, precision=17, separator=', ')} "
        f"tau_min={fmt(lo, precision=17, separator=', ')} "
        f"tau_max={fmt(hi, precision=17, separator=', ')}"
    )


def write_formats(folder: Path, vertices, stem: str = "part") -> dict[str, Path]:
    """The outline ``vertices`` in every supported part format (a smaller second outline in
    the DXF, a hole in the GeoJSON)."""
    import ezdxf

    files = {}
    files["json"] = folder / f"{stem}.json"
    files["json"].write_text(json.dumps({"vertices": vertices}))
    files["csv"] = folder / f"{stem}.csv"
    files["csv"].write_text("x,y\n" + "\n".join(f"{x},{y}" for x, y in vertices) + "\n")
    doc = ezdxf.new()
    doc.modelspace().add_lwpolyline(vertices, close=True)
    doc.modelspace().add_lwpolyline([(10, 10), (10.5, 10), (10.5, 10.5)], close=True)  # smaller
    files["dxf"] = folder / f"{stem}.dxf"
    doc.saveas(files["dxf"])
    d = " ".join(f"{'M' if k == 0 else 'L'} {x} {-y}" for k, (x, y) in enumerate(vertices))
    files["svg"] = folder / f"{stem}.svg"
    files["svg"].write_text(
        f'<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10"><path d="{d} Z"/></svg>'
    )
    ring = ", ".join(f"{x} {y}" for x, y in vertices + [vertices[0]])
    files["wkt"] = folder / f"{stem}.wkt"
    files["wkt"].write_text(f"POLYGON (({ring}))")
    files["geojson"] = folder / f"{stem}.geojson"
    files["geojson"].write_text(
        json.dumps(
            {
                "type": "Feature",
                "geometry": {
                    "type": "Polygon",
                    "coordinates": [
                        [list(p) for p in vertices + [vertices[0]]],
                        [[0.5, 0.5], [0.6, 0.5], [0.6, 0.6], [0.5, 0.5]],
                    ],
                },
            }
        )
    )
    return files


def run(*args, cwd=None) -> subprocess.CompletedProcess:
    """The ``formclosure`` command in a fresh interpreter, its output captured."""
    return subprocess.run(
        [sys.executable, "-m", "formclosure", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )
