"""Closed-loop grasping with the learned model and the paper's baselines, and their metrics (Figs. 7-8).

Takes a controller (:mod:`gentlegrasp_min.controllers`' protocol, or :class:`DualCNNController` on a trained
model) and objects; gives :class:`EvalResult` s (per-trial records, per-object and overall tables, plots) from
:func:`evaluate_controller`, :func:`compare` and :func:`ranking`;
:func:`rerun` runs a saved result again from its file.  Taught in notebooks 07 and 08.
"""

from __future__ import annotations

from .learned import DualCNNController, HistoryDualCNNController
from .registry import BASELINES, make_controller
from ..controllers import (CONSTANT_FORCE, OnlineFrictionController, SlipDetectionController,
                           ring_friction_estimate)
from .result import (EvalResult, plot_comparison, plot_ranking, plot_rates_by_profile, ranking, ranking_key,
                     ranking_table, safety_distance)
from .sweep import EVAL_TAG, compare, evaluate_controller, trial_seed
from .replay import rerun

__all__ = ["DualCNNController", "HistoryDualCNNController", "OnlineFrictionController", "SlipDetectionController",
           "ring_friction_estimate", "BASELINES", "make_controller", "CONSTANT_FORCE",
           "evaluate_controller", "EvalResult", "compare", "plot_comparison", "ranking",
           "ranking_key", "ranking_table", "plot_ranking", "plot_rates_by_profile", "safety_distance", "trial_seed",
           "EVAL_TAG", "rerun"]
