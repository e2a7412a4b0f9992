"""Pictures of a grasp: the part with its contacts, P_f with Q_f, and P_w with the ball of Q."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from formclosure.base.extras import require
from formclosure.geometry.polygon import GeometryWarning, Polygon
from formclosure.search.object_optimal import ObjectOptimalResult

FORMATS = (".png", ".svg", ".pdf")
SIZE_INCHES = (15.0, 5.0)
DPI = 100
LABEL_EDGES = 24  # parts with more edges get labels on the contact edges only


def plot_grasp(
    result: ObjectOptimalResult,
    part: Polygon | None,
    path: str | Path,
    margin: float = 0.0,
    regions=None,
    worst_case: float | None = None,
) -> Path:
    """Write the picture of ``result`` to ``path`` (.png, .svg or .pdf, 1500 x 500 px).

    ``regions`` (``tolerance.ContactRegions``): each contact's region drawn as a thick segment
    on its edge; ``worst_case``: the worst-case ball drawn beside the nominal one.
    """
    matplotlib = require("matplotlib", "plot", "a picture (--plot)")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise ValueError(f"picture format must be one of {', '.join(FORMATS)}, got {path.suffix!r}")
    fig = plt.figure(figsize=SIZE_INCHES, dpi=DPI)
    ax_part = fig.add_subplot(1, 3, 1)
    ax_force = fig.add_subplot(1, 3, 2)
    ax_wrench = fig.add_subplot(1, 3, 3, projection="3d")
    angles = np.array([c.angle for c in result.contacts])
    torques = np.array([c.torque for c in result.contacts])

    if part is not None:
        v = np.vstack([part.vertices, part.vertices[:1]])
        size = float(np.ptp(part.vertices, axis=0).max())
        ax_part.fill(v[:, 0], v[:, 1], color="0.93", zorder=0)
        ax_part.plot(v[:, 0], v[:, 1], color="0.55", lw=1)
        # every edge's label on small parts; on parts of many (flattened) edges only the
        # contact edges', which would otherwise be lost among the others
        named = {c.label for c in result.contacts}
        for e in part.edges:
            if len(part.edges) <= LABEL_EDGES or e.label in named:
                mid = 0.5 * (e.start + e.end)
                ax_part.annotate(
                    e.label,
                    mid - 0.06 * size * e.normal,
                    ha="center",
                    va="center",
                    fontsize=8,
                    color="0.3",
                )
        limits = result.constraints
        if limits is not None and limits.zones is not None:
            import shapely

            for k, zone in enumerate(shapely.get_parts(limits.zones)):
                x, y = zone.exterior.xy
                ax_part.fill(
                    x,
                    y,
                    facecolor="none",
                    edgecolor="tab:orange",
                    hatch="///",
                    lw=1,
                    zorder=1,
                    label="keep-out" if k == 0 else None,
                )
            ax_part.update_datalim(shapely.get_coordinates(limits.zones))
        if result.table is not None and result.table.spans is not None:  # the pieces searched
            f, t = part.frame, result.table
            k = [
                part.labels.index(e)
                for e, r in zip(t.edges, range(len(t)), strict=True)
                if r not in t.fixed
            ]
            spans = np.array([t.spans[r] for r in range(len(t)) if r not in t.fixed])
            usable = [
                (f.start[e] + a * f.direction[e], f.start[e] + b * f.direction[e])
                for e, (a, b) in zip(k, spans, strict=True)
            ]
        else:
            with warnings.catch_warnings():  # the solve has said which edges are unusable
                warnings.simplefilter("ignore", GeometryWarning)
                usable = [(a, b) for _, a, b in part.usable_edges(margin)]
        ax_part.add_collection(LineCollection(usable, color="tab:blue", lw=2.5))
        ax_part.plot(*part.center, marker="+", color="k", ms=12, mew=2, label="centre of mass")
        if regions is not None and regions.segments is not None:
            for k, seg in enumerate(regions.segments):
                ax_part.plot(
                    seg[:, 0],
                    seg[:, 1],
                    color="tab:green",
                    lw=7,
                    alpha=0.6,
                    solid_capstyle="butt",
                    label=f"regions (±{regions.tolerance:.3g})" if k == 0 else None,
                )
        tails = []
        for c in result.contacts:
            p = np.array(c.point)
            f = np.array([np.cos(c.angle), np.sin(c.angle)])
            tails.append(p - 0.18 * size * f)
            for edge in c.forces or ():  # the friction cone, drawn outside the part
                g = np.asarray(edge) / np.hypot(*edge)
                tails.append(p - 0.18 * size * g)
                ax_part.plot(*np.stack([p, tails[-1]]).T, color="tab:red", lw=1, alpha=0.6)
            ax_part.annotate(
                "", p, tails[-1], arrowprops={"arrowstyle": "-|>", "color": "tab:red", "lw": 2}
            )
            if c.fixed:
                ax_part.plot(*p, "s", color="k", ms=9, mfc="none", mew=2, zorder=5)
            ax_part.plot(*p, "o", color="tab:red", ms=6)
        if any(c.fixed for c in result.contacts):
            ax_part.plot([], [], "s", color="k", ms=9, mfc="none", mew=2, label="fixed")
        ax_part.update_datalim(np.array(tails).reshape(-1, 2))  # the arrows inside the frame
        ax_part.autoscale_view()
        ax_part.set_aspect("equal")
        ax_part.set_title(f"contacts: {', '.join(c.label for c in result.contacts)}")
        ax_part.legend(loc="best", fontsize=8)
    else:
        ax_part.axis("off")
        rows = [f"{c.label}: angle {c.angle:.4f}, torque {c.torque:.4f}" for c in result.contacts]
        ax_part.text(0.02, 0.5, "\n".join(rows), family="monospace", va="center")

    # force space: P_f and the circle of radius Q_f (eq. 6); with friction the cone edges
    f = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    w = np.column_stack([f, torques])
    mu = result.friction
    if mu > 0:
        from scipy.spatial import ConvexHull

        w = result.cone_wrenches()
        f = w[:, :2]
    order = np.argsort(np.mod(np.arctan2(f[:, 1], f[:, 0]), 2 * np.pi))
    hull = np.vstack([f[order], f[order][:1]])
    t = np.linspace(0, 2 * np.pi, 200)
    ax_force.plot(np.cos(t), np.sin(t), ":", color="0.6", lw=1)
    ax_force.fill(hull[:, 0], hull[:, 1], color="tab:blue", alpha=0.2)
    ax_force.plot(hull[:, 0], hull[:, 1], color="tab:blue", label="P_f")
    ax_force.plot(
        result.upper_bound * np.cos(t),
        result.upper_bound * np.sin(t),
        color="tab:orange",
        label=f"Q_f = {result.upper_bound:.4f}",
    )
    per = len(f) // len(result.contacts)  # forces per contact: 1, or 2 with friction
    for k, g in enumerate(f):
        ax_force.annotate("", g, (0, 0), arrowprops={"arrowstyle": "-|>", "color": "tab:red"})
        label = result.contacts[k // per].label + ("+-"[k % per] if per == 2 else "")
        ax_force.annotate(label, 1.08 * g, ha="center", va="center", fontsize=8)
    reach = 1.25 * max(1.0, float(np.abs(f).max()))
    ax_force.set_aspect("equal")
    ax_force.set_xlim(-reach, reach)
    ax_force.set_ylim(-reach, reach)
    ax_force.set_title("force space")
    ax_force.legend(loc="lower right", fontsize=8)

    # wrench space: the tetrahedron P_w and the inscribed ball of radius Q
    faces = ((0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3))
    if mu > 0:
        faces = ConvexHull(w).simplices
    tris = [[w[i], w[j], w[k]] for i, j, k in faces]
    ax_wrench.add_collection3d(
        Poly3DCollection(tris, alpha=0.15, facecolor="tab:blue", edgecolor="tab:blue")
    )
    ax_wrench.scatter(w[:, 0], w[:, 1], w[:, 2], color="tab:red")
    u, s = np.meshgrid(np.linspace(0, 2 * np.pi, 24), np.linspace(0, np.pi, 12))
    q = result.quality
    ax_wrench.plot_wireframe(
        q * np.cos(u) * np.sin(s),
        q * np.sin(u) * np.sin(s),
        q * np.cos(s),
        color="tab:orange",
        lw=0.5,
    )
    if worst_case is not None and worst_case > 0:
        ax_wrench.plot_wireframe(
            worst_case * np.cos(u) * np.sin(s),
            worst_case * np.sin(u) * np.sin(s),
            worst_case * np.cos(s),
            color="tab:green",
            lw=0.5,
        )
    lim = max(1.0, float(np.abs(w[:, 2]).max()))
    side = max(1.0, float(np.abs(w[:, :2]).max()))
    ax_wrench.set_xlim(-side, side)
    ax_wrench.set_ylim(-side, side)
    ax_wrench.set_zlim(-lim, lim)
    ax_wrench.set_box_aspect((side, side, lim))  # equal units: the ball looks like a ball
    ax_wrench.set_xlabel("f_x")
    ax_wrench.set_ylabel("f_y")
    ax_wrench.set_zlabel("torque")
    title = f"wrench space, Q = {q:.4f}"
    if worst_case is not None:
        title += f" (worst case {worst_case:.4f}, green)"
    ax_wrench.set_title(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_tolerance_curve(curves: dict, path: str | Path, label: str = "") -> Path:
    """Worst-case Q against tolerance r for each fixture in ``curves`` (name -> (r, Q))."""
    matplotlib = require("matplotlib", "plot", "a picture (--plot)")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise ValueError(f"picture format must be one of {', '.join(FORMATS)}, got {path.suffix!r}")
    fig, ax = plt.subplots(figsize=(7.5, 5.0), dpi=DPI)
    for name, (r, q) in curves.items():
        ax.plot(r, q, marker=".", label=name)
    ax.set_xlabel("locator tolerance r (each contact anywhere within +-r of its place)")
    ax.set_ylabel("worst-case Q")
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    ax.set_title(f"worst-case quality against tolerance{': ' + label if label else ''}")
    ax.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_solid(result, path: str | Path) -> Path:
    """Write the picture of a solid's fixture to ``path`` (.png, .svg or .pdf): three
    orthographic views and an isometric view (``display.solid_picture``: face edges, hidden
    ones dimmed), the contacts with their inward normals and faces (with friction, their
    pyramids' edges), Q, status and gap."""
    from formclosure.display.picture import summary
    from formclosure.display.solid_picture import VIEWS, cone_edges, face_edges, projected

    matplotlib = require("matplotlib", "plot", "a picture (--plot)")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise ValueError(f"picture format must be one of {', '.join(FORMATS)}, got {path.suffix!r}")
    part = result.part
    ends, faces = face_edges(part)
    fig, axes = plt.subplots(1, 4, figsize=(16.0, 4.6), dpi=DPI)
    size = float(np.ptp(part.vertices, axis=0).max()) or 1.0
    for ax, (name, frame, view_dir) in zip(axes, VIEWS, strict=True):
        flat = ends @ frame.T
        front = projected(part, view_dir, faces)
        ax.add_collection(
            LineCollection(flat[~front], colors="0.82", linewidths=0.6, linestyles="dashed")
        )
        ax.add_collection(LineCollection(flat[front], colors="0.45", linewidths=1.0))
        c = part.center @ frame.T
        ax.plot(*c, "o", color="0.3", ms=3)
        for contact in result.contacts:
            p = np.asarray(contact.point) @ frame.T
            n = np.asarray(contact.normal) @ frame.T
            cone = [(p, p + 0.12 * size * f) for f in cone_edges(contact, frame)]
            ax.add_collection(LineCollection(cone, colors="tab:red", linewidths=0.6, zorder=4))
            ax.plot(*p, "o", color="tab:red", ms=5, zorder=5)
            ax.annotate(
                "",
                p + 0.12 * size * n,
                p,
                arrowprops={"arrowstyle": "->", "color": "tab:red", "lw": 1.4},
            )
            ax.annotate(
                contact.label,
                p - 0.07 * size * n,
                ha="center",
                va="center",
                fontsize=8,
                color="tab:red",
            )
        pts = part.vertices @ frame.T
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        pad = 0.12 * float(np.max(hi - lo))
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
        ax.set_aspect("equal")
        ax.set_title(name, fontsize=10)
        ax.tick_params(labelsize=7)
    fig.suptitle(summary(result), fontsize=11)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


SMALL_MULTIPLES = 5  # the next fixtures drawn beside the best


def plot_modular(result, path: str | Path) -> Path:
    """Write the picture of a modular kit's fixtures to ``path`` (.png, .svg or .pdf): the
    best fixture large — the plate's holes, the part at its pose, the three pins and the
    clamp's push — and the next ones small beside it, each with its Q."""
    matplotlib = require("matplotlib", "plot", "a picture (--plot)")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise ValueError(f"picture format must be one of {', '.join(FORMATS)}, got {path.suffix!r}")
    part, shown = result.part, result.fixtures[: 1 + SMALL_MULTIPLES]
    rest = len(shown) - 1
    cols = max(1, (rest + 1) // 2)
    fig = plt.figure(figsize=(6.0 + 3.0 * cols if rest else 6.5, 6.0), dpi=DPI)
    grid = fig.add_gridspec(2, 2 + cols) if rest else fig.add_gridspec(1, 1)
    axes = [fig.add_subplot(grid[:, :2])] + [
        fig.add_subplot(grid[n // cols, 2 + n % cols]) for n in range(rest)
    ]
    d, r = result.pitch, result.pin_radius
    frame = part.frame
    for rank, (ax, f) in enumerate(zip(axes, shown, strict=False), 1):
        outline = f.to_plate(np.vstack([part.vertices, part.vertices[:1]]))
        pins = f.to_plate([p.centre for p in f.locators])
        lo = np.minimum(outline.min(axis=0), pins.min(axis=0)) - 2 * r - 0.5 * d
        hi = np.maximum(outline.max(axis=0), pins.max(axis=0)) + 2 * r + 0.5 * d
        if result.plate is not None:
            lo, hi = np.minimum(lo, (0.0, 0.0)), np.maximum(hi, result.plate)
            ax.add_patch(plt.Rectangle((0, 0), *result.plate, fill=False, ec="0.6", lw=0.8))
        i = np.arange(np.ceil(lo[0] / d), np.floor(hi[0] / d) + 1)
        j = np.arange(np.ceil(lo[1] / d), np.floor(hi[1] / d) + 1)
        hx, hy = np.meshgrid(i * d, j * d)
        if result.plate is not None:
            inside = (hx >= 0) & (hx <= result.plate[0]) & (hy >= 0) & (hy <= result.plate[1])
            hx, hy = hx[inside], hy[inside]
        ax.plot(np.ravel(hx), np.ravel(hy), "o", ms=2.0 if rank == 1 else 1.2, color="0.7")
        ax.fill(outline[:, 0], outline[:, 1], color="0.93", zorder=1)
        ax.plot(outline[:, 0], outline[:, 1], color="0.45", lw=1.0, zorder=2)
        for pin, centre in zip(f.locators, pins, strict=True):
            ax.add_patch(Circle(centre, r, color="tab:blue", zorder=3))
            if rank == 1:
                ax.annotate(pin.label, centre + (r, r), xytext=(3, 3), textcoords="offset points",
                            color="tab:blue", fontsize=8)  # fmt: skip
        k = part.labels.index(f.clamp.label)
        p = f.to_plate([f.clamp.point])[0]
        c, s = np.cos(f.angle), np.sin(f.angle)
        n = np.array([[c, -s], [s, c]]) @ frame.inward[k]
        size = float(np.ptp(outline, axis=0).max())
        ax.annotate("", xy=p, xytext=p - 0.15 * size * n, zorder=4,
                    arrowprops={"arrowstyle": "-|>", "color": "tab:red", "lw": 1.5})  # fmt: skip
        if rank == 1:
            ax.annotate(f"clamp {f.clamp.label}", p - 0.15 * size * n, color="tab:red",
                        fontsize=8, xytext=(4, -10), textcoords="offset points")  # fmt: skip
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7 if rank > 1 else 8)
        title = f"#{rank}  Q {f.quality:.5f}"
        ax.set_title(title if rank > 1 else f"best of {result.count} fixtures: Q {f.quality:.6f}",
                     fontsize=9 if rank > 1 else 11)  # fmt: skip
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
