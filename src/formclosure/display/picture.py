"""Pictures as plain SVG strings: the part and its grasp, force space, wrench space.

What Jupyter shows (``_repr_svg_`` / ``_repr_html_`` of parts and results) and what the HTML
report inlines; no matplotlib (``import formclosure`` stays light).  Coordinates are the
part's, y up: the drawing maps them to SVG's y-down pixels itself, so text is never mirrored.
"""

from __future__ import annotations

import html
import math

import numpy as np

from formclosure.base.status import no_grasp_line

COLOURS = {
    "part": "#eeeeee",
    "outline": "#8c8c8c",
    "usable": "#1f77b4",
    "contact": "#d62728",
    "zone": "#ff7f0e",
    "region": "#2ca02c",
    "ball": "#ff7f0e",
}


class _Canvas:
    """An SVG drawing of the box ``lo..hi`` (part units, y up) ``width`` pixels wide."""

    def __init__(self, lo, hi, width: int = 420, pad: float = 0.08) -> None:
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        span = np.maximum(hi - lo, 1e-300)
        lo, hi = lo - pad * span.max(), hi + pad * span.max()
        self.lo, self.hi = lo, hi
        self.scale = width / float(hi[0] - lo[0]) if hi[0] > lo[0] else 1.0
        self.width = width
        self.height = max(1, int(round((hi[1] - lo[1]) * self.scale)))
        self.items: list[str] = []

    def xy(self, p) -> tuple[float, float]:
        return (float(p[0] - self.lo[0]) * self.scale, float(self.hi[1] - p[1]) * self.scale)

    def path(self, points, closed=True, **style) -> None:
        pts = " ".join(f"{x:.2f},{y:.2f}" for x, y in map(self.xy, points))
        tag = "polygon" if closed else "polyline"
        self.items.append(f"<{tag} points='{pts}'{_style(style)}/>")

    def line(self, a, b, **style) -> None:
        (x1, y1), (x2, y2) = self.xy(a), self.xy(b)
        self.items.append(
            f"<line x1='{x1:.2f}' y1='{y1:.2f}' x2='{x2:.2f}' y2='{y2:.2f}'{_style(style)}/>"
        )

    def circle(self, c, r_pixels: float, **style) -> None:
        x, y = self.xy(c)
        self.items.append(f"<circle cx='{x:.2f}' cy='{y:.2f}' r='{r_pixels:.2f}'{_style(style)}/>")

    def text(self, p, words: str, size: int = 11, **style) -> None:
        x, y = self.xy(p)
        self.items.append(
            f"<text x='{x:.1f}' y='{y:.1f}' font-size='{size}' text-anchor='middle' "
            f"dominant-baseline='middle'{_style(style)}>{html.escape(words)}</text>"
        )

    def svg(self, caption: str = "", title: str = "") -> str:
        extra = 18 if caption else 0
        head = (
            f"<svg xmlns='http://www.w3.org/2000/svg' width='{self.width}' "
            f"height='{self.height + extra}' viewBox='0 0 {self.width} {self.height + extra}' "
            "font-family='sans-serif'>"
        )
        defs = (
            "<defs><pattern id='fc-hatch' width='6' height='6' patternUnits='userSpaceOnUse' "
            "patternTransform='rotate(45)'><line x1='0' y1='0' x2='0' y2='6' "
            f"stroke='{COLOURS['zone']}' stroke-width='1.5'/></pattern>"
            "<marker id='fc-arrow' viewBox='0 0 10 10' refX='9' refY='5' markerWidth='6' "
            f"markerHeight='6' orient='auto'><path d='M0,0 L10,5 L0,10 z' "
            f"fill='{COLOURS['contact']}'/></marker></defs>"
        )
        label = f"<title>{html.escape(title)}</title>" if title else ""
        foot = (
            f"<text x='4' y='{self.height + 13}' font-size='12'>{html.escape(caption)}</text>"
            if caption
            else ""
        )
        return head + label + defs + "".join(self.items) + foot + "</svg>"


def _style(style: dict) -> str:
    return "".join(f" {k.replace('_', '-')}='{v}'" for k, v in style.items())


def part_svg(part, result=None, regions=None, margin: float = 0.0, width: int = 420) -> str:
    """The part: its outline, the usable parts of its edges (the pieces a constrained search
    used), keep-out zones hatched, and with a grasp its contacts with their inward normals
    (fixed ones boxed), its contact regions, and Q, status and gap below."""
    import warnings

    v = part.vertices
    size = float(np.ptp(v, axis=0).max())
    lo, hi = v.min(axis=0), v.max(axis=0)
    limits = getattr(result, "constraints", None)
    zones = []
    if limits is not None and limits.zones is not None:
        import shapely

        zones = list(shapely.get_parts(limits.zones))
        zlo, zhi = np.array(limits.zones.bounds[:2]), np.array(limits.zones.bounds[2:])
        lo, hi = np.minimum(lo, zlo), np.maximum(hi, zhi)
    arrow = 0.16 * size
    canvas = _Canvas(lo - arrow, hi + arrow, width)
    canvas.path(v, fill=COLOURS["part"], stroke=COLOURS["outline"], stroke_width=1)
    for zone in zones:
        for ring in [zone.exterior, *zone.interiors]:
            canvas.path(np.asarray(ring.coords)[:-1], fill="url(#fc-hatch)", stroke=COLOURS["zone"])
    table = getattr(result, "table", None)
    if table is not None and table.spans is not None:
        f = part.frame
        for r, (edge, (a, b)) in enumerate(zip(table.edges, table.spans, strict=True)):
            if r in table.fixed:
                continue
            k = part.labels.index(edge)
            canvas.line(
                f.start[k] + a * f.direction[k],
                f.start[k] + b * f.direction[k],
                stroke=COLOURS["usable"],
                stroke_width=2.5,
            )
    else:
        with warnings.catch_warnings():  # (the solve has said which edges are unusable)
            warnings.simplefilter("ignore")
            used = margin if result is None else getattr(result, "margin", margin)
            for _, a, b in part.usable_edges(used):
                canvas.line(a, b, stroke=COLOURS["usable"], stroke_width=2.5)
    c = part.center
    canvas.line(c - (0.03 * size, 0), c + (0.03 * size, 0), stroke="black", stroke_width=1.5)
    canvas.line(c - (0, 0.03 * size), c + (0, 0.03 * size), stroke="black", stroke_width=1.5)
    if regions is not None and regions.segments is not None:
        for seg in regions.segments:
            canvas.line(
                seg[0], seg[1], stroke=COLOURS["region"], stroke_width=7, stroke_opacity=0.6
            )
    caption = f"{len(part.edges)} edges, area {part.area:.4g}"
    if result is not None:
        for contact in result.contacts:
            p = np.asarray(contact.point)
            n = np.array([math.cos(contact.angle), math.sin(contact.angle)])
            canvas.line(
                p - arrow * n,
                p,
                stroke=COLOURS["contact"],
                stroke_width=2,
                marker_end="url(#fc-arrow)",
            )
            for edge in getattr(contact, "forces", None) or ():  # the friction cone
                g = np.asarray(edge) / math.hypot(*edge)
                canvas.line(p - arrow * g, p, stroke=COLOURS["contact"], stroke_opacity=0.5)
            canvas.circle(p, 3.5, fill=COLOURS["contact"])
            if contact.fixed:
                x, y = canvas.xy(p)
                canvas.items.append(
                    f"<rect x='{x - 6:.1f}' y='{y - 6:.1f}' width='12' height='12' "
                    "fill='none' stroke='black' stroke-width='2'/>"
                )
            canvas.text(p - 1.25 * arrow * n, contact.label, 11, fill=COLOURS["contact"])
        caption = summary(result)
    return canvas.svg(caption, "formclosure part" if result is None else "formclosure grasp")


def summary(result) -> str:
    """'Q 0.3141075, optimal, gap 0' (a robust grasp: its worst case too)."""
    if not result.form_closure:
        return no_grasp_line(result.status, "no form closure")
    text = f"Q {result.quality:.7g}, {result.status}"
    gap = getattr(result, "gap", None)
    if gap is not None and not isinstance(gap, np.ndarray):
        text += f", gap {gap:.2g}"
    worst = getattr(result, "worst_case_quality", None)
    if worst is not None:
        text += f", worst case {worst:.7g}"
    return text


def force_svg(angles, width: int = 260, forces=None) -> str:
    """Force space (eq. 6): the contacts' unit forces, their hull P_f and the disc of radius
    Q_f inside it; ``forces (2k, 2)``: the friction cones' edges instead."""
    from formclosure.model.force_space import upper_bounds

    angles = np.asarray(angles, dtype=float)
    f = np.column_stack([np.cos(angles), np.sin(angles)])
    if forces is not None:
        f = np.asarray(forces, dtype=float)
        angles = np.arctan2(f[:, 1], f[:, 0])
    reach = 1.15 * max(1.0, float(np.abs(f).max()))
    canvas = _Canvas((-reach, -reach), (reach, reach), width, pad=0.02)
    t = np.linspace(0, 2 * np.pi, 73)[:-1]
    canvas.path(
        np.column_stack([np.cos(t), np.sin(t)]),
        fill="none",
        stroke="#bbbbbb",
        stroke_dasharray="2,3",
    )
    order = np.argsort(np.mod(angles, 2 * np.pi))
    canvas.path(f[order], fill=COLOURS["usable"], fill_opacity=0.18, stroke=COLOURS["usable"])
    four = angles.size == 4 and forces is None
    _, q_f = upper_bounds(angles.reshape(1, 4)) if four else (None, [0.0])
    if q_f[0] > 0:
        canvas.path(
            float(q_f[0]) * np.column_stack([np.cos(t), np.sin(t)]),
            fill="none",
            stroke=COLOURS["ball"],
            stroke_width=1.5,
        )
    for p in f:
        canvas.line(
            (0, 0), p, stroke=COLOURS["contact"], stroke_width=1.5, marker_end="url(#fc-arrow)"
        )
    caption = (
        "force space: friction cones"
        if forces is not None
        else f"force space: Q_f {float(q_f[0]):.4g}"
    )
    return canvas.svg(caption, "force space")


# an orthographic view of wrench space, turned so that all three axes show
_AZIMUTH, _ELEVATION = math.radians(35.0), math.radians(25.0)


def _view(points: np.ndarray) -> np.ndarray:
    ca, sa = math.cos(_AZIMUTH), math.sin(_AZIMUTH)
    ce, se = math.cos(_ELEVATION), math.sin(_ELEVATION)
    x, y, z = points[:, 0], points[:, 1], points[:, 2]
    u = ca * x - sa * y
    w = se * (sa * x + ca * y) + ce * z
    return np.column_stack([u, w])


def wrench_svg(angles, torques, quality: float, width: int = 260, points=None) -> str:
    """Wrench space: the contacts' wrenches (cos a, sin a, torque), or the primitive
    wrenches ``points`` of frictional contacts, the segments between them, and the ball of
    radius Q about the origin (an orthographic view)."""
    angles, torques = np.asarray(angles, float), np.asarray(torques, float)
    w = np.column_stack([np.cos(angles), np.sin(angles), torques])
    if points is not None:
        w = np.asarray(points, dtype=float)
    flat = _view(w)
    reach = max(float(np.abs(flat).max()), quality, 1e-12) * 1.1
    canvas = _Canvas((-reach, -reach), (reach, reach), width, pad=0.02)
    axes = np.eye(3) * 0.9 * reach
    for axis, name in zip(_view(axes), ("f_x", "f_y", "torque"), strict=True):
        canvas.line((0, 0), axis, stroke="#999999", stroke_width=1)
        canvas.text(axis * 1.08, name, 10, fill="#666666")
    for i in range(len(w)):
        for j in range(i + 1, len(w)):
            canvas.line(flat[i], flat[j], stroke=COLOURS["usable"], stroke_width=1.2)
    if quality > 0:
        canvas.circle(
            (0, 0),
            quality * canvas.scale,
            fill=COLOURS["ball"],
            fill_opacity=0.35,
            stroke=COLOURS["ball"],
        )
    for p in flat:
        canvas.circle(p, 3, fill=COLOURS["contact"])
    return canvas.svg(f"wrench space: Q {quality:.4g}", "wrench space")


def contacts_table(contacts) -> str:
    """An HTML table of the contacts: edge, point, normal, torque, where on the drawing."""
    head = (
        "<tr><th>edge</th><th>point</th><th>normal</th><th>torque</th><th>along</th>"
        "<th>source</th><th>fixed</th></tr>"
    )
    rows = []
    for c in contacts:
        point = "-" if c.point is None else f"({c.point[0]:.6g}, {c.point[1]:.6g})"
        normal = f"({math.cos(c.angle):.4f}, {math.sin(c.angle):.4f})"
        along = "-" if c.outline_position is None else f"{c.outline_position:.6g}"
        rows.append(
            f"<tr><td>{html.escape(c.label)}</td><td>{point}</td><td>{normal}</td>"
            f"<td>{c.torque:.6g}</td><td>{along}</td><td>{html.escape(c.source or '-')}</td>"
            f"<td>{'yes' if c.fixed else ''}</td></tr>"
        )
    return f"<table class='fc-contacts'>{head}{''.join(rows)}</table>"


def grasp_views(result, width: int = 260) -> list[str]:
    """The force-space and wrench-space views of a grasp (with friction: of its cones)."""
    angles = np.array([c.angle for c in result.contacts])
    if result.friction > 0:
        w = result.cone_wrenches()
        return [
            force_svg(angles, width, forces=w[:, :2]),
            wrench_svg(angles, result.torques, result.quality, width, points=w),
        ]
    return [force_svg(angles, width), wrench_svg(angles, result.torques, result.quality, width)]


def result_html(result, part=None, regions=None) -> str:
    """A grasp for Jupyter: the drawing (or, without an outline, the force and wrench views)
    beside a table of its contacts."""
    views = []
    if part is not None and result.form_closure:
        views.append(part_svg(part, result, regions))
    if result.form_closure:
        views += grasp_views(result)
    else:
        views.append(f"<p>{html.escape(summary(result))}</p>")
    table = contacts_table(result.contacts) if result.contacts else ""
    return (
        "<div class='formclosure'><div style='display:flex;gap:8px;flex-wrap:wrap'>"
        + "".join(views)
        + f"</div><p>{html.escape(summary(result))}</p>{table}</div>"
    )


def rows_html(rows, columns, limit: int = 10) -> str:
    """A compact HTML table of the first ``limit`` rows (dicts) in ``columns``."""
    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = []
    for row in rows[:limit]:
        cells = []
        for c in columns:
            value = row.get(c)
            text = f"{value:.6g}" if isinstance(value, float) else "" if value is None else value
            cells.append(f"<td>{html.escape(str(text))}</td>")
        body.append(f"<tr>{''.join(cells)}</tr>")
    more = f"<p>{len(rows) - limit} more rows</p>" if len(rows) > limit else ""
    return f"<table class='fc-rows'><tr>{head}</tr>{''.join(body)}</table>{more}"
