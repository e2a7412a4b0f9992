"""Polygon validation and simplification."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import formclosure as fc


def test_validation_errors():
    with pytest.raises(fc.InvalidPolygon, match="three"), pytest.warns(fc.GeometryWarning):
        fc.Polygon([(0, 0), (1, 0), (1, 0)])
    with pytest.raises(fc.InvalidPolygon, match="vertex 2 is .*finite"):
        fc.Polygon([(0, 0), (math.inf, 0), (1, 1)])
    with pytest.raises(fc.InvalidPolygon, match="zero area"):
        fc.Polygon([(0, 0), (1, 1), (3, 3)])
    with pytest.raises(fc.InvalidPolygon, match="intersects itself: edges E1 and E3"):
        fc.Polygon([(0, 0), (2, 2), (2, 0), (0, 2)])
    with pytest.raises(fc.InvalidPolygon, match="shape"):
        fc.Polygon([1, 2, 3])


def test_repeated_vertices_and_collinear_edges_are_simplified():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        p = fc.Polygon([(0, 0), (1, 0), (1, 0), (2, 0), (2, 1), (0, 1), (0, 0)])
    messages = " ".join(str(w.message) for w in caught)
    assert "repeated" in messages and "collinear" in messages
    assert len(p.vertices) == 4
    assert "E1+E3" in p.labels
    table = p.edge_table()
    assert len(table) == 4


def test_orientation_and_inward_normals():
    square = [(0, 0), (1, 0), (1, 1), (0, 1)]
    for verts in (square, square[::-1]):
        p = fc.Polygon(verts)
        for e in p.edges:
            mid = 0.5 * (e.start + e.end)
            assert np.linalg.norm(mid + 0.1 * e.normal - [0.5, 0.5]) < np.linalg.norm(
                mid - [0.5, 0.5]
            )


def test_the_outline_is_read_only_and_its_edge_table_follows_the_vertices():
    """The edge geometry is computed once per part, so the outline cannot change under it."""
    p = fc.Polygon([(0, 0), (3, 0), (3, 1), (1, 2), (0, 1)], center=(1.0, 0.5))
    with pytest.raises(ValueError, match="read-only"):
        p.vertices[0, 0] = 5.0
    with pytest.raises(ValueError, match="read-only"):
        p.edges[0].normal[0] = 1.0
    # the table from the cached frames equals the definition, edge by edge
    table = p.edge_table(0.1, 1.0)
    for k, (e, p0, p1) in enumerate(p.usable_edges(0.1)):
        taus = [(q - p.center)[0] * e.normal[1] - (q - p.center)[1] * e.normal[0] for q in (p0, p1)]
        assert table.labels[k] == e.label
        assert table.angles[k] == pytest.approx(math.atan2(e.normal[1], e.normal[0]) % math.tau)
        assert (table.tau_min[k], table.tau_max[k]) == pytest.approx((min(taus), max(taus)))
    # the outline position of a contact point
    source, along = p.locate("E3", (3.0 - 1.0, 1.5))
    assert source is None and along == pytest.approx(3.0 + 1.0 + math.sqrt(1.25))


def test_margin_makes_short_edges_unusable():
    p = fc.Polygon([(0, 0), (4, 0), (4.05, 0.05), (4, 1), (0, 1)])
    with pytest.warns(fc.GeometryWarning, match="margin .* at each end that is a corner"):
        table = p.edge_table(margin=0.1)
    assert len(table) == 4
    with pytest.raises(fc.InvalidPolygon, match="margin must be"):
        p.edge_table(margin=-1)
    with pytest.raises(fc.InvalidPolygon, match="torque_scale"):
        p.edge_table(torque_scale="big")


def test_contact_points_have_the_torque_asked_for_within_the_margins():
    """A contact point lies on its edge, its force (the inward normal) has the given torque
    about the centre of mass, and it is clipped to the usable part of the edge."""
    part = fc.Polygon([(0, 0), (4, 0), (4, 1), (1, 1), (1, 3), (0, 3)])
    table = part.edge_table(0.2, 1.0)
    for k, label in enumerate(table.labels):
        lo, hi = table.tau_min[k], table.tau_max[k]
        torques = [lo, 0.5 * (lo + hi), hi, hi + 1.0, lo - 1.0]
        points = part.contact_points([label] * 5, torques, 0.2, 1.0)
        np.testing.assert_array_equal(points[1], part.contact_point(label, torques[1], 0.2, 1.0))
        edge = part.edges[part.labels.index(label)]
        a = table.angles[k]
        for p, t in zip(points, torques, strict=True):
            r = p - part.center
            tau = r[0] * math.sin(a) - r[1] * math.cos(a)  # (p - c) x (cos a, sin a)
            assert tau == pytest.approx(min(max(t, lo), hi), abs=1e-12)
            along = np.dot(p - edge.start, edge.end - edge.start) / np.sum(
                (edge.end - edge.start) ** 2
            )
            assert -1e-12 <= along <= 1 + 1e-12
            u, v = edge.end - edge.start, p - edge.start
            gap = u[0] * v[1] - u[1] * v[0]  # off the edge's line
            assert gap == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(fc.InvalidPolygon, match="no edge 'E9'"):
        part.contact_points(["E1", "E9"], [0.0, 0.0])
    for margin in (-0.1, float("nan")):  # the margin is checked as edge_table checks it
        with pytest.raises(fc.InvalidPolygon, match="margin must be"):
            part.contact_points(["E1"], [0.0], margin)


def _geos_touching_pairs(v: np.ndarray) -> int:
    """How many non-adjacent pairs of edges GEOS finds touching (the reference)."""
    import shapely

    n = len(v)
    edges = shapely.linestrings(np.stack([v, np.roll(v, -1, axis=0)], axis=1))
    i, j = np.triu_indices(n, 1)
    keep = (j != i + 1) & ~((i == 0) & (j == n - 1))
    with np.errstate(all="ignore"):  # GEOS's own arithmetic at 1e300
        return int(shapely.intersects(edges[i[keep]], edges[j[keep]]).sum())


def _rounding_traps():
    """Outlines a, b, w1, c, w2 whose vertex c, a few ulps from edge ab's middle, is on the
    other side of ab's line (or on it) than orient2d in floats says, with w1 and w2 on the
    float's side: the edges w1-c and c-w2 cross or touch ab, which floats alone would miss."""
    from fractions import Fraction

    a, b = np.array([0.1, 0.3]), np.array([17.3, 24.9])

    def det(c, exact):
        x = [Fraction(t) if exact else t for t in (*a, *b, *c)]
        return (x[0] - x[4]) * (x[3] - x[5]) - (x[1] - x[5]) * (x[2] - x[4])

    normal = np.array([a[1] - b[1], b[0] - a[0]])  # det(c) grows along it
    mid, found = (a + b) / 2, 0
    for i in range(-20, 21):
        for j in range(-20, 21):
            c = mid + np.array([i, j]) * 2.0**-49
            f, e = det(c, False), det(c, True)
            if f != 0 and (e == 0 or (e > 0) != (f > 0)):
                found += 1
                out = np.sign(f) * normal
                yield np.array([a, b, c + out + (b - a) / 4, c, c + out - (b - a) / 4])
    assert found >= 2


def _outlines(rng: np.random.Generator):
    """Random outlines, simple and not, and degenerate ones: a vertex on another edge,
    collinear edges apart, touching corners, near-touching within rounding, huge and tiny."""
    for _ in range(300):
        n = int(rng.integers(3, 30))
        yield rng.normal(size=(n, 2))  # mostly self-crossing
        t = np.sort(rng.uniform(0, 2 * np.pi, n))
        r = rng.uniform(0.5, 1.5, n)
        yield np.c_[r * np.cos(t), r * np.sin(t)]  # star-shaped: simple
    yield np.array([(0, 0), (4, 0), (4, 1), (2, 0), (0, 1)], float)  # a vertex on an edge
    yield np.array([(0, 0), (4, 0), (4, 1), (2, 1e-17), (0, 1)], float)  # within rounding
    yield np.array([(0, 0), (4, 0), (4, 1), (2, -1e-17), (0, 1)], float)
    yield np.array([(0, 0), (1, 0), (1, 1), (2, 1), (2, 2), (1, 2), (1, 1), (0, 1)], float)
    yield np.array([(0, 0), (3, 0), (3, 1), (2, 1), (2, 0.5), (1, 0.5), (1, 1), (0, 1)])
    yield np.array([(0, 0), (1, 0), (1, 1), (3, 1), (3, 0), (4, 0), (4, 2), (0, 2)], float)
    yield from _rounding_traps()
    square = np.array([(0, 0), (1, 0), (1, 1), (0, 1)], float)
    for scale in (1e-300, 1e-150, 1e150, 1e300):
        yield square * scale
        yield np.array([(0, 0), (2, 2), (2, 0), (0, 2)], float) * scale


def test_the_apart_filter_never_passes_an_outline_that_geos_finds_touching():
    """The pairwise filter before GEOS says "apart" only where GEOS finds no touching pair,
    and it does pass the simple random outlines (it is not always False)."""
    from formclosure.geometry.polygon import _certainly_apart, _first_self_intersection

    rng = np.random.default_rng(17)
    passed = touching = 0
    for v in _outlines(rng):
        hits = _geos_touching_pairs(v)
        touching += hits > 0
        if _certainly_apart(v):
            passed += 1
            assert hits == 0, v
        with np.errstate(all="ignore"):
            assert (_first_self_intersection(v) is None) == (hits == 0), v
    assert passed >= 300 and touching >= 200


def _outline_steps(parts):
    """The edge tables, piece tables and contact points of ``parts`` on the backend in use."""
    from formclosure.geometry import fixture

    out = []
    for part in parts:
        for share, scale in ((0.0, "radius"), (0.004, "radius"), (0.01, 1.0)):
            margin = share * part.radius()
            t = part.edge_table(margin, scale)
            rows = np.array([t.angles, t.tau_min, t.tau_max, t.distances])
            # torques across each range and past its ends (the points are clipped to them)
            k = np.arange(len(t)) % len(t)
            tau = t.tau_min + np.linspace(-0.2, 1.2, len(t)) * (t.tau_max - t.tau_min)
            strided = np.repeat(tau, 2)[::2]  # (not contiguous: as a column of a table is)
            points = part.contact_points([t.labels[j] for j in k], strided, margin, scale)
            lo, hi = part.vertices.min(axis=0), part.vertices.max(axis=0)
            zone = (*lo - 1, *(0.6 * lo + 0.4 * hi))  # a corner of the part's box kept out
            limits = fixture.constraints(part, [zone], None, None)
            pieces = fixture.piece_table(part, margin, scale, limits)
            spans = [pieces.spans[j] for j in range(len(pieces))]
            mid = 0.5 * (pieces.tau_min + pieces.tau_max)
            kept = part.contact_points(list(pieces.edges), mid, margin, scale, spans)
            piece_rows = np.array([pieces.angles, pieces.tau_min, pieces.tau_max])
            out.append((t.labels, rows, points, pieces.labels, piece_rows, kept))
    return out


def test_the_compiled_outline_steps_follow_the_numpy_reference(monkeypatch):
    """The edge table's rows, the piece table's and the contact points (edges, pieces), on
    random stars from 1e-3 to 1e6 across and on parts read from files, alike to 1e-12."""
    from formclosure.geometry.samples import random_polygon
    from formclosure.readers import read_part

    rng = np.random.default_rng(8)
    parts = [fc.Polygon(random_polygon(rng, n, convex=False, scale=s)) for n, s in
             ((6, 1.0), (40, 1e6), (90, 1e-3))]  # fmt: skip
    parts += [read_part(f"examples/{name}")[0] for name in ("bracket.dxf", "plate.svg")]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fc.GeometryWarning)
        monkeypatch.setenv("FORMCLOSURE_BACKEND", "numpy")
        want = _outline_steps(parts)
        monkeypatch.setenv("FORMCLOSURE_BACKEND", "compiled")
        got = _outline_steps(parts)
    for w, g in zip(want, got, strict=True):
        assert w[0] == g[0] and w[3] == g[3]  # the same rows
        for a, b in zip(w[1:], g[1:], strict=True):
            if isinstance(a, tuple):
                continue
            scale = np.maximum(np.abs(a), 1.0) if a.shape == b.shape else 1.0
            assert a.shape == b.shape and np.all(np.abs(a - b) <= 1e-12 * scale)


def test_the_compiled_outline_says_the_same_of_torques_too_large(monkeypatch):
    part = fc.Polygon(np.array([(0, 0), (4, 0), (4, 3), (0, 3)]) * 1e151)
    for backend in ("numpy", "compiled"):
        monkeypatch.setenv("FORMCLOSURE_BACKEND", backend)
        with pytest.raises(fc.InvalidPolygon, match=r"the torques reach 2e\+151 \(at most"):
            part.edge_table(0.0, 1.0)


def test_the_compiled_contact_points_broadcast_as_the_reference_does(monkeypatch):
    """One torque for every contact, as NumPy broadcasts it; torques or spans of another
    length than the labels are NumPy's ValueError on both backends, and rows of edges the part
    does not have an IndexError (the compiled kernels read by row: never past an end)."""
    part = fc.Polygon([(0, 0), (0, 1), (1.2, 1.3), (1.7, 2.6), (2.2, 1.8), (1.7, 0.5),
                       (3.6, -0.8), (0.8, -0.8)])  # fmt: skip
    got = {}
    for backend in ("numpy", "compiled"):
        monkeypatch.setenv("FORMCLOSURE_BACKEND", backend)
        got[backend] = part.contact_points(["E1", "E2", "E5"], 0.1)
        with pytest.raises(ValueError, match="broadcast"):
            part.contact_points(["E1", "E2", "E3"], [0.1, 0.2])
        with pytest.raises(ValueError, match="broadcast"):
            part.contact_points(["E1", "E2"], [0.1, 0.2], spans=[(0.0, 0.1)] * 3)
        with pytest.raises(IndexError):  # (rows of edges the part does not have)
            part.table_rows([0, 8], np.zeros((2, 2)), np.ones((2, 2)), 1.0)
    np.testing.assert_allclose(got["compiled"], got["numpy"], rtol=1e-12, atol=1e-12)
    assert got["numpy"].shape == (3, 2)
