"""Pictures of solids as plain SVG: three orthographic views and an isometric view.

Each view draws the part's face edges (mesh edges between two different planar faces): an
edge of a face turned towards the viewer is drawn solid, the others dimmed (hidden lines, as
far as back faces hide them); the contacts as dots with their inward normals (with friction,
the edges of their friction pyramids too), their faces labelled.  ``views`` and ``projected``
are shared with the command line's matplotlib picture.
"""

from __future__ import annotations

import html

import numpy as np

from formclosure.display.picture import COLOURS, _Canvas, summary

MAX_EDGES = 20_000  # face edges drawn per view (a finely tessellated part: the longest)
_ISO = np.array([[1.0, -1.0, 0.0], [-1.0, -1.0, 2.0]]) / np.array([[2**0.5], [6**0.5]])
VIEWS = (
    ("top (x, y)", np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]), np.array([0.0, 0.0, -1.0])),
    ("front (x, z)", np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]), np.array([0.0, 1.0, 0.0])),
    ("side (y, z)", np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]), np.array([-1.0, 0.0, 0.0])),
    ("isometric", _ISO, -np.array([1.0, 1.0, 1.0]) / 3**0.5),
)


def face_edges(part) -> tuple[np.ndarray, np.ndarray]:
    """``(E, 2, 3)`` ends of the mesh edges between two different faces (or at a triangle in
    no face), and ``(E, 2)`` the two faces (-1: none)."""
    t = part.triangles
    a = t[:, [0, 1, 2]].ravel()
    b = t[:, [1, 2, 0]].ravel()
    key = np.minimum(a, b) * len(part.vertices) + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    first, second = order[0::2], order[1::2]
    faces = np.stack([part.face_of_triangle[first // 3], part.face_of_triangle[second // 3]], 1)
    keep = (faces[:, 0] != faces[:, 1]) | (faces[:, 0] < 0)
    ends = np.stack([part.vertices[a[first[keep]]], part.vertices[b[first[keep]]]], axis=1)
    faces = faces[keep]
    if len(ends) > MAX_EDGES:
        length = np.linalg.norm(ends[:, 1] - ends[:, 0], axis=1)
        pick = np.sort(np.argsort(-length, kind="stable")[:MAX_EDGES])
        ends, faces = ends[pick], faces[pick]
    return ends, faces


def projected(part, view_dir: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """``(E,)`` True where an edge belongs to a face turned towards the viewer (looking along
    ``view_dir``; the inward normal then points away from the viewer)."""
    normals = np.vstack([part.face_normals, np.zeros((1, 3))])  # (face -1: no normal)
    facing = normals @ view_dir > 1e-12
    return facing[faces[:, 0]] | facing[faces[:, 1]]


def _view_svg(part, name, axes, view_dir, ends, faces, result, width) -> str:
    flat = ends @ axes.T  # (E, 2, 2)
    pts = part.vertices @ axes.T
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    canvas = _Canvas(lo, hi, width)
    front = projected(part, view_dir, faces)
    for (p, q), shown in zip(flat, front, strict=True):
        if not shown:
            canvas.line(p, q, stroke="#c8c8c8", stroke_width="0.6", stroke_dasharray="2,2")
    for (p, q), shown in zip(flat, front, strict=True):
        if shown:
            canvas.line(p, q, stroke=COLOURS["outline"], stroke_width="1")
    centre = part.center @ axes.T
    canvas.circle(centre, 2.5, fill="#555555")
    if result is not None and result.form_closure:
        size = float(np.max(hi - lo)) or 1.0
        for c in result.contacts:
            p = np.asarray(c.point) @ axes.T
            n = np.asarray(c.normal) @ axes.T
            for f in cone_edges(c, axes):  # the friction pyramid's edges, thin
                canvas.line(p, p + 0.12 * size * f, stroke=COLOURS["contact"], stroke_width="0.6")
            canvas.line(
                p,
                p + 0.12 * size * n,
                stroke=COLOURS["contact"],
                stroke_width="1.5",
                marker_end="url(#fc-arrow)",
            )
            canvas.circle(p, 3.5, fill=COLOURS["contact"])
            canvas.text(p - 0.06 * size * n, c.label, size=10, fill=COLOURS["contact"])
    return canvas.svg(caption=name)


def cone_edges(contact, axes: np.ndarray) -> np.ndarray:
    """``(m, 2)``: a frictional contact's pyramid edges (unit normal force, so an edge's length
    is ``sqrt(1 + mu^2)``) projected by ``axes``; none without friction."""
    if contact.forces is None:
        return np.zeros((0, 2))
    return np.asarray(contact.forces) @ axes.T


def solid_svg(part, result=None, width: int = 260) -> str:
    """The four views of a solid (with a fixture: its contacts), side by side."""
    ends, faces = face_edges(part)
    views = [_view_svg(part, name, axes, d, ends, faces, result, width) for name, axes, d in VIEWS]
    return "<div style='display:flex;gap:6px;flex-wrap:wrap'>" + "".join(views) + "</div>"


def solid_contacts_table(contacts) -> str:
    """An HTML table of a solid's contacts: face, point, inward normal, fixed."""
    head = "<tr><th>face</th><th>point</th><th>normal</th><th>fixed</th></tr>"
    rows = []
    for c in contacts:
        point = "(" + ", ".join(f"{x:.6g}" for x in c.point) + ")"
        normal = "(" + ", ".join(f"{x:.4f}" for x in c.normal) + ")"
        rows.append(
            f"<tr><td>{html.escape(c.label)}</td><td>{point}</td><td>{normal}</td>"
            f"<td>{'yes' if c.fixed else ''}</td></tr>"
        )
    return f"<table class='fc-contacts'>{head}{''.join(rows)}</table>"


def solid_result_html(result) -> str:
    """A solid's fixture for Jupyter: the four views, Q, status and gap, the contacts."""
    table = solid_contacts_table(result.contacts) if result.contacts else ""
    return (
        f"<div class='formclosure'>{solid_svg(result.part, result)}"
        f"<p>{html.escape(summary(result))}</p>{table}</div>"
    )
