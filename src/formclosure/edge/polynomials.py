"""Real roots of small batched polynomials on an interval (closed form via companion matrices).

Coefficients are lowest order first, shape ``(N, d + 1)``.  Each polynomial is first mapped to
``u`` in ``[-1, 1]`` over its interval and normalised, so that roots are found where they matter
with the conditioning of the interval, not of the raw coefficients.
"""

from __future__ import annotations

from math import comb

import numpy as np

ZERO_POLY = 1e-11  # relative size below which a polynomial counts as identically zero
IMAG_TOL = 1e-7
EDGE_TOL = 1e-9


def _binomials(d: int) -> np.ndarray:
    return np.array([[comb(j, k) for k in range(d + 1)] for j in range(d + 1)], dtype=float)


def _to_unit_interval(coeffs: np.ndarray, mid: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Coefficients of ``p(mid + half u)`` in ``u``: sum_j c_j C(j, k) mid^(j-k) half^k."""
    d = coeffs.shape[1] - 1
    e = np.arange(d + 1)
    shift = np.subtract.outer(e, e)  # j - k
    mids = np.where(shift >= 0, mid[:, None, None] ** np.maximum(shift, 0), 0.0)
    out = np.einsum("nj,jk,njk->nk", coeffs, _binomials(d), mids)
    return out * half[:, None] ** e[None, :]


def real_roots(
    coeffs: np.ndarray, lo: np.ndarray, hi: np.ndarray, scale: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Real roots in ``[lo, hi]`` of each row of ``coeffs``.

    Args:
        coeffs: ``(N, d + 1)`` coefficients, lowest order first.
        lo, hi: ``(N,)`` interval per row.
        scale: ``(N, d + 1)`` magnitudes of the terms that were summed into ``coeffs``; a row
            whose coefficients all cancel below ``ZERO_POLY * scale`` is identically zero and has
            no isolated roots.

    Returns:
        ``rows, roots``: the row of each root and the root, clipped into ``[lo, hi]``.
    """
    coeffs = np.asarray(coeffs, dtype=float)
    n, d1 = coeffs.shape
    mid = 0.5 * (lo + hi)
    half = np.maximum(0.5 * (hi - lo), 1e-300)
    u = _to_unit_interval(coeffs, mid, half)
    if scale is not None:
        su = _to_unit_interval(np.abs(scale), np.abs(mid), half)
        ref = np.max(su, axis=1)
    else:
        ref = np.max(np.abs(u), axis=1)
    size = np.max(np.abs(u), axis=1)
    alive = size > ZERO_POLY * np.maximum(ref, 1e-300)
    u = u / np.where(size > 0, size, 1.0)[:, None]
    significant = np.abs(u) > 1e-13
    degree = np.where(significant.any(axis=1), d1 - 1 - np.argmax(significant[:, ::-1], axis=1), 0)
    rows_out, roots_out = [], []
    for deg in range(1, d1):
        sel = np.flatnonzero(alive & (degree == deg))
        if sel.size == 0:
            continue
        c = u[sel, : deg + 1]
        comp = np.zeros((sel.size, deg, deg))
        if deg > 1:
            comp[:, np.arange(1, deg), np.arange(deg - 1)] = 1.0
        comp[:, :, -1] = -c[:, :deg] / c[:, deg : deg + 1]
        eig = np.linalg.eigvals(comp)
        ok = (np.abs(eig.imag) <= IMAG_TOL * (1 + np.abs(eig.real))) & (
            np.abs(eig.real) <= 1 + EDGE_TOL
        )
        r, k = np.nonzero(ok)
        x = eig.real[r, k]
        # two Newton steps on the normalised polynomial
        cc = c[r]
        for _ in range(2):
            p = np.zeros_like(x)
            dp = np.zeros_like(x)
            for j in range(deg, -1, -1):
                dp = dp * x + p
                p = p * x + cc[:, j]
            step = np.where(np.abs(dp) > 1e-300, p / np.where(dp == 0, 1.0, dp), 0.0)
            x = np.where(np.abs(step) < 1e-3, x - step, x)
        x = np.clip(x, -1.0, 1.0)
        rows_out.append(sel[r])
        roots_out.append(mid[sel[r]] + half[sel[r]] * x)
    if not rows_out:
        return np.zeros(0, dtype=int), np.zeros(0)
    return np.concatenate(rows_out), np.concatenate(roots_out)


def polymul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise product of two batches of polynomials (lowest order first)."""
    out = np.zeros((a.shape[0], a.shape[1] + b.shape[1] - 1))
    for i in range(a.shape[1]):
        out[:, i : i + b.shape[1]] += a[:, i : i + 1] * b
    return out


def polyval(c: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Row-wise value of polynomials ``c`` (lowest order first) at ``x``."""
    p = np.zeros_like(x, dtype=float)
    for j in range(c.shape[1] - 1, -1, -1):
        p = p * x + c[:, j]
    return p
