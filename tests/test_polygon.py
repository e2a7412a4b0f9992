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


def test_margin_makes_short_edges_unusable():
    p = fc.Polygon([(0, 0), (4, 0), (4.05, 0.05), (4, 1), (0, 1)])
    with pytest.warns(fc.GeometryWarning, match="not longer than twice the margin"):
        table = p.edge_table(margin=0.1)
    assert len(table) == 4
    with pytest.raises(fc.InvalidPolygon, match="margin must be"):
        p.edge_table(margin=-1)
    with pytest.raises(fc.InvalidPolygon, match="torque_scale"):
        p.edge_table(torque_scale="big")
