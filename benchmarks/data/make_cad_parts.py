"""Write the CAD parts of the solid bench with CadQuery (OpenCASCADE): STEP, and STL as
CadQuery tessellates it.  Not run by the bench or the tests (CadQuery is a large install);
the files it wrote are committed beside it (``cad/``).  Run with CadQuery 2.8:

    python -m venv /tmp/cq && /tmp/cq/bin/pip install cadquery==2.8.0
    /tmp/cq/bin/python benchmarks/data/make_cad_parts.py
"""

from pathlib import Path

import cadquery as cq

OUT = Path(__file__).resolve().parent / "cad"


def fixture_block():
    """An 80 x 50 x 30 block: a through hole (d 12), a 30 x 20 x 10 pocket, fillets (r 3)
    on its vertical edges."""
    return (
        cq.Workplane("XY")
        .box(80, 50, 30)
        .edges("|Z")
        .fillet(3)
        .faces(">Z")
        .workplane()
        .center(-20, 0)
        .hole(12)
        .faces(">Z")
        .workplane()
        .center(35, 0)
        .rect(30, 20)
        .cutBlind(-10)
    )


def l_bracket():
    """An L-bracket, 60 x 45 x 20, arms 15 thick, the inner corner filleted (r 5), a hole in
    each arm (d 8)."""
    profile = (
        cq.Workplane("XY")
        .polyline([(0, 0), (60, 0), (60, 15), (15, 15), (15, 45), (0, 45)])
        .close()
        .extrude(20)
    )
    inner = cq.selectors.NearestToPointSelector((15, 15, 10))
    holes = cq.Workplane("XY").pushPoints([(40, 7.5), (7.5, 32)]).circle(4).extrude(20)
    return profile.edges("|Z").edges(inner).fillet(5).cut(holes)


def flange():
    """A 100 x 100 x 12 plate with rounded corners (r 10), a centre bore (d 40) and four
    bolt holes (d 10) on a 70 mm square."""
    return (
        cq.Workplane("XY")
        .box(100, 100, 12)
        .edges("|Z")
        .fillet(10)
        .faces(">Z")
        .workplane()
        .hole(40)
        .faces(">Z")
        .workplane()
        .rect(70, 70, forConstruction=True)
        .vertices()
        .hole(10)
    )


def main() -> None:
    OUT.mkdir(exist_ok=True)
    for name, make in (
        ("fixture_block", fixture_block),
        ("l_bracket", l_bracket),
        ("flange", flange),
    ):
        part = make()
        cq.exporters.export(part, str(OUT / f"{name}.step"))
        cq.exporters.export(part, str(OUT / f"{name}.stl"), tolerance=0.05, angularTolerance=0.2)
        print(name, "written")


if __name__ == "__main__":
    main()
