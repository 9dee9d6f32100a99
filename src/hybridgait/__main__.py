"""``python -m hybridgait``: the command line (:mod:`hybridgait.cli`)."""
import sys

from .cli import main

sys.exit(main())
