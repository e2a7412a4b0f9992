"""Typed errors: each names what is wrong, where, and what to do."""


class FormClosureError(ValueError):
    """Base class of every validation error raised by formclosure."""


class InvalidEdgeTable(FormClosureError):
    """An edge table (angles and torque ranges) is malformed."""


class InvalidEdgeSet(FormClosureError):
    """A set of four contact edges does not fit the edge table."""


class InvalidPolygon(FormClosureError):
    """A part outline cannot be used (too few vertices, zero area, self-intersection, ...)."""


class InvalidPolyhedron(FormClosureError):
    """A solid part's mesh cannot be used (not closed, not manifold, no volume, ...)."""


class PartFileError(FormClosureError):
    """A part file is missing, unreadable or has no usable outline."""


class LimitExceeded(FormClosureError):
    """The input is larger than a documented limit (see the README, "Limits and guarantees")."""


class InvalidTolerance(FormClosureError):
    """A locator tolerance or region fraction is out of range, or the grasp has no closure."""


class BatchError(FormClosureError):
    """A batch cannot start: no part files, an unknown results format, a bad option."""


class MissingExtra(FormClosureError):
    """A feature needs an optional dependency (an extra) that is not installed."""


class InvalidConstraint(FormClosureError):
    """A keep-out zone, allowed edge or fixed contact cannot be used on this part."""


class InvalidFriction(FormClosureError):
    """A friction coefficient or contact count cannot be used (or the option does not apply
    to frictional grasps)."""


class InvalidKit(FormClosureError):
    """A modular fixture kit cannot be used (a pitch, pin radius or plate that is not a
    positive number, a part that is not a polygon)."""
