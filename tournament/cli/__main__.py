"""``python -m tournament.cli``."""

import sys

from tournament.cli import entry

sys.exit(entry())
