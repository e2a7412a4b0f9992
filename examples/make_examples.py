"""Write the example part files (run from the repository root: python examples/make_examples.py).

- bracket.dxf: a 100 x 60 mm plate, four r = 8 mm fillets as LWPOLYLINE bulges, a 20 x 15 mm
  notch in the top edge (one closed LWPOLYLINE, as drawn in one stroke).
- bracket_lines.dxf: the same outline as separate LINE and ARC entities, as most CAD programs
  export an outline, with a d = 10 mm bolt-hole CIRCLE.
- d_shaft.dxf: the section of a d = 40 mm shaft with a 4 mm deep flat (a D cut), one ARC and
  one LINE, as a CAD program exports it.
- plate.svg: an L-shaped plate drawn by matplotlib's savefig from a polygon patch (with the
  standard SVG 1.1 DOCTYPE and the figure's white background, as matplotlib writes them).
"""

from __future__ import annotations

import math
from pathlib import Path

HERE = Path(__file__).resolve().parent
R = 8.0  # fillet radius
W, H = 100.0, 60.0
NOTCH = (40.0, 60.0, 15.0)  # x from, x to, depth


def bracket_vertices():
    """(x, y, bulge) counter-clockwise; the bulge is that of the segment starting there."""
    b = math.tan(math.pi / 8)  # a 90 degree arc
    x0, x1, d = NOTCH
    return [
        (R, 0, 0), (W - R, 0, b), (W, R, 0), (W, H - R, b), (W - R, H, 0),
        (x1, H, 0), (x1, H - d, 0), (x0, H - d, 0), (x0, H, 0),
        (R, H, b), (0, H - R, 0), (0, R, b),
    ]  # fmt: skip


def write_dxf_files() -> None:
    import ezdxf

    doc = ezdxf.new("R2010")
    doc.header["$INSUNITS"] = 4  # millimetres
    doc.modelspace().add_lwpolyline(
        [(x, y, 0, 0, b) for x, y, b in bracket_vertices()], format="xyseb", close=True
    )
    doc.saveas(HERE / "bracket.dxf")

    doc = ezdxf.new("R2010")
    doc.header["$INSUNITS"] = 4
    msp = doc.modelspace()
    v = bracket_vertices()
    for k, (x, y, b) in enumerate(v):
        nx, ny, _ = v[(k + 1) % len(v)]
        if b == 0:
            msp.add_line((x, y), (nx, ny))
        else:  # a fillet: a counter-clockwise quarter circle
            cx, cy = _fillet_centre((x, y), (nx, ny))
            start = math.degrees(math.atan2(y - cy, x - cx))
            msp.add_arc((cx, cy), R, start, start + 90.0)
    msp.add_circle((20.0, 20.0), 5.0)  # a bolt hole
    doc.saveas(HERE / "bracket_lines.dxf")


def write_d_shaft() -> None:
    import ezdxf

    doc = ezdxf.new("R2010")
    doc.header["$INSUNITS"] = 4
    msp = doc.modelspace()
    r, flat = 20.0, 16.0  # radius; the flat at y = 16 (4 mm deep)
    half = math.sqrt(r * r - flat * flat)
    start = math.degrees(math.atan2(flat, -half))  # from the flat's left end, counter-clockwise
    end = math.degrees(math.atan2(flat, half))  # round to its right end
    msp.add_arc((0.0, 0.0), r, start, end)
    msp.add_line((half, flat), (-half, flat))
    doc.saveas(HERE / "d_shaft.dxf")


def _fillet_centre(p, q):
    """Centre of the counter-clockwise quarter circle of radius R from p to q."""
    mx, my = (p[0] + q[0]) / 2, (p[1] + q[1]) / 2
    dx, dy = q[0] - p[0], q[1] - p[1]
    half = math.hypot(dx, dy) / 2
    offset = math.sqrt(R * R - half * half)
    return mx - dy / (2 * half) * offset, my + dx / (2 * half) * offset


def write_svg() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon as Patch

    matplotlib.rcParams["svg.hashsalt"] = "formclosure"
    vertices = [(0, 0), (60, 0), (60, 25), (42, 25), (42, 40), (0, 40)]
    fig, ax = plt.subplots(figsize=(4, 3))
    ax.add_patch(Patch(vertices, closed=True, facecolor="#7aa6c2", edgecolor="black"))
    ax.set_xlim(-5, 65)
    ax.set_ylim(-5, 45)
    ax.set_aspect("equal")
    ax.set_axis_off()
    fig.savefig(HERE / "plate.svg", metadata={"Date": None})


if __name__ == "__main__":
    write_dxf_files()
    write_d_shaft()
    write_svg()
