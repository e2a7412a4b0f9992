"""Write ``tour.ipynb``, without outputs (the test suite executes it): ``python make_tour.py``."""

from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

cells = [
    new_markdown_cell(
        "# A tour of formclosure\n\n"
        "From a DXF drawing to the proven optimal four-locator fixture, its contact regions, "
        "the worst case against locator tolerance, fixture constraints and a batch. Every "
        "result shows itself: parts and grasps as SVG drawings, batches as tables."
    ),
    new_code_cell(
        "import formclosure as fc\n"
        "from formclosure.readers import read_part\n\n"
        'part, notes = read_part("bracket.dxf")  # 100 x 60 mm, four r = 8 fillets, a notch\n'
        "print(notes[0])\n"
        "part"
    ),
    new_markdown_cell(
        "The best-first search ends with a proof: no placement of four contacts has a larger "
        "Q than `upper_bound_global`."
    ),
    new_code_cell(
        "grasp = fc.optimal_grasp(part, margin=1.0)\n"
        "print(grasp.status, grasp.quality, grasp.upper_bound_global, grasp.gap)\n"
        "grasp"
    ),
    new_markdown_cell(
        "Where can each locator go and keep at least half the optimum? The regions are exact "
        "(worst cases over boxes are attained at their corners), not sampled."
    ),
    new_code_cell("regions = fc.contact_regions(part, grasp, fraction=0.5)\nregions"),
    new_markdown_cell("The worst-case Q against the locator tolerance r, for this fixture:"),
    new_code_cell(
        "import matplotlib.pyplot as plt\n"
        "import numpy as np\n\n"
        "r = np.linspace(0.0, 4.0, 9)\n"
        "worst = [fc.worst_case_quality(part, grasp, x).quality for x in r]\n"
        "plt.figure(figsize=(5, 3))\n"
        "plt.plot(r, worst, marker='o')\n"
        "plt.xlabel('tolerance r (mm)')\n"
        "plt.ylabel('worst-case Q')\n"
        "plt.title('bracket.dxf, the optimal fixture')\n"
        "plt.show()\n"
        "fc.worst_case_quality(part, grasp, 2.0)"
    ),
    new_markdown_cell(
        "A fixture designer keeps the locators out of a clamp's reach and starts from a "
        "locator already placed:"
    ),
    new_code_cell(
        "fixed = grasp.contacts[3].point  # the locator on E107, already placed\n"
        "clamped = fc.optimal_grasp(part, margin=1.0, keep_out=[(65, -5, 90, 5)], fixed=[fixed])\n"
        "print(clamped.status, clamped.quality, [c.fixed for c in clamped.contacts])\n"
        "clamped"
    ),
    new_markdown_cell(
        "A library of parts, one row each (in this process; `workers=` runs them on Dask):"
    ),
    new_code_cell(
        'rows = fc.solve_many(["paper_object.json", "plate.svg", "bracket_lines.dxf"])\nrows'
    ),
]
KERNEL = {"name": "python3", "display_name": "Python 3", "language": "python"}
nb = new_notebook(cells=cells, metadata={"kernelspec": KERNEL, "language_info": {"name": "python"}})
nbformat.write(nb, Path(__file__).with_name("tour.ipynb"))
