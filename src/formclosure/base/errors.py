"""Typed errors: each names what is wrong, where, and what to do."""


class FormClosureError(ValueError):
    """Base class of every validation error raised by formclosure.

    Examples:
        >>> import formclosure as fc
        >>> try:
        ...     fc.Polygon([(0, 0), (1, 1)])
        ... except fc.FormClosureError as error:
        ...     print(type(error).__name__, error)
        InvalidPolygon the outline has 2 vertices; a part needs three
    """


class InvalidEdgeTable(FormClosureError):
    """An edge table (angles and torque ranges) is malformed.

    Examples:
        >>> import formclosure as fc
        >>> try:
        ...     fc.EdgeTable([0.0, 1.0, 2.0, 3.0], [1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 1.0, 1.0])
        ... except fc.InvalidEdgeTable as error:
        ...     print(error)
        edge 1: tau_min 1.0 > tau_max 0.0; swap them or fix the range
    """


class InvalidEdgeSet(FormClosureError):
    """A set of four contact edges does not fit the edge table.

    Examples:
        >>> import formclosure as fc
        >>> part = fc.Polygon([(0, 0), (0, 1), (1.2, 1.3), (1.7, 2.6), (2.2, 1.8),
        ...                    (1.7, 0.5), (3.6, -0.8), (0.8, -0.8)])
        >>> try:
        ...     fc.edge_optimal(part.edge_table(), ['E1', 'E2', 'E99', 'E3'])
        ... except fc.InvalidEdgeSet as error:
        ...     print(error)
        unknown edge label 'E99'; the table has E1, E2, E3, E4, E5, E6, E7, E8
    """


class InvalidPolygon(FormClosureError):
    """A part outline cannot be used (too few vertices, zero area, self-intersection, ...).

    Examples:
        >>> import formclosure as fc
        >>> try:
        ...     fc.Polygon([(0, 0), (1, 0), (0, 1), (1, 1)])
        ... except fc.InvalidPolygon as error:
        ...     print(error)
        the outline intersects itself: edges E2 and E4 cross
    """


class InvalidPolyhedron(FormClosureError):
    """A solid part's mesh cannot be used (not closed, not manifold, no volume, ...).

    Examples:
        >>> import formclosure as fc
        >>> try:
        ...     fc.Polyhedron([(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)], [(0, 1, 2), (0, 1, 3)])
        ... except fc.InvalidPolyhedron as error:
        ...     print(error)
        the mesh has 2 triangles; a closed solid needs four
    """


class PartFileError(FormClosureError):
    """A part file is missing, unreadable or has no usable outline.

    Examples:
        >>> import formclosure as fc
        >>> try:
        ...     fc.read_part('no/such/part.dxf')
        ... except fc.PartFileError as error:
        ...     print(error)
        no/such/part.dxf: cannot read the file (No such file or directory)
    """


class LimitExceeded(FormClosureError):
    """The input is larger than a documented limit (see the README, "Limits and guarantees").

    Examples:
        >>> import formclosure as fc
        >>> import numpy as np
        >>> t = np.linspace(0, 2 * np.pi, 1_000_002)[:-1]
        >>> try:
        ...     fc.Polygon(np.c_[np.cos(t), np.sin(t)])
        ... except fc.LimitExceeded as error:
        ...     print(error)
        the outline has 1000001 vertices; the limit is 1000000 (simplify it, or flatten
        curves with a coarser chord tolerance)
    """


class InvalidTolerance(FormClosureError):
    """A locator tolerance or region fraction is out of range, or the grasp has no closure.

    Examples:
        >>> import formclosure as fc
        >>> part = fc.Polygon([(0, 0), (0, 1), (1.2, 1.3), (1.7, 2.6), (2.2, 1.8),
        ...                    (1.7, 0.5), (3.6, -0.8), (0.8, -0.8)])
        >>> try:
        ...     fc.contact_regions(part, fc.optimal_grasp(part), 1.5)
        ... except fc.InvalidTolerance as error:
        ...     print(error)
        the fraction must be strictly between 0 and 1, got 1.5
    """


class BatchError(FormClosureError):
    """A batch cannot start: no part files, an unknown results format, a bad option.

    Examples:
        >>> import formclosure as fc
        >>> try:
        ...     fc.solve_many([])
        ... except fc.BatchError as error:
        ...     print(error)
        no part files given
    """


class MissingExtra(FormClosureError):
    """A feature needs an optional dependency (an extra) that is not installed.

    Examples:
        >>> import formclosure as fc
        >>> issubclass(fc.MissingExtra, fc.FormClosureError)
        True
    """


class InvalidConstraint(FormClosureError):
    """A keep-out zone, allowed edge or fixed contact cannot be used on this part.

    Examples:
        >>> import formclosure as fc
        >>> part = fc.Polygon([(0, 0), (0, 1), (1.2, 1.3), (1.7, 2.6), (2.2, 1.8),
        ...                    (1.7, 0.5), (3.6, -0.8), (0.8, -0.8)])
        >>> try:
        ...     fc.optimal_grasp(part, fixed=[(1, 2)])
        ... except fc.InvalidConstraint as error:
        ...     print(error)
        fixed contact (1, 2) is 0.438 off the outline; the nearest edge is E3, its nearest
        point (1.40876289, 1.84278351)
    """


class InvalidFriction(FormClosureError):
    """A friction coefficient or contact count cannot be used (or the option does not apply
    to frictional grasps).

    Examples:
        >>> import formclosure as fc
        >>> part = fc.Polygon([(0, 0), (0, 1), (1.2, 1.3), (1.7, 2.6), (2.2, 1.8),
        ...                    (1.7, 0.5), (3.6, -0.8), (0.8, -0.8)])
        >>> try:
        ...     fc.optimal_grasp(part, friction=-1)
        ... except fc.InvalidFriction as error:
        ...     print(error)
        friction must be a finite number >= 0, got -1
    """


class InvalidKit(FormClosureError):
    """A modular fixture kit cannot be used (a pitch, pin radius or plate that is not a
    positive number, a part that is not a polygon).

    Examples:
        >>> import formclosure as fc
        >>> part = fc.Polygon([(0, 0), (0, 1), (1.2, 1.3), (1.7, 2.6), (2.2, 1.8),
        ...                    (1.7, 0.5), (3.6, -0.8), (0.8, -0.8)])
        >>> try:
        ...     fc.modular_fixtures(part, pitch=0, pin_radius=0.1)
        ... except fc.InvalidKit as error:
        ...     print(error)
        pitch must be a positive number, got 0
    """
