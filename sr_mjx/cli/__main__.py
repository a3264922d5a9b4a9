"""``python -m sr_mjx.cli``: the same as the ``sr-mjx`` command."""
import sys

from . import entry

sys.exit(entry())
