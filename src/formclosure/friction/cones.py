"""The frictional contact model (MATH.md "Friction"): each contact pushes within its friction
cone, and Q is the radius of the largest origin-centred ball in the hull of the primitive wrenches.

A contact on a table row with inward normal ``n`` (angle ``a``), tangent ``t`` (``n`` turned by
+90 degrees), scaled torque ``tau`` and friction coefficient ``mu`` has the two primitive
wrenches ``w± = (n ± mu t, tau ∓ mu delta)`` (unit normal force, the L1 metric), ``delta`` the
scaled signed distance from the centre to the edge's line (``EdgeTable.distances``).  Moving the
contact moves both along the torque axis: one parameter per contact, as without friction.

The bound of a box of placements (each contact's torque in an interval) is the ball of the hull
of every wrench at both ends of its interval: each wrench of a placement in the box is a convex
combination of those two, so no placement in the box has a larger ball (``box_bound``).
The wrenches come from the derivation (``derivation/friction_cones.py``).
"""

from __future__ import annotations

import importlib
import itertools
from functools import cache

import numpy as np

from formclosure.base.backend import backend_in_use
from formclosure.base.errors import InvalidFriction, InvalidTolerance
from formclosure.generated.numpy import cones as cone_kernels

CONTACTS = (2, 3, 4)
SUPPORT_TOL = 1e-11  # a point this far (relative) beyond a plane still lies on it
CHUNK = 2048  # sets or boxes bounded per kernel call (memory: CHUNK x triples x points)
SPLIT_RATIO = 4.0  # a box's widest interval this many times the nearest facet's is split first


def check_friction(mu) -> float:
    """The friction coefficient as a float, or a typed error saying what is wrong."""
    try:
        value = float(mu)
    except (TypeError, ValueError):
        raise InvalidFriction(f"friction must be a number >= 0, got {mu!r}") from None
    if not np.isfinite(value) or value < 0.0:
        raise InvalidFriction(f"friction must be a finite number >= 0, got {mu!r}")
    return value


def check_contacts(k) -> int:
    if isinstance(k, bool) or not isinstance(k, int | np.integer) or int(k) not in CONTACTS:
        raise InvalidFriction(f"contacts must be 2, 3 or 4, got {k!r}")
    return int(k)


def check_options(search: str, method: str, tolerance) -> None:
    """What the frictional search does not do says so."""
    if search == "paper":
        raise InvalidFriction(
            "search='paper' is the paper's Algorithm 1, for four frictionless contacts; "
            "friction and other contact counts use search='best-first'"
        )
    if method != "analytic":
        raise InvalidFriction(
            f"method={method!r} solves frictionless edge sets; the frictional search bounds "
            "its boxes itself (use method='analytic')"
        )
    if tolerance is not None:
        raise InvalidTolerance(
            "a locator tolerance needs four frictionless contacts: with friction a box's "
            "least Q need not be at its corners (MATH.md, 'Friction'), so no proven worst "
            "case is built for it yet; solve without a tolerance"
        )


def cone_forces(angles: np.ndarray, mu: float) -> np.ndarray:
    """``(..., 2, 2)``: the unit-normal-force cone edges ``n + mu t`` and ``n - mu t``."""
    return _cone_wrenches(angles, 0.0, 0.0, mu)[..., :2]


def _cone_wrenches(angles, torques, distances, mu: float) -> np.ndarray:
    """``(..., 2, 3)``: ``w+`` and ``w-`` of each contact (``generated/numpy/cones.py``)."""
    plus, minus = cone_kernels.cone_wrenches(angles, torques, distances, mu)
    return np.stack(np.broadcast_arrays(plus, minus), axis=-2)


def wrenches(angles, distances, torques, mu: float) -> np.ndarray:
    """``(..., 2k, 3)``: the primitive wrenches of contacts ``(..., k)``, ``w+`` then ``w-`` of
    each contact in turn."""
    w = _cone_wrenches(angles, torques, distances, mu)  # (..., k, 2, 3)
    return w.reshape(*w.shape[:-3], -1, 3)


def box_wrenches(angles, distances, lo, hi, mu: float) -> np.ndarray:
    """``(..., 4k, 3)``: every contact's two wrenches at both ends of its torque interval."""
    both = np.stack([wrenches(angles, distances, lo, mu), wrenches(angles, distances, hi, mu)])
    return np.moveaxis(both, 0, -2).reshape(*both.shape[1:-2], -1, 3)


@cache
def _triples(m: int) -> np.ndarray:
    return np.array(list(itertools.combinations(range(m), 3)), dtype=np.int64)


def ball_radius(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The radius of the largest origin-centred ball in the hull of ``points (B, m, 3)``, and
    the index (into ``_triples(m)``) of a facet at that distance.

    Every plane through three of the points that has all of them on one side is a facet's
    plane, and the hull is the intersection of those half-spaces: the radius is the least
    signed distance from the origin to them (negative: the origin is outside; 0 for a flat
    hull, whose plane supports it from both sides).  Returned clamped at 0.
    """
    radius, facet = _nearest_facet(points)
    return np.maximum(radius, 0.0), facet


def compiled(name: str):
    """The compiled kernel module ``kernels.<name>`` (``_cones``, ``_programme``), or None
    with ``FORMCLOSURE_BACKEND=numpy`` (read at every call, as the other kernels' callers do:
    the switch takes effect at once)."""
    return None if backend_in_use() != "compiled" else _kernel_module(name)


@cache
def _kernel_module(name: str):
    return importlib.import_module(f"formclosure.friction.kernels.{name}")


def _nearest_facet(points):
    kernel = compiled("_cones")
    if kernel is not None:
        radius, facet = kernel.nearest_facet(
            np.ascontiguousarray(points, dtype=float), _triples(points.shape[1]), SUPPORT_TOL
        )
        return np.where(np.isfinite(radius), radius, 0.0), facet
    return _nearest_facet_numpy(points)


def supporting_planes(points: np.ndarray):
    """The plane through every triple (``_triples(m)``) of ``points (B, m, 3)``: its normal
    ``(w_j - w_i) x (w_l - w_i)`` ``(B, T, 3)``, length, offset ``N . w_i``, and whether all
    the points lie below it (``N . x <= N . w_i``, to ``SUPPORT_TOL``) or above it: the
    facets' planes of the hull, the same test wherever facets are asked for."""
    tri = _triples(points.shape[1])
    a = points[:, tri[:, 0]]
    normal = np.cross(points[:, tri[:, 1]] - a, points[:, tri[:, 2]] - a)  # (B, T, 3)
    norm = np.sqrt((normal * normal).sum(axis=2))
    offset = (normal * a).sum(axis=2)
    side = np.matmul(normal, points.transpose(0, 2, 1)) - offset[..., None]  # (B, T, m)
    scale = np.abs(points).max(axis=(1, 2))[:, None]
    eps = SUPPORT_TOL * norm * scale
    plane = norm > 1e-13 * scale * scale  # three points not on one line
    below = plane & (side.max(axis=2) <= eps)
    above = plane & (side.min(axis=2) >= -eps)
    return normal, norm, offset, below, above


def normal_derivatives(a: np.ndarray, b: np.ndarray, da: np.ndarray, db: np.ndarray):
    """``(..., k, 3)``: ``dN / dtau_r`` of ``N = a x b`` when ``a`` and ``b`` (``(..., 3)``)
    move along the torque axis by ``da_r``, ``db_r`` per unit of ``tau_r`` (``(..., k)``):
    ``da_r e_z x b + a x db_r e_z = (-da_r b_y + db_r a_y, da_r b_x - db_r a_x, 0)``."""
    x = -da * b[..., 1:2] + db * a[..., 1:2]
    y = da * b[..., 0:1] - db * a[..., 0:1]
    return np.stack([x, y, np.zeros_like(x)], axis=-1)


def _nearest_facet_numpy(points):
    b = points.shape[0]
    _, norm, offset, below, above = supporting_planes(points)
    with np.errstate(divide="ignore", invalid="ignore"):
        signed = offset / norm
    dist = np.minimum(np.where(below, signed, np.inf), np.where(above, -signed, np.inf))
    facet = np.argmin(dist, axis=1)
    radius = dist[np.arange(b), facet]
    return np.where(np.isfinite(radius), radius, 0.0), facet


def _chunked(fn, *arrays):
    n = len(arrays[0])
    outs = [fn(*(x[i : i + CHUNK] for x in arrays)) for i in range(0, max(n, 1), CHUNK)]
    return tuple(np.concatenate(parts) for parts in zip(*outs, strict=True))


def _rows(*arrays) -> list[np.ndarray]:
    """The arrays broadcast to rows ``(S, k)`` of contiguous floats (a compiled kernel's)."""
    shape = np.shape(arrays[0])
    if len(shape) == 2 and all(
        type(x) is np.ndarray
        and x.shape == shape
        and x.dtype == np.float64
        and x.flags.c_contiguous
        for x in arrays
    ):  # (the search's own arrays: as they are)
        return list(arrays)
    out = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in arrays))
    return [np.ascontiguousarray(x.reshape(-1, x.shape[-1])) for x in out]


def _clamped(radius: np.ndarray) -> np.ndarray:
    """A kernel's radius as ``ball_radius`` gives it: 0 where no plane supports the hull or
    the origin is outside."""
    return np.maximum(np.where(np.isfinite(radius), radius, 0.0), 0.0)


def quality(angles, distances, torques, mu: float) -> np.ndarray:
    """Q of the grasps ``(S, k)``: the ball radius of their ``2k`` primitive wrenches."""
    kernel = compiled("_cones")
    if kernel is not None:
        a, d, t = _rows(angles, distances, torques)
        shape = (
            a.shape
            if a is angles
            else np.broadcast_shapes(*map(np.shape, (angles, distances, torques)))
        )
        radius, _ = kernel.grasp_radius(a, d, t, float(mu), _triples(2 * a.shape[1]), SUPPORT_TOL)
        return _clamped(radius).reshape(shape[:-1])
    w = wrenches(angles, distances, torques, mu)
    return _chunked(lambda x: ball_radius(x), w)[0]


def box_bound(angles, distances, lo, hi, mu: float) -> tuple[np.ndarray, np.ndarray]:
    """An upper bound on Q over each box ``lo <= tau <= hi`` (rows of ``(S, k)``), and per box
    the contact to split (``_split_numpy``; -1 for a point, whose bound is its Q)."""
    kernel = compiled("_cones")
    if kernel is not None:
        a, d, lo, hi = _rows(angles, distances, lo, hi)
        k = a.shape[1]
        return kernel.box_bound(a, d, lo, hi, float(mu), _triples(4 * k), SUPPORT_TOL, SPLIT_RATIO)
    bound, facet = _chunked(ball_radius, box_wrenches(angles, distances, lo, hi, mu))
    return bound, _split_numpy(lo, hi, facet)


def _split_numpy(lo, hi, facet) -> np.ndarray:
    """Per box the contact whose interval to split: the widest of the contacts of the
    bounding hull's nearest facet (``facet`` into ``_triples(4k)``), unless that is
    ``SPLIT_RATIO`` times narrower than the widest interval of all (the contact it leaves out
    could stay unsplit for ever, along a ridge of the others): then the widest; -1 for a
    point (every interval closed)."""
    contacts = _triples(4 * lo.shape[-1])[facet] // 4  # (S, 3): the facet's points' contacts
    width = np.take_along_axis(hi - lo, contacts, axis=1)
    pick = np.take_along_axis(contacts, np.argmax(width, axis=1)[:, None], axis=1)[:, 0]
    widest = np.argmax(hi - lo, axis=1)
    top = (hi - lo).max(axis=1)
    pick = np.where(width.max(axis=1) >= top / SPLIT_RATIO, pick, widest)
    return np.where(top > 0.0, pick, -1)


def edge_supports(angles, distances, lo, hi, mu: float, directions) -> np.ndarray:
    """``(E, U)``: each table row's support in each direction ``u``: the largest ``u . w`` over
    both cone wrenches of a contact anywhere on the row (``tau`` in ``[lo, hi]``)."""
    w = _cone_wrenches(angles, 0.0 * angles, distances, mu)  # (E, 2, 3): the wrenches at tau 0
    flat = (w @ directions.T).max(axis=1)  # (E, U)
    uz = directions[:, 2][None, :]
    return flat + np.maximum(uz * lo[:, None], uz * hi[:, None])


def set_bounds(supports: np.ndarray, sets: np.ndarray, chunk: int = 8192) -> np.ndarray:
    """``(S,)``: an upper bound on Q of each set of rows over all its placements: the least,
    over the directions, of the largest support of its contacts (Q is the least support of
    the wrench hull over every direction, and the hull's support in ``u`` is the largest of
    its contacts')."""
    out = np.empty(len(sets))
    for i in range(0, len(sets), chunk):
        part = sets[i : i + chunk]
        top = supports[part[:, 0]]
        for j in range(1, part.shape[1]):
            np.maximum(top, supports[part[:, j]], out=top)
        out[i : i + len(part)] = top.min(axis=1)
    return np.maximum(out, 0.0)
