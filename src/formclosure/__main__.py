"""``python -m formclosure``: the ``formclosure`` command."""

from formclosure.app.cli import run

run()
