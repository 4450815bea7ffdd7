"""The reference marker grid of a Tac3D-like pad (m) and masks on it; notebook 01."""

from __future__ import annotations

import functools
from typing import Any, Sequence

import numpy as np

from .. import _checks

#: Default grid of the Tac3D sensor: 20 x 20 markers (paper, Sec. II-A).
ROWS = 20
COLS = 20
#: Default marker pitch in m (the FEM stage's ``GelPad`` uses the same default).
PITCH = 1.0e-3
#: Camera frame rate of Tac3D in Hz (paper, Sec. II-A).
FRAME_RATE = 30.0


def marker_grid(rows: int = ROWS, cols: int = COLS, pitch: float = PITCH) -> np.ndarray:
    """Reference (undeformed) marker positions ``(rows, cols, 3)`` in m, centred, in the plane z = 0:
    ``x = (col - (cols - 1) / 2) * pitch``, ``y = (row - (rows - 1) / 2) * pitch``."""
    rows = _checks.integer("rows", rows, minimum=1)
    cols = _checks.integer("cols", cols, minimum=1)
    pitch = _checks.positive("pitch", pitch)
    _checks.memory(f"marker_grid({rows}, {cols})", rows * cols * 3 * 8,
                   lambda limit: f"rows * cols may be at most {limit // 24:,}")
    x = (np.arange(cols) - (cols - 1) / 2.0) * pitch
    y = (np.arange(rows) - (rows - 1) / 2.0) * pitch
    grid = np.zeros((rows, cols, 3))
    grid[..., 0] = x[None, :]
    grid[..., 1] = y[:, None]
    return grid


@functools.lru_cache(maxsize=8)
def _default_grid(rows: int, cols: int) -> np.ndarray:
    """A read-only cached :func:`marker_grid` at the default pitch."""
    g = marker_grid(rows, cols)
    g.flags.writeable = False
    return g


def _center(center: Any) -> np.ndarray:
    c = _checks.finite_array("center", center)
    if c.shape != (2,):
        raise ValueError(f"center must be an (x, y) pair in m, got shape {c.shape}")
    return c


def _polar(grid: np.ndarray, center: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """In-plane offsets ``(..., rows, cols, 2)`` from ``center`` and their lengths ``(..., rows, cols)``."""
    d = grid[..., :2] - center
    return d, np.hypot(d[..., 0], d[..., 1])


def disc_mask(reference: Any, radius: float, center: Sequence[float] = (0.0, 0.0)) -> np.ndarray:
    """Boolean mask ``(..., rows, cols)`` of the markers within ``radius`` (m) of ``center`` (in-plane),
    e.g. the ``weights`` of :func:`best_fit_rigid_motion` / :func:`slip_cue` for the contact patch."""
    grid = _checks.field("reference", reference)
    radius = _checks.positive("radius", radius)
    _, r = _polar(grid, _center(center))
    return r <= radius * (1.0 + 1e-12)
