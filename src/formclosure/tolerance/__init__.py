"""Locator tolerance: the exact worst case over a box of contact positions and contact regions
(``worst_case``), and the robust-optimal grasp on given edges (``robust``)."""

from formclosure.tolerance.worst_case import (
    ContactRegions,
    WorstCase,
    contact_regions,
    worst_case_quality,
)

__all__ = ["ContactRegions", "WorstCase", "contact_regions", "worst_case_quality"]
