"""Property-based tests (hypothesis): degenerate geometry never crashes or lies."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import formclosure as fc
from formclosure.crosscheck import ipopt_contacts
from formclosure.edge.edge_optimal import edge_optimal_contacts
from formclosure.model.force_space import force_space

SETTINGS = settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True
)

angle = st.floats(0.0, 2 * np.pi, allow_nan=False, exclude_max=True)
width = st.sampled_from([0.0, 1e-9, 0.005, 0.5, 2.0, 5.0]) | st.floats(0.0, 4.0)


@st.composite
def contact_sets(draw):
    a = [draw(angle) for _ in range(4)]
    pattern = draw(st.sampled_from(["free", "same edge", "opposite", "near opposite", "two pairs"]))
    if pattern == "same edge":
        a[1] = a[0]
    elif pattern == "opposite":
        a[2] = a[0] + np.pi
    elif pattern == "near opposite":
        a[2] = a[0] + np.pi + draw(st.sampled_from([1e-12, -1e-12, 1e-9]))
    elif pattern == "two pairs":
        a[2], a[3] = a[0] + np.pi, a[1] + np.pi
    lo = np.array([draw(st.floats(-3.0, 3.0)) for _ in range(4)])
    hi = lo + np.array([draw(width) for _ in range(4)])
    if pattern == "same edge":
        lo[1], hi[1] = lo[0], hi[0]
    return np.array(a), lo, hi


@SETTINGS
@given(contact_sets())
def test_edge_optimal_properties(case):
    a, lo, hi = case
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # no silent NaN arithmetic either
        r = edge_optimal_contacts(a, lo, hi)
    assert 0.0 <= r.quality <= force_space(a).upper_bound + 1e-12
    assert np.all(r.torques >= lo) and np.all(r.torques <= hi)
    assert abs(fc.quality(a, r.torques) - r.quality) <= 1e-12
    if r.quality > 0:
        assert r.diagnostics.certified, (a, lo, hi)


@settings(max_examples=25, deadline=None, derandomize=True)
@given(contact_sets())
def test_edge_optimal_agrees_with_ipopt_on_a_sample(case):
    a, lo, hi = case
    r = edge_optimal_contacts(a, lo, hi)
    q_ip, _, status = ipopt_contacts(a, lo, hi)
    assert r.quality >= q_ip - 1e-9
    if "Solve_Succeeded" in status:
        assert abs(r.quality - q_ip) <= 1e-7


def regular(n, radius=1.0):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False) + 0.1
    return radius * np.column_stack([np.cos(t), np.sin(t)])


@st.composite
def polygons(draw):
    kind = draw(st.sampled_from(["rectangle", "regular", "triangle", "star", "tiny edge"]))
    if kind == "rectangle":
        v = np.array([(0, 0), (draw(st.floats(0.2, 3)), 0), (0, 0), (0, 0)], dtype=float)
        w, h = v[1, 0], draw(st.floats(0.2, 3))
        v = np.array([(0, 0), (w, 0), (w, h), (0, h)])
    elif kind == "regular":
        v = regular(draw(st.integers(3, 9)))
    elif kind == "triangle":
        v = np.array([(0, 0), (1, 0), (draw(st.floats(-1, 2)), draw(st.floats(0.2, 2)))])
    elif kind == "star":
        n = draw(st.integers(4, 8))
        t = np.sort(np.array([draw(st.floats(0, 2 * np.pi)) for _ in range(n)]))
        t = t + np.arange(n) * 1e-3  # distinct angles
        r = np.array([draw(st.floats(0.5, 1.0)) for _ in range(n)])
        v = np.column_stack([r * np.cos(t), r * np.sin(t)])
    else:  # an edge of 1e-9 of the part's size
        v = np.array([(0, 0), (2, 0), (2, 1), (1e-9, 1), (0, 1)])
    scale = draw(st.sampled_from([1e-3, 1.0, 1e6]))
    offset = draw(st.sampled_from([0.0, 1e6]))
    return v * scale + offset, scale


def solve(vertices, scale):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fc.GeometryWarning)
        part = fc.Polygon(vertices)
        return fc.optimal_grasp(part, margin=0.01 * scale, torque_scale="radius")


@settings(max_examples=30, deadline=None, derandomize=True)
@given(polygons(), st.floats(-np.pi, np.pi))
def test_polygon_properties_and_invariance(case, turn):
    v, scale = case
    try:
        r = solve(v, scale)
    except fc.FormClosureError as exc:  # only the documented validation errors
        assert isinstance(exc, fc.InvalidPolygon | fc.InvalidEdgeTable | fc.LimitExceeded)
        return
    assert 0.0 <= r.quality <= r.upper_bound + 1e-12
    if r.form_closure:
        angles = np.array([c.angle for c in r.contacts])
        assert abs(fc.quality(angles, r.torques) - r.quality) <= 1e-12
    rot = np.array([[np.cos(turn), -np.sin(turn)], [np.sin(turn), np.cos(turn)]])
    centre = v.mean(axis=0)
    moved = ((v - centre) @ rot.T + centre + 3.5 * scale)[::-1]
    r2 = solve(moved, scale)
    # to the precision the coordinates carry: a part 1e-3 across drawn at 1e6 is known to
    # eps * 1e9 of its size (its centre of mass too), and so is its Q
    carried = np.finfo(float).eps * np.abs(moved).max() / np.ptp(v, axis=0).max()
    assert r2.quality == pytest.approx(r.quality, abs=1e-8 + carried)
