"""formclosure: exact optimal four-point form-closure grasps of polygonal parts, and the
seven-locator fixtures of solid parts (``Polyhedron``, from STL, OBJ, PLY, OFF, 3MF, GLB, STEP).

Cornellà & Suárez, "Efficient Determination of Four-Point Form-Closure Optimal Constraints of
Polygonal Objects".  The numeric kernels are generated from SymPy derivations (``derivation/``)
into ``formclosure.generated``; the runtime needs only NumPy, SciPy and CasADi.
"""

import sys

from formclosure import _moved
from formclosure.base.errors import (
    BatchError,
    FormClosureError,
    InvalidConstraint,
    InvalidEdgeSet,
    InvalidEdgeTable,
    InvalidFriction,
    InvalidKit,
    InvalidPolygon,
    InvalidPolyhedron,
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
from formclosure.search.object_optimal import Contact, ObjectOptimalResult, optimal_grasp

_moved.install(sys.modules[__name__])  # the module paths of version 0.1, for one more version

# imported when first named: a process that solves a part does not pay for them
LAZY = {
    "force_space": "formclosure.model.force_space",
    "quality": "formclosure.model.wrench",
    "solve_many": "formclosure.app.batch",
    "ContactRegions": "formclosure.tolerance.worst_case",
    "WorstCase": "formclosure.tolerance.worst_case",
    "contact_regions": "formclosure.tolerance.worst_case",
    "worst_case_quality": "formclosure.tolerance.worst_case",
    "read_part": "formclosure.readers",
    "Polyhedron": "formclosure.geometry.polyhedron",
    "face_optimal": "formclosure.solids.optimal",
    "SolidGraspResult": "formclosure.solids.optimal",
    "SolidContact": "formclosure.solids.optimal",
    "modular_fixtures": "formclosure.modular.fixtures",
    "ModularFixture": "formclosure.modular.fixtures",
    "ModularResult": "formclosure.modular.fixtures",
}


def __getattr__(name: str):
    if name in LAZY:
        import importlib

        value = getattr(importlib.import_module(LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'formclosure' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(LAZY))


__all__ = [
    "Contact",
    "ContactRegions",
    "WorstCase",
    "contact_regions",
    "worst_case_quality",
    "GeometryWarning",
    "ObjectOptimalResult",
    "Polygon",
    "Polyhedron",
    "SolidContact",
    "SolidGraspResult",
    "face_optimal",
    "ModularFixture",
    "ModularResult",
    "modular_fixtures",
    "read_part",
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
    "InvalidKit",
    "InvalidPolygon",
    "InvalidPolyhedron",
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
