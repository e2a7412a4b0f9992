"""The cells the solid search splits: a tree over the usable surface of the part.

At the top, groups of faces (split by where their wrenches lie, a median cut in R^6); below a
face, groups of its pieces (``Polyhedron.pieces``); below a piece, its halves by longest-edge
bisection, made when first needed, without end.  Every cell keeps the wrenches of its corners
(``points``): every contact in the cell has its wrench in their convex hull, because a face's
wrenches are affine in the contact's position (MATH.md, "Solids", the moment polygon).  With
friction the points are every corner's primitive wrenches (one per edge of the pyramid, each
affine in the position: MATH.md, "Friction in 3-D").  A
cell's support on the search's fixed directions is kept too (``support``).
"""

from __future__ import annotations

import numpy as np

from formclosure.solids.local import Region, convex_region


class CellTree:
    """The cells of a part's usable surface (see the module).  ``fixed`` points become cells
    of their own that are never split."""

    def __init__(
        self, part, pieces, lam: float, directions: np.ndarray, allowed=None, primitive=None
    ) -> None:
        self.part = part
        self.a, self.b = part.wrench_maps(lam)
        # the wrenches a cell's corners hold: ``a (n, m, 6)``, ``B (n, m, 6, 2)`` (m = 1 without
        # friction; ``Polyhedron.pyramid_maps`` with it)
        self.pa, self.pb = primitive or (self.a[:, None], self.b[:, None])
        self.directions = directions
        self.points: list[np.ndarray] = []
        self.support: list[np.ndarray] = []
        self.face: list[int] = []
        self.corners: list[np.ndarray | None] = []
        self.rep: list[np.ndarray] = []  # (s, t) of a point of the cell, on face rep_face
        self.rep_face: list[int] = []
        self.size: list[float] = []
        self.span: list[int] = []  # affinely independent wrenches the cell can hold (dim + 1)
        self.children: list[list[int] | None] = []
        self.region_of: list[Region | None] = []
        face, corners, part = pieces.face, pieces.corners, pieces.part
        if allowed is not None:
            keep = np.isin(face, allowed)
            face, corners, part = face[keep], corners[keep], part[keep]
        self.usable_faces = tuple(np.unique(face).tolist())
        # the climb's region of a piece: the convex part of its face that holds it
        self.convex = [convex_region(0, c) for c in pieces.convex]
        self.face_roots = {}
        for f in self.usable_faces:
            rows = np.flatnonzero(face == f)
            self.face_roots[f] = self._piece_tree(f, corners[rows], part[rows])
        self.root = self._group(list(self.face_roots.values())) if self.face_roots else None

    # -- building --------------------------------------------------------------------------
    def wrench(self, face: int, st: np.ndarray) -> np.ndarray:
        return self.a[face] + self.b[face] @ st

    def corner_blocks(self, cid: int) -> np.ndarray:
        """``(V, m, 6)``: the wrenches of the cell's corners, one block of ``m`` per corner."""
        return self.points[cid].reshape(-1, self.pa.shape[1], 6)

    def corner_wrenches(self, face: int, corners: np.ndarray) -> np.ndarray:
        """``(P m, 6)``: the primitive wrenches of contacts at ``corners (P, 2)`` of a face."""
        w = self.pa[face][None] + np.einsum("mij,pj->pmi", self.pb[face], corners)
        return w.reshape(-1, 6)

    def _add(self, points, face, corners, rep_face, rep, children, region) -> int:
        cid = len(self.points)
        self.points.append(points)
        self.support.append((points @ self.directions.T).max(axis=0))
        self.face.append(face)
        self.corners.append(corners)
        self.rep_face.append(rep_face)
        self.rep.append(rep)
        centre = points.mean(axis=0)
        self.size.append(float(np.sqrt(((points - centre) ** 2).sum(axis=1).max())))
        if face >= 0:  # a face's wrenches lie in a plane of R^6 (its moment polygon)
            self.span.append(min(3, len(points)))
        else:
            sv = np.linalg.svd(points - centre, compute_uv=False)
            self.span.append(1 + int(np.sum(sv > 1e-9 * max(float(sv[0]), 1e-300))))
        self.children.append(children)
        self.region_of.append(region)
        return cid

    def region(self, face: int, part: int) -> Region:
        r = self.convex[part]
        return Region(face, r.a, r.b, r.inside)

    def piece(self, face: int, corners: np.ndarray, part: int) -> int:
        w = self.corner_wrenches(face, corners)
        region = self.region(face, part)
        return self._add(w, face, corners, face, corners.mean(axis=0), None, region)

    def _piece_tree(self, face: int, corners: np.ndarray, part: np.ndarray) -> int:
        if len(corners) == 1:
            return self.piece(face, corners[0], int(part[0]))
        centres = corners.mean(axis=1)
        spread = centres.max(axis=0) - centres.min(axis=0)
        order = np.argsort(centres[:, int(np.argmax(spread))], kind="stable")
        half = len(corners) // 2
        left = self._piece_tree(face, corners[order[:half]], part[order[:half]])
        right = self._piece_tree(face, corners[order[half:]], part[order[half:]])
        return self._join(left, right, face)

    def _join(self, left: int, right: int, face: int) -> int:
        m = self.pa.shape[1]  # (each corner's m wrenches kept together: ``corner_blocks``)
        blocks = np.concatenate([self.points[left], self.points[right]]).reshape(-1, 6 * m)
        points = np.unique(blocks, axis=0).reshape(-1, 6)
        # the representative: the child nearer the points' mean
        centre = points.mean(axis=0)
        pick = min(
            (left, right),
            key=lambda c: np.linalg.norm(self.wrench(self.rep_face[c], self.rep[c]) - centre),
        )
        region = self.region_of[pick] if face >= 0 else None  # the climb's, from the rep
        return self._add(
            points, face, None, self.rep_face[pick], self.rep[pick], [left, right], region
        )

    def _group(self, cells: list[int]) -> int:
        if len(cells) == 1:
            return cells[0]
        centres = np.array([self.points[c].mean(axis=0) for c in cells])
        spread = centres.max(axis=0) - centres.min(axis=0)
        order = np.argsort(centres[:, int(np.argmax(spread))], kind="stable")
        half = len(cells) // 2
        left = self._group([cells[i] for i in order[:half]])
        right = self._group([cells[i] for i in order[half:]])
        return self._join(left, right, -1)

    def point_cell(self, face: int, st: np.ndarray) -> int:
        """A cell of one point (a fixed contact): never split."""
        st = np.asarray(st, dtype=float)
        w = self.corner_wrenches(face, st[None, :])
        pin = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
        region = Region(face, pin, pin @ st, st, pinned=True)  # the climb may not move it
        return self._add(w, face, None, face, np.asarray(st, dtype=float), [], region)

    # -- splitting -------------------------------------------------------------------------
    def split(self, cid: int) -> list[int]:
        """The two halves of a cell (made on first need for a piece's triangles)."""
        children = self.children[cid]
        if children is None:
            t = self.corners[cid]
            lengths = np.linalg.norm(t[[1, 2, 0]] - t, axis=1)
            i = int(np.argmax(lengths))
            p, q, r = t[i], t[(i + 1) % 3], t[(i + 2) % 3]
            mid = 0.5 * (p + q)
            face = self.face[cid]
            region = self.region_of[cid]
            halves = [np.array([p, mid, r]), np.array([mid, q, r])]
            children = []
            for h in halves:
                w = self.corner_wrenches(face, h)
                children.append(self._add(w, face, h, face, h.mean(axis=0), None, region))
            self.children[cid] = children
        return children

    def splittable(self, cid: int) -> bool:
        return self.children[cid] != []
