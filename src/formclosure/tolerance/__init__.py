"""Locator tolerance: the exact worst case over a box of contact positions and contact regions
(``worst_case``), and the robust-optimal grasp on given edges (``robust``); the options both
take (``options``).  The names below are imported when first used: checking a tolerance
option imports neither module."""

import importlib

__all__ = ["ContactRegions", "WorstCase", "contact_regions", "worst_case_quality"]


def __getattr__(name: str):
    if name in __all__:
        value = getattr(importlib.import_module("formclosure.tolerance.worst_case"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'formclosure.tolerance' has no attribute {name!r}")
