"""Seeded random edge sets and polygons, shared by the tests and the benchmarks."""

from __future__ import annotations

import numpy as np

KINDS = (
    "two on one edge",
    "opposite pair",
    "two opposite pairs",
    "narrow ranges",
    "wide ranges",
    "general",
    "two on one edge",
    "opposite pair",
    "general",
    "any directions",
)


def random_edge_sets(n: int, seed: int) -> list[tuple[str, np.ndarray, np.ndarray, np.ndarray]]:
    """``n`` edge sets ``(kind, angles, tau_min, tau_max)`` that cover the degenerate cases.

    Kinds cycle through ``KINDS``: two contacts on one edge (20 %), an exactly opposite pair
    (20 %), two opposite pairs, narrow ranges (width 0.005), wide ranges, general sets whose
    directions can close, and unrestricted directions (often without closure).
    """
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        kind = KINDS[k % len(KINDS)]
        while True:
            a = rng.uniform(0.0, 2.0 * np.pi, 4)
            if kind == "any directions":
                break
            s = np.sort(a)
            if np.max(np.diff(np.append(s, s[0] + 2 * np.pi))) < np.pi:
                break
        lo = rng.uniform(-1.5, 0.5, 4)
        hi = lo + rng.uniform(0.05, 2.5, 4)
        if kind == "two on one edge":
            a[1], lo[1], hi[1] = a[0], lo[0], hi[0]
        elif kind == "opposite pair":
            a[2] = a[0] + np.pi
        elif kind == "two opposite pairs":
            a[2], a[3] = a[0] + np.pi, a[1] + np.pi
        elif kind == "narrow ranges":
            hi = lo + 0.005
        elif kind == "wide ranges":
            lo = rng.uniform(-6.0, -2.0, 4)
            hi = rng.uniform(2.0, 6.0, 4)
        out.append((kind, a, lo, hi))
    return out


def random_polygon(rng: np.random.Generator, n: int, convex: bool, scale: float) -> np.ndarray:
    """A simple polygon with ``n`` vertices, star-shaped about its centre (convex if asked)."""
    angles = np.sort(rng.uniform(0, 2 * np.pi, n))
    while np.max(np.diff(np.append(angles, angles[0] + 2 * np.pi))) > 0.9 * np.pi:
        angles = np.sort(rng.uniform(0, 2 * np.pi, n))
    radii = np.ones(n) if convex else rng.uniform(0.4, 1.0, n)
    v = np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])
    v += rng.uniform(-0.2, 0.2, 2)
    return scale * v
