"""Solid test parts made here: boxes, and prisms extruded from planar outlines (with holes)."""

from __future__ import annotations

import numpy as np
import shapely


def box(size=(3.0, 2.0, 1.0), center=(0.0, 0.0, 0.0)):
    """``(vertices, triangles)`` of an axis-aligned box."""
    half = np.asarray(size, dtype=float) / 2.0
    v = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    v = v * half + np.asarray(center, dtype=float)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    t = []
    for a, b, c, d in quads:
        t += [(a, b, c), (a, c, d)]
    return v, np.array(t)


def extrude(outline, height: float):
    """``(vertices, triangles)`` of a shapely polygon (holes allowed) extruded along z from 0
    to ``height``: caps triangulated (constrained Delaunay), walls as quads."""
    outline = shapely.orient_polygons(outline)
    cap = shapely.get_coordinates(shapely.constrained_delaunay_triangles(outline))
    cap = cap.reshape(-1, 4, 2)[:, :3]
    points, index = [], {}

    def vid(x, y, z):
        key = (round(x, 12), round(y, 12), z)
        if key not in index:
            index[key] = len(points)
            points.append((x, y, z))
        return index[key]

    tris = []
    for tri in cap:
        a, b, c = tri
        area = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])
        if area < 0:
            b, c = c, b
        tris.append((vid(*a, 0.0), vid(*c, 0.0), vid(*b, 0.0)))  # bottom, facing down
        tris.append((vid(*a, height), vid(*b, height), vid(*c, height)))
    rings = [outline.exterior, *outline.interiors]
    for ring in rings:
        xy = np.asarray(ring.coords)[:-1]
        for k in range(len(xy)):
            p, q = xy[k], xy[(k + 1) % len(xy)]
            a, b = vid(*p, 0.0), vid(*q, 0.0)
            c, d = vid(*q, height), vid(*p, height)
            tris += [(a, b, c), (a, c, d)]
    return np.array(points, float), np.array(tris)


def l_bracket():
    """An L-shaped bracket: 4 x 3 outline, 1 thick, 2 deep (8 planar faces)."""
    outline = shapely.Polygon([(0, 0), (4, 0), (4, 1), (1, 1), (1, 3), (0, 3)])
    return extrude(outline, 2.0)


def plate_with_holes():
    """A plate with a square hole and a round one (a 24-gon): a prismatic part of 38 faces."""
    outer = shapely.box(0.0, 0.0, 6.0, 4.0)
    square = shapely.box(1.0, 1.0, 2.0, 2.0)
    circle = shapely.Point(4.0, 2.0).buffer(0.8, quad_segs=6)
    return extrude(outer.difference(square).difference(circle), 1.0)


def rotated(vertices, angles=(0.3, -0.7, 1.1), scale=1.0, shift=(0.0, 0.0, 0.0)):
    """The vertices turned about x, y, z by ``angles``, scaled and moved."""
    a, b, c = angles
    rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    rz = np.array([[np.cos(c), -np.sin(c), 0], [np.sin(c), np.cos(c), 0], [0, 0, 1]])
    return scale * np.asarray(vertices) @ (rz @ ry @ rx).T + np.asarray(shift)
