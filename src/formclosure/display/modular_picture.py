"""A modular kit's fixtures as plain SVG: the plate's holes, the part at its pose, the three
pins and the clamp's push (Jupyter's display of ``ModularResult`` and the HTML report)."""

from __future__ import annotations

import html

import numpy as np

from formclosure.display.picture import COLOURS, _Canvas

PIN = "#1f77b4"


def fixture_svg(result, fixture, width: int = 420, caption: str | None = None) -> str:
    """One fixture of ``result`` on the plate (plate coordinates, y up)."""
    part, d, r = result.part, result.pitch, result.pin_radius
    outline = fixture.to_plate(part.vertices)
    pins = fixture.to_plate([p.centre for p in fixture.locators])
    size = float(np.ptp(outline, axis=0).max())
    lo = np.minimum(outline.min(axis=0), pins.min(axis=0)) - r - 0.2 * size
    hi = np.maximum(outline.max(axis=0), pins.max(axis=0)) + r + 0.2 * size
    if result.plate is not None:
        lo, hi = np.minimum(lo, (0.0, 0.0)), np.maximum(hi, result.plate)
    canvas = _Canvas(lo, hi, width, pad=0.02)
    if result.plate is not None:
        w, h = result.plate
        canvas.path([(0, 0), (w, 0), (w, h), (0, h)], fill="none", stroke="#bbbbbb")
    for i in np.arange(np.ceil(canvas.lo[0] / d), np.floor(canvas.hi[0] / d) + 1):
        for j in np.arange(np.ceil(canvas.lo[1] / d), np.floor(canvas.hi[1] / d) + 1):
            if result.plate is None or (
                0 <= i * d <= result.plate[0] and 0 <= j * d <= result.plate[1]
            ):
                canvas.circle((i * d, j * d), 1.5, fill="#bbbbbb")
    canvas.path(outline, fill=COLOURS["part"], stroke=COLOURS["outline"], stroke_width=1)
    for pin, centre in zip(fixture.locators, pins, strict=True):
        canvas.circle(centre, max(r * canvas.scale, 2.0), fill=PIN, fill_opacity=0.85)
        canvas.text(centre + (0, r + 0.06 * size), pin.label, 10, fill=PIN)
    k = part.labels.index(fixture.clamp.label)
    c, s = np.cos(fixture.angle), np.sin(fixture.angle)
    n = np.array([[c, -s], [s, c]]) @ part.frame.inward[k]
    p = fixture.to_plate([fixture.clamp.point])[0]
    arrow = 0.15 * size
    canvas.line(p - arrow * n, p, stroke=COLOURS["contact"], stroke_width=2,
                marker_end="url(#fc-arrow)")  # fmt: skip
    canvas.text(p - 1.3 * arrow * n, "clamp " + fixture.clamp.label, 10, fill=COLOURS["contact"])
    if caption is None:
        caption = f"Q {fixture.quality:.7f}, turn {np.degrees(fixture.angle):.2f} deg"
    return canvas.svg(caption, "formclosure modular fixture")


def kit_svg(result, width: int = 420) -> str:
    """The best fixture, or why there is none."""
    if not result.fixtures:
        reasons = ", ".join(f"{n} {why}" for why, n in result.rejected.items() if n) or "none"
        return (
            "<svg xmlns='http://www.w3.org/2000/svg' width='420' height='40' "
            "font-family='sans-serif'><text x='4' y='24' font-size='13'>"
            f"{html.escape('no valid fixture with closure (poses ruled out: ' + reasons + ')')}"
            "</text></svg>"
        )
    best = result.fixtures[0]
    caption = (
        f"best of {result.count} fixtures: Q {best.quality:.7f} ({result.status}), pitch "
        f"{result.pitch:g}, pins r {result.pin_radius:g}"
    )
    return fixture_svg(result, best, width, caption)


def fixtures_table(result, limit: int = 10) -> str:
    """The best fixtures as an HTML table: Q, the turn, the pins' holes and edges, the clamp."""
    head = (
        "<tr><th>#</th><th>Q</th><th>turn (deg)</th><th>locators: hole, edge, point</th>"
        "<th>clamp</th></tr>"
    )
    rows = []
    for n, f in enumerate(result.fixtures[:limit], 1):
        pins = "<br>".join(
            f"({p.hole[0]}, {p.hole[1]}) {html.escape(p.label)} "
            f"({p.point[0]:.6g}, {p.point[1]:.6g})"
            for p in f.locators
        )
        clamp = f"{html.escape(f.clamp.label)} ({f.clamp.point[0]:.6g}, {f.clamp.point[1]:.6g})"
        rows.append(
            f"<tr><td>{n}</td><td>{f.quality:.7f}</td><td>{np.degrees(f.angle):.2f}</td>"
            f"<td>{pins}</td><td>{clamp}</td></tr>"
        )
    return f"<table>{head}{''.join(rows)}</table>"
