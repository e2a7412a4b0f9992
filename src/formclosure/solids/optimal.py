"""The optimal seven-locator fixture of a solid part (``optimal_grasp`` on a Polyhedron), its
optimal frictional grasp with two to four fingers, and the optimum on given faces
(``face_optimal``, the analogue of the plane's edge-optimal grasp).

Seven frictionless contacts, the least that can hold a solid (MATH.md, "Solids"), placed on
the part's planar faces by the best-first search of ``search``; with friction, two to four
fingers, each pushing within an ``m``-edge pyramid (``friction_search``).  The answer is
always the best placement found with a certified upper bound on every placement
(``upper_bound_global``); its status is ``"optimal"`` when the two agree to ``search.GAP``
(relative).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from formclosure.base.errors import InvalidConstraint, InvalidFriction, InvalidPolyhedron
from formclosure.geometry.polyhedron import Polyhedron
from formclosure.solids.quality import SIMPLEX, quality
from formclosure.solids.search import GAP, SolidSearch

DEFAULT_TIME_LIMIT = 10.0  # seconds, when none is given: the proof of a solid is slow
CONE_EDGES = 8  # edges of the friction pyramid (as GraspIt! and Dex-Net)
FINGERS = (2, 3, 4)  # frictional contacts on a solid
# Two point contacts, however rough, let the part turn about the line through them: every
# force passes through that line, so the twist about it does no work against any primitive
# wrench and the origin lies on their hull's boundary (Q = 0 exactly, for every placement).
TWO_FINGERS = (
    "no form closure with 2 fingers: two point contacts with friction cannot resist turning "
    "about the line through them (the pyramid has no torsional friction), so Q = 0 for every "
    "placement; use 3 or 4 fingers"
)
NEAR_REVOLUTION = 0.02  # a turning reach below this: the part is nearly a solid of revolution


@dataclass(frozen=True)
class SolidContact:
    """One contact of a solid's fixture: its face (0-based; label ``F<face + 1>``), point,
    inward unit normal and position ``(s, t)`` in the face's frame.

    Attributes:
        face: the face's 0-based number (label ``F<face + 1>``).
        label: the face's label, ``"F3"``.
        point: ``(x, y, z)`` on the face.
        normal: the face's inward unit normal.
        position: ``(s, t)`` in the face's own frame (``Polyhedron.point``).
        fixed: placed by the designer (``optimal_grasp(..., fixed=...)``).

    Examples:
        >>> import formclosure as fc
        >>> part, _ = fc.read_part('examples/bracket_3d.stl')
        >>> c = fc.optimal_grasp(part, margin=1.0, time_limit=2).contacts[0]
        >>> c.label.startswith('F'), len(c.point), len(c.normal)
        (True, 3, 3)
    """

    face: int
    label: str
    point: tuple[float, float, float]
    normal: tuple[float, float, float]
    position: tuple[float, float]
    fixed: bool = False
    forces: tuple | None = None  # with friction: the pyramid's m edge forces (unit normal force)


@dataclass(frozen=True)
class SolidGraspResult:
    """The optimal fixture of a solid: ``quality`` Q of the seven contacts (0 without
    closure), ``upper_bound_global`` (no placement on the part does better), ``status``.

    Attributes:
        quality: Q of the contacts, the radius of the largest ball in their wrench hull in R^6
            (0 without closure).
        contacts: one :class:`SolidContact` per contact.
        status: ``"optimal"`` when proven, else why it stopped.
        upper_bound_global: no placement on the part has Q above this (the proof).
        stats: counts of the search (nodes, climbs, samples, ...).
        margin: the margin solved with.
        torque_scale: the lambda used.
        part: the :class:`Polyhedron` solved on.
        contact_count: the number of contacts (seven without friction).
        notes: what the solver noticed (a part nearly a solid of revolution, ...).
        friction: the friction coefficient mu of every contact.

    Examples:
        >>> import formclosure as fc
        >>> part, _ = fc.read_part('examples/bracket_3d.stl')
        >>> fixture = fc.optimal_grasp(part, margin=1.0, time_limit=2)
        >>> fixture.contact_count, fixture.form_closure
        (7, True)
        >>> fixture.quality <= fixture.upper_bound_global
        True
    """

    quality: float
    contacts: tuple[SolidContact, ...]
    status: str
    upper_bound_global: float
    stats: dict
    margin: float
    torque_scale: float
    part: Polyhedron | None = field(default=None, repr=False)
    contact_count: int = SIMPLEX
    notes: tuple[str, ...] = ()
    friction: float = 0.0
    cone_edges: int = 0

    @property
    def form_closure(self) -> bool:
        return self.quality > 0.0

    @property
    def gap(self) -> float:
        """Certified distance to the optimum: ``upper_bound_global - quality`` (>= 0)."""
        return max(self.upper_bound_global - self.quality, 0.0)

    @property
    def faces(self) -> tuple[int, ...]:
        return tuple(c.face for c in self.contacts)

    @property
    def center(self) -> np.ndarray:
        return self.part.center

    def wrenches(self) -> np.ndarray:
        """``(7, 6)``: the contacts' wrenches ``(n, lambda (p - c) x n)``; with friction
        ``(k m, 6)``, the primitive wrenches ``(f, lambda (p - c) x f)`` of every contact's
        pyramid edges ``f`` (``forces``)."""
        if self.friction:
            p = np.array([c.point for c in self.contacts for _ in c.forces])
            f = np.array([force for c in self.contacts for force in c.forces])
        else:
            p = np.array([c.point for c in self.contacts])
            f = np.array([c.normal for c in self.contacts])
        return np.hstack([f, self.torque_scale * np.cross(p - self.part.center, f)])

    def _repr_html_(self) -> str:
        from formclosure.display.solid_picture import solid_result_html

        return solid_result_html(self)


def _check_friction(mu, contacts, cone_edges) -> tuple[float, int, int]:
    """``(mu, contacts, m)`` checked: seven frictionless contacts, or two to four frictional
    fingers with an ``m``-edge pyramid (3 <= m <= 64)."""
    from formclosure.friction.cones import check_friction

    mu = check_friction(mu)
    if mu == 0.0:
        return 0.0, SIMPLEX if contacts is None else contacts, 0
    k = 3 if contacts is None else contacts
    if isinstance(k, bool) or not isinstance(k, int | np.integer) or int(k) not in FINGERS:
        raise InvalidFriction(
            f"with friction a solid is grasped by 2, 3 or 4 fingers, got contacts={contacts!r}"
        )
    m = CONE_EDGES if cone_edges is None else cone_edges
    if isinstance(m, bool) or not isinstance(m, int | np.integer) or not 3 <= int(m) <= 64:
        raise InvalidFriction(f"cone_edges must be a whole number from 3 to 64, got {m!r}")
    return mu, int(k), int(m)


def _check(part, margin, time_limit) -> tuple[float, float]:
    if not isinstance(part, Polyhedron):
        raise TypeError(f"part must be a Polyhedron, not {type(part).__name__}")
    m = float(margin)
    if not (m >= 0.0 and math.isfinite(m)):
        raise InvalidPolyhedron(f"the margin must be a non-negative length, got {margin!r}")
    if time_limit is not None and not (time_limit > 0 and math.isfinite(time_limit)):
        raise ValueError(f"time_limit must be a positive number of seconds, got {time_limit!r}")
    return m, DEFAULT_TIME_LIMIT if time_limit is None else float(time_limit)


def optimal_grasp(
    part: Polyhedron,
    margin: float = 0.0,
    torque_scale: float | str | None = None,
    time_limit: float | None = None,
    progress=None,
    *,
    contacts: int | None = None,
    allowed_faces=None,
    fixed=None,
    keep_out=None,
    gap: float = GAP,
    friction: float = 0.0,
    cone_edges: int | None = None,
) -> SolidGraspResult:
    """The optimal seven-contact fixture of a solid, or its optimal grasp by two to four
    frictional fingers (see the module).

    Args:
        part: the solid.
        margin: contacts stay at least this far from every face's boundary.
        torque_scale: lambda; default ``"radius"`` (1 / the largest distance from the centre
            of mass to a vertex: Q does not depend on the mesh's unit).
        time_limit: seconds (default 10); the best placement by then, with its certified
            upper bound, status ``"time limit"``.
        progress: optional ``progress(info)`` (``quality``, ``upper_bound``).
        contacts: 7 without friction (the least number for a solid); with friction 2, 3 or
            4 fingers (default 3).
        allowed_faces: the faces contacts may use (labels ``"F3"`` or 0-based numbers).
        fixed: contacts already placed: points ``(x, y, z)`` on the surface.
        keep_out: zones no contact may lie strictly inside: boxes ``(xmin, ymin, zmin, xmax,
            ymax, zmax)`` or closed meshes (a :class:`Polyhedron` read from a clamp's STL, a
            ``trimesh.Trimesh``, or ``(vertices, triangles)``).
        gap: the relative gap below which the result is ``"optimal"``.
        friction: the friction coefficient mu of every finger (MATH.md, "Friction in 3-D"):
            each pushes within the pyramid of ``n + mu (cos phi t1 + sin phi t2)``, unit
            normal force.  0 (the default): seven frictionless locators.
        cone_edges: the pyramid's edges m (default 8, as GraspIt! and Dex-Net).
    """
    mu, k, m = _check_friction(friction, contacts, cone_edges)
    margin, limit = _check(part, margin, time_limit)
    lam = part.torque_scale("radius" if torque_scale is None else torque_scale)
    if not mu and k != SIMPLEX:
        if k not in FINGERS:
            raise InvalidConstraint(
                f"a solid's fixture has {SIMPLEX} frictionless contacts (the least that can "
                f"hold a solid); {k} asked for"
            )
        status = (
            f"no form closure with {k} frictionless contacts: a solid needs seven (give "
            "friction > 0 for a grasp by fingers)"
        )
        return SolidGraspResult(0.0, (), status, 0.0, {}, margin, lam, part, contact_count=k)
    if mu and k == 2:
        return SolidGraspResult(0.0, (), TWO_FINGERS, 0.0, {}, margin, lam, part, 2, (), mu, m)
    allowed = _faces(part, allowed_faces)
    points = _fixed(part, fixed, k)
    zones = _zones(keep_out)
    kw = {"allowed": allowed, "fixed": points, "gap": gap, "progress": progress, "zones": zones}
    if mu:
        from formclosure.solids.friction_search import FrictionSolidSearch

        search = FrictionSolidSearch(part, lam, margin, k, mu, m, **kw)
    else:
        search = SolidSearch(part, lam, margin, **kw)
    out = search.run(limit)
    return _result(part, out, search, margin, lam, len(points), time_limit is None)


def face_optimal(
    part: Polyhedron,
    faces,
    margin: float = 0.0,
    torque_scale: float | str | None = None,
    time_limit: float | None = None,
    gap: float = GAP,
    *,
    friction: float = 0.0,
    cone_edges: int | None = None,
) -> SolidGraspResult:
    """The optimal placement of seven contacts on the given faces (labels or 0-based numbers;
    repeat one for two contacts on it), or of two to four frictional fingers, with its
    certified bound.

    Args:
        part: the solid.
        faces: seven face labels (``"F3"``) or 0-based numbers, a face repeated for two
            contacts on it.
        margin: distance kept from each face polygon's boundary.
        torque_scale: lambda (default ``"radius"``: 1 / the largest distance from the
            centroid).
        time_limit: seconds; the best placement by then, with its bound.
        gap: the relative gap at which the search stops as proven.
        friction: mu of every finger; then ``faces`` holds one face per finger (2 to 4).
        cone_edges: the friction pyramid's edges m (default 8).

    Returns:
        A :class:`SolidGraspResult`: ``quality``, seven ``contacts`` (face, point, normal),
        ``upper_bound_global`` (no placement on these faces has Q above it), ``status``.

    Raises:
        InvalidConstraint: not seven faces, or a face label the part does not have.

    Examples:
        >>> import formclosure as fc
        >>> part, _ = fc.read_part('examples/bracket_3d.stl')
        >>> r = fc.face_optimal(part, ['F1', 'F1', 'F2', 'F4', 'F7', 'F8', 'F37'], time_limit=1)
        >>> r.form_closure, len(r.contacts), r.quality <= r.upper_bound_global
        (True, 7, True)
    """
    margin, limit = _check(part, margin, time_limit)
    chosen = _face_numbers(part, faces)
    mu, k, m = _check_friction(friction, len(chosen) if friction else None, cone_edges)
    if len(chosen) != k:
        raise InvalidConstraint(f"give {SIMPLEX} faces (repeat one for two contacts on it)")
    lam = part.torque_scale("radius" if torque_scale is None else torque_scale)
    if mu and k == 2:
        return SolidGraspResult(0.0, (), TWO_FINGERS, 0.0, {}, margin, lam, part, 2, (), mu, m)
    kw = {"allowed": sorted(set(chosen)), "gap": gap}
    if mu:
        from formclosure.solids.friction_search import FrictionSolidSearch

        search = FrictionSolidSearch(part, lam, margin, k, mu, m, **kw)
    else:
        search = SolidSearch(part, lam, margin, **kw)
    missing = [part.labels[f] for f in set(chosen) if f not in search.tree.face_roots]
    if missing:
        raise InvalidConstraint(f"no usable region on {', '.join(sorted(missing))} (margin)")
    search.start = tuple(sorted(search.tree.face_roots[f] for f in chosen))
    search.face_set = tuple(sorted(chosen))
    out = search.run(limit)
    return _result(part, out, search, margin, lam, 0, time_limit is None)


def _result(part, out, search, margin, lam, fixed_count, default_limit) -> SolidGraspResult:
    stats = {
        "search": "best-first, solid",
        "nodes": out.stats.nodes,
        "split": out.stats.split,
        "climbs": out.stats.climbs,
        "samples": out.stats.samples,
        "hops": out.stats.hops,
        "level_tests": out.stats.level_tests,
        "level_proofs": out.stats.level_proofs,
        "faces": len(part.labels),
        "usable_faces": len(search.tree.usable_faces),
    }
    notes = []
    mu = getattr(search, "mu", 0.0)
    k, m = search.contacts, getattr(search, "edges", 0)
    if mu:
        stats["search"] = f"best-first, solid, {k} frictional fingers"
        stats["game_bounds"] = out.stats.game_bounds
    elif search.axis_reach < NEAR_REVOLUTION:
        axis = ", ".join(f"{x:.4f}" for x in search.axis)
        notes.append(
            f"the part is nearly a solid of revolution about the axis ({axis}): no "
            f"frictionless contacts resist turning about it by more than {search.axis_reach:.3g}, "
            "so Q is at most that"
        )
    kind = f"{k} fingers with friction {mu:g}" if mu else "seven frictionless contacts"
    common = (margin, lam, part, k, tuple(notes), mu, m)  # (the result's other fields)
    if out.quality <= 0.0:
        status = (
            f"no form closure with {kind} on this part"
            if out.finished
            else f"{out.stopped}: no form-closure placement found yet"
        )
        contacts, quality = (), 0.0
        return SolidGraspResult(quality, contacts, status, out.upper_bound_global, stats, *common)
    contacts = []
    for j, (f, st) in enumerate(zip(out.faces, out.positions, strict=True)):
        p = part.point(f, st)
        contacts.append(
            SolidContact(
                int(f),
                part.labels[f],
                tuple(float(x) for x in p),
                tuple(float(x) for x in part.face_normals[f]),
                (float(st[0]), float(st[1])),
                j < fixed_count,
                _forces(search, f) if mu else None,
            )
        )
    order = sorted(range(len(contacts)), key=lambda j: (not contacts[j].fixed, contacts[j].face))
    contacts = tuple(contacts[j] for j in order)
    if out.finished:
        status = "optimal"
    elif out.stopped == "time limit" and default_limit:
        status = f"time limit (the solid search's default {DEFAULT_TIME_LIMIT:g} s)"
    else:
        status = out.stopped or "stopped"
    return SolidGraspResult(
        float(out.quality), contacts, status, float(out.upper_bound_global), stats, *common
    )


def _forces(search, face: int) -> tuple:
    """The pyramid's edge forces on a face: the force parts of its primitive wrenches."""
    return tuple(tuple(float(x) for x in f[:3]) for f in search.pa[face])


def _face_numbers(part, faces) -> list[int]:
    index = {label: k for k, label in enumerate(part.labels)}
    out = []
    for f in faces:
        if isinstance(f, str):
            if f.upper() not in index:
                raise InvalidConstraint(f"no face {f!r} on the part (faces F1..F{len(index)})")
            out.append(index[f.upper()])
        else:
            k = int(f)
            if not 0 <= k < len(index):
                raise InvalidConstraint(f"no face {k} on the part (0..{len(index) - 1})")
            out.append(k)
    return out


def _faces(part, allowed) -> list[int] | None:
    if allowed is None:
        return None
    out = sorted(set(_face_numbers(part, allowed)))
    if not out:
        raise InvalidConstraint("allowed_faces is empty")
    return out


def _fixed(part, fixed, contacts: int = SIMPLEX) -> list[tuple[int, np.ndarray]]:
    if not fixed:
        return []
    points = list(fixed)
    if len(points) > contacts:
        raise InvalidConstraint(f"{len(points)} fixed contacts; this grasp has {contacts}")
    out = []
    for p in points:
        try:
            out.append(part.locate(p))
        except InvalidPolyhedron as exc:
            raise InvalidConstraint(f"fixed contact: {exc}") from None
    return out


def _zones(zones) -> tuple:
    """Keep-out zones, checked (``geometry.polyhedron.keep_out_zone``)."""
    from formclosure.geometry.polyhedron import keep_out_zone

    return tuple(keep_out_zone(z) for z in zones or ())


def recomputed_quality(result: SolidGraspResult) -> float:
    """Q of the result's contacts from their points and normals alone (Qhull in R^6 for any
    count, the simplex formula for seven): the independent check of the tests."""
    return quality(result.wrenches())
