"""Rewrite ``generated/`` from the derivations: ``python -m derivation.generate [--out DIR]``.

Every topic module is rendered once per backend: NumPy, CasADi, scalar Python for numba, and
C header files (``generated/c/*.h``) that the compiled core includes.
Run with ``PYTHONHASHSEED=0`` (``make generate`` does) so that set orderings are reproducible.
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from derivation import (
    bisector,
    force_space,
    friction_cones,
    lagrange,
    modular_poses,
    solid_wrenches,
    wrench_faces,
)
from derivation.codegen import ROOT, lower, render_template

TOPICS = {
    "faces": (wrench_faces, "Faces of the wrench tetrahedron: determinant, normal, distance."),
    "force_space": (force_space, "Force-space bounds that depend on the directions only."),
    "bisector": (bisector, "Bisector-plane form of the equal-distance constraints."),
    "lagrange": (lagrange, "Evaluation function F of the Lagrange conditions."),
    "cones": (friction_cones, "Primitive wrenches of a frictional contact's cone."),
    "solids": (solid_wrenches, "Wrenches of a solid's faces and the facets of seven wrenches."),
    "modular": (modular_poses, "Poses of three pins on a lattice of holes touching three edges."),
}
BACKENDS = ("numpy", "casadi", "scalar")  # Python subpackages of formclosure.generated
C_BACKEND = "c"  # header files for the compiled extension (not a Python package) ...
C_TOPICS = ("faces", "force_space", "cones")  # ... of the topics its kernels include


def render_all() -> dict[str, str]:
    """Relative path -> file text for everything under ``generated/``."""
    files: dict[str, str] = {}
    files["__init__.py"] = render_template("package_init.py.jinja", backends=BACKENDS)
    for backend in BACKENDS:
        files[f"{backend}/__init__.py"] = render_template(
            "backend_init.py.jinja", backend=backend, topics=list(TOPICS)
        )
    for topic, (module, title) in TOPICS.items():
        kernels = module.kernels()
        constants = {}
        for k in kernels:
            constants.update(k.constants)
        for backend in BACKENDS:
            files[f"{backend}/{topic}.py"] = render_template(
                f"{backend}/kernels.py.jinja",
                title=title,
                script=f"derivation/{module.__name__.split('.')[-1]}.py",
                template=f"templates/{backend}/kernels.py.jinja",
                constants=sorted(constants.items()),
                kernels=[lower(k, backend) for k in kernels],
            )
        if topic not in C_TOPICS:
            continue
        files[f"{C_BACKEND}/{topic}.h"] = render_template(
            "c/kernels.h.jinja",
            title=title,
            topic=topic,
            script=f"derivation/{module.__name__.split('.')[-1]}.py",
            template="templates/c/kernels.h.jinja",
            constants=sorted(constants.items()),
            kernels=[lower(k, C_BACKEND) for k in kernels],
        )
    return files


def write(out: Path) -> None:
    """Replace the contents of ``out`` with freshly generated files."""
    files = render_all()
    if out.exists():
        shutil.rmtree(out)
    for rel, text in sorted(files.items()):
        path = out / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=ROOT / "generated")
    write(parser.parse_args().out)


if __name__ == "__main__":
    main()
