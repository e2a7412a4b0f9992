"""The part: polygon validation and centre of mass, the Fig. 6 edge table, the fixture
designer's constraints (keep-out zones, datum edges, fixed locators), and seeded samples."""

import sys


def is_solid(part) -> bool:
    """Whether ``part`` is a :class:`~formclosure.geometry.polyhedron.Polyhedron`, without
    importing the solid model: a process that never made one has none."""
    module = sys.modules.get("formclosure.geometry.polyhedron")
    return module is not None and isinstance(part, module.Polyhedron)
