"""``python -m formclosure``: the ``formclosure`` command."""

import sys

from formclosure.app.cli import main

sys.exit(main())
