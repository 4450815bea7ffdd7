"""``python -m gentlegrasp_min`` — see :mod:`gentlegrasp_min.cli`."""

import sys

from .cli import main

sys.exit(main())
