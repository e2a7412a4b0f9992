"""Equal-distance constraints D_a = D_b as polynomials in the unknown torques (eq. 32).

Faces ``F_a`` and ``F_b`` (without contacts ``a`` and ``b``) share the edge of the other two
contacts ``h < i``; ``F_a`` holds ``b`` and ``F_b`` holds ``a``, so in the roles of eq. (32)
``(h, i, j, k) = (h, i, b, a)``.  The generated kernel gives the coefficients of the monomials in
those roles; here they are mapped to the torques of contacts 0..3 and the known torques are
substituted, leaving a polynomial in one or two unknowns.
"""

from __future__ import annotations

from functools import cache
from itertools import combinations

import numpy as np

from formclosure.generated.numpy import bisector as bisector_kernels

MONOMIALS = np.array(bisector_kernels.BISECTOR_MONOMIALS)  # (M, 4) exponents of (h, i, j, k)
FACE_PAIRS = tuple(combinations(range(4), 2))


@cache
def roles(a: int, b: int) -> tuple[int, int, int, int]:
    """Contacts playing (h, i, j, k) of eq. (32) for the constraint D_a = D_b."""
    h, i = sorted({0, 1, 2, 3} - {a, b})
    return h, i, b, a


@cache
def exponents(a: int, b: int) -> np.ndarray:
    """``(M, 4)`` exponents of tau_0..tau_3 in the monomials of D_a = D_b."""
    out = np.zeros_like(MONOMIALS)
    for role, contact in enumerate(roles(a, b)):
        out[:, contact] = MONOMIALS[:, role]
    out.setflags(write=False)
    return out


def degree(a: int, b: int, m: int) -> int:
    """Degree of D_a = D_b in tau_m (3 for a shared contact, 1 otherwise)."""
    return int(exponents(a, b)[:, m].max())


def coefficients(angles: np.ndarray, a: int, b: int) -> np.ndarray:
    """``(M,)`` coefficients of D_a = D_b for one set of four angles."""
    return bisector_kernels.bisector_coefficients(np.asarray(angles)[list(roles(a, b))])


def _known_products(exps: np.ndarray, torques: np.ndarray, unknown: tuple[int, ...]) -> np.ndarray:
    """``(N, M)`` products of the known torques' powers in each monomial."""
    prod = np.ones((torques.shape[0], exps.shape[0]))
    for m in range(4):
        if m in unknown:
            continue
        e = exps[:, m]
        if e.any():
            prod *= torques[:, m : m + 1] ** e[None, :]
    return prod


def univariate(
    coeffs: np.ndarray, a: int, b: int, m: int, torques: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """D_a = D_b as a polynomial in tau_m with the other torques of ``torques`` (N, 4) known.

    Returns ``(N, 4)`` coefficients (lowest order first) and their term magnitudes.
    """
    exps = exponents(a, b)
    prod = _known_products(exps, torques, (m,))
    onehot = np.zeros((exps.shape[0], 4))
    onehot[np.arange(exps.shape[0]), exps[:, m]] = 1.0
    return (coeffs * prod) @ onehot, (np.abs(coeffs) * np.abs(prod)) @ onehot


def bivariate(
    coeffs: np.ndarray, a: int, b: int, x: int, y: int, torques: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """D_a = D_b as ``(N, 4, 4)`` coefficients ``[power of tau_x, power of tau_y]``.

    Returns the coefficients and the magnitudes of the terms summed into them.
    """
    exps = exponents(a, b)
    prod = _known_products(exps, torques, (x, y))
    onehot = np.zeros((exps.shape[0], 16))
    onehot[np.arange(exps.shape[0]), 4 * exps[:, x] + exps[:, y]] = 1.0
    value = ((coeffs * prod) @ onehot).reshape(-1, 4, 4)
    scale = ((np.abs(coeffs) * np.abs(prod)) @ onehot).reshape(-1, 4, 4)
    return value, scale
