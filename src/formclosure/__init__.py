"""formclosure: exact optimal four-point form-closure grasps of polygonal parts.

Cornellà & Suárez, "Efficient Determination of Four-Point Form-Closure Optimal Constraints of
Polygonal Objects".  The numeric kernels are generated from SymPy derivations (``derivation/``)
into ``formclosure.generated``; the runtime needs only NumPy, SciPy and CasADi.
"""

import sys

from formclosure import _moved
from formclosure.app.batch import solve_many
from formclosure.base.errors import (
    BatchError,
    FormClosureError,
    InvalidConstraint,
    InvalidEdgeSet,
    InvalidEdgeTable,
    InvalidFriction,
    InvalidPolygon,
    InvalidTolerance,
    LimitExceeded,
    MissingExtra,
    PartFileError,
)
from formclosure.edge.edge_optimal import (
    EdgeOptimalBatch,
    EdgeOptimalResult,
    edge_optimal,
    edge_optimal_many,
)
from formclosure.geometry.edge_table import EdgeTable
from formclosure.geometry.polygon import GeometryWarning, Polygon
from formclosure.model.force_space import force_space
from formclosure.model.wrench import quality
from formclosure.search.object_optimal import Contact, ObjectOptimalResult, optimal_grasp
from formclosure.tolerance.worst_case import (
    ContactRegions,
    WorstCase,
    contact_regions,
    worst_case_quality,
)

_moved.install(sys.modules[__name__])  # the module paths of version 0.1, for one more version

__all__ = [
    "Contact",
    "ContactRegions",
    "WorstCase",
    "contact_regions",
    "worst_case_quality",
    "GeometryWarning",
    "ObjectOptimalResult",
    "Polygon",
    "optimal_grasp",
    "EdgeOptimalBatch",
    "EdgeOptimalResult",
    "EdgeTable",
    "BatchError",
    "FormClosureError",
    "InvalidConstraint",
    "InvalidEdgeSet",
    "InvalidEdgeTable",
    "InvalidFriction",
    "InvalidPolygon",
    "InvalidTolerance",
    "LimitExceeded",
    "MissingExtra",
    "PartFileError",
    "edge_optimal",
    "edge_optimal_many",
    "force_space",
    "quality",
    "solve_many",
]
