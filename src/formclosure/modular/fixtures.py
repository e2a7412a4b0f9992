"""Every fixture a modular kit can build for a polygonal part — three round pins on a square
lattice of holes and a clamp — ranked by Q, the best proven (Brost & Goldberg 1996, with the
clamp placed optimally).

The algorithm, in the order it runs:

1. the lattice vectors a pair of pins can span (``poses.lattice_vectors``), kept per pair of
   edges where the pins' centres can be that far apart (``poses.segment_gaps``);
2. every pose at which three pins touch three edges (``poses.poses``: at most two per edges
   and pair of holes), the locators' touching points within the usable edges;
3. valid: the pins apart (holes at least 2r apart), no disc overlapping the part anywhere
   (GEOS, via shapely), the holes on the plate;
4. the same fixture found again (pins relabelled, another congruent hole triangle, a quarter
   turn of the lattice) counted once: the same three touching points and edges;
5. closure and the bound D_3 of every fixture (``clamp.closure_intervals``), then the best
   clamps in the bound's order until the K-th best Q is at least every bound left
   (``clamp.best_clamps``): the best K are proven without solving every clamp.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from formclosure.base.errors import InvalidKit, LimitExceeded
from formclosure.generated.numpy import faces as faces_kernels
from formclosure.geometry.polygon import Polygon
from formclosure.modular.clamp import (
    NIL,
    ClampEdges,
    Faces,
    best_clamps,
    closes,
    closure_intervals,
)
from formclosure.modular.poses import first_quadrant, lattice_vectors, poses, segment_gaps

MAX_REACH = 200  # pitches two pins may be apart: ~126,000 lattice vectors
MAX_PAIRS = 2e9  # places of the second and third pins to join (a few minutes)
SIZE_TOL = 1e-9  # of the part's size: a touching point this far past a usable end still counts
KEY_DIGITS = 7  # the same fixture: touching points equal to 1e-7 of the part's size
CHUNK = 200_000  # candidate poses solved at once
BATCH = 256  # clamps solved at once, best bound first


@dataclass(frozen=True)
class Locator:
    """A pin: its hole ``(i, j)`` on the plate, the edge it touches (0-based number and
    label), the touching point and the pin's centre, both in the part's coordinates."""

    hole: tuple[int, int]
    edge: int
    label: str
    point: tuple[float, float]
    centre: tuple[float, float]


@dataclass(frozen=True)
class Clamp:
    """The clamp: the edge it pushes on and its point, in the part's coordinates."""

    edge: int
    label: str
    point: tuple[float, float]


@dataclass(frozen=True)
class ModularFixture:
    """One fixture: Q, the part's pose on the plate (plate point = R(angle) part point +
    translation), the three locators and the best clamp.

    Attributes:
        quality: Q of the fixture (three locators and the clamp).
        angle: the part's rotation on the plate (radians).
        translation: the part's translation on the plate.
        locators: the three locator pins (hole, edge, contact point).
        clamp: the best clamp.

    Examples:
        >>> import formclosure as fc
        >>> part, _ = fc.read_part('examples/bracket.dxf')
        >>> best = fc.modular_fixtures(part, pitch=25, pin_radius=6, top=1).fixtures[0]
        >>> [pin.label for pin in best.locators], best.clamp.label
        (['E1', 'E52', 'E107'], 'E104')
    """

    quality: float
    angle: float
    translation: tuple[float, float]
    locators: tuple[Locator, Locator, Locator]
    clamp: Clamp

    def to_plate(self, points) -> np.ndarray:
        """Part coordinates ``(..., 2)`` to plate coordinates."""
        c, s = math.cos(self.angle), math.sin(self.angle)
        p = np.asarray(points, dtype=float)
        return p @ np.array([[c, s], [-s, c]]) + np.asarray(self.translation)


@dataclass
class ModularResult:
    """The best fixtures, best first, and what the enumeration found.

    ``count``: distinct valid fixtures with closure (Q > 0); ``status``: "optimal" (no valid
    fixture outside ``fixtures`` has a higher Q than the last listed) or "time limit" (then
    ``upper_bound_rest`` bounds the Q of those not solved, ``inf`` when the enumeration itself
    did not finish: ``stats["edges_done"]`` of the usable edges were taken as the first
    locator's); ``rejected``: the poses of three
    pins touching three edges that were not valid, by reason.

    Attributes:
        fixtures: the best :class:`ModularFixture` objects, best first.
        count: distinct valid fixtures with closure (Q > 0).
        status: ``"optimal"`` or ``"time limit"``.
        pitch: the lattice's hole spacing.
        pin_radius: the pins' radius.
        margin: the margin solved with.
        plate: the plate's size ``(width, height)``, or None for an unbounded lattice.
        upper_bound_rest: with a time limit, a bound on the Q of the fixtures not solved.
        rejected: poses of three pins touching three edges that were not valid, by reason.
        stats: counts of the enumeration.
        part: the outline.

    Examples:
        >>> import formclosure as fc
        >>> part, _ = fc.read_part('examples/bracket.dxf')
        >>> kit = fc.modular_fixtures(part, pitch=25, pin_radius=6, top=2)
        >>> len(kit.fixtures), kit.count, kit.fixtures[0].quality >= kit.fixtures[1].quality
        (2, 302, True)
    """

    fixtures: list[ModularFixture]
    count: int
    status: str
    pitch: float
    pin_radius: float
    margin: float
    plate: tuple[float, float] | None
    upper_bound_rest: float = 0.0
    rejected: dict[str, int] = field(default_factory=dict)
    stats: dict = field(default_factory=dict)
    part: Polygon | None = field(default=None, repr=False)

    @property
    def best(self) -> ModularFixture | None:
        return self.fixtures[0] if self.fixtures else None

    def _repr_svg_(self) -> str:
        """The best fixture on the plate, in Jupyter."""
        from formclosure.display.modular_picture import kit_svg

        return kit_svg(self)

    def _repr_html_(self) -> str:
        """The best fixture on the plate and the table of the best, in Jupyter."""
        from formclosure.display.modular_picture import fixtures_table, kit_svg

        return f"<div>{kit_svg(self)}</div>" + (fixtures_table(self) if self.fixtures else "")


def _positive(name: str, value) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InvalidKit(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(x) or x <= 0:
        raise InvalidKit(f"{name} must be a positive number, got {value!r}")
    return x


def _check(part, pitch, pin_radius, top, plate, time_limit):
    if not isinstance(part, Polygon):
        raise InvalidKit(
            f"a modular fixture needs a planar part (a Polygon), got {type(part).__name__}"
        )
    pitch, radius = _positive("pitch", pitch), _positive("pin_radius", pin_radius)
    if top is not None and (
        isinstance(top, bool) or not isinstance(top, int | np.integer) or top < 1
    ):
        raise InvalidKit(
            f"top must be a whole number of fixtures, at least 1 (or None: every one), got {top!r}"
        )
    if plate is not None:
        try:
            w, h = plate
        except (TypeError, ValueError):
            raise InvalidKit(f"plate must be (width, height), got {plate!r}") from None
        plate = (_positive("the plate's width", w), _positive("the plate's height", h))
    if time_limit is not None:
        time_limit = _positive("time_limit", time_limit)
    return pitch, radius, None if top is None else int(top), plate, time_limit


def modular_fixtures(
    part: Polygon,
    pitch: float,
    pin_radius: float,
    margin: float = 0.0,
    top: int | None = 10,
    plate=None,
    time_limit: float | None = None,
    torque_scale: float | str = "radius",
) -> ModularResult:
    """The valid fixtures of three pins and a clamp a modular kit builds for ``part``, best Q
    first.

    Args:
        part: the part's outline.
        pitch: the lattice's pitch d: holes at ``(i d, j d)``.
        pin_radius: the pins' radius r.
        margin: length kept free at both ends of every edge (pins and clamp).
        top: how many fixtures to list (the best ``top``, proven); None: every fixture with
            closure (every clamp solved).
        plate: ``(W, H)``: every pin's hole within ``[0, W] x [0, H]``; unbounded if None.
        time_limit: seconds for the whole enumeration; past it the status is "time limit"
            and ``upper_bound_rest`` bounds what was not solved (``inf`` if poses were left
            unenumerated).  Without one, a kit too fine for the part (more than ``MAX_PAIRS``
            places of pins to join) is refused (``LimitExceeded``).
        torque_scale: lambda of Q, as in ``optimal_grasp`` (the radius by default).

    Returns:
        A :class:`ModularResult`.

    Raises:
        InvalidKit: a pitch, pin radius or plate that is not a positive number, or a part
            that is not a polygon.

    Examples:
        >>> import formclosure as fc
        >>> part, _ = fc.read_part('examples/bracket.dxf')
        >>> kit = fc.modular_fixtures(part, pitch=25, pin_radius=6, top=3)
        >>> kit.count, kit.status
        (302, 'optimal')
        >>> round(kit.fixtures[0].quality, 7)
        0.3207606
    """
    start = time.perf_counter()
    pitch, r, top, plate, time_limit = _check(part, pitch, pin_radius, top, plate, time_limit)
    lam = part.torque_scale(torque_scale)
    k, s0, s1, p0, p1 = part.usable_spans(margin)
    # in coordinates about the part's box centre (a lattice translation is the same fixture):
    # far from the origin the poses' equation would cancel digits
    origin = 0.5 * (part.vertices.min(axis=0) + part.vertices.max(axis=0))
    p0, p1, centre = p0 - origin, p1 - origin, part.center - origin
    f = part.frame
    inward = f.inward[k]
    m = -inward  # outward normals
    size = float(np.max(part.vertices.max(axis=0) - part.vertices.min(axis=0)))
    tol = SIZE_TOL * size
    g0, g1 = p0 + r * m, p1 + r * m  # where the pins' centres can be
    least, greatest = segment_gaps(g0, g1)
    reach = float(greatest.max()) + tol if len(k) else 0.0
    if reach > MAX_REACH * pitch:
        raise LimitExceeded(
            f"pitch {pitch:g} is too fine for this part: its pins can be {reach:.4g} apart, "
            f"{reach / pitch:.0f} pitches (at most {MAX_REACH}); use a pitch of at least "
            f"{reach / MAX_REACH:.3g}"
        )
    vectors = lattice_vectors(reach, pitch)
    stats = {"usable_edges": int(len(k)), "lattice_vectors": int(len(vectors))}
    deadline = None if time_limit is None else start + time_limit
    found = _enumerate(
        part,
        k,
        p0,
        p1,
        m,
        r,
        pitch,
        least,
        greatest,
        vectors,
        tol,
        plate,
        stats,
        deadline,
        origin,
    )
    rejected = found.pop("rejected")
    keys, touch, edges, holes, phi, centres = (
        found[x] for x in ("keys", "touch", "edges", "holes", "phi", "centres")
    )
    # 5: closure and bounds, then the clamps best bound first
    angles = f.angle[k][edges]
    torques = lam * faces_kernels.contact_torque(touch, centre, angles)
    clamp = ClampEdges(
        k,
        f.angle[k],
        lam * faces_kernels.contact_torque(p0, centre, f.angle[k]),
        lam * faces_kernels.contact_torque(p1, centre, f.angle[k]),
        p0,
        p1,
    )
    closed = np.zeros(len(keys), dtype=np.int8)
    bound = np.zeros(len(keys))
    for lo in range(0, len(keys), BATCH):
        sl = slice(lo, lo + BATCH)
        faces = Faces(angles[sl], torques[sl], clamp)
        c, bound[sl], low, high = closure_intervals(angles[sl], torques[sl], clamp, faces)
        closed[sl] = closes(faces, c, low, high)
    unsure = np.flatnonzero(closed < 0)  # (Q tiny wherever the probes looked: solved here)
    for lo in range(0, len(unsure), BATCH):
        rows = unsure[lo : lo + BATCH]
        closed[rows] = best_clamps(angles[rows], torques[rows], clamp)[0] > NIL
    closed = closed.astype(bool)
    rejected["no closure"] = int(np.count_nonzero(~closed))
    order = np.flatnonzero(closed)
    order = order[np.lexsort((order, -bound[order]))]  # best bound first (ties: found first)
    got_q, got_row, got_u = (
        np.zeros(len(keys)),
        np.zeros(len(keys), dtype=np.int64),
        np.zeros(len(keys)),
    )
    status, rest, solved = "optimal", 0.0, 0
    while solved < len(order):
        if top is not None and solved >= top:
            kth = np.partition(got_q[order[:solved]], solved - top)[solved - top]
            if kth >= bound[order[solved]]:  # no clamp left can beat the K-th best
                break
        if solved and time_limit is not None and time.perf_counter() - start > time_limit:
            status, rest = "time limit", float(bound[order[solved]])
            break
        rows = order[solved : solved + BATCH]
        got_q[rows], got_row[rows], got_u[rows] = best_clamps(angles[rows], torques[rows], clamp)
        solved += len(rows)
    done = order[:solved]
    done = done[np.lexsort((done, -got_q[done]))]  # best Q first (ties: found first)
    best = [(float(got_q[i]), int(i), int(got_row[i]), float(got_u[i])) for i in done]
    fixtures = [
        _fixture(
            part, k, p0, p1, q, i, j, u, touch, edges, holes, phi, centres, pitch, plate, origin
        )
        for q, i, j, u in (best if top is None else best[:top])
        if q > NIL
    ]
    if stats["edges_done"] < len(k):  # the enumeration stopped at the time limit
        status, rest = "time limit", math.inf
    stats.update(clamps_solved=solved, seconds=time.perf_counter() - start)
    return ModularResult(
        fixtures, int(closed.sum()), status, pitch, r, float(margin), plate, rest,
        rejected, stats, part,
    )  # fmt: skip


def _enumerate(
    part, k, p0, p1, m, r, pitch, least, greatest, vectors, tol, plate, stats, deadline, origin
):
    """Steps 1-4: the distinct valid fixtures' locators (closure not yet checked); past the
    ``deadline`` the edges not yet taken as the first locator's are left (``stats``
    says how many were done)."""
    import shapely

    u = len(k)
    lengths = pitch * np.hypot(vectors[:, 0], vectors[:, 1])
    quad = np.flatnonzero(first_quadrant(vectors))

    def fits(e: int) -> np.ndarray:  # 1: pins on edges e and j can be pitch |v| apart (U, V)
        return (lengths[None, :] >= least[e][:, None] - tol) & (
            lengths[None, :] <= greatest[e][:, None] + tol
        )

    d = p1 - p0
    span = np.linalg.norm(d, axis=1)
    direction = d / np.where(span > 0, span, 1.0)[:, None]
    g = np.einsum("ij,ij->i", m, p0) + r  # grown lines: m . P = g
    outline = shapely.Polygon(part.vertices - origin)
    shapely.prepare(outline)
    rejected = {"pins overlap each other": 0, "a pin overlaps the part": 0, "off the plate": 0}
    out = {x: [] for x in ("touch", "edges", "holes", "phi", "centres")}
    candidates = poses_found = 0
    work = 0  # pairs of the second and third pins' places to join
    for e in range(u):
        near = fits(e)[e:]
        work += np.count_nonzero(near[:, quad]) * np.count_nonzero(near)
    if deadline is None and work > MAX_PAIRS:
        raise LimitExceeded(
            f"pitch {pitch:g} with pins of radius {r:g} leaves {work:.3g} pairs of pin "
            f"places to try on this part (at most {MAX_PAIRS:.0e} without a time limit): use a "
            "coarser pitch, or give a time limit for what it finds in that time"
        )
    stats["edges_done"] = 0
    late = False
    for e1 in range(u):
        if late:
            break
        # pin 2 on e2 >= e1 at b (first quadrant), pin 3 on e3 >= e2 at c
        reach = fits(e1)
        e2, bi = np.nonzero(reach[:, quad])
        keep = e2 >= e1
        e2, b = e2[keep], vectors[quad[bi[keep]]]
        e3, c = np.nonzero(reach)
        c = vectors[c]
        for lo in range(0, len(e2) if len(e3) else 0, max(1, CHUNK // max(len(e3), 1))):
            if deadline is not None and time.perf_counter() > deadline:
                late = True
                break
            sl = slice(lo, lo + max(1, CHUNK // max(len(e3), 1)))
            a2, b2 = e2[sl, None], b[sl, None, :]
            gap = pitch * np.hypot(*(c[None, :, :] - b2).transpose(2, 0, 1))
            ok = (e3[None, :] >= a2) & (gap >= least[a2, e3[None, :]] - tol)
            ok &= gap <= greatest[a2, e3[None, :]] + tol
            ok &= np.any(c[None, :, :] != b2, axis=-1)
            i2, i3 = np.nonzero(ok)
            if not len(i2):
                continue
            candidates += len(i2)
            trip = np.column_stack([np.full(len(i2), e1), e2[sl][i2], e3[i3]])
            bb, cc = b[sl][i2], c[i3]
            row, phi, centres = poses(m[trip], g[trip], bb, cc, pitch)
            trip, bb, cc = trip[row], bb[row], cc[row]
            poses_found += len(row)
            # 2: the touching points within the usable edges
            touch = centres - r * m[trip]
            s = np.einsum("kij,kij->ki", touch - p0[trip], direction[trip])
            on = np.all((s >= -tol) & (s <= span[trip] + tol), axis=1)
            s = np.clip(s, 0.0, span[trip])  # (a touch within tol of an end: at the end)
            s = np.where(s <= tol, 0.0, np.where(s >= span[trip] - tol, span[trip], s))
            touch = p0[trip] + s[..., None] * direction[trip]
            # 3: valid
            apart = (
                np.minimum(np.minimum(np.hypot(*bb.T), np.hypot(*cc.T)), np.hypot(*(cc - bb).T))
                * pitch
                >= 2 * r - tol
            )
            clear = np.ones(len(row), dtype=bool)
            test = np.flatnonzero(on & apart)
            if len(test):
                gaps = shapely.distance(outline, shapely.points(centres[test].reshape(-1, 2)))
                clear[test] = np.all(gaps.reshape(-1, 3) >= r - tol, axis=1)
            holes = np.stack([np.zeros_like(bb), bb, cc], axis=1)
            board = _on_plate(holes, pitch, plate, tol)
            rejected["pins overlap each other"] += int(np.count_nonzero(on & ~apart))
            rejected["a pin overlaps the part"] += int(np.count_nonzero(on & apart & ~clear))
            rejected["off the plate"] += int(np.count_nonzero(on & apart & clear & ~board))
            good = on & apart & clear & board
            out["touch"].append(touch[good])
            out["edges"].append(trip[good])
            out["holes"].append(holes[good])
            out["phi"].append(phi[good])
            out["centres"].append(centres[good])
        stats["edges_done"] = e1 if late else e1 + 1
    cat = {
        x: np.concatenate(v) if v else np.zeros((0,) + shape)
        for (x, v), shape in zip(out.items(), [(3, 2), (3,), (3, 2), (), (3, 2)], strict=True)
    }
    cat["edges"] = cat["edges"].astype(np.int64)
    cat["holes"] = cat["holes"].astype(np.int64)
    # 4: the same fixture once: its locators sorted, their points rounded
    size = tol / SIZE_TOL  # (the part's size)
    q = np.round(cat["touch"] / (size * 10.0**-KEY_DIGITS)).astype(np.int64)
    per = np.concatenate([cat["edges"][..., None], q], axis=-1)  # (N, 3, 3)
    order = np.lexsort((per[..., 2], per[..., 1], per[..., 0]), axis=-1)
    keys = np.take_along_axis(per, order[..., None], axis=1).reshape(len(per), 9)
    _, first = np.unique(keys, axis=0, return_index=True)
    first = np.sort(first)
    stats.update(
        candidates=candidates,
        poses=poses_found,
        valid_poses=int(len(keys)),
        distinct=int(len(first)),
    )
    found = {x: v[first] for x, v in cat.items()}
    found["keys"] = keys[first]
    found["rejected"] = rejected
    return found


def _on_plate(holes: np.ndarray, pitch: float, plate, tol: float) -> np.ndarray:
    """Do the holes fit the plate (as placed, or after a quarter turn of the lattice)?"""
    if plate is None:
        return np.ones(len(holes), dtype=bool)
    w, h = plate
    di = pitch * (holes[..., 0].max(axis=1) - holes[..., 0].min(axis=1))
    dj = pitch * (holes[..., 1].max(axis=1) - holes[..., 1].min(axis=1))
    return ((di <= w + tol) & (dj <= h + tol)) | ((dj <= w + tol) & (di <= h + tol))


def _fixture(part, k, p0, p1, q, i, j, u, touch, edges, holes, phi, centres, pitch, plate, origin):
    """The fixture ``i`` with its clamp on usable edge ``j`` at ``u``, posed on the plate:
    of the four quarter turns of the lattice (the same fixture), the one with the smallest
    turn of the part that fits the plate."""
    best = None
    for turn in range(4):
        theta = -float(phi[i]) + turn * math.pi / 2  # plate = R(theta) part + t
        theta = math.remainder(theta, 2 * math.pi)
        c, s = math.cos(theta), math.sin(theta)
        rot = np.array([[c, -s], [s, c]])
        plate_pts = centres[i] @ rot.T  # d h - t
        h = holes[i] @ np.linalg.matrix_power(np.array([[0, -1], [1, 0]]), turn).T
        h = h - h.min(axis=0)
        t = pitch * h[0] - plate_pts[0]
        if plate is not None:
            span = pitch * (h.max(axis=0))
            if span[0] > plate[0] * (1 + 1e-12) or span[1] > plate[1] * (1 + 1e-12):
                continue
        if best is None or abs(theta) < abs(best[0]) - 1e-12:
            best = (theta, t, h)
    theta, t, h = best
    c, s = math.cos(theta), math.sin(theta)
    t = t - np.array([[c, -s], [s, c]]) @ origin  # (the poses are about ``origin``)
    pins = sorted(range(3), key=lambda a: (int(edges[i][a]), *touch[i][a].tolist()))
    locators = tuple(
        Locator(
            (int(h[a][0]), int(h[a][1])),
            part.numbers[int(k[edges[i][a]])],
            part.labels[int(k[edges[i][a]])],
            tuple(float(x) for x in touch[i][a] + origin),
            tuple(float(x) for x in centres[i][a] + origin),
        )
        for a in pins
    )
    point = p0[j] + u * (p1[j] - p0[j]) + origin
    clamp = Clamp(part.numbers[int(k[j])], part.labels[int(k[j])], tuple(float(x) for x in point))
    return ModularFixture(float(q), theta, (float(t[0]), float(t[1])), locators, clamp)
