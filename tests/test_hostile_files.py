"""Hostile part files: a clear one-line error or bounded work, never a traceback or a hang."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

CASES = {
    "truncated.json": ('{"vertices": [[0, 0], [1, 0], [1, ', "invalid JSON"),
    "types.json": ('{"vertices": [[0, 0], ["a", 0], [1, 1]]}', "numbers"),
    "wrongshape.json": ('{"vertices": {"x": 1}}', "list"),
    "inf.json": ('{"vertices": [[0, 0], [1, Infinity], [1, 1]]}', "finite"),
    "edges.json": ('{"edges": [{"angle": "x", "torque": [0, 1]}]}', "numbers"),
    "list.json": ("[1, 2, 3]", "object"),
    "garbled.dxf": ("0\nSECTION\n2\nENTITIES\n0\nLWPOLYLINE\n8\n", "DXF"),
    "binary.dxf": (bytes(range(256)) * 10, "DXF"),
    "garbled.svg": ("<svg><path d='M 0 0 L 1 0 L", "SVG"),
    "xxe.svg": (
        '<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
        '<svg xmlns="http://www.w3.org/2000/svg"><path d="M 0 0 L 1 0 L 1 1 Z"/>&x;</svg>',
        "refused",
    ),
    "external.svg": (
        '<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink">'
        '<image xlink:href="http://example.invalid/x.png"/><use xlink:href="other.svg#p"/></svg>',
        "no visible closed outline",
    ),
    "bad.wkt": ("POLYGON ((0 0, 1 0", "WKT"),
    "line.wkt": ("LINESTRING (0 0, 1 0, 1 1)", "Polygon"),
    "notutf8.csv": (b"\xff\xfe\x00\x01", "UTF-8"),
    "text.csv": ("x,y\n0,0\nfoo,bar\n", "line 3"),
}


def solve_within_a_minute(path):
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "formclosure", "solve", str(path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert time.perf_counter() - start < 60
    return done


@pytest.mark.parametrize("name", sorted(CASES))
def test_hostile_file(tmp_path, name):
    content, words = CASES[name]
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    done = solve_within_a_minute(path)
    assert done.returncode == 2, (done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    assert words in lines[0] and name in lines[0]


def test_a_million_vertices_are_read_and_validated_and_more_refused_quickly(tmp_path):
    import numpy as np

    path = tmp_path / "huge.csv"
    n = 10**6
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    np.savetxt(path, np.column_stack([np.cos(t), np.sin(t)]), delimiter=",", fmt="%.9f")
    done = solve_within_a_minute(path)  # read, merged (9 digits), validated by GEOS
    assert done.returncode == 2 and "usable edges; the best-first search's group-bound" in (
        done.stderr
    ), done.stderr
    assert len(done.stderr.strip().splitlines()) == 1
    with path.open("a") as f:
        f.write("0.5,0.5\n")
    done = solve_within_a_minute(path)
    assert done.returncode == 2 and "limit is 1000000" in done.stderr, done.stderr
