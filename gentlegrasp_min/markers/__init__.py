"""Stage 1, the markers: the 20 x 20 marker grid of a Tac3D-like pad, kinematic deformation fields,
rigid motion and the slip cue, and :class:`Frame` (one camera frame, SI units, sensor frame with z
along the outward normal) with the Tac3D SDK's layout; it takes nothing and gives marker fields
``(..., rows, cols, 3)`` and frames to the FEM stage.  :mod:`.tac3d` reads real recordings."""

from __future__ import annotations

from .fields import (add_noise, combined_field, hertz_contact_radius, indentation_field, shear_field,
                     twist_field)
from .frame import (SIM_SERIAL, TAC3D_KEYS, Frame, resultant_force, resultant_moment, stack_frames)
from .frame import grid_to_sdk, sdk_to_grid  # noqa: F401  (public, outside __all__ as before)
from .grid import COLS, FRAME_RATE, PITCH, ROWS, disc_mask, marker_grid
from .plots import plot_deformation, plot_heatmap, plot_quiver, plot_surface
from .rigid import apply_rigid_motion, best_fit_rigid_motion, remove_rigid_motion, slip_cue

__all__ = [
    "ROWS", "COLS", "PITCH", "FRAME_RATE", "TAC3D_KEYS", "SIM_SERIAL",
    "marker_grid", "disc_mask", "hertz_contact_radius", "indentation_field", "shear_field",
    "twist_field", "combined_field", "add_noise", "best_fit_rigid_motion", "apply_rigid_motion",
    "remove_rigid_motion", "slip_cue", "resultant_force", "resultant_moment", "Frame", "stack_frames",
    "plot_quiver", "plot_surface", "plot_heatmap", "plot_deformation",
]
