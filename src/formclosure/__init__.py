"""formclosure: exact optimal four-point form-closure grasps of polygonal parts.

Cornellà & Suárez, "Efficient Determination of Four-Point Form-Closure Optimal Constraints of
Polygonal Objects".  The numeric kernels are generated from SymPy derivations (``derivation/``)
into ``formclosure.generated``; the runtime needs only NumPy, SciPy and CasADi.
"""

from formclosure.batch import solve_many
from formclosure.edge_optimal import (
    EdgeOptimalBatch,
    EdgeOptimalResult,
    edge_optimal,
    edge_optimal_many,
)
from formclosure.edge_table import EdgeTable
from formclosure.errors import (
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
from formclosure.force_space import force_space
from formclosure.object_optimal import Contact, ObjectOptimalResult, optimal_grasp
from formclosure.polygon import GeometryWarning, Polygon
from formclosure.tolerance import ContactRegions, WorstCase, contact_regions, worst_case_quality
from formclosure.wrench import quality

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
