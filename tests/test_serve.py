"""``formclosure serve``'s HTTP API, on a real server (uvicorn on a free loopback port) with
httpx: the answers equal the command line's, the errors are one-line 4xx, the limits hold,
concurrent solves are right and a tab's solve in flight is cancelled."""

from __future__ import annotations

import contextlib
import io
import json
import socket
import tempfile
import threading
import time
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import formclosure as fc
from formclosure.app.cli import main
from formclosure.readers import read_part

httpx = pytest.importorskip("httpx")
serving = pytest.importorskip("formclosure.app.serve")
pytest.importorskip("uvicorn")

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "examples" / "paper_object.json"
BRACKET = ROOT / "examples" / "bracket.dxf"


def star_file(folder: Path, n: int = 2000) -> Path:
    """The near-circular star of issue 47 (68 s to prove on one thread): a slow solve."""
    rng = np.random.default_rng(2000)
    theta = np.sort(rng.uniform(0.0, 2.0 * np.pi, n))
    r = 1.0 + 0.3 * rng.uniform(size=n)
    path = folder / "star.json"
    path.write_text(json.dumps({"vertices": np.c_[r * np.cos(theta), r * np.sin(theta)].tolist()}))
    return path


@contextlib.contextmanager
def running(**settings):
    server = serving.serve("127.0.0.1", 0, serving.Settings(**settings), block=False, quiet=True)
    try:
        yield server
    finally:
        server.stop()


@pytest.fixture(scope="module")
def server():
    with running() as s:
        yield s


def post(url: str, path: Path, fields=(), name: str | None = None, timeout: float = 60.0):
    with open(path, "rb") as f:
        files = {"part": (name or path.name, f.read())}
    data: dict[str, list[str]] = {}
    for key, value in fields:  # (a field given twice: both values)
        data.setdefault(key, []).append(value)
    return httpx.post(f"{url}/api/solve", data=data, files=files, timeout=timeout)


def cli_document(*args) -> dict:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        assert main(["solve", *map(str, args), "--json", "--quiet"]) == 0
    return json.loads(out.getvalue())


def test_the_answer_is_the_command_lines_document(server):
    fields = [("margin", "0.05"), ("keep_out", "-1,-1,0.5,0.5"), ("fixed", "0,0.5"),
              ("torque_scale", "1")]  # fmt: skip
    got = post(server.url, PAPER, fields)
    assert got.status_code == 200, got.text
    doc = got.json()
    want = cli_document(
        PAPER, "--margin", "0.05", "--keep-out=-1,-1,0.5,0.5", "--fix", "0,0.5",
        "--torque-scale", "1", "--time-limit", "10",
    )  # fmt: skip
    assert doc["part"] == "paper_object.json"
    assert {k: v for k, v in doc.items() if k != "part"} == {
        k: v for k, v in want.items() if k != "part"
    }
    assert doc["form_closure"] and any(c["fixed"] for c in doc["contacts"])
    notes = json.loads(got.headers["X-Formclosure-Notes"])
    assert isinstance(notes, list)


def test_friction_and_contacts_as_fields(server):
    doc = post(server.url, BRACKET, [("friction", "0.3"), ("contacts", "3")]).json()
    part, _ = read_part(BRACKET)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        want = fc.optimal_grasp(part, friction=0.3, contacts=3, time_limit=10)
    assert doc["contact_count"] == 3 and doc["status"] == want.status
    assert doc["quality"] == pytest.approx(want.quality, abs=1e-9)
    assert all(c["forces"] is not None for c in doc["contacts"])


def test_the_report_the_views_and_the_document_of_a_result(server):
    got = post(server.url, BRACKET, [("margin", "1")])
    key = got.headers["X-Formclosure-Result"]
    page = httpx.get(f"{server.url}/api/results/{key}/report")
    assert page.status_code == 200 and "attachment" in page.headers["content-disposition"]
    assert f"{got.json()['quality']:.7f}" in page.text
    assert "formclosure solve bracket.dxf --margin 1 --time-limit 10" in page.text
    assert "<script" not in page.text and "http://" not in page.text.replace(
        "http://www.w3.org", ""
    )
    views = httpx.get(f"{server.url}/api/results/{key}/views").json()["views"]
    assert len(views) == 2 and all(v.lstrip().startswith("<svg") for v in views)
    assert httpx.get(f"{server.url}/api/results/{key}").json() == got.json()
    missing = httpx.get(f"{server.url}/api/results/nothing/report")
    assert missing.status_code == 404 and "solve again" in missing.json()["error"]


def test_the_part_as_read_for_drawing(server):
    with open(BRACKET, "rb") as f:
        got = httpx.post(
            f"{server.url}/api/part", data={"margin": "0.5"}, files={"part": ("b.dxf", f.read())}
        )
    doc = got.json()
    part, _ = read_part(BRACKET)
    assert doc["kind"] == "outline" and len(doc["edges"]) == len(part.edges)
    assert np.allclose(doc["vertices"], part.vertices) and np.allclose(doc["center"], part.center)
    unusable = [e for e in doc["edges"] if e["usable"] is None]
    assert len(unusable) == 8  # the short chords of the arcs (the note says so)
    assert any("margin 0.5" in n for n in doc["notes"])


def test_a_solid_is_solved_and_drawn(server):
    solid = ROOT / "examples" / "bracket_3d.stl"
    got = post(server.url, solid, [("margin", "1"), ("time_limit", "3"), ("contacts", "7")])
    assert got.status_code == 200, got.text
    doc = got.json()
    assert doc["kind"] == "solid" and doc["contact_count"] == 7 and doc["form_closure"]
    views = httpx.get(f"{server.url}/api/results/{got.headers['X-Formclosure-Result']}/views")
    assert views.json()["views"][0].count("<svg") >= 1
    fields = [("margin", "1"), ("time_limit", "1"), ("friction", "0.5"), ("cone_edges", "6")]
    fingers = post(server.url, solid, [*fields, ("contacts", "3")]).json()
    assert fingers["contact_count"] == 3 and fingers["cone_edges"] == 6
    assert all(len(c["forces"]) == 6 for c in fingers["contacts"])


@pytest.mark.parametrize(
    "fields, message",
    [
        ([("margin", "abc")], "field 'margin': expected a number, got 'abc'"),
        ([("margin", "-1")], "field 'margin': expected a non-negative length"),
        ([("friction", "-0.1")], "field 'friction': friction must be a finite number >= 0"),
        ([("contacts", "5")], "field 'contacts': expected 2, 3, 4 or 7 contacts"),
        ([("contacts", "7")], "paper_object.json: contacts must be 2, 3 or 4, got 7"),
        ([("keep_out", "1,2,3")], "field 'keep_out': expected XMIN,YMIN,XMAX,YMAX"),
        ([("fixed", "1,2")], "paper_object.json: fixed contact (1, 2) is 0.438 off the outline"),
        ([("colour", "red")], "unknown field 'colour'; the fields are part, tab, margin"),
        ([("margin", "1"), ("margin", "2")], "field 'margin' is given 2 times"),
        ([("time_limit", "1000")], "above this server's limit of 120 s"),
    ],
)
def test_a_bad_option_is_a_400_with_one_line(server, fields, message):
    got = post(server.url, PAPER, fields)
    assert got.status_code == 400, got.text
    error = got.json()["error"]
    assert message in error and "\n" not in error and "Traceback" not in error


def test_bad_files_are_a_400_with_the_readers_message(server, tmp_path):
    broken = tmp_path / "broken.dxf"
    broken.write_text("0\nSECTION\n2\nENTITIES\n0\nLINE\n8\n0\n10\nnot a number\n")
    got = post(server.url, broken)
    assert got.status_code == 400 and got.json()["error"].startswith("broken.dxf: ")
    bomb = tmp_path / "bomb.svg"  # entity expansion (defusedxml refuses it)
    bomb.write_text(
        '<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY a "aaaaaaaaaa">'
        '<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]>'
        '<svg xmlns="http://www.w3.org/2000/svg"><text>&b;</text></svg>'
    )
    got = post(server.url, bomb)
    assert got.status_code == 400 and got.json()["error"].startswith("bomb.svg: ")
    for name, message in [
        ("part.exe", "unknown part file type '.exe'"),
        ("../../etc/passwd.json", "passwd.json: "),  # (the name without its directories)
    ]:
        got = post(server.url, PAPER, name=name)
        if message.startswith("unknown"):
            assert got.status_code == 400 and message in got.json()["error"]
        else:
            assert got.status_code == 200 and got.json()["part"] == "passwd.json"
    no_file = httpx.post(f"{server.url}/api/solve", data={"margin": "1"}, files={"x": b""})
    assert no_file.status_code == 400
    assert httpx.post(f"{server.url}/api/solve", json={}).status_code == 400
    assert httpx.get(f"{server.url}/api/solve").status_code == 405


def test_uploads_above_the_limit_are_a_413(server):
    big = b"x" * (25 * 1024 * 1024)
    got = httpx.post(f"{server.url}/api/solve", files={"part": ("big.dxf", big)}, timeout=60)
    assert got.status_code == 413 and "at most 20 MB" in got.json()["error"]

    def chunks():  # no Content-Length: counted as it streams in
        for _ in range(25):
            yield b"y" * (1024 * 1024)

    got = httpx.post(
        f"{server.url}/api/solve",
        content=chunks(),
        headers={"content-type": "multipart/form-data; boundary=zz"},
        timeout=60,
    )
    assert got.status_code == 413


def test_twenty_concurrent_solves_all_answer_correctly(server):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        want = fc.optimal_grasp(read_part(PAPER)[0], margin=0.05)
    with ThreadPoolExecutor(20) as pool:
        answers = list(pool.map(lambda _: post(server.url, PAPER, [("margin", "0.05")]), range(20)))
    assert [a.status_code for a in answers] == [200] * 20
    for a in answers:
        doc = a.json()
        assert doc["status"] == "optimal" and doc["quality"] == want.quality
        assert doc["edges"] == [c.label for c in want.contacts]


def test_a_newer_solve_of_the_tab_cancels_the_one_in_flight(server, tmp_path):
    star = star_file(tmp_path)
    first = {}

    def slow():
        first["answer"] = post(server.url, star, [("tab", "T"), ("time_limit", "60")])

    thread = threading.Thread(target=slow)
    thread.start()
    info = {}
    for _ in range(300):  # the progress of the tab's solve, as the page polls it
        info = httpx.get(f"{server.url}/api/progress", params={"tab": "T"}).json()
        if info.get("quality", 0) > 0:
            break
        time.sleep(0.05)
    assert info["state"] == "running" and info["upper_bound"] >= info["quality"] > 0
    start = time.perf_counter()
    second = post(server.url, PAPER, [("tab", "T")])
    thread.join(timeout=20)
    assert not thread.is_alive(), "the replaced solve went on"
    assert time.perf_counter() - start < 20
    assert second.status_code == 200 and second.json()["status"] == "optimal"
    assert first["answer"].status_code == 409
    assert "a newer solve from the same tab" in first["answer"].json()["error"]
    assert httpx.get(f"{server.url}/api/progress", params={"tab": "T"}).json() == {"state": "idle"}


def test_a_cancel_and_a_browser_going_away_stop_the_solve(server, tmp_path):
    star = star_file(tmp_path)
    answer = {}
    thread = threading.Thread(
        target=lambda: answer.setdefault("r", post(server.url, star, [("tab", "C")]))
    )
    thread.start()
    for _ in range(300):
        if httpx.get(f"{server.url}/api/progress", params={"tab": "C"}).json()["state"] != "idle":
            break
        time.sleep(0.05)
    assert httpx.post(f"{server.url}/api/cancel", data={"tab": "C"}).json() == {"cancelled": True}
    thread.join(timeout=20)
    assert answer["r"].status_code == 409
    assert httpx.post(f"{server.url}/api/cancel", data={"tab": "C"}).json() == {"cancelled": False}
    # a client that goes away: its solve ends (nothing left in flight) long before its limit
    with pytest.raises(httpx.TimeoutException):
        post(server.url, star, [("time_limit", "60")], timeout=1.0)
    for _ in range(100):
        if server.solves.pending == 0:
            break
        time.sleep(0.1)
    assert server.solves.pending == 0


def test_every_solve_has_the_servers_time_limit(tmp_path):
    with running(time_limit=1.0) as s:
        start = time.perf_counter()
        doc = post(s.url, star_file(tmp_path)).json()
        assert time.perf_counter() - start < 15
    assert doc["status"].startswith("time limit") and doc["gap"] > 0


def test_a_full_queue_is_a_503(tmp_path):
    star = star_file(tmp_path)
    with running(workers=1, max_queue=1) as s:
        thread = threading.Thread(target=lambda: post(s.url, star, [("tab", "Q")]))
        thread.start()
        for _ in range(300):
            if s.solves.pending:
                break
            time.sleep(0.02)
        busy = post(s.url, PAPER)
        assert busy.status_code == 503 and busy.json()["error"].startswith("busy: ")
        httpx.post(f"{s.url}/api/cancel", data={"tab": "Q"})
        thread.join(timeout=20)
        assert post(s.url, PAPER).status_code == 200


def test_nothing_is_left_in_the_temporary_directory(server):
    before = set(Path(tempfile.gettempdir()).glob("formclosure-serve-*"))
    post(server.url, PAPER)
    post(server.url, ROOT / "tests" / "test_serve.py", name="x.dxf")  # (an error)
    assert set(Path(tempfile.gettempdir()).glob("formclosure-serve-*")) == before


def test_the_page_and_its_files_are_served(server):
    page = httpx.get(server.url + "/")
    assert page.status_code == 200 and "/static/app.js" in page.text
    for name in ("app.js", "style.css"):
        assert httpx.get(f"{server.url}/static/{name}").status_code == 200
    script = httpx.get(f"{server.url}/static/app.js").text
    elsewhere = script.replace("http://www.w3.org/2000/svg", "")  # (the SVG namespace)
    assert "http://" not in elsewhere and "https://" not in elsewhere  # nothing from elsewhere
    assert httpx.get(f"{server.url}/api/settings").json()["time_limit"] == 10


def test_the_command_says_in_one_line_when_the_port_is_taken(capsys):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen(1)
        port = taken.getsockname()[1]
        assert main(["serve", "--port", str(port)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"formclosure: cannot listen on 127.0.0.1:{port}: ")
    assert "\n" not in err
    assert main(["serve", "--port", "70000"]) == 2
    assert main(["serve", "--time-limit", "0"]) == 2


def test_another_host_than_loopback_is_warned_of(capsys):
    server = serving.serve("0.0.0.0", 0, serving.Settings(), block=False)
    try:
        assert httpx.get(server.url.replace("0.0.0.0", "127.0.0.1") + "/api/settings").is_success
    finally:
        server.stop()
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("formclosure: warning: serving on 0.0.0.0: anyone who can reach")
    assert err[1].startswith("formclosure: the page is at http://0.0.0.0:")
