"""No size or number a file can hold makes formclosure fall over: coordinates scaled by
1e-300 .. 1e300, mixed magnitudes, huge torques in edge tables, through the API, the readers
and the command line.  Every finite input either solves (the same answer as at unit scale,
with the radius torque scale) or gets one typed error / one line and exit 2."""

from __future__ import annotations

import functools
import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import formclosure as fc
from conftest import run, write_formats
from formclosure.readers import read_part

ROOT = Path(__file__).resolve().parent.parent
PAPER = np.array(json.loads((ROOT / "examples" / "paper_object.json").read_text())["vertices"])


GRIPS = {  # four frictionless contacts, and three frictional fingers
    "frictionless": {},
    "three fingers": {"friction": 0.5, "contacts": 3},
}


@pytest.fixture(scope="module")
def unit_optimum():
    return fc.optimal_grasp(fc.Polygon(PAPER), 0.0)


@functools.cache
def unit_optimum_of(grip: str):
    return fc.optimal_grasp(fc.Polygon(PAPER), 0.0, **GRIPS[grip])


def attempt(call):
    """The call's result, or the typed error it raised (anything else fails the test)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fc.GeometryWarning)
        try:
            return call()
        except fc.FormClosureError as exc:
            assert "\\n" not in str(exc) and str(exc)
            return exc


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    exponent=st.integers(-305, 305),
    mantissa=st.floats(1.0, 9.99),
    shift=st.floats(-1e3, 1e3),
    angle=st.floats(0.0, 2 * math.pi),
)
@pytest.mark.parametrize("grip", GRIPS)
def test_a_scaled_moved_turned_part_solves_as_at_unit_scale(grip, exponent, mantissa, shift, angle):
    """The same proven optimum (four frictionless contacts, or three frictional fingers) at
    every scale the radius torque scale can take."""
    unit = unit_optimum_of(grip)
    c, s = math.cos(angle), math.sin(angle)
    scale = mantissa * 10.0**exponent
    with np.errstate(over="ignore"):
        v = (PAPER @ np.array([[c, s], [-s, c]]) + shift) * scale
    if not np.all(np.isfinite(v)):
        return
    got = attempt(lambda: fc.optimal_grasp(fc.Polygon(v), 0.0, **GRIPS[grip]))
    if isinstance(got, fc.FormClosureError):
        # only where the part is too small for 1 / radius, or its offset swamps its size
        assert "too small" in str(got) or "distinct vertices" in str(got), str(got)
        return
    assert got.status == "optimal"
    assert got.quality == pytest.approx(unit.quality, abs=1e-9)
    assert [c.label for c in got.contacts] == [c.label for c in unit.contacts]
    assert all(np.all(np.isfinite(c.point)) for c in got.contacts)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.lists(
        st.tuples(
            st.floats(allow_nan=False, allow_infinity=False),
            st.floats(allow_nan=False, allow_infinity=False),
        ),
        min_size=3,
        max_size=8,
    )
)
@pytest.mark.parametrize(
    "grip", [{}, {"friction": 0.1, "contacts": 2}, {"friction": 1e6, "contacts": 3}]
)
def test_any_finite_vertices_solve_or_are_one_typed_error(grip, vertices):
    got = attempt(lambda: fc.optimal_grasp(fc.Polygon(vertices), time_limit=1.0, **grip))
    if not isinstance(got, fc.FormClosureError):
        assert 0.0 <= got.quality <= got.upper_bound_global + 1e-9
        assert all(np.all(np.isfinite(c.point)) for c in got.contacts)
        assert len(got.contacts) in (0, grip.get("contacts", 4))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=4, max_size=4),
    st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=4, max_size=4),
    st.lists(st.floats(0.0, 1e300), min_size=4, max_size=4),
)
def test_edge_tables_with_extreme_numbers(angles, lows, widths):
    highs = [lo + w for lo, w in zip(lows, widths, strict=True)]
    table = attempt(lambda: fc.EdgeTable(angles, lows, highs))
    if isinstance(table, fc.FormClosureError):
        return
    got = attempt(lambda: fc.optimal_grasp(table, time_limit=5.0))
    if not isinstance(got, fc.FormClosureError):
        assert math.isfinite(got.quality) and got.quality >= 0.0


def test_a_table_of_nil_torque_ranges_has_no_grasp_and_ends():
    # (every torque 0: no band above nil; the band search once looped at level 0)
    table = fc.EdgeTable([0.0, 1.6, 3.2, 4.7], [0.0] * 4, [0.0] * 4)
    got = fc.optimal_grasp(table, time_limit=5.0)
    assert not got.form_closure and got.quality == 0.0 and got.upper_bound_global == 0.0


def test_huge_torques_in_a_table_are_one_clear_error():
    with pytest.raises(fc.InvalidEdgeTable, match="overflow the solver's squares"):
        fc.EdgeTable([0, 1.6, 3.1, 4.7], [-1e200] * 4, [1e200] * 4)
    # the paper's lambda on a part drawn in huge units: says which scale to use
    with pytest.raises(fc.InvalidPolygon, match="torque_scale='radius'"):
        fc.optimal_grasp(fc.Polygon(PAPER * 1e300), torque_scale=1.0)


@pytest.mark.parametrize("scale", [1e300, 1e154, 1e-154, 1e-300])
def test_every_reader_and_the_command_line_take_extreme_coordinates(tmp_path, scale, unit_optimum):
    files = write_formats(tmp_path, (PAPER * scale).tolist())
    for fmt, path in files.items():
        if fmt in ("dxf", "svg"):  # (their second shapes are at unit size)
            continue
        part, _ = read_part(path)
        got = attempt(lambda p=part: fc.optimal_grasp(p, 0.0))
        assert not isinstance(got, fc.FormClosureError), (fmt, got)
        assert got.quality == pytest.approx(unit_optimum.quality, abs=1e-9), fmt
    done = run("solve", files["json"], "--json", "--quiet")
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["quality"] == pytest.approx(unit_optimum.quality, abs=1e-9)


def test_subnormal_and_overflowing_coordinates_are_one_line(tmp_path):
    cases = (
        ("tiny", PAPER * 1e-310, "too small"),
        ("wide", np.vstack([PAPER, [[1.7e308, 0.0], [-1.7e308, 0.0]]]), "more than a float holds"),
        # a far vertex next to the part: at the outline's size, the part is one point
        ("far", np.vstack([PAPER, [[1.7e308, -1.7e308]]]), "distinct vertices"),
    )
    for name, v, message in cases:
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps({"vertices": v.tolist()}))
        done = run("solve", path)
        assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
        assert len(done.stderr.strip().splitlines()) == 1
        assert message in done.stderr, done.stderr


def _single_outline_files(folder: Path, vertices) -> dict[str, Path]:
    """``vertices`` as the only outline in each format: JSON, CSV, WKT and GeoJSON written
    here, the DXF by ezdxf, the SVG path with its own y axis (down)."""
    import ezdxf

    files = {"json": folder / "p.json", "csv": folder / "p.csv", "wkt": folder / "p.wkt"}
    files["json"].write_text(json.dumps({"vertices": vertices}))
    files["csv"].write_text("x,y\n" + "\n".join(f"{x!r},{y!r}" for x, y in vertices) + "\n")
    ring = vertices + [vertices[0]]
    files["wkt"].write_text("POLYGON ((" + ", ".join(f"{x!r} {y!r}" for x, y in ring) + "))")
    files["geojson"] = folder / "p.geojson"
    files["geojson"].write_text(json.dumps({"type": "Polygon", "coordinates": [ring]}))
    doc = ezdxf.new()
    doc.modelspace().add_lwpolyline(vertices, close=True)
    files["dxf"] = folder / "p.dxf"
    doc.saveas(files["dxf"])
    d = " ".join(f"{'M' if i == 0 else 'L'} {x!r} {-y!r}" for i, (x, y) in enumerate(vertices))
    files["svg"] = folder / "p.svg"
    files["svg"].write_text(f'<svg xmlns="http://www.w3.org/2000/svg"><path d="{d} Z"/></svg>')
    return files


_FINITE = st.floats(allow_nan=False, allow_infinity=False)


@st.composite
def _extreme_outlines(draw):
    """The paper's part at any scale from subnormal to near overflow, moved by an offset of
    another magnitude (mixed magnitudes), or three to six arbitrary finite points."""
    if draw(st.booleans()):
        return draw(st.lists(st.tuples(_FINITE, _FINITE), min_size=3, max_size=6))
    scale = draw(st.floats(1.0, 9.99)) * 10.0 ** draw(st.integers(-320, 307))
    shift = draw(st.floats(-1.0, 1.0)) * 10.0 ** draw(st.integers(-320, 307))
    with np.errstate(over="ignore", under="ignore"):
        v = PAPER * scale + shift
    return [tuple(map(float, p)) for p in v if np.all(np.isfinite(p))]


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(vertices=_extreme_outlines())
def test_every_reader_takes_any_finite_outline_or_says_why_in_one_line(tmp_path_factory, vertices):
    """Whatever finite coordinates a file holds, each reader gives the outline (the same
    polygon as the vertices given directly: the same Q) or one typed one-line error, and the
    search on what was read gives a result or a typed error: never another exception."""
    folder = tmp_path_factory.mktemp("extreme")
    direct = attempt(lambda: fc.optimal_grasp(fc.Polygon(vertices), 0.0, time_limit=5.0))
    for fmt, path in _single_outline_files(folder, vertices).items():
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", fc.GeometryWarning)
                part, _ = read_part(path)
        except fc.FormClosureError as exc:
            assert str(exc) and "\n" not in str(exc), (fmt, str(exc))
            # (the SVG reader merges points closer than its join tolerance, and says so)
            if not (fmt == "svg" and "join tolerance" in str(exc)):
                assert isinstance(direct, fc.FormClosureError), (fmt, str(exc), direct)
            continue
        got = attempt(lambda p=part: fc.optimal_grasp(p, 0.0, time_limit=5.0))
        if isinstance(direct, fc.FormClosureError) or isinstance(got, fc.FormClosureError):
            continue  # (a file may lose or merge what the direct polygon refuses, or the reverse)
        assert got.quality == pytest.approx(direct.quality, abs=1e-9), (fmt, vertices)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=3, max_size=3),
    st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=3, max_size=3),
    st.lists(st.floats(0.0, 1e300), min_size=3, max_size=3),
    st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=3, max_size=3),
    st.sampled_from([0.5, 1e6, 1e300]),
)
def test_edge_tables_with_extreme_numbers_and_friction(angles, lows, widths, distances, mu):
    """Edge tables with distances and friction: any finite numbers solve or are one typed
    error (torques or ``mu * distance`` beyond what floating point can square say so)."""
    highs = [lo + w for lo, w in zip(lows, widths, strict=True)]
    table = attempt(lambda: fc.EdgeTable(angles, lows, highs, distances=distances))
    if isinstance(table, fc.FormClosureError):
        return
    got = attempt(lambda: fc.optimal_grasp(table, friction=mu, contacts=3, time_limit=5.0))
    if not isinstance(got, fc.FormClosureError):
        assert math.isfinite(got.quality) and 0.0 <= got.quality <= got.upper_bound_global + 1e-9
