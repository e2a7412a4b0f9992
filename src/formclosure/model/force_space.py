"""Intrinsic grasp parameters from the force directions only (Section V-A, Def. 5, Prop. 2).

Upper bound ``Q_f`` (eq. 6), internal bounds ``C_13``, ``C_24`` (Def. 5), types of the
directional ranges (eq. 9-10) and the case ``s`` of Proposition 2.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np

from formclosure.generated.numpy import force_space as kernels

TWO_PI = 2.0 * np.pi
PARALLEL_TOL = 1e-12
GAP_LIMIT = np.pi - 1e-12  # the origin is strictly inside P_f when the largest gap is below


@dataclass(frozen=True)
class ForceSpace:
    """Force-space parameters of four contact directions."""

    order: tuple[int, ...]  # contacts in angular order f_1..f_4
    largest_gap: float
    upper_bound: float  # Q_f, eq. (6); 0 when the origin is not strictly inside P_f
    internal_bounds: tuple[float, float]  # C_13, C_24 (Def. 5)
    infinite_ranges: tuple[int, ...]  # contacts with an infinite directional range
    case: int  # s of Proposition 2 (0 without form closure)

    @property
    def closure_possible(self) -> bool:
        return bool(self.largest_gap < GAP_LIMIT)


def angular_order(angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Contacts sorted by angle and the gaps between consecutive ones (last wraps around).

    ``angles``: ``(..., n)``; returns the order and the gaps, both ``(..., n)``.
    """
    wrapped = np.mod(angles, TWO_PI)
    order = np.argsort(wrapped, axis=-1, kind="stable")
    s = np.take_along_axis(wrapped, order, axis=-1)
    gaps = np.diff(np.concatenate([s, s[..., :1] + TWO_PI], axis=-1), axis=-1)
    return order, gaps


def _sorted_gaps(angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Angles in ``[0, 2 pi)`` sorted along the last axis, and the gaps between consecutive ones
    (the last wraps around)."""
    s = np.sort(np.mod(np.asarray(angles, dtype=float), TWO_PI), axis=-1)
    gaps = np.diff(s, axis=-1, append=s[..., :1] + TWO_PI)
    return s, gaps


def _q_f(g: np.ndarray) -> np.ndarray:
    q_f = np.where(g < np.pi, kernels.upper_bound(np.minimum(g, np.pi)), 0.0)
    return np.maximum(q_f, 0.0)


def upper_bounds(angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Largest gap g and upper bound Q_f (eq. 6; 0 where g >= pi) for ``(..., 4)`` angles."""
    _, gaps = _sorted_gaps(angles)
    g = np.max(gaps, axis=-1)
    return g, _q_f(g)


def bounds_and_case(angles: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`upper_bounds` and the case s of Proposition 2 for ``(..., 4)`` angles, from one
    sort: ``s = 1 + [C_13 < Q_f] + [C_24 < Q_f]`` (Def. 5), 0 where the origin is not strictly
    inside P_f (``|cos((a_i - a_k) / 2)|`` does not change when an angle moves by 2 pi)."""
    s, gaps = _sorted_gaps(angles)
    g = np.max(gaps, axis=-1)
    q_f = _q_f(g)
    c13 = kernels.internal_bound(s[..., 0::2])
    c24 = kernels.internal_bound(s[..., 1::2])
    case = np.where(g < np.pi, 1 + (c13 < q_f - 1e-12) + (c24 < q_f - 1e-12), 0)
    return g, q_f, case


def directional_range_types(angles: np.ndarray) -> tuple[int, ...]:
    """Contacts whose directional range R_d is infinite (one finite extreme, eq. 9-10).

    For contact i and each pair (j, k) of the others, eq. (9) gives a finite extreme of R_d_i
    where beta_{i,jk} <= 0 and beta_{i,kj} <= 0; a range with fewer than two such extremes is
    infinite.
    """
    infinite = []
    for i in range(4):
        others = [j for j in range(4) if j != i]
        extremes = 0
        for j, k in combinations(others, 2):
            if abs(np.sin(angles[j] - angles[k])) < PARALLEL_TOL:
                continue
            beta = kernels.beta_coefficients(angles[[i, j, k]])
            if beta[0] <= 0.0 and beta[1] <= 0.0:
                extremes += 1
        if extremes < 2:
            infinite.append(i)
    return tuple(infinite)


def force_space(angles) -> ForceSpace:
    """Q_f, C_13, C_24, range types and the case s of Proposition 2 for four directions.

    Args:
        angles: the four contacts' inward normal angles (radians).

    Returns:
        A ``ForceSpace``: ``upper_bound`` (Q_f, eq. 6), ``internal_bounds`` (C_13, C_24), the
        contacts with infinite ranges and ``case`` (s of Proposition 2).

    Examples:
        >>> import formclosure as fc
        >>> import numpy as np
        >>> fs = fc.force_space(np.array([0.0, np.pi / 2, np.pi, 3 * np.pi / 2]))
        >>> type(fs).__name__
        'ForceSpace'
    """
    angles = np.asarray(angles, dtype=float)
    order, _ = angular_order(angles)
    g, q_f = (float(x) for x in upper_bounds(angles))
    c13 = float(kernels.internal_bound(angles[[order[0], order[2]]]))
    c24 = float(kernels.internal_bound(angles[[order[1], order[3]]]))
    case = 0
    if g < np.pi:
        case = 1 + int(c13 < q_f - 1e-12) + int(c24 < q_f - 1e-12)
    return ForceSpace(
        tuple(int(i) for i in order),
        g,
        q_f,
        (c13, c24),
        directional_range_types(angles),
        case,
    )
