"""The course map: the pipeline's stages, the module and the notebook that teach each one.

One source of truth for notebook 00's pipeline figure, the README's notebook list and the tests that
check every listed notebook exists.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from .. import plotstyle


@dataclass(frozen=True)
class Stage:
    key: str
    title: str
    module: str
    notebook: str
    summary: str
    paper: str = ""  # where the paper describes it


STAGES: tuple[Stage, ...] = (
    Stage("markers", "Marker\ndeformation", "gentlegrasp_min.markers", "01_marker_deformation.ipynb",
          "the 20 x 20 marker grid, indentation/shear/twist fields, noise, rigid-motion removal, Frame"),
    Stage("fem", "FEM\nforce map", "gentlegrasp_min.fem", "02_fem_force_map.ipynb",
          "linear elastic gel: bar, quad4, hex8, condensation onto the markers, K: u -> f", "Sec. II-A"),
    Stage("contact", "Contact\nfactor", "gentlegrasp_min.contact", "03_contact_factor.ipynb",
          "normals, MER forces, contact factor, Hertz and Cattaneo-Mindlin contact", "eqs. 1-11"),
    Stage("control", "Safety margin,\nforce law", "gentlegrasp_min.control", "03_contact_factor.ipynb",
          "safety margin, target force, secant force update, the demonstration controller", "eqs. 12-15"),
    Stage("sim", "Tactile\nsimulator", "gentlegrasp_min.sim", "04_tactile_simulator.ipynb",
          "pymunk world, gripper lag, arm compliance, analytic tactile sensor through the FEM"),
    Stage("demos", "Human-free\ndemos", "gentlegrasp_min.demos", "05_demonstrations.ipynb",
          "friction measurement, demonstration generation, the dataset", "Fig. 4a"),
    Stage("model", "Dual-CNN", "gentlegrasp_min.model", "06_dual_cnn.ipynb",
          "two CNN branches (coordinates, forces), training, Table I", "Fig. 5"),
    Stage("evaluate", "Closed-loop\ngrasping", "gentlegrasp_min.evaluate", "07_closed_loop.ipynb",
          "the learned controller on unseen objects, baselines, Fig. 7 and 8", "Fig. 4b"),
)

NOTEBOOKS: tuple[tuple[str, str], ...] = (
    ("00_overview.ipynb", "Gentle grasping, the pipeline, and how exercises work"),
    ("01_marker_deformation.ipynb", "Marker deformation: what the Tac3D camera sees"),
    ("02_fem_force_map.ipynb", "A linear elastic FEM model turns marker displacements into forces"),
    ("03_contact_factor.ipynb", "Contact factor, safety margin and the demonstration force law"),
    ("04_tactile_simulator.ipynb", "The tactile grasp simulator and the slip threshold"),
    ("05_demonstrations.ipynb", "Human-free force-control demonstrations"),
    ("06_dual_cnn.ipynb", "The Dual-CNN and the paper's ablation"),
    ("07_closed_loop.ipynb", "Closed-loop gentle grasping and the baselines"),
    ("08_playground.ipynb", "The playground: your own controller, ranked against the baselines"),
)


def available_stages() -> set[str]:
    """Keys of the stages whose module is present in this installation."""
    import importlib.util

    return {st.key for st in STAGES if importlib.util.find_spec(st.module) is not None}


def plot_pipeline(ax=None, available: set[str] | None = None):
    """Draw the pipeline (markers → … → evaluate) as boxes with module and notebook under each.

    ``available``: stage keys whose module exists (drawn solid; others dashed as "coming").
    """
    from matplotlib.patches import FancyBboxPatch

    if ax is None:
        _, ax = plotstyle.subplots(figsize=(13, 2.8))
    n = len(STAGES)
    for i, st in enumerate(STAGES):
        done = available is None or st.key in available
        box = FancyBboxPatch((i * 1.25, 0), 1.0, 1.0, boxstyle="round,pad=0.04",
                             fc="#dbe9f6" if done else "white", ec="#1f4e79",
                             ls="-" if done else "--", lw=1.4)
        ax.add_patch(box)
        ax.text(i * 1.25 + 0.5, 0.68, st.key, ha="center", va="center", fontsize=11, weight="bold")
        ax.text(i * 1.25 + 0.5, 0.40, st.title, ha="center", va="center", fontsize=9, wrap=True)
        label = f"notebook {st.notebook[:2]}" + (f"\n{st.paper}" if st.paper else "")
        ax.text(i * 1.25 + 0.5, -0.28, label, ha="center", va="center", fontsize=9, color="#555")
        if i < n - 1:
            ax.annotate("", xy=(i * 1.25 + 1.2, 0.5), xytext=(i * 1.25 + 1.05, 0.5),
                        arrowprops=dict(arrowstyle="->", lw=1.4, color="#1f4e79"))
    ax.set_xlim(-0.15, n * 1.25)
    ax.set_ylim(-0.6, 1.15)
    ax.set_axis_off()
    ax.set_title("gentlegrasp_min: data flows left to right; each stage is one module and one notebook")
    return ax


def human_grasp_profile(t, *, f_min: float = 2.0, t_load: float = 0.3, t_lift: float = 0.8,
                        overshoot: float = 0.35, margin: float = 1.3):
    """A smooth schematic of the human grasp-lift of the paper's Fig. 1 (Johansson and Flanagan).

    Returns ``(phase, grasp_force, load_force)`` arrays for times ``t`` (s): reach (no contact),
    load (grasp and load forces rise together, with an overshoot), lift and hold (the grasp force
    settles at ``margin * f_min``).  A teaching picture, not a model fitted to data.
    """
    t = np.asarray(t, dtype=float)
    s = np.clip((t - t_load) / (t_lift - t_load), 0.0, None)
    rise = 1.0 - np.exp(-4.0 * s)
    load = np.where(t < t_load, 0.0, f_min * np.minimum(1.0, rise * 1.05))  # per-pad load, as grasp units
    bump = overshoot * np.exp(-((s - 0.9) ** 2) / 0.08) * (t >= t_load)
    grasp = np.where(t < t_load - 0.05, 0.0, margin * f_min * (rise + bump) + 0.05 * (t >= t_load - 0.05))
    phase = np.select([t < t_load, t < t_lift, t < t_lift + 0.6], ["reach", "load", "lift"], "hold")
    return phase, grasp, load
