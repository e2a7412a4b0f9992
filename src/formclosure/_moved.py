"""Module paths of version 0.1, importable for one more version (0.2) with a DeprecationWarning.

Version 0.2 arranged the modules in layers (README, "Layout"); ``formclosure.edge_optimal``
became ``formclosure.edge.edge_optimal`` and so on.  ``install`` puts a finder on
``sys.meta_path`` that maps each old name in ``MOVED`` to the module that is there now (the same
module object, so classes and functions are identical).  ``formclosure.search`` and
``formclosure.tolerance`` are packages now and re-export what their modules offered;
``formclosure.friction`` is a package (``cones``, ``certificate``, ``search``).

``formclosure.edge_optimal`` and ``formclosure.force_space`` are also functions at the top; the
import system binds a module it loads to its name in the parent package, so the top package
keeps those two functions when their old module paths are imported (``_Top``).
"""

from __future__ import annotations

import importlib
import importlib.machinery
import sys
import types
import warnings

MOVED = {
    "errors": "base.errors",
    "extras": "base.extras",
    "wrench": "model.wrench",
    "force_space": "model.force_space",
    "face_affine": "model.face_affine",
    "picture": "display.picture",
    "polygon": "geometry.polygon",
    "edge_table": "geometry.edge_table",
    "fixture": "geometry.fixture",
    "samples": "geometry.samples",
    "closure_region": "edge.closure_region",
    "constraints": "edge.constraints",
    "polynomials": "edge.polynomials",
    "candidates": "edge.candidates",
    "lagrange_newton": "edge.lagrange_newton",
    "enumeration": "edge.enumeration",
    "structures": "edge.structures",
    "certificate": "edge.certificate",
    "interior_point": "edge.interior_point",
    "structure_newton": "edge.structure_newton",
    "class_optimum": "edge.class_optimum",
    "edge_optimal": "edge.edge_optimal",
    "front_compiled": "edge.kernels._front",
    "interior_point_compiled": "edge.kernels._interior_point",
    "class_optimum_compiled": "edge.kernels._class_optimum",
    "robust": "tolerance.robust",
    "bounds": "search.bounds",
    "level_test": "search.level_test",
    "bands": "search.bands",
    "object_optimal": "search.object_optimal",
    "bounds_compiled": "search.kernels._bounds",
    "search_compiled": "search.kernels._queue",
    "cli": "app.cli",
    "document": "app.document",
    "batch": "app.batch",
    "report": "app.report",
    "plot": "app.plot",
}


class _Moved:
    """Finds ``formclosure.<old name>`` and loads it as the module at its new path (a meta
    path finder and loader; not derived from ``importlib.abc``, whose import costs a new
    process 20 ms)."""

    def find_spec(self, name, path=None, target=None):
        old = name.removeprefix("formclosure.")
        if name.startswith("formclosure.") and old in MOVED:
            return importlib.machinery.ModuleSpec(name, self)
        return None

    def create_module(self, spec):
        new = "formclosure." + MOVED[spec.name.removeprefix("formclosure.")]
        warnings.warn(
            f"{spec.name} moved to {new} in formclosure 0.2; the old path goes in 0.3",
            DeprecationWarning,
            stacklevel=2,
        )
        module = importlib.import_module(new)
        self._spec = module.__spec__  # the import system sets the alias's spec on it
        return module

    def exec_module(self, module) -> None:
        module.__spec__ = self._spec  # the module keeps its own spec (and name)


PROTECTED = ("edge_optimal", "force_space")  # functions at the top named like an old module


class _Top(types.ModuleType):
    """The top package: an old module path imported does not replace a function's name."""

    def __setattr__(self, name: str, value) -> None:
        if name in PROTECTED and isinstance(value, types.ModuleType):
            if name not in self.__dict__:
                getattr(self, name)  # a name imported when first named (``LAZY``): bound now
            return
        super().__setattr__(name, value)


def install(top: types.ModuleType) -> None:
    top.__class__ = _Top
    if not any(isinstance(f, _Moved) for f in sys.meta_path):
        sys.meta_path.append(_Moved())
