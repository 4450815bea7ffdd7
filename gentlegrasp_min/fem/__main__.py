"""``python -m gentlegrasp_min.fem``: build the default force map and print a summary."""

import sys

from . import main

sys.exit(main())
