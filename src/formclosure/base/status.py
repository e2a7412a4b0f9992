"""The words of a result without a grasp: statuses that say there is none begin with
``PROVEN_NONE`` and are shown as they are; any other (a search stopped first) gets a
prefix."""

from __future__ import annotations

PROVEN_NONE = ("no form-closure grasp", "no form closure")  # statuses that say there is none


def no_grasp_line(status: str, prefix: str = "no form-closure grasp") -> str:
    """A result without closure in one line: its status when that says so, else ``prefix:
    status`` (why none was found)."""
    return status if status.startswith(PROVEN_NONE) else f"{prefix}: {status}"
