"""Every controller of the course in one place, and the protocol they follow.

A controller is any object with ``reset(**episode_info)`` and ``__call__(obs) -> float`` (the grasp
force command, N, for the next camera frame); see :mod:`.protocol`.

* :mod:`.protocol` — :class:`Observation` (what a controller sees), :class:`Controller` (the base
  class), :class:`ControllerProtocol` and the checks every runner uses.
* :mod:`.paper` — the paper's law (eqs. 12-15: :func:`safety_margin`, :func:`target_normal_force`,
  :func:`next_grasp_force`) and :class:`DemoController` with its guards; :class:`MeasuredMuController`
  for the demonstrations (notebooks 03, 05).
* :mod:`.learned` — :class:`DualCNNController`, the Dual-CNN's prediction as the command (notebook 07);
  :class:`HistoryDualCNNController`, the same with the frame index and history inputs.
* :mod:`.baselines` — :class:`ConstantForce`, :class:`OnlineFrictionController` and
  :class:`SlipDetectionController`, the baselines of Fig. 8 (notebook 07).
* :mod:`.registry` — :data:`BASELINES` and :func:`make_controller`: controllers by name.
* :mod:`.examples` — the playground's examples (notebook 08): :class:`ContactFactorController`,
  :class:`FieldFrictionCFController`, :func:`extrapolate`, :class:`LeadCompensated`.

The stage modules keep their names for them: ``gentlegrasp_min.control`` (the law and the protocol),
``gentlegrasp_min.evaluate`` (the learned controller and the baselines), ``gentlegrasp_min.course.playground``
(the examples).
"""

from __future__ import annotations

from .plant import ToyLoopResult, plot_toy_loop, simulate_toy_loop, synthetic_load_ramp
from .baselines import (CONSTANT_FORCE, ConstantForce, OnlineFrictionController, SlipDetectionController,
                        ring_friction_estimate)
from .examples import ContactFactorController, FieldFrictionCFController, LeadCompensated, extrapolate
from .paper import (FRAME_RATE, PAPER_MARGIN, DemoController, MeasuredMuController, next_grasp_force,
                    safety_margin, safety_margin_decreasing, target_normal_force)
from .protocol import (CONTROLLER_PROTOCOL, Controller, ControllerProtocol, Observation, is_controller,
                       not_a_controller, zero_argument_factory)

__all__ = ["Observation", "Controller", "ControllerProtocol", "CONTROLLER_PROTOCOL", "is_controller",
           "not_a_controller", "zero_argument_factory", "FRAME_RATE", "PAPER_MARGIN", "safety_margin",
           "safety_margin_decreasing", "target_normal_force", "next_grasp_force", "DemoController",
           "MeasuredMuController", "CONSTANT_FORCE", "ConstantForce",
           "OnlineFrictionController", "SlipDetectionController", "ring_friction_estimate", "ContactFactorController", "FieldFrictionCFController", "extrapolate",
           "LeadCompensated", "synthetic_load_ramp", "ToyLoopResult", "simulate_toy_loop",
           "plot_toy_loop"]
