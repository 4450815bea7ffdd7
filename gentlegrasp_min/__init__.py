"""gentlegrasp_min: learning gentle grasping from human-free force-control demonstrations.

The small tested package behind a JupyterLab course that rebuilds the method of Li, Zhang, Li and
Jiang, "Learning Gentle Grasping from Human-Free Force Control Demonstration", one folder per stage:
markers -> fem -> contact -> objects -> controllers -> sim -> demos -> model -> evaluate -> study.
"""

from __future__ import annotations

import os
from pathlib import Path

__version__ = "0.1.0"

#: The checkout that holds the package (for an editable install, the course's folder) and its ``data/``.
REPO_DIR = Path(__file__).resolve().parent.parent
DATA_DIR = REPO_DIR / "data"

#: Environment variable that switches the course into its fast mode (small sizes, used by CI).
FAST_ENV = "GENTLEGRASP_FAST"


def fast_mode() -> bool:
    """True when the course runs in fast mode (``GENTLEGRASP_FAST=1``), as in the test suite.

    Notebooks use it to shrink sizes, e.g. ``n = 50 if fast_mode() else 5000``.
    """
    return os.environ.get(FAST_ENV, "").strip().lower() in {"1", "true", "yes", "on"}


__all__ = ["__version__", "fast_mode", "FAST_ENV", "REPO_DIR", "DATA_DIR"]
