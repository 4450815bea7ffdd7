"""Human-free demonstrations (paper, section II-B; notebook 05): takes the simulator (``sim``), the
catalog objects and the teacher law (eqs. 12-15); gives each object's measured friction
(:mod:`.friction`), the demonstration grasps (:mod:`.generation`) and the :class:`DemoDataset` of
load-phase tactile frames with their next-frame grasp-force targets in N (:mod:`.dataset`).
The choices the paper leaves open are in ``docs/design/demos-and-model.md``.
"""

from __future__ import annotations

from .dataset import DATASET_KIND, FRAME_COLUMNS, DemoDataset, dataset_profile
from .friction import (FrictionMeasurement, HoldTrial, estimate_mu, hold_trial, measure_friction,
                       measure_friction_details)
from .generation import (FRICTION_TAG, RunInterrupted, WorkerDied, episode_seed, generate_demos,
                         paper_scale_spec, resample_indices, run_demo_episode)

__all__ = ["measure_friction", "measure_friction_details", "hold_trial", "HoldTrial", "estimate_mu",
           "FrictionMeasurement", "resample_indices", "run_demo_episode", "episode_seed", "generate_demos",
           "DemoDataset", "DATASET_KIND", "FRAME_COLUMNS", "paper_scale_spec", "RunInterrupted",
           "WorkerDied", "dataset_profile", "FRICTION_TAG"]
