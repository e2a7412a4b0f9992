"""Results that show themselves: Jupyter's rich display, the tour notebook, the HTML report
(in a real browser where the machine has one)."""

from __future__ import annotations

import html.parser
import json
import os
import re
import shutil
import subprocess
import sys
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import formclosure as fc
from conftest import run
from formclosure.display.picture import COLOURS

ROOT = Path(__file__).resolve().parent.parent
PAPER = json.loads((ROOT / "examples" / "paper_object.json").read_text())["vertices"]
SVG = "{http://www.w3.org/2000/svg}"


@pytest.fixture(scope="module")
def paper():
    return fc.Polygon(PAPER)


def svg_root(text: str) -> ET.Element:
    root = ET.fromstring(text)
    assert root.tag == f"{SVG}svg"
    return root


def svgs_in(text: str) -> list[ET.Element]:
    return [svg_root(s) for s in re.findall(r"<svg.*?</svg>", text, flags=re.S)]


def contact_marks(root: ET.Element) -> int:
    red = COLOURS["contact"]
    return sum(1 for c in root.iter(f"{SVG}circle") if c.get("fill") == red)


def test_a_polygon_draws_itself_as_svg(paper):
    root = svg_root(paper._repr_svg_())
    (outline,) = [p for p in root.iter(f"{SVG}polygon") if p.get("fill") == "#eeeeee"]
    assert len(outline.get("points").split()) == len(PAPER)
    assert len(list(root.iter(f"{SVG}line"))) >= len(PAPER)  # usable edges, the centre


def test_a_grasp_shows_its_contacts_q_status_and_gap(paper):
    grasp = fc.optimal_grasp(paper, margin=0.05)
    text = grasp._repr_html_()
    views = svgs_in(text)
    assert len(views) == 3  # the part, force space, wrench space
    assert contact_marks(views[0]) == 4 and contact_marks(views[2]) == 4
    for c in grasp.contacts:
        assert f">{c.label}<" in text
    assert f"Q {grasp.quality:.7g}, optimal, gap" in text
    # without a grasp: the status says why
    none = fc.optimal_grasp(fc.EdgeTable([0.0, 0.5, 1.0], [-1.0] * 3, [1.0] * 3))  # a half-plane
    html = none._repr_html_()  # (the status says why, once)
    assert none.status in html and "no form closure: no form-closure" not in html


def test_keep_out_zones_and_fixed_contacts_are_drawn(paper):
    fixed = fc.optimal_grasp(paper, margin=0.05).contacts[0].point
    grasp = fc.optimal_grasp(paper, margin=0.05, keep_out=[(3, -1, 4, 0)], fixed=[fixed])
    (part_view, *_) = svgs_in(grasp._repr_html_())
    hatched = [p for p in part_view.iter(f"{SVG}polygon") if p.get("fill") == "url(#fc-hatch)"]
    assert len(hatched) == 1
    assert len(list(part_view.iter(f"{SVG}rect"))) == 1  # the fixed contact's box


def test_edge_results_batches_and_tolerances_show_tables(paper, fig6):
    r = fc.edge_optimal(fig6, ["E6", "E1", "E7", "E4"])
    text = r._repr_html_()
    assert len(svgs_in(text)) == 2 and f"Q {r.quality:.7g}" in text
    b = fc.edge_optimal_many(fig6, [("E2", "E8", "E5", "E6"), ("E6", "E1", "E7", "E4")])
    assert "2 edge sets, 2 with closure" in b._repr_html_()
    grasp = fc.optimal_grasp(paper, margin=0.05)
    worst = fc.worst_case_quality(paper, grasp, 0.05)
    assert f"worst-case Q {worst.quality:.7g}" in worst._repr_html_()
    regions = fc.contact_regions(paper, grasp, 0.5)
    assert f"{regions.tolerance:.6g}" in regions._repr_html_()
    rows = fc.solve_many([ROOT / "examples" / "paper_object.json", ROOT / "examples" / "plate.svg"])
    assert "2 parts, 2 solved" in rows._repr_html_() and isinstance(rows, list)


def test_display_imports_no_matplotlib():
    probe = (
        "import sys, formclosure as fc\n"
        f"p = fc.Polygon({PAPER!r})\n"
        "p._repr_svg_(); fc.optimal_grasp(p, 0.05)._repr_html_()\n"
        "print('matplotlib' in sys.modules)"
    )
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert done.stdout.strip() == "False", done.stderr


class _Page(html.parser.HTMLParser):
    """What an HTML report holds: its tables' rows and every address it names."""

    def __init__(self) -> None:
        super().__init__()
        self.tables: list[list[list[str]]] = []
        self.addresses: list[str] = []
        self.scripts = 0
        self._cell: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        for k, v in attrs:
            if k in ("href", "src", "xlink:href") and v and not v.startswith("#"):
                self.addresses.append(v)
        if tag == "table":
            self.tables.append([])
        elif tag == "tr":
            self.tables[-1].append([])
        elif tag in ("td", "th"):
            self._cell = []
        elif tag == "script":
            self.scripts += 1

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self.tables[-1][-1].append("".join(self._cell).strip())
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


def report_of(path: Path) -> _Page:
    page = _Page()
    page.feed(path.read_text(encoding="utf-8"))
    return page


def test_solve_html_is_one_self_contained_report(tmp_path):
    out = tmp_path / "report.html"
    part = ROOT / "examples" / "bracket.dxf"
    done = run(
        "solve",
        part,
        "--margin",
        "1",
        "--regions",
        "0.5",
        "--html",
        out,
        "--quiet",
        "--keep-out",
        "65,-5,90,5",
    )
    assert done.returncode == 0, done.stderr
    text = out.read_text(encoding="utf-8")
    page = report_of(out)
    assert page.addresses == [] and page.scripts == 0
    assert "http://" not in text and "https://" not in text  # nothing to fetch
    contacts = page.tables[0]
    assert contacts[0][:3] == ["edge", "point", "normal"] and len(contacts) == 5
    doc = json.loads(
        run("solve", part, "--margin", "1", "--json", "--quiet", "--keep-out", "65,-5,90,5").stdout
    )
    assert [row[0] for row in contacts[1:]] == doc["edges"]
    assert [row[5] for row in contacts[1:]] == [c["source"] for c in doc["contacts"]]
    assert f"Q = {doc['quality']:.7f}, optimal" in text
    assert "Contact regions" in text and "Constraints" in text
    assert "formclosure solve" in text and "--html" in text  # the command that made it
    assert len(re.findall(r"<svg", text)) == 3


def test_batch_html_writes_a_report_per_part_and_an_index(tmp_path):
    parts = tmp_path / "parts"
    parts.mkdir()
    for name in ("paper_object.json", "plate.svg"):
        shutil.copy(ROOT / "examples" / name, parts)
    (parts / "broken.json").write_text("{")
    reports = tmp_path / "reports"
    done = run(
        "batch", parts, "--out", tmp_path / "r.csv", "--workers", "1", "--html", reports, "--quiet"
    )
    assert done.returncode == 1, done.stderr  # the broken file is an error row
    index = report_of(reports / "index.html")
    links = index.addresses
    assert len(links) == 2 and all((reports / a).exists() for a in links)
    assert len(index.tables[0]) == 4  # a header and the three parts
    for a in links:
        page = report_of(reports / a)
        assert len(page.tables[0]) == 5 and page.addresses == []


def _chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


BROWSER_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
]


@pytest.mark.skipif(
    _chromium() is None,
    reason="no chromium on this machine (make test installs Debian's chromium when it runs "
    "as root on Debian; otherwise install it to run this test)",
)
def test_a_real_browser_renders_the_report(tmp_path):
    from PIL import Image

    out = tmp_path / "report.html"
    done = run(
        "solve",
        ROOT / "examples" / "paper_object.json",
        "--margin",
        "0.05",
        "--html",
        out,
        "--quiet",
    )
    assert done.returncode == 0, done.stderr
    shot = tmp_path / "shot.png"
    common = [_chromium(), *BROWSER_FLAGS, f"--user-data-dir={tmp_path / 'profile'}"]
    env = {**os.environ, "HOME": str(tmp_path)}
    subprocess.run(
        [*common, "--window-size=1200,1400", f"--screenshot={shot}", out.as_uri()],
        capture_output=True,
        timeout=120,
        env=env,
        check=True,
    )
    image = np.asarray(Image.open(shot).convert("RGB"), dtype=float)
    assert image.std() > 10  # not blank
    red = (image[..., 0] > 180) & (image[..., 1] < 80) & (image[..., 2] < 80)
    assert red.sum() > 50  # the contacts and their normals, drawn
    dom = subprocess.run(
        [*common, "--dump-dom", out.as_uri()],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
        check=True,
    ).stdout
    page = _Page()
    page.feed(dom)
    assert page.tables and len(page.tables[0]) == 5  # the contact table, as the browser built it
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        grasp = fc.optimal_grasp(fc.Polygon(PAPER), margin=0.05)
    assert [row[0] for row in page.tables[0][1:]] == [c.label for c in grasp.contacts]
