"""Closed-loop grasping with the learned model, the paper's baselines, and their metrics (Figs. 7-8).

Taught in ``notebooks/07_closed_loop.ipynb`` (the online evaluation on objects 8-12, the
comparison on 13-14, the out-of-distribution objects 15-16) and ``notebooks/08_playground.ipynb``
(a student's controller ranked against the baselines).

Controllers (they live in :mod:`gentlegrasp_min.controllers` and follow its protocol: ``reset(**episode_info)`` then one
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

Modules: :mod:`.controllers` (the controllers and the registry, by their former import path), :mod:`.sweep`
(:func:`evaluate_controller`, :func:`compare`), :mod:`.result` (:class:`EvalResult`, the plots, the
ranking).  The command line (``python -m gentlegrasp_min evaluate`` or ``python -m gentlegrasp_min evaluate
--controller dual_cnn --objects online``) is :mod:`gentlegrasp_min.cli.evaluate`.

What the shipped model does on these protocols is measured by ``python -m gentlegrasp_min reproduce``
(its ``report.json``) and shown in notebook 07; README's tables give the latest measurement.

Deviations from the paper (and why)
-----------------------------------
* The load-phase duration is the same for every controller that does not let the object slip
  (about 0.5-2.2 s by object): in the simulator the load stops rising when the object leaves the
  ground, which depends on the arm's compliance and the weight, not on the controller.  The paper's
  "the second method takes 0.75 times longer" comes from [21]'s separate preload/estimation phase
  (over 20 s in [21]); our online-friction baseline estimates during the load ramp instead (the
  protocol is the same for all methods), so it is not slower here.
* ``peak_overshoot`` is the largest actual grasp force over the final one (1 = never above what
  it settled at); the paper shows overshoot only in its curves.
"""


from __future__ import annotations

from .learned import DualCNNController, HistoryDualCNNController
from .registry import BASELINES, make_controller
from ..controllers import (CONSTANT_FORCE, OnlineFrictionController, SlipDetectionController,
                           ring_friction_estimate)
from .result import (EvalResult, plot_comparison, plot_ranking, ranking, ranking_key, ranking_table,
                     safety_distance)
from .sweep import EVAL_TAG, compare, evaluate_controller, trial_seed

__all__ = ["DualCNNController", "HistoryDualCNNController", "OnlineFrictionController", "SlipDetectionController",
           "ring_friction_estimate", "BASELINES", "make_controller", "CONSTANT_FORCE",
           "evaluate_controller", "EvalResult", "compare", "plot_comparison", "ranking",
           "ranking_key", "ranking_table", "plot_ranking", "safety_distance", "trial_seed", "EVAL_TAG"]
