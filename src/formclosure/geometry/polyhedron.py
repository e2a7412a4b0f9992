"""Solid parts: a closed triangle mesh, its planar faces, their usable regions and wrenches.

A planar face is a maximal edge-connected set of coplanar triangles (it may have holes); faces
are numbered ``F1 .. Fn`` by the first of their triangles in the file.  Each face has an
inward unit normal ``n``, a point ``p0`` (its area centroid) and a right-handed frame
``e1, e2`` of its plane (``e1 x e2 = n``; ``e1`` from the coordinate axis least aligned with
``n``), so a contact is ``p = p0 + s e1 + t e2``.  Its wrench ``w = (n, lambda (p - c) x n)``
is affine in ``(s, t)`` (the generated ``face_wrench``): ``w = a + B (s, t)`` (MATH.md,
"Solids").  A margin ``m`` keeps contacts at least ``m`` from the face's boundary (its
outline and holes); the usable region is cut into triangles, the *pieces* the search splits.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from formclosure.base.errors import InvalidPolyhedron, LimitExceeded
from formclosure.generated.numpy import solids as solid_kernels
from formclosure.geometry.mesh import clean_mesh, closed_mesh
from formclosure.geometry.polygon import GeometryWarning

FLAT_TOLERANCE = 1e-7  # of the part's size: how far a neighbour may leave a face's plane
QUAD_SEGS = 4  # segments per quarter circle where a margin rounds a reflex corner
AXES = np.eye(3)


@dataclass(frozen=True)
class SolidFace:
    """One planar face: its label, its triangles (rows of ``Polyhedron.triangles``), inward
    unit normal, origin ``p0``, frame ``e1, e2`` and area."""

    index: int
    label: str
    triangles: np.ndarray
    normal: np.ndarray
    origin: np.ndarray
    axes: np.ndarray  # (2, 3): e1, e2
    area: float


@dataclass(frozen=True)
class Pieces:
    """The usable regions of the faces cut into triangles: ``face (P,)`` and the corners
    ``corners (P, 3, 2)`` in their face's ``(s, t)``; faces without a usable region listed."""

    face: np.ndarray
    corners: np.ndarray
    unusable: tuple[int, ...]
    margin: float
    zones: tuple = ()
    part: np.ndarray | None = None  # (P,) each piece's convex part (``convex``)
    convex: tuple = ()  # the convex parts: corners (m, 2), counter-clockwise


@dataclass(frozen=True, eq=False)
class MeshZone:
    """A keep-out zone given as a closed triangle mesh (a clamp's body, a fixture plate): no
    contact may lie strictly inside it.  ``vertices (n, 3)``, ``triangles (m, 3)``; every
    edge is shared by two triangles (``mesh_zone`` checks it)."""

    vertices: np.ndarray
    triangles: np.ndarray

    def section(self, origin: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """``(k, 2, 3)``: the segments where the plane through ``origin`` with unit ``normal``
        cuts the triangles.  A vertex on the plane counts as above it; each crossing point
        is computed from its edge's lower-numbered vertex, so the two triangles of an edge
        give it bit for bit (the segments close into loops)."""
        v, t = self.vertices, self.triangles
        height = (v - origin) @ normal
        above = height >= 0.0
        rows = np.flatnonzero(above[t].any(axis=1) & ~above[t].all(axis=1))
        if not len(rows):
            return np.zeros((0, 2, 3))
        tri = t[rows]
        points = np.zeros((len(rows), 2, 3))
        found = np.zeros(len(rows), dtype=np.int64)
        for a, b in ((0, 1), (1, 2), (2, 0)):
            lo, hi = np.minimum(tri[:, a], tri[:, b]), np.maximum(tri[:, a], tri[:, b])
            cross = above[lo] != above[hi]
            f = height[lo] / np.where(cross, height[lo] - height[hi], 1.0)
            at = v[lo] + f[:, None] * (v[hi] - v[lo])
            k = np.flatnonzero(cross)
            points[k, found[k]] = at[k]
            found[k] += 1
        return points


def keep_out_zone(zone):
    """A keep-out zone, checked: a box ``(xmin, ymin, zmin, xmax, ymax, zmax)`` as six
    floats, or a closed mesh as a :class:`MeshZone` (``mesh_zone``)."""
    from formclosure.base.errors import InvalidConstraint

    if isinstance(zone, MeshZone):
        return zone
    flat = isinstance(zone, tuple | list | np.ndarray) and not hasattr(zone, "vertices")
    if not flat or (len(zone) == 2 and all(np.ndim(x) == 2 for x in zone)):
        return mesh_zone(zone)
    try:
        b = tuple(float(x) for x in zone)
    except (TypeError, ValueError):
        raise InvalidConstraint(f"a keep-out box needs six numbers, got {zone!r}") from None
    if len(b) != 6 or not all(math.isfinite(x) for x in b):
        raise InvalidConstraint(f"a keep-out box needs six finite numbers, got {zone!r}")
    if not all(b[k] < b[k + 3] for k in range(3)):
        raise InvalidConstraint(
            f"a keep-out box is (xmin, ymin, zmin, xmax, ymax, zmax) with each min below its "
            f"max, got {zone!r}"
        )
    return b


def mesh_zone(mesh) -> MeshZone:
    """A keep-out zone from a closed mesh: a :class:`Polyhedron`, or anything with
    ``vertices`` and ``faces`` (a ``trimesh.Trimesh``) or ``triangles``, or a pair
    ``(vertices, triangles)``, checked as a solid's mesh is (``mesh.closed_mesh``); an open
    mesh is refused (its inside is not defined)."""
    from formclosure.base.errors import InvalidConstraint

    if isinstance(mesh, MeshZone):
        return mesh
    if isinstance(mesh, tuple | list) and len(mesh) == 2:
        vertices, triangles = mesh
    else:
        vertices = getattr(mesh, "vertices", None)
        triangles = getattr(mesh, "triangles", getattr(mesh, "faces", None))
    if vertices is None or triangles is None:
        raise InvalidConstraint(
            "a keep-out zone is a box (six numbers) or a closed mesh (a Polyhedron, a "
            f"trimesh, or (vertices, triangles)), got {type(mesh).__name__}"
        )
    try:
        v, t = closed_mesh(vertices, triangles)
    except (InvalidPolyhedron, LimitExceeded) as exc:
        raise InvalidConstraint(f"a keep-out mesh: {exc}") from None
    v.setflags(write=False)
    t.setflags(write=False)
    return MeshZone(v, t)


def _frames(normal: np.ndarray) -> np.ndarray:
    """``(n, 2, 3)``: ``e1, e2`` of planes with unit normals ``n``: e1 from the axis of least
    ``|e . n|`` (ties: the lowest index), e2 = n x e1."""
    e = AXES[np.argmin(np.abs(normal), axis=1)]
    e1 = e - np.einsum("ij,ij->i", e, normal)[:, None] * normal
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    return np.stack([e1, np.cross(normal, e1)], axis=1)


def _neighbours(triangles: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """The pairs of triangles that share an edge (the mesh is closed and manifold)."""
    a = triangles[:, [0, 1, 2]].ravel()
    b = triangles[:, [1, 2, 0]].ravel()
    key = np.minimum(a, b) * count + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    return order[0::2] // 3, order[1::2] // 3


class Polyhedron:
    """A solid part from a closed triangle mesh.

    Args:
        vertices: ``(V, 3)`` coordinates.
        triangles: ``(T, 3)`` vertex indices (any consistent or inconsistent winding: it is
            repaired; the mesh must be closed and manifold).
        center: the centre of mass; default the volume centroid (uniform density).

    Repairs (repeated vertices and triangles, winding, extra bodies) are reported as
    :class:`GeometryWarning`; a mesh that cannot be a solid raises :class:`InvalidPolyhedron`.

    Raises:
        InvalidPolyhedron: a mesh that is not closed, not manifold, not orientable, crosses
            itself, is flat or has coordinates that are not finite.

    Examples:
        >>> import formclosure as fc
        >>> cube = fc.Polyhedron(
        ...     [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0),
        ...      (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)],
        ...     [(0, 2, 1), (0, 3, 2), (4, 5, 6), (4, 6, 7), (0, 1, 5), (0, 5, 4),
        ...      (1, 2, 6), (1, 6, 5), (2, 3, 7), (2, 7, 6), (3, 0, 4), (3, 4, 7)])
        >>> len(cube.faces), [round(float(x), 6) for x in cube.center]
        (6, [0.5, 0.5, 0.5])
    """

    def __init__(self, vertices, triangles, center=None) -> None:
        mesh = clean_mesh(vertices, triangles)
        for note in mesh.notes:
            warnings.warn(note, GeometryWarning, stacklevel=2)
        self.notes = mesh.notes
        self.vertices = mesh.vertices
        self.triangles = mesh.triangles
        self.volume = mesh.volume
        if center is None:
            self.center = mesh.center
        else:
            c = np.array(center, dtype=float).reshape(-1)
            if c.shape != (3,) or not np.all(np.isfinite(c)):
                raise InvalidPolyhedron(f"center must be three finite numbers, got {center!r}")
            self.center = c
        lo, hi = self.vertices.min(axis=0), self.vertices.max(axis=0)
        self.size = float(np.max(hi - lo))
        self._planar_faces(mesh.source_triangles)

    # -- faces ---------------------------------------------------------------------------
    def _planar_faces(self, source: np.ndarray) -> None:
        """Group the triangles into planar faces (vectorised: a million triangles in a few
        seconds) and compute each face's normal, origin, frame and area."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        v, t = self.vertices, self.triangles
        p = v[t]
        cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        twice_area = np.linalg.norm(cross, axis=1)
        flat = twice_area <= 1e-14 * self.size**2  # no normal: in no face
        unit = cross / np.where(flat, 1.0, twice_area)[:, None]
        a, b = _neighbours(t, len(v))
        # b's vertices within FLAT_TOLERANCE of a's plane (and the other way), same side
        tol = FLAT_TOLERANCE * self.size
        off_a = np.abs(np.einsum("ij,ikj->ik", unit[a], p[b] - p[a][:, :1])).max(axis=1)
        off_b = np.abs(np.einsum("ij,ikj->ik", unit[b], p[a] - p[b][:, :1])).max(axis=1)
        join = (~flat[a]) & (~flat[b]) & (np.einsum("ij,ij->i", unit[a], unit[b]) > 0.5)
        join &= (off_a <= tol) & (off_b <= tol)
        graph = coo_matrix((np.ones(int(join.sum())), (a[join], b[join])), shape=(len(t),) * 2)
        _, group = connected_components(graph, directed=False)
        group = self._flat_groups(group, cross, p, tol)
        group[flat] = -1
        # number the faces by their first triangle in the file
        keep = np.flatnonzero(group >= 0)
        _, dense = np.unique(group[keep], return_inverse=True)
        count = int(dense.max()) + 1 if len(keep) else 0
        first = np.full(count, np.iinfo(np.int64).max)
        np.minimum.at(first, dense, source[keep])
        rank = np.empty(count, dtype=np.int64)
        rank[np.argsort(first, kind="stable")] = np.arange(count)
        face = np.full(len(t), -1, dtype=np.int64)
        face[keep] = rank[dense]
        if count < 4:
            raise InvalidPolyhedron(f"the mesh has {count} planar faces; a solid needs four")
        outward = np.stack([np.bincount(face[keep], cross[keep, k], count) for k in range(3)], 1)
        norm = np.linalg.norm(outward, axis=1)
        weights = twice_area[keep]
        centroid = p[keep].mean(axis=1) * weights[:, None]
        origin = np.stack([np.bincount(face[keep], centroid[:, k], count) for k in range(3)], 1)
        origin /= np.bincount(face[keep], weights, count)[:, None]
        self.face_of_triangle = face
        self.face_normals = -outward / norm[:, None]
        self.face_origins = origin
        self.face_axes = _frames(self.face_normals)
        self.face_areas = 0.5 * norm
        for array in (face, self.face_normals, self.face_origins, self.face_axes, self.face_areas):
            array.setflags(write=False)
        self.labels = tuple(f"F{k + 1}" for k in range(count))

    def _flat_groups(self, group, cross, p, tol) -> np.ndarray:
        """A group whose triangles leave its mean plane by more than the flatness tolerance (a
        long, gently curved strip) is split back into its triangles."""
        count = int(group.max()) + 1
        n = np.stack([np.bincount(group, cross[:, k], count) for k in range(3)], axis=1)
        n /= np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]
        d = np.einsum("tkj,tj->tk", p, n[group])
        hi = np.full(count, -np.inf)
        lo = np.full(count, np.inf)
        np.maximum.at(hi, group, d.max(axis=1))
        np.minimum.at(lo, group, d.min(axis=1))
        bent = hi - lo > 2.0 * tol
        if not bent.any():
            return group
        group = group.copy()
        rows = np.flatnonzero(bent[group])
        group[rows] = count + np.arange(len(rows))
        warnings.warn(
            f"{int(bent.sum())} sets of nearly coplanar triangles are not flat to "
            f"{FLAT_TOLERANCE:g} of the part's size; their triangles are faces of their own",
            GeometryWarning,
            stacklevel=4,
        )
        return group

    @cached_property
    def faces(self) -> tuple[SolidFace, ...]:
        """The planar faces, in their numbering (``F1`` first)."""
        order = np.argsort(self.face_of_triangle, kind="stable")
        order = order[self.face_of_triangle[order] >= 0]
        cuts = np.flatnonzero(np.diff(self.face_of_triangle[order])) + 1
        out = []
        for k, rows in enumerate(np.split(order, cuts)):
            rows.setflags(write=False)
            out.append(
                SolidFace(
                    k,
                    self.labels[k],
                    rows,
                    self.face_normals[k],
                    self.face_origins[k],
                    self.face_axes[k],
                    float(self.face_areas[k]),
                )
            )
        return tuple(out)

    def face_coordinates(self, k: int, points: np.ndarray) -> np.ndarray:
        """``(..., 2)``: the ``(s, t)`` of points in face ``k``'s frame (projected onto it)."""
        return (np.asarray(points, dtype=float) - self.face_origins[k]) @ self.face_axes[k].T

    def point(self, k: int, st) -> np.ndarray:
        """``(..., 3)``: the point ``p0 + s e1 + t e2`` of face ``k``."""
        st = np.asarray(st, dtype=float)
        e1, e2 = self.face_axes[k]
        return self.face_origins[k] + st[..., :1] * e1 + st[..., 1:2] * e2

    def face_polygon(self, k: int, margin: float = 0.0, zones=()):
        """Face ``k``'s usable region in its ``(s, t)``: a shapely (Multi)Polygon, empty when
        the margin leaves nothing; keep-out ``zones`` (boxes ``(x0, y0, z0, x1, y1, z1)`` or
        closed meshes, ``keep_out_zone``) are cut out of it (their boundary stays usable)."""
        margin = _check_margin(margin)
        zones = tuple(keep_out_zone(z) for z in zones)
        region = self._outline(k)
        if margin > 0.0:
            erode = margin / math.cos(math.pi / (4 * QUAD_SEGS))
            region = region.buffer(-erode, quad_segs=QUAD_SEGS)
        for box in zones:
            cut = self._zone_section(k, box)
            if cut is not None:
                region = region.difference(cut)
        return region

    def face_polygons(self, margin: float = 0.0, zones=()) -> list:
        """Every face's usable region (``face_polygon``), in face order."""
        return [self.face_polygon(k, margin, zones) for k in range(len(self.labels))]

    def _zone_section(self, k: int, box):
        """The section of a zone (a box, or a :class:`MeshZone`) by face ``k``'s plane, in
        its ``(s, t)`` (None: none)."""
        import shapely

        if isinstance(box, MeshZone):
            return self._mesh_section(k, box)
        lo, hi = np.asarray(box[:3], dtype=float), np.asarray(box[3:], dtype=float)
        corners = np.array(np.meshgrid(*zip(lo, hi, strict=True), indexing="ij")).reshape(3, -1).T
        height = (corners - self.face_origins[k]) @ self.face_normals[k]
        points = [corners[height == 0.0]]
        for i in range(8):
            for j in range(i + 1, 8):
                if np.count_nonzero(corners[i] != corners[j]) != 1:
                    continue  # not an edge of the box
                if height[i] * height[j] < 0.0:
                    f = height[i] / (height[i] - height[j])
                    points.append((corners[i] + f * (corners[j] - corners[i]))[None, :])
        points = np.concatenate(points)
        if len(points) < 3:
            return None
        section = shapely.MultiPoint(self.face_coordinates(k, points)).convex_hull
        return section if section.area > 0.0 else None

    def _mesh_section(self, k: int, zone: MeshZone):
        """A mesh zone's section by face ``k``'s plane, in its ``(s, t)``: the loops where
        the mesh crosses the plane, filled even-odd; taken a hair (1e-9 of the part's size)
        to either side of the plane and united, so that a zone resting on the face (its own
        face in the plane, from outside or inside) takes its footprint, as a box does."""
        import shapely

        normal = self.face_normals[k]
        out = None
        for side in (-1.0, 1.0):
            segments = zone.section(self.face_origins[k] + side * 1e-9 * self.size * normal, normal)
            if not len(segments):
                continue
            lines = shapely.linestrings(self.face_coordinates(k, segments))
            region = shapely.Polygon()
            for piece in shapely.get_parts(shapely.polygonize(lines)):
                region = region.symmetric_difference(shapely.Polygon(piece.exterior))
            out = region if out is None else out.union(region)
        return out if out is not None and out.area > 0.0 else None

    def _face_corners(self, k: int) -> np.ndarray:
        """``(m, 3, 2)``: the ``(s, t)`` of face ``k``'s triangles, counter-clockwise."""
        rows = self.faces[k].triangles
        return self.face_coordinates(k, self.vertices[self.triangles[rows]])[:, ::-1]

    def _outline(self, k: int):
        import shapely

        outline = self._outline_cache.get(k)
        if outline is None:
            polygons = shapely.polygons(self._face_corners(k))
            if len(polygons) == 1:
                outline = polygons[0]
            else:
                outline = shapely.coverage_union_all(polygons)
                if not outline.is_valid:
                    outline = shapely.make_valid(shapely.unary_union(polygons))
            outline = self._outline_cache[k] = outline
        return outline

    @cached_property
    def _outline_cache(self) -> dict:
        return {}

    def pieces(self, margin: float = 0.0, zones=()) -> Pieces:
        """The usable regions cut into triangles (constrained Delaunay), once per margin and
        keep-out zones.  A face of one triangle is its own piece, inset about its incentre by
        the margin, unless a zone cuts it."""
        margin = _check_margin(margin)
        zones = tuple(keep_out_zone(z) for z in zones)
        cached = self._piece_cache.get((margin, zones))
        if cached is not None:
            return cached
        import shapely

        tiny = 1e-12 * self.size**2
        counts = np.bincount(self.face_of_triangle[self.face_of_triangle >= 0])
        single = np.flatnonzero(counts == 1)
        rows = np.flatnonzero(self.face_of_triangle >= 0)
        rows = rows[counts[self.face_of_triangle[rows]] == 1]
        single = self.face_of_triangle[rows]
        if zones:  # the faces a zone cuts go the general way
            cut = np.array([any(self._zone_section(k, z) for z in zones) for k in single.tolist()])
            cut = cut.astype(bool).reshape(-1)
            counts = counts.copy()
            counts[single[cut]] = 2
            rows, single = rows[~cut], single[~cut]
        corners = [_inset(self._single_corners(single, rows), margin)]
        faces = [single]
        for k in np.flatnonzero(counts > 1).tolist():
            region = self.face_polygon(k, margin, zones)
            if region.is_empty or region.area <= tiny:
                continue
            cut = shapely.constrained_delaunay_triangles(region)
            tri = shapely.get_coordinates(cut).reshape(-1, 4, 2)[:, :3]
            faces.append(np.full(len(tri), k, dtype=np.int64))
            corners.append(tri)
        face, tri = np.concatenate(faces), np.concatenate(corners)
        keep = _areas(tri) > tiny
        face, tri = face[keep], tri[keep]
        if not len(face):
            raise InvalidPolyhedron(f"margin {margin} leaves no usable region on any face")
        order = np.argsort(face, kind="stable")
        face, tri = face[order], tri[order]
        tri = _counter_clockwise(tri)
        unusable = tuple(np.setdiff1d(np.arange(len(self.labels)), face).tolist())
        part, convex = _convex_parts(face, tri)
        out = Pieces(face, tri, unusable, margin, zones, part, convex)
        for array in (out.face, out.corners):
            array.setflags(write=False)
        self._piece_cache[(margin, zones)] = out
        return out

    def _single_corners(self, faces: np.ndarray, rows: np.ndarray) -> np.ndarray:
        p = self.vertices[self.triangles[rows]] - self.face_origins[faces][:, None, :]
        return np.einsum("tkj,tij->tki", p, self.face_axes[faces])[:, ::-1]

    @cached_property
    def _piece_cache(self) -> dict:
        return {}

    # -- wrenches ------------------------------------------------------------------------
    def radius(self) -> float:
        """Largest distance from the centre of mass to a vertex."""
        return float(np.max(np.linalg.norm(self.vertices - self.center, axis=1)))

    def torque_scale(self, torque_scale: float | str = "radius") -> float:
        """The metric constant lambda: a number, or ``"radius"`` for 1 / radius()."""
        if isinstance(torque_scale, str):
            if torque_scale != "radius":
                raise InvalidPolyhedron(
                    f"torque_scale must be a number or 'radius', got {torque_scale!r}"
                )
            return 1.0 / self.radius()
        lam = float(torque_scale)
        if not np.isfinite(lam) or lam <= 0:
            raise InvalidPolyhedron(f"torque_scale must be a positive number, got {torque_scale!r}")
        return lam

    def wrench_maps(self, lam: float) -> tuple[np.ndarray, np.ndarray]:
        """``a (n, 6)`` and ``B (n, 6, 2)``: face k's wrenches are ``a_k + B_k (s, t)``."""
        n = len(self.labels)
        wrench, jacobian = solid_kernels.face_wrench(
            self.face_normals,
            self.face_origins - self.center,
            self.face_axes.reshape(n, 6),
            np.full(n, lam),
            np.zeros((n, 2)),
        )
        return wrench, jacobian.reshape(-1, 6, 2)

    def pyramid_maps(self, lam: float, mu: float, edges: int) -> tuple[np.ndarray, np.ndarray]:
        """``a (n, m, 6)`` and ``B (n, m, 6, 2)``: the primitive wrenches of a contact at
        ``(s, t)`` on face k are ``a_kj + B_kj (s, t)``, one per edge
        ``f_j = n + mu (cos(2 pi j / m) t1 + sin(2 pi j / m) t2)`` of the friction pyramid
        (the generated ``pyramid_wrench``; MATH.md, "Friction in 3-D").  The tangent frame
        ``t1, t2`` is the face's own ``e1, e2`` (``e1`` from the coordinate axis of least
        ``|e . n|``, ``e2 = n x e1``)."""
        n = len(self.labels)
        phi = 2.0 * np.pi * np.arange(edges) / edges
        wrench, jacobian = solid_kernels.pyramid_wrench(
            self.face_normals[:, None, :],
            self.face_axes.reshape(n, 1, 6),
            (self.face_origins - self.center)[:, None, :],
            self.face_axes.reshape(n, 1, 6),
            np.full((n, 1), lam),
            np.full((n, 1), float(mu)),
            phi[None, :],
            np.zeros((n, 1, 2)),
        )
        return wrench, jacobian.reshape(n, edges, 6, 2)

    def wrenches(self, faces, st, lam: float) -> np.ndarray:
        """``(..., 6)``: the wrenches of contacts at ``st (..., 2)`` on ``faces (...)``."""
        a, b = self.wrench_maps(lam)
        faces = np.asarray(faces)
        return a[faces] + np.einsum("...ij,...j->...i", b[faces], np.asarray(st, dtype=float))

    def locate(self, point, tolerance: float | None = None) -> tuple[int, np.ndarray]:
        """The face a surface point lies on (the nearest face region within ``tolerance``,
        default 1e-6 of the part's size) and its ``(s, t)``; InvalidPolyhedron when none."""
        import shapely

        p = np.asarray(point, dtype=float).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise InvalidPolyhedron(f"a surface point needs three finite numbers, got {point!r}")
        tol = 1e-6 * self.size if tolerance is None else tolerance
        heights = np.abs(np.einsum("ij,ij->i", p - self.face_origins, self.face_normals))
        best, where = math.inf, None
        for k in np.flatnonzero(heights <= tol).tolist():
            st = self.face_coordinates(k, p)
            gap = self._outline(k).distance(shapely.Point(st))
            if heights[k] + gap < best:
                best, where = heights[k] + gap, (k, st)
        if where is None or best > tol:
            raise InvalidPolyhedron(
                f"the point {p.tolist()} is not on the part's surface (within {tol:.3g})"
            )
        return where

    def _repr_svg_(self) -> str:
        from formclosure.display.solid_picture import solid_svg

        return solid_svg(self)


def _counter_clockwise(tri: np.ndarray) -> np.ndarray:
    d1, d2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    turned = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0] < 0
    tri = tri.copy()
    tri[turned] = tri[turned][:, ::-1]
    return tri


def _convex_parts(face: np.ndarray, tri: np.ndarray) -> tuple[np.ndarray, tuple]:
    """Each face's pieces merged into convex parts (Hertel and Mehlhorn: across each shared
    side, longest first, while the union stays convex): the regions the local climb moves
    in.  ``part (P,)`` and the parts' corners, counter-clockwise."""
    import shapely

    part = np.arange(len(tri))
    polygons: dict[int, np.ndarray] = {k: tri[k] for k in range(len(tri))}
    sides: dict[tuple, list[int]] = {}
    for k in range(len(tri)):
        for i in range(3):
            a, b = tri[k, i], tri[k, (i + 1) % 3]
            key = (int(face[k]), *sorted([tuple(np.round(a, 12)), tuple(np.round(b, 12))]))
            sides.setdefault(key, []).append(k)
    shared = [(k, v) for k, v in sides.items() if len(v) == 2]
    shared.sort(key=lambda kv: -float(np.hypot(*np.subtract(kv[0][1], kv[0][2]))))
    for _, (i, j) in shared:
        pi, pj = part[i], part[j]
        if pi == pj:
            continue
        union = shapely.Polygon(polygons[pi]).union(shapely.Polygon(polygons[pj]))
        hull = union.convex_hull
        if union.geom_type != "Polygon" or union.area < (1.0 - 1e-9) * hull.area:
            continue
        corners = np.asarray(shapely.get_coordinates(hull))[:-1]
        if not shapely.Polygon(corners).exterior.is_ccw:
            corners = corners[::-1]
        part[part == pj] = pi
        polygons[pi] = corners
        del polygons[pj]
    keys = sorted(polygons)
    index = {k: n for n, k in enumerate(keys)}
    return np.array([index[p] for p in part], dtype=np.int64), tuple(polygons[k] for k in keys)


def _areas(tri: np.ndarray) -> np.ndarray:
    d1, d2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    return 0.5 * np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])


def _inset(tri: np.ndarray, margin: float) -> np.ndarray:
    """Triangles shrunk about their incentres so that every point is ``margin`` inside (the
    exact erosion of a triangle by a disc); nothing left where the inradius is smaller."""
    if margin == 0.0 or not len(tri):
        return tri
    side = np.linalg.norm(tri[:, [1, 2, 0]] - tri[:, [2, 0, 1]], axis=2)  # opposite corner k
    perimeter = side.sum(axis=1)
    incentre = np.einsum("tk,tkj->tj", side, tri) / perimeter[:, None]
    inradius = 2.0 * _areas(tri) / perimeter
    factor = np.clip(1.0 - margin / inradius, 0.0, None)
    return incentre[:, None, :] + factor[:, None, None] * (tri - incentre[:, None, :])


def _check_margin(margin) -> float:
    m = float(margin)
    if not (m >= 0.0 and math.isfinite(m)):
        raise InvalidPolyhedron(f"the margin must be a non-negative length, got {margin!r}")
    return m
