"""Pictures as plain SVG strings (no matplotlib): the part, its grasp, force and wrench space,
for ``_repr_svg_`` / ``_repr_html_`` in Jupyter and the HTML report."""
