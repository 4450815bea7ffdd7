"""Closed-loop grasping with the learned model, the paper's baselines, and their metrics (Figs. 7-8).

Taught in ``notebooks/07_online_evaluation.ipynb`` (the online evaluation on objects 8-12, the
comparison on 13-14, the out-of-distribution objects 15-16) and ``notebooks/08_playground.ipynb``
(a student's controller ranked against the baselines).

Controllers (all follow :mod:`gentlegrasp_min.control`'s protocol: ``reset(**episode_info)`` then one
call per camera frame returning the grasp-force command in N; the episode's protocol — preload, the
1 mm/s load phase ending at 4 s or on a load steady over 0.2 s, the 10 mm/s lift holding the last
command, the gripper lag — is :func:`gentlegrasp_min.sim.run_episode`'s):

* :class:`DualCNNController` — Fig. 4(b): one Dual-CNN prediction per frame from the measured marker
  positions and the reconstructed force field is the command.
* :class:`OnlineFrictionController` — the baseline of [21] (Fig. 8c): hold a 0.5 N preload, estimate
  mu from the incipient-slip annulus of the tactile frames, then command ``beta F_t / mu_hat``.
* :class:`SlipDetectionController` — the slip-feedback baseline (Fig. 8d): step the force up by a fixed
  increment whenever the marker field shows slip.
* ``"oracle"`` — :class:`~gentlegrasp_min.control.DemoController` with the *true* mu (the law the
  demonstrations were made with), and ``"constant"`` — :class:`~gentlegrasp_min.control.ConstantForce`
  at :data:`CONSTANT_FORCE`.

:data:`BASELINES` maps the names to factories and :func:`make_controller` builds one.

Evaluation: :func:`evaluate_controller` runs ``trials`` grasps per object (each with its own seed and a
randomised grasp position, as the demonstrations), on 1 process, n processes or any executor, and
returns an :class:`EvalResult` (per-trial records, light traces, per-object and overall tables, JSON,
markdown, the plots of Fig. 7 b-d).  :func:`compare`, :func:`plot_comparison` (Fig. 8) and
:func:`ranking` put several controllers side by side.

Modules: :mod:`.controllers` (the controllers and the registry), :mod:`.sweep`
(:func:`evaluate_controller`, :func:`compare`), :mod:`.result` (:class:`EvalResult`, the plots, the
ranking).
"""


from __future__ import annotations

from .controllers import (BASELINES, CONSTANT_FORCE, DualCNNController, OnlineFrictionController,
                          SlipDetectionController, make_controller, ring_friction_estimate)
from .result import EvalResult, plot_comparison, ranking, ranking_key, safety_distance
from .sweep import EVAL_TAG, compare, evaluate_controller, trial_seed

__all__ = ["DualCNNController", "OnlineFrictionController", "SlipDetectionController",
           "ring_friction_estimate", "BASELINES", "make_controller", "CONSTANT_FORCE",
           "evaluate_controller", "EvalResult", "compare", "plot_comparison", "ranking",
           "ranking_key", "safety_distance", "trial_seed", "EVAL_TAG"]
