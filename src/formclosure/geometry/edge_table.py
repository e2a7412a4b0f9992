"""The Fig. 6 description of a part: inward normal angle and real torque range per edge."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from formclosure.base.errors import InvalidEdgeSet, InvalidEdgeTable

MAX_TORQUE = 1e150  # torques beyond this overflow the squares of the face distances


@dataclass(frozen=True, eq=False)
class EdgeTable:
    """Edges of a part as the optimisation sees them (Def. 3: the real range R_i).

    Args:
        angles: inward normal angle ``a_i`` of each edge, radians.
        tau_min, tau_max: the real torque range ``R_i = [tau_min, tau_max]`` of each edge.
        labels: edge names; default ``E1``, ``E2``, ...
        edges: the part's edge label of each row, when rows are pieces of a part's edges
            (``fixture.piece_table``: keep-out zones split an edge); default ``labels``.
        spans: each row's ``(start, stop)`` arc length along its part edge, or None.
        fixed: rows that are fixed contacts (zero torque width): every set holds them.
        distances: per row, lambda times the signed distance from the centre to the edge's
            line (positive on the inward side); frictional grasps need it (a contact's
            tangential force has the torque ``-mu * distance``).  ``Polygon.edge_table``
            fills it.

    Raises:
        InvalidEdgeTable: lengths that differ, numbers that are not finite, a range with
            ``tau_min > tau_max``, or repeated labels.

    Examples:
        >>> import formclosure as fc
        >>> table = fc.EdgeTable([0.0, 4.9574, 5.9160, 3.7002],      # angles
        ...                      [-0.5979, 0.0179, -2.1544, 0.8559],  # tau_min
        ...                      [0.3021, 1.1548, -0.8615, 1.6993])   # tau_max
        >>> len(table), table.labels
        (4, ('E1', 'E2', 'E3', 'E4'))
    """

    angles: np.ndarray
    tau_min: np.ndarray
    tau_max: np.ndarray
    labels: tuple[str, ...]
    edges: tuple[str, ...]
    spans: tuple[tuple[float, float], ...] | None
    fixed: tuple[int, ...]
    distances: np.ndarray | None

    def __init__(
        self,
        angles: Sequence[float],
        tau_min: Sequence[float],
        tau_max: Sequence[float],
        labels: Sequence[str] | None = None,
        *,
        edges: Sequence[str] | None = None,
        spans: Sequence[tuple[float, float]] | None = None,
        fixed: Sequence[int] = (),
        distances: Sequence[float] | None = None,
    ) -> None:
        arrays = []
        for name, values in (("angles", angles), ("tau_min", tau_min), ("tau_max", tau_max)):
            try:
                arr = np.array(values, dtype=float).reshape(-1)
            except (TypeError, ValueError) as exc:
                raise InvalidEdgeTable(f"{name} must be a sequence of numbers: {exc}") from None
            arrays.append(arr)
        a, lo, hi = arrays
        _check_ranges(a, lo, hi)
        if labels is None:
            labels = tuple(f"E{k + 1}" for k in range(a.size))
        else:
            labels = tuple(map(str, labels))
            if len(labels) != a.size:
                raise InvalidEdgeTable(f"{len(labels)} labels for {a.size} edges")
            if len(set(labels)) != len(labels):
                raise InvalidEdgeTable("edge labels must be unique")
        edges = labels if edges is None else tuple(map(str, edges))
        if len(edges) != a.size or (spans is not None and len(spans) != a.size):
            raise InvalidEdgeTable(f"give one part edge and one span per row ({a.size} rows)")
        fixed = tuple(sorted(int(k) for k in fixed))
        if any(not 0 <= k < a.size for k in fixed) or len(set(fixed)) != len(fixed):
            raise InvalidEdgeTable(f"fixed rows {fixed} are not distinct rows of the table")
        if distances is not None:
            try:
                distances = np.array(distances, dtype=float).reshape(-1)
            except (TypeError, ValueError) as exc:
                raise InvalidEdgeTable(f"distances must be a sequence of numbers: {exc}") from None
            # (NaN and infinities fail the first test, which is all a usual table runs)
            if distances.size != a.size or not np.abs(distances).max() <= MAX_TORQUE:
                _check_distances(distances, a.size)
            distances.setflags(write=False)
        object.__setattr__(self, "distances", distances)
        for name, arr in (("angles", a), ("tau_min", lo), ("tau_max", hi)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "edges", edges)
        object.__setattr__(self, "spans", None if spans is None else tuple(map(tuple, spans)))
        object.__setattr__(self, "fixed", fixed)

    def __len__(self) -> int:
        return int(self.angles.size)

    def index(self, edge: int | str) -> int:
        """0-based index of an edge given by index or label."""
        if isinstance(edge, str):
            if edge in self.labels:
                return self.labels.index(edge)
            raise InvalidEdgeSet(
                f"unknown edge label {edge!r}; the table has {', '.join(self.labels)}"
            )
        if isinstance(edge, bool) or not isinstance(edge, int | np.integer):
            raise InvalidEdgeSet(f"edge {edge!r} is neither an index nor a label")
        if not 0 <= edge < len(self):
            raise InvalidEdgeSet(f"edge index {edge} is outside 0..{len(self) - 1}")
        return int(edge)

    def contact_data(
        self, edges: Sequence[int | str]
    ) -> tuple[tuple[int, ...], np.ndarray, np.ndarray, np.ndarray]:
        """Indices, angles, tau_min, tau_max of four contacts on ``edges`` (repeats allowed)."""
        if isinstance(edges, str) or len(edges) != 4:
            raise InvalidEdgeSet(f"give exactly four contact edges, got {edges!r}")
        idx = tuple(self.index(e) for e in edges)
        sel = list(idx)
        return idx, self.angles[sel], self.tau_min[sel], self.tau_max[sel]

    def rows(self) -> list[tuple[str, float, float, float]]:
        """(label, angle, tau_min, tau_max) per edge, as in Fig. 6."""
        return [
            (s, float(a), float(lo), float(hi))
            for s, a, lo, hi in zip(
                self.labels, self.angles, self.tau_min, self.tau_max, strict=True
            )
        ]


def _check_distances(distances: np.ndarray, rows: int) -> None:
    """What is wrong with the table's distances, raised."""
    if distances.size != rows or not np.all(np.isfinite(distances)):
        raise InvalidEdgeTable(f"give one finite distance per row ({rows} rows)")
    raise InvalidEdgeTable(
        f"distances beyond {MAX_TORQUE:g} overflow the solver's squares; scale them"
    )


def _check_ranges(a: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
    """The first thing wrong with the table's arrays, raised.  The usual table passes one
    combined test first (equal non-zero sizes, finite angles, torques within MAX_TORQUE: NaN
    fails it, tau_min <= tau_max); the checks below name what fails it."""
    if a.size == lo.size == hi.size and a.size:
        reach = np.abs(np.concatenate((lo, hi))).max()
        if np.isfinite(a).all() and reach <= MAX_TORQUE and not (lo > hi).any():
            return
    for name, arr in (("angles", a), ("tau_min", lo), ("tau_max", hi)):
        if not np.isfinite(arr).all():
            k = int(np.flatnonzero(~np.isfinite(arr))[0])
            raise InvalidEdgeTable(
                f"{name}[{k}] is {arr[k]}: every angle and torque must be finite"
            )
    if not (a.size == lo.size == hi.size):
        raise InvalidEdgeTable(
            f"angles, tau_min and tau_max have lengths {a.size}, {lo.size}, {hi.size}; "
            "give one of each per edge"
        )
    if a.size == 0:
        raise InvalidEdgeTable("the edge table is empty: give at least three edges")
    for name, arr in (("tau_min", lo), ("tau_max", hi)):
        if not np.abs(arr).max() <= MAX_TORQUE:
            k = int(np.flatnonzero(np.abs(arr) > MAX_TORQUE)[0])
            raise InvalidEdgeTable(
                f"{name}[{k}] is {arr[k]:.3g}: torques beyond {MAX_TORQUE:g} "
                "overflow the solver's squares; scale the table's torques (a smaller "
                "torque scale)"
            )
    if (lo > hi).any():
        k = int(np.flatnonzero(lo > hi)[0])
        raise InvalidEdgeTable(
            f"edge {k + 1}: tau_min {lo[k]} > tau_max {hi[k]}; swap them or fix the range"
        )
