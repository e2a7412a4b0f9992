"""``python -m formclosure``: the ``formclosure`` command."""

import sys

from formclosure.cli import main

sys.exit(main())
