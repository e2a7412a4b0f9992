"""Frictional grasps with two to four contacts (MATH.md, "Friction"; beyond the paper).

``cones``: the contact model (cone forces, primitive wrenches, the ball radius of their hull,
the bound of a box of placements); ``certificate``: the structure certificate of a box;
``search``: the best-first branch and bound over (edge set, box) that proves the optimum.
"""
