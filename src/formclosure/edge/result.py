"""What the edge stage returns for one set: the edge-optimal grasp and the solver's path.

Below the solvers, so that the independent optimisers (``formclosure.crosscheck``) return the
same type without importing the analytic solver.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Diagnostics:
    """The path the solver took for one edge set."""

    case: int  # s of Proposition 2 from the force directions (0: no closure possible)
    orientation: int  # sign of V of the optimum (0 without closure)
    structure: str  # which optimality structure the optimum has
    at_extremes: tuple[int, ...]  # contacts (positions in ``edges``) fixed at an extreme
    active_faces: tuple[int, ...]  # faces (by the contact they omit) at distance Q
    evaluation_function: float | None  # F of eq. (28) where the structure has one
    root_iterations: int  # interior-point iterations, or 1-D search iterations (enumeration)
    candidates: int  # candidate points evaluated
    certified: bool  # KKT certificate of global optimality in the class
    certificate_residual: float
    searched: tuple[str, ...] = field(default=())
    gap: float = 0.0  # proven: no grasp on these edges is better than quality + gap


@dataclass(frozen=True)
class EdgeOptimalResult:
    """Edge-optimal grasp: quality, torques (in the order of ``edges``) and how it was found.

    Attributes:
        quality: Q of the optimum on the four edges (0 without closure).
        torques: ``(4,)`` the optimal torques, in the order of ``edges``.
        edges: the edges (table rows) of the set.
        status: ``"optimal"`` when certified, else what the solver found.
        upper_bound: the force-space bound Q_f of the set.
        diagnostics: how the optimum was found (case, orientation class, iterations), or
            None.
        angles: the contacts' inward normal angles.

    Examples:
        >>> import formclosure as fc
        >>> part = fc.Polygon([(0, 0), (0, 1), (1.2, 1.3), (1.7, 2.6), (2.2, 1.8),
        ...                    (1.7, 0.5), (3.6, -0.8), (0.8, -0.8)])
        >>> r = fc.edge_optimal(part.edge_table(torque_scale=1.0), ['E2', 'E8', 'E5', 'E6'])
        >>> round(r.quality, 7), r.status, r.edges
        (0.4013033, 'optimal', (1, 7, 4, 5))
        >>> [round(float(t), 4) for t in r.torques]
        [1.1218, -0.4644, 1.0007, -2.463]
    """

    quality: float
    torques: np.ndarray
    edges: tuple[int, ...]
    status: str
    upper_bound: float
    diagnostics: Diagnostics | None = None
    angles: np.ndarray | None = field(default=None, repr=False)  # the contacts' normals

    @property
    def form_closure(self) -> bool:
        return self.quality > 0.0

    def _repr_html_(self) -> str:
        """In Jupyter: force and wrench space, the torques, Q and status."""
        from formclosure.display.picture import force_svg, rows_html, summary, wrench_svg

        rows = [
            {"edge": int(e), "torque": float(t)}
            for e, t in zip(self.edges, self.torques, strict=True)
        ]
        views = ""
        if self.angles is not None and self.form_closure:
            views = force_svg(self.angles) + wrench_svg(self.angles, self.torques, self.quality)
        return (
            f"<div class='formclosure'><div style='display:flex;gap:8px'>{views}</div>"
            f"<p>{summary(self)}</p>{rows_html(rows, ['edge', 'torque'])}</div>"
        )
