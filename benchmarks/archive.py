"""Every bench run kept: ``keep(name, rep, text)`` writes the run's JSON and Markdown to
``benchmarks/results/runs/<date>-<time>-<commit>-<name>.{json,md}`` beside the latest run's
``benchmarks/results/<name>.{json,md}`` (which the docs' performance page draws)."""

from __future__ import annotations

import json
import subprocess
from datetime import UTC, datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RUNS = ROOT / "benchmarks" / "results" / "runs"


def commit() -> str:
    """The checkout's short commit, ``+`` when it has uncommitted changes."""
    try:
        sha = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=ROOT,
            capture_output=True,
            text=True,
        ).stdout.strip()
    except OSError:
        return "unknown"
    return (sha or "unknown") + ("+" if dirty else "")


def keep(name: str, rep: dict, text: str) -> Path:
    """Write this run into ``runs/`` (see the module); returns the Markdown file's path."""
    RUNS.mkdir(parents=True, exist_ok=True)
    stamp = datetime.now(UTC).strftime("%Y-%m-%d-%H%M")
    stem = RUNS / f"{stamp}-{commit()}-{name}"
    stem.with_suffix(".json").write_text(json.dumps(rep, indent=2))
    stem.with_suffix(".md").write_text(text)
    return stem.with_suffix(".md")


def publish(name: str, rep: dict, text: str, folder: Path) -> None:
    """Write the run as ``folder/<name>.{json,md}`` (the latest), keep it in ``runs/`` and
    print its Markdown."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{name}.json").write_text(json.dumps(rep, indent=2))
    (folder / f"{name}.md").write_text(text)
    keep(name, rep, text)
    print(text)
