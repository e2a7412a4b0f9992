"""The page of ``formclosure serve`` in a real browser: Playwright driving Debian's chromium
(``make test`` installs it) against a server on a free loopback port.  A designer drops the
bracket, drags contacts, draws a keep-out zone and changes options; every answer on the page
equals ``optimal_grasp`` with the same inputs."""

from __future__ import annotations

import base64
import json
import os
import shutil
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

import formclosure as fc
from formclosure.readers import read_part
from test_serve import running, star_file

ROOT = Path(__file__).resolve().parent.parent
BRACKET = ROOT / "examples" / "bracket.dxf"
PAPER = ROOT / "examples" / "paper_object.json"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
SHOT = os.environ.get("FORMCLOSURE_SCREENSHOT")  # make screenshot: docs/serve.png

pytestmark = [
    pytest.mark.skipif(
        CHROMIUM is None,
        reason="no chromium on this machine (make test installs Debian's chromium when it "
        "runs as root on Debian; otherwise install it to run these tests)",
    ),
    pytest.mark.filterwarnings("ignore::formclosure.GeometryWarning"),
]
playwright = pytest.importorskip("playwright.sync_api")


@pytest.fixture(scope="module")
def server():
    with running() as s:
        yield s


@pytest.fixture(scope="module")
def browser():
    with playwright.sync_playwright() as p:
        # Playwright's own browser download is not used: the system's chromium
        b = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--disable-gpu"])
        yield b
        b.close()


@pytest.fixture
def page(browser, server):
    context = browser.new_context(viewport={"width": 1360, "height": 900}, accept_downloads=True)
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(server.url + "/")
    yield page
    context.close()
    assert errors == []  # no script error on the page


def drop(page, path: Path, name: str | None = None) -> None:
    """Drop a file on the page as a person does (a drop event carrying the file)."""
    data = base64.b64encode(path.read_bytes()).decode()
    page.evaluate(
        """([name, data]) => {
            const bytes = Uint8Array.from(atob(data), (c) => c.charCodeAt(0));
            const transfer = new DataTransfer();
            transfer.items.add(new File([bytes], name));
            const target = document.getElementById("drawing");
            const event = (kind) => new DragEvent(kind, {dataTransfer: transfer, bubbles: true});
            target.dispatchEvent(event("dragover"));
            target.dispatchEvent(event("drop"));
        }""",
        [name or path.name, data],
    )


def settled(page, timeout: float = 30_000) -> dict:
    """Wait until the latest request's answer is on the page; the page's state."""
    page.wait_for_function(
        "() => formclosure.sequence > 0 && formclosure.shown === formclosure.sequence",
        timeout=timeout,
    )
    return page.evaluate("() => ({result: formclosure.result, fixed: formclosure.fixed, "
                         "zones: formclosure.zones})")  # fmt: skip


def on_screen(page, point) -> tuple[float, float]:
    """Where a point of the part is on the screen."""
    return tuple(
        page.evaluate(
            """([x, y]) => {
                const q = formclosure.view.px([x, y]);
                const svg = document.getElementById("drawing");
                const pt = svg.createSVGPoint();
                pt.x = q[0]; pt.y = q[1];
                const s = pt.matrixTransform(svg.getScreenCTM());
                return [s.x, s.y];
            }""",
            list(point),
        )
    )


def drag(page, start, end, steps: int = 12) -> None:
    """Press at part point ``start``, move to ``end`` and let go."""
    a, b = on_screen(page, start), on_screen(page, end)
    page.mouse.move(*a)
    page.mouse.down()
    for t in np.linspace(0.0, 1.0, steps)[1:]:
        page.mouse.move(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))
    page.mouse.up()


def optimum(part, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fc.optimal_grasp(part, time_limit=10, **kwargs)


def test_a_designer_drops_the_bracket_drags_locators_and_draws_a_zone(page, tmp_path):
    part, _ = read_part(BRACKET)
    drop(page, BRACKET)
    state = settled(page)
    assert page.inner_text("#status") == "optimal"
    q = float(page.get_attribute("#summary", "data-quality"))
    assert q == pytest.approx(optimum(part).quality, abs=1e-12)
    rows = page.locator("#contacts-table tbody tr")
    assert rows.count() == 4 and state["result"]["contacts"][0]["source"] in rows.first.inner_text()
    page.wait_for_function("() => document.querySelectorAll('#views svg').length === 2")

    # drag the contact on E1 along the bottom edge: it becomes a fixed locator
    first = next(c for c in state["result"]["contacts"] if c["edge"] == "E1")
    drag(page, first["point"], (60.0, 0.0))
    state = settled(page)
    assert page.inner_text("#status") == "optimal"
    (fixed,) = state["fixed"]
    assert fixed[1] == 0.0 and abs(fixed[0] - 60.0) < 1.0  # on the edge, where it was let go
    held = [c for c in state["result"]["contacts"] if c["fixed"]]
    assert len(held) == 1 and np.allclose(held[0]["point"], fixed, atol=1e-9)
    want = optimum(part, fixed=[fixed])
    assert state["result"]["quality"] == pytest.approx(want.quality, abs=1e-9)

    # a second drag fixes a second one: a free contact moved along its own edge
    other = next(c for c in state["result"]["contacts"] if not c["fixed"])
    edges = page.evaluate("() => formclosure.part.edges")
    a, b = np.array(next(e["usable"] for e in edges if e["label"] == other["edge"]))
    target = max((a + 0.25 * (b - a), a + 0.75 * (b - a)),
                 key=lambda p: np.hypot(*(p - other["point"])))  # fmt: skip
    drag(page, other["point"], target)
    state = settled(page)
    assert len(state["fixed"]) == 2 and np.hypot(*(np.subtract(state["fixed"][1], target))) < 1
    want = optimum(part, fixed=state["fixed"])
    assert state["result"]["quality"] == pytest.approx(want.quality, abs=1e-9)
    assert sum(c["fixed"] for c in state["result"]["contacts"]) == 2

    # draw a keep-out box around a free contact: the grasp is solved again without it there
    free = next(c for c in state["result"]["contacts"] if not c["fixed"])
    x, y = free["point"]
    drag(page, (x - 6.0, y - 6.0), (x + 6.0, y + 6.0))
    state = settled(page)
    (box,) = state["zones"]
    assert box[0] < x < box[2] and box[1] < y < box[3]
    for c in state["result"]["contacts"]:
        (cx, cy) = c["point"]
        assert not (box[0] < cx < box[2] and box[1] < cy < box[3])
    want = optimum(part, fixed=state["fixed"], keep_out=[box])
    assert state["result"]["quality"] == pytest.approx(want.quality, abs=1e-9)
    assert page.locator("#zone-list li").count() == 1

    # the downloads are what is on screen
    with page.expect_download() as saved:
        page.click("#download-json")
    assert json.loads(Path(saved.value.path()).read_text()) == state["result"]
    with page.expect_download() as saved:
        page.click("#download-report")
    report = Path(saved.value.path()).read_text()
    assert f"{state['result']['quality']:.7f}" in report and "--keep-out" in report
    assert saved.value.suggested_filename == "bracket-report.html"

    shot = Path(SHOT) if SHOT else tmp_path / "serve.png"
    page.wait_for_function("() => document.querySelectorAll('#views svg').length === 2")
    page.screenshot(path=str(shot))
    from PIL import Image

    image = np.asarray(Image.open(shot).convert("RGB"), dtype=float)
    assert image.std() > 10  # not blank
    red = (image[..., 0] > 180) & (image[..., 1] < 80) & (image[..., 2] < 80)
    assert red.sum() > 100  # the contacts and their normals, drawn

    # the zone removed from its list: the fixed-only grasp again
    page.click("#zone-list button")
    state = settled(page)
    want = optimum(part, fixed=state["fixed"])
    assert state["zones"] == [] and state["result"]["quality"] == pytest.approx(
        want.quality, abs=1e-9
    )


def test_the_options_are_solved_as_the_api_would(page):
    part, _ = read_part(BRACKET)
    drop(page, BRACKET)
    settled(page)
    page.select_option("#contacts", "3")
    page.fill("#friction", "0.3")
    page.dispatch_event("#friction", "change")
    state = settled(page)
    want = optimum(part, friction=0.3, contacts=3)
    assert state["result"]["contact_count"] == 3 and state["result"]["status"] == want.status
    assert state["result"]["quality"] == pytest.approx(want.quality, abs=1e-9)
    page.fill("#margin", "2")
    page.dispatch_event("#margin", "change")
    state = settled(page)
    want = optimum(part, margin=2.0, friction=0.3, contacts=3)
    assert state["result"]["quality"] == pytest.approx(want.quality, abs=1e-9)


def test_a_broken_file_shows_its_message(page, tmp_path, server):
    broken = tmp_path / "broken.dxf"
    broken.write_text("this is not a drawing\n")
    drop(page, broken)
    settled(page)
    with open(broken, "rb") as f:
        import httpx

        message = httpx.post(f"{server.url}/api/part", files={"part": ("broken.dxf", f.read())})
    assert page.inner_text("#error") == message.json()["error"]
    assert page.inner_text("#error").startswith("broken.dxf: ")
    assert page.inner_text("#status") == "error"


def test_a_new_part_cancels_the_solve_in_flight(page, server, tmp_path):
    page.fill("#time_limit", "60")
    drop(page, star_file(tmp_path))
    page.wait_for_function("() => formclosure.solving")
    page.wait_for_function("() => document.getElementById('progress').textContent.includes('Q')")
    drop(page, PAPER)
    state = settled(page)
    assert state["result"]["part"] == "paper_object.json"
    assert state["result"]["quality"] == pytest.approx(optimum(read_part(PAPER)[0]).quality)
    for _ in range(50):  # the star's solve ended (cancelled), long before its 60 s
        if server.solves.pending == 0:
            break
        time.sleep(0.1)
    assert server.solves.pending == 0


def test_a_solid_is_shown_in_its_views(page):
    page.fill("#margin", "1")
    page.fill("#time_limit", "3")
    drop(page, ROOT / "examples" / "bracket_3d.stl")
    state = settled(page)
    assert state["result"]["kind"] == "solid" and state["result"]["contact_count"] == 7
    page.wait_for_function("() => document.querySelectorAll('#solid-views svg').length >= 1")
    assert page.locator("#contacts-table tbody tr").count() == 7
