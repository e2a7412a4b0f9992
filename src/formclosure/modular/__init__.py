"""Modular fixtures: three pins on a lattice of holes and a clamp (Brost & Goldberg 1996),
every one a kit builds for a part, ranked by Q with the clamp placed optimally."""
