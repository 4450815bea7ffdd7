"""The playground's example controllers (notebook 08): a contact-factor feedback law, its variant with
the friction estimated from the field, and a lead-compensating wrapper around any controller."""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from typing import Any

import numpy as np

from .. import _checks
from .protocol import Controller, Observation, is_controller

__all__ = ["ContactFactorController", "FieldFrictionCFController", "extrapolate", "LeadCompensated"]


# ---------------------------------------------------------------------------------------------------
# 1. a contact-factor feedback law (exercise 08.contact_factor_controller)


class ContactFactorController(Controller):
    """A proportional feedback law on the estimated contact factor (eq. 8), without the true mu.

    Every frame, with ``F_MER,n``, ``F_MER,t`` from the measured field (``obs.mer()``), the command in
    force ``F_g`` (``obs.command``) and the friction belief ``mu_hat`` (:meth:`mu_estimate`)::

        cf_hat = 1 - F_MER,t / (mu_hat F_MER,n)         (0 when mu_hat F_MER,n = 0: no contact, squeeze)
        F_new  = F_g + gain (cf_target - cf_hat) F_g      (a relative step: dimensionless gain)
        F_new  clipped to [F_g - max_rate, F_g + max_rate], then to [preload, f_max]

    A contact factor below the target (too close to slip) raises the force, above it lowers it.  At
    equilibrium ``F_MER,n = F_MER,t / (mu_hat (1 - cf_target))``: the achieved safety margin is
    ``mu / (mu_hat (1 - cf_target))``, i.e. ``1/(1 - cf_target)`` if the belief is right and more
    (or less) when the belief under- (over-) estimates the friction.

    Parameters
    ----------
    cf_target : in [0, 1); the contact factor to hold (0.4 → margin 1.67 with a right belief).
    gain : > 0, relative force change per unit of contact-factor error and frame.
    mu_prior : > 0, the friction belief of :meth:`mu_estimate` (a typical household value, not the
        object's).
    max_rate : N per frame, bound on the change of the command.
    preload : N, the floor of the command; ``reset(preload=...)`` overrides it (the episode's preload).
    f_max : N, the ceiling of the command.

    ``last_cf`` and ``last_mu`` hold the last frame's estimate (for plots).  Reference solution of
    exercise ``08.contact_factor_controller``.
    """

    name = "contact_factor"

    def __init__(self, *, cf_target: float = 0.4, gain: float = 1.0, mu_prior: float = 0.5,
                 max_rate: float = 0.3, preload: float = 0.4, f_max: float = 20.0):
        self.cf_target = _checks.in_range("cf_target", cf_target, 0.0, 1.0, hi_open=True)
        self.gain = _checks.positive("gain", gain)
        self.mu_prior = _checks.positive("mu_prior", mu_prior)
        self.max_rate = _checks.positive("max_rate", max_rate)
        self.preload = _checks.positive("preload", preload)
        self.f_max = _checks.positive("f_max", f_max)
        if self.preload > self.f_max:
            raise ValueError(f"f_max must be >= preload, got f_max={self.f_max} < preload={self.preload}")
        self.reset()

    def reset(self, **episode_info: Any) -> None:
        """Start a grasp: takes ``preload`` from the episode; ``mu`` is deliberately NOT used."""
        super().reset(**episode_info)
        self._floor = _checks.positive("preload", episode_info.get("preload", self.preload))
        self._fg = self._floor
        self.last_cf = math.nan
        self.last_mu = self.mu_prior

    def mu_estimate(self, obs: Observation) -> float:
        """The friction belief for this frame: the fixed prior (subclasses estimate it online)."""
        return self.mu_prior

    def __call__(self, obs: Observation) -> float:
        fmn, fmt = obs.mer()                                    # eqs. 9-10 from the measured field
        fg = self._fg if obs.command is None else float(obs.command)
        mu = self.mu_estimate(obs)
        den = mu * fmn
        cf = 1.0 - fmt / den if den > 0 else 0.0                # eq. 8 with the belief
        new = fg + self.gain * (self.cf_target - cf) * fg
        new = min(max(new, fg - self.max_rate), fg + self.max_rate)
        new = min(max(new, self._floor), self.f_max)
        self.last_cf, self.last_mu, self._fg = cf, mu, new
        return new

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(cf_target={self.cf_target:g}, gain={self.gain:g}, "
                f"mu_prior={self.mu_prior:g})")


class FieldFrictionCFController(ContactFactorController):
    """:class:`ContactFactorController` whose friction belief comes from the tactile field.

    Each frame's reading is :func:`gentlegrasp_min.controllers.ring_friction_estimate`: the traction
    ratio of the contact's outer ring, which equals mu once the Cattaneo-Mindlin slip annulus covers
    the ring and is smaller before (the stuck zone still reaches into it).  ``mu_hat`` is the running
    maximum of an exponential moving average (weight ``smoothing`` per frame) of the readings, never
    below ``mu_floor``: a cautious belief before the annulus appears (a low belief squeezes harder,
    the safe side), which can only rise toward the truth.  The online-friction baseline freezes one
    estimate and then commands ``beta F_t / mu_hat``; this one keeps the contact-factor feedback and
    refines its belief every frame (ours, not the paper's: a starting point for the low-friction
    direction of notebook 08).

    Extra parameters: ``mu_floor`` (default 0.3, the frozen orange's friction), ``smoothing`` in
    (0, 1] (default 0.3); ``cf_target`` defaults to 0.3 here (margin 1/(1 - 0.3) = 1.43 with a right
    belief, the middle of the gentle band).
    """

    name = "field_friction_cf"

    def __init__(self, *, mu_floor: float = 0.3, smoothing: float = 0.3, cf_target: float = 0.3, **kw):
        from .baselines import ring_friction_estimate

        self._ring = ring_friction_estimate
        self.mu_floor = _checks.positive("mu_floor", mu_floor)
        self.smoothing = _checks.in_range("smoothing", smoothing, 0.0, 1.0, lo_open=True)
        super().__init__(cf_target=cf_target, **kw)

    def reset(self, **episode_info: Any) -> None:
        super().reset(**episode_info)
        self._ema = None
        self._mu_run = self.mu_floor
        self.last_mu = self.mu_floor

    def mu_estimate(self, obs: Observation) -> float:
        flds = obs.fields()
        if flds is None:                       # scalar-only observation: keep the belief
            return self._mu_run
        reading = self._ring(flds[0])[0]
        if not math.isfinite(reading):         # no contact, or its edge off the pad: nothing to read
            return self._mu_run
        a = self.smoothing
        self._ema = reading if self._ema is None else (1 - a) * self._ema + a * reading
        self._mu_run = max(self._mu_run, self._ema)
        return self._mu_run

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(cf_target={self.cf_target:g}, gain={self.gain:g}, "
                f"mu_floor={self.mu_floor:g})")


# ---------------------------------------------------------------------------------------------------
# 2. a temporal model: predict F_MER,t ahead (exercise 08.extrapolate)


def extrapolate(values, lead: float, window: int = 5) -> float:
    """Predict a signal ``lead`` frames after its last sample from a straight-line least-squares fit
    to its last ``window`` samples (taken at frames 0, 1, ..., n-1 of that window).

    ``values``: a sequence of floats, oldest first (at least one); ``lead`` >= 0 (frames, may be
    fractional); ``window`` >= 2.  One sample gives that sample.  Returns a float: the fitted line at
    frame ``n - 1 + lead``.  Reference solution of exercise ``08.extrapolate``; used by
    :class:`LeadCompensated`.
    """
    lead = _checks.non_negative("lead", lead)
    window = _checks.integer("window", window, 2)
    y = _checks.finite_array("values", values, ndim=1)
    if y.size == 0:
        raise ValueError("values must hold at least one sample")
    y = y[-window:]
    n = y.size
    if n == 1:
        return float(y[0])
    x = np.arange(n, dtype=float)
    xm, ym = x.mean(), y.mean()
    slope = float(np.dot(x - xm, y - ym) / np.dot(x - xm, x - xm))
    return float(ym + slope * (n - 1 + lead - xm))


class LeadCompensated(Controller):
    """Wrap a controller so that it sees ``F_MER,t`` predicted ``lead`` frames ahead.

    The gripper reaches a command only after its delay and lag (40 ms by default, about 1.2 camera
    frames), while the load keeps growing: a law fed with the current ``F_MER,t`` is always a little
    late.  This wrapper keeps the last ``window`` values of ``F_MER,t`` (a deque), replaces the
    observation's ``f_mer_t`` by :func:`extrapolate` of them (never below 0) and passes it to
    ``inner`` — any controller whose law reads ``obs.mer()``, such as :class:`ContactFactorController`
    or :class:`~gentlegrasp_min.control.DemoController`.  A starting point for the paper's "temporal
    information" future work (ours).  ``last_prediction`` holds the predicted value.
    """

    name = "lead_compensated"

    def __init__(self, inner, *, lead: float = 1.2, window: int = 5):
        if not is_controller(inner):
            raise TypeError(f"inner must be a controller (reset + __call__), got {type(inner).__name__}")
        self.inner = inner
        self.lead = _checks.non_negative("lead", lead)
        self.window = _checks.integer("window", window, 2)
        self.reset()

    def reset(self, **episode_info: Any) -> None:
        super().reset(**episode_info)
        self.inner.reset(**episode_info)
        self.history: deque = deque(maxlen=self.window)
        self.last_prediction = math.nan

    def __call__(self, obs: Observation) -> float:
        fmn, fmt = obs.mer()
        self.history.append(fmt)
        pred = max(0.0, extrapolate(self.history, self.lead, self.window))
        self.last_prediction = pred
        return self.inner(dataclasses.replace(obs, f_mer_n=fmn, f_mer_t=pred))

    def __getattr__(self, name):               # last_cf, last_target, ... of the inner controller
        if name.startswith("__") or name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    def __repr__(self) -> str:
        return f"LeadCompensated({self.inner!r}, lead={self.lead:g}, window={self.window})"
