"""Controllers by name: the registry of the evaluation's comparison (``--controller`` of the CLI)."""

from __future__ import annotations

from typing import Any, Callable

from ..controllers.baselines import (CONSTANT_FORCE, ConstantForce, OnlineFrictionController,
                                     SlipDetectionController)
from .learned import DualCNNController, HistoryDualCNNController
from ..controllers.paper import DemoController

__all__ = ["BASELINES", "NEEDS_MODEL", "make_controller"]


def _oracle(**kw) -> DemoController:
    """The demonstrations' law (eqs. 12-15 with guards) with the *true* mu: ``run_episode`` resets
    every controller with the object's true ``mu``, and ``DemoController`` uses it.  Named
    ``"oracle"`` (its results are labelled so)."""
    c = DemoController(**kw)
    c.name = "oracle"
    return c


def _constant(force: float = CONSTANT_FORCE, **kw) -> ConstantForce:
    return ConstantForce(force, **kw)


#: name -> factory of a fresh controller (keywords go to the constructor).
BASELINES: dict[str, Callable[..., Any]] = {
    "dual_cnn": DualCNNController,
    "online_friction": OnlineFrictionController,
    "slip_detection": SlipDetectionController,
    "oracle": _oracle,
    "constant": _constant,
    "dual_history": HistoryDualCNNController,   # needs model=: a trained dual_history network
}

#: The registry names that cannot be built without ``model=`` (no trained network of theirs is shipped).
NEEDS_MODEL: frozenset[str] = frozenset({"dual_history"})


def make_controller(name: str, **kw):
    """A fresh controller of the registry :data:`BASELINES` (``"dual_cnn"``, ``"online_friction"``,
    ``"slip_detection"``, ``"oracle"``, ``"constant"``, ``"dual_history"`` with ``model=``); keywords go
    to its constructor."""
    if not isinstance(name, str):
        raise TypeError(f"name must be a string, one of {sorted(BASELINES)}, got {type(name).__name__}")
    if name not in BASELINES:
        raise ValueError(f"unknown controller {name!r}; known: {sorted(BASELINES)}")
    return BASELINES[name](**kw)
