"""Bad input raises a typed error that says what is wrong and where."""

from __future__ import annotations

import math

import pytest

import formclosure as fc


def test_edge_table_validation():
    with pytest.raises(fc.InvalidEdgeTable, match=r"tau_min\[1\] is nan"):
        fc.EdgeTable([0, 1, 2], [0, math.nan, 0], [1, 1, 1])
    with pytest.raises(fc.InvalidEdgeTable, match="lengths 3, 2, 3"):
        fc.EdgeTable([0, 1, 2], [0, 0], [1, 1, 1])
    with pytest.raises(fc.InvalidEdgeTable, match="edge 2: tau_min 2.0 > tau_max 1.0"):
        fc.EdgeTable([0, 1, 2], [0, 2, 0], [1, 1, 1])
    with pytest.raises(fc.InvalidEdgeTable, match="sequence of numbers"):
        fc.EdgeTable([0, "x", 2], [0, 0, 0], [1, 1, 1])
    with pytest.raises(fc.InvalidEdgeTable, match="labels must be unique"):
        fc.EdgeTable([0, 1], [0, 0], [1, 1], labels=["A", "A"])


def test_edge_set_validation(fig6):
    with pytest.raises(fc.InvalidEdgeSet, match="exactly four"):
        fc.edge_optimal(fig6, [0, 1, 2])
    with pytest.raises(fc.InvalidEdgeSet, match="unknown edge label 'E9'"):
        fc.edge_optimal(fig6, ["E1", "E2", "E3", "E9"])
    with pytest.raises(fc.InvalidEdgeSet, match="outside 0..7"):
        fc.edge_optimal(fig6, [0, 1, 2, 8])
    assert issubclass(fc.InvalidEdgeSet, ValueError)
