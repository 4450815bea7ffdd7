"""``python -m gentlegrasp_min.evaluate``: see :mod:`gentlegrasp_min.evaluate.cli`."""

import sys

from .cli import main

sys.exit(main())
