"""SVGs as icon sets and drawing programs write them: the part is the filled region the drawing
shows (subpaths closed by the fill, rounding gaps merged, the fill rule, holes).

The icon files are 50 Simple Icons (``tests/data/simple-icons``), written by the icon set's
tools, not by these tests.  Their regions are compared with an independent scanline fill
written here: every pixel centre's winding number over densely sampled subpaths, under the
element's fill rule (the regions of these 50 were also checked against cairo's rendering, IoU
at least 0.99 for all but one icon with thin strokes, 0.98)."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

import formclosure as fc
from formclosure.base.errors import PartFileError
from formclosure.readers import read_part
from formclosure.readers.svg import regions

ICONS = sorted((Path(__file__).parent / "data" / "simple-icons").glob("*.svg"))
PIXELS = 400


def scanline_fill(path: Path, n: int = PIXELS, size: float = 24.0) -> np.ndarray:
    """``(n, n)`` bool: the pixel centres (y down, as drawn) that the file's filled shapes
    cover, by each shape's fill rule."""
    import svgelements as se

    centres = (np.arange(n) + 0.5) * size / n
    out = np.zeros((n, n), dtype=bool)
    for el in se.SVG.parse(str(path)).elements():
        if not isinstance(el, se.Shape) or el.fill is None or el.fill.value is None:
            continue
        rings = []
        for sub in se.Path(el).as_subpaths():
            pts = []
            for seg in sub:
                if isinstance(seg, se.Move) or seg.start is None:
                    continue
                k = 2 if isinstance(seg, se.Line | se.Close) else 48
                pts += [(p.x, p.y) for p in (seg.point(t) for t in np.linspace(0, 1, k)[:-1])]
            if len(pts) >= 3:
                rings.append(np.asarray(pts))  # closed by the fill, z or not
        if not rings:
            continue
        a = np.concatenate(rings)
        b = np.concatenate([np.roll(r, -1, axis=0) for r in rings])
        winding = np.zeros((n, n), dtype=int)
        for row, y in enumerate(centres):
            up = (a[:, 1] <= y) & (b[:, 1] > y)
            down = (a[:, 1] > y) & (b[:, 1] <= y)
            cross = up | down
            t = (y - a[cross, 1]) / (b[cross, 1] - a[cross, 1])
            x = a[cross, 0] + t * (b[cross, 0] - a[cross, 0])
            sign = np.where(up[cross], 1, -1)
            order = np.argsort(x)
            cum = np.concatenate([[0], np.cumsum(sign[order])])
            winding[row] = cum[np.searchsorted(x[order], centres)]
        rule = str(el.values.get("fill-rule") or "nonzero")
        out |= winding % 2 == 1 if rule == "evenodd" else winding != 0
    return out


def region_pixels(found, n: int = PIXELS, size: float = 24.0) -> np.ndarray:
    import shapely

    centres = (np.arange(n) + 0.5) * size / n
    x, y = np.meshgrid(centres, centres)
    geometry = shapely.union_all([r.geometry for r in found])
    return shapely.contains_xy(geometry, x, -y)  # the reader's y is up


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max((a | b).sum(), 1))


def test_the_icons_are_the_sample_the_readme_describes():
    assert len(ICONS) == 50


@pytest.mark.parametrize("icon", ICONS, ids=[p.stem for p in ICONS])
def test_an_icons_region_is_what_a_scanline_fill_of_it_covers(icon):
    assert iou(region_pixels(regions(icon)), scanline_fill(icon)) >= 0.99


@pytest.mark.parametrize("icon", ICONS, ids=[p.stem for p in ICONS])
def test_an_icons_part_is_the_outline_of_its_largest_piece(icon):
    import shapely

    part, notes = read_part(icon)
    pieces = [p for r in regions(icon) for p, _ in r.pieces]
    enclosed = [shapely.Polygon(p.exterior) for p in pieces]
    mine = shapely.Polygon(part.vertices)
    assert mine.area == pytest.approx(max(e.area for e in enclosed), rel=1e-9)
    assert min(mine.symmetric_difference(e).area for e in enclosed) <= 1e-9 * mine.area
    assert all(c.source for c in fc.optimal_grasp(part, time_limit=2.0).contacts)


def test_the_icons_solve_and_their_contacts_name_the_path_and_segment():
    solved = 0
    for icon in ICONS[::5]:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", fc.GeometryWarning)
            grasp = fc.optimal_grasp(read_part(icon)[0], time_limit=2.0)
        solved += grasp.form_closure
        for c in grasp.contacts:
            assert c.source.startswith("shape 1"), c.source
            kinds = ("line", "bezier", "arc", "close", "closing line")
            assert any(k in c.source for k in kinds), c.source
    assert solved == len(ICONS[::5])


# --- SVGs written by hand, one of each kind an icon set or drawing program writes -------------


def sources(part: fc.Polygon) -> list:
    """The file source of every input edge of the part."""
    return [src for piece in part.pieces for _, src, _, _ in piece]


def svg(tmp_path, body: str, size: float = 24.0, name: str = "x.svg") -> Path:
    path = tmp_path / name
    path.write_text(
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{size}" height="{size}" '
        f'viewBox="0 0 {size} {size}">{body}</svg>'
    )
    return path


def test_a_filled_subpath_without_z_is_closed_by_the_fill(tmp_path):
    part, notes = read_part(svg(tmp_path, '<path d="M2 2 L20 2 L20 12 L2 12"/>'))
    assert part.area == pytest.approx(180.0)
    assert len(part.edges) == 4
    assert any("closing line" in s.entity for s in sources(part))
    # a subpath that ends where it starts, without z (the outer oval of an icon), is one too
    ring = "M12 2 A10 10 0 1 1 11.999 2"  # ends 0.001 from its start: the designer's rounding
    part, notes = read_part(svg(tmp_path, f'<path d="{ring} M12 8 L14 12 L10 12 Z"/>'))
    assert part.area == pytest.approx(math.pi * 100, rel=1e-3)
    assert "1 point merged, 1 at the start (up to 0.001 apart" in notes[0]
    assert "1 hole ignored" not in notes[0]  # nonzero: the triangle inside is filled


def test_a_stroke_only_open_subpath_is_not_a_shape(tmp_path):
    open_line = '<path d="M2 2 L20 2 L20 12" fill="none" stroke="black"/>'
    with pytest.raises(PartFileError, match="no visible closed outline"):
        read_part(svg(tmp_path, open_line))
    part, _ = read_part(svg(tmp_path, open_line.replace("L20 12", "L20 12 Z")))
    assert part.area == pytest.approx(90.0)


def test_a_rounding_gap_at_the_start_is_merged_not_a_spike(tmp_path):
    # the last point 0.001 from the first: kept, the closing edge would run back along the
    # first edge (the 'intersects itself' refusal the icon set met)
    d = "M2 2 L20 2 L20 20 L2 20 L2.001 2 Z"
    part, notes = read_part(svg(tmp_path, f'<path d="{d}"/>'))
    assert len(part.edges) == 4 and part.area == pytest.approx(324.0, abs=0.02)
    assert "1 point merged, 1 at the start (up to 0.001 apart; snap 0.0015)" in notes[0]
    # the snap follows the precision the coordinates are written with, through transforms
    d6 = "M2 2 L20 2 L20 20 L2 20 L2.000001 2 Z"
    _, notes = read_part(svg(tmp_path, f'<g transform="scale(0.5)"><path d="{d6}"/></g>'))
    assert "snap 7.5e-07" in notes[0]
    # --join-tolerance applies to SVG: a gap wider than the default snap, merged when asked
    wide = "M2 2 L20 2 L20 20 L2 20 L2.05 2 Z"
    _, notes = read_part(svg(tmp_path, f'<path d="{wide}"/>'))
    assert "merged" not in notes[0]
    _, notes = read_part(svg(tmp_path, f'<path d="{wide}"/>'), join_tolerance=0.1)
    assert "1 point merged, 1 at the start (up to 0.05 apart; snap 0.1)" in notes[0]


def test_a_filled_square_with_holes_is_the_part_not_a_page_background(tmp_path):
    frame = '<path d="M0 0H24V24H0Z M6 6V18H18V6Z M9 9H15V15H9Z"/>'  # a frame and a filled core
    part, notes = read_part(svg(tmp_path, frame))
    assert part.area == pytest.approx(576.0)
    assert "1 hole ignored" in notes[0] and "background" not in notes[0]
    plain = '<rect width="24" height="24" fill="#336699"/><path d="M6 6H18V18Z"/>'
    part, notes = read_part(svg(tmp_path, plain))
    assert part.area == pytest.approx(72.0) and "1 page background skipped" in notes[0]


STAR = "M12 1 L18.5 21 L1.5 8.5 L22.5 8.5 L5.5 21 Z"  # a pentagram: a self-crossing subpath


def test_the_fill_rule_decides_the_region(tmp_path):
    # nonzero fills the whole star (its crossings become vertices); evenodd leaves the
    # pentagon in the middle empty, and five points that touch only at corners remain
    part, notes = read_part(svg(tmp_path, f'<path d="{STAR}"/>'))
    assert len(part.edges) == 10
    part, notes = read_part(svg(tmp_path, f'<path d="{STAR}" fill-rule="evenodd"/>'))
    assert len(part.edges) == 3 and "the largest of 5" in notes[0]
    # two nested squares drawn the same way round: a hole under evenodd only
    nested = "M2 2 H22 V22 H2 Z M8 8 H16 V16 H8 Z"
    for rule, area in (("nonzero", 400.0), ("evenodd", 336.0)):
        (found,) = regions(svg(tmp_path, f'<g fill-rule="{rule}"><path d="{nested}"/></g>'))
        assert found.geometry.area == pytest.approx(area)
        assert f"filled region ({rule}) of 2 subpaths" == found.filled_from


def test_a_figure_eight_is_the_region_its_fill_makes(tmp_path):
    bowtie = "M2 2 L22 22 L22 2 L2 22 Z"
    part, notes = read_part(svg(tmp_path, f'<path d="{bowtie}" fill-rule="evenodd"/>'))
    assert len(part.edges) == 3 and part.area == pytest.approx(100.0)
    assert "the largest of 2 visible closed outlines" in notes[0]


def test_transforms_on_groups_apply_to_the_region(tmp_path):
    body = '<g transform="translate(4 4)"><g transform="scale(2)"><path d="M0 0 H8 V8"/></g></g>'
    part, _ = read_part(svg(tmp_path, body, size=48))
    assert part.area == pytest.approx(128.0)
    np.testing.assert_allclose(part.vertices.min(axis=0), [4.0, -20.0])


def test_the_subpaths_of_one_element_are_one_region(tmp_path):
    # a letter O: the inner subpath is its hole, not a second outline
    o = "M2 2 H22 V22 H2 Z M6 6 V18 H18 V6 Z"
    part, notes = read_part(svg(tmp_path, f'<path id="o" d="{o}"/>'))
    assert "path 'o': the only visible closed outline" in notes[0]
    assert "1 hole ignored" in notes[0]
    # subpaths that cross: the contact sources still name the element, subpath and segment
    cross = "M2 8 H22 V16 H2 Z M8 2 H16 V22 H8 Z"
    part, notes = read_part(svg(tmp_path, f'<path id="plus" d="{cross}"/>'))
    assert len(part.edges) == 12 and part.area == pytest.approx(160 + 160 - 64)
    entities = {s.entity for s in sources(part)}
    assert all(e.startswith("path 'plus', subpath ") for e in entities), entities
