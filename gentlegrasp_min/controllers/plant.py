"""A toy plant for notebook 03: a load ramp, a lagging gripper and a gel whose F_MER follows the forces,
on which each guard of :class:`DemoController` shows its failure mode."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._checks import integer, non_negative, positive, rng
from .. import plotstyle
from .paper import FRAME_RATE
from .protocol import Observation

__all__ = ["synthetic_load_ramp", "ToyLoopResult", "simulate_toy_loop", "plot_toy_loop"]


# ---------------------------------------------------------------------------------------------------
# a toy plant for notebook 03: a load ramp, a lagging gripper, a gel whose F_MER follows the forces


def synthetic_load_ramp(n_frames: int = 150, peak: float = 1.0, ramp_frames: int = 90,
                        shape: str = "smooth") -> np.ndarray:
    """Load (tangential) force per finger (N) during a load phase: 0 → ``peak`` over ``ramp_frames``.

    ``shape="linear"`` ramps linearly; ``"smooth"`` uses a smoothstep (the arm's compliance makes the
    load build up gradually, fastest mid-way).  After the ramp the load stays at ``peak`` (the object
    is off the ground and carried, ``peak = m g / 2``).  Returns an array ``(n_frames,)``.
    """
    n_frames = integer("n_frames", n_frames, 1)
    peak = non_negative("peak", peak)
    ramp_frames = integer("ramp_frames", ramp_frames, 1)
    if shape not in ("linear", "smooth"):
        raise ValueError(f"shape must be 'linear' or 'smooth', got {shape!r}")
    s = np.clip(np.arange(n_frames) / ramp_frames, 0.0, 1.0)
    if shape == "smooth":
        s = s * s * (3.0 - 2.0 * s)
    return peak * s


@dataclass(frozen=True)
class ToyLoopResult:
    """Per-frame arrays ``(n_frames,)`` of :func:`simulate_toy_loop` (N unless stated).

    ``load`` tangential load per finger, ``command`` the controller's output, ``grasp`` the gripper's
    actual force, ``f_mer_n``/``f_mer_t`` measured, ``target`` the controller's eq. 12 target (NaN if it
    has none), ``f_min = load / mu`` the least grasp force without slip, ``slip`` (bool) frames with
    ``load > mu · grasp``, ``beta`` the margin at each frame (NaN if none).
    """

    t: np.ndarray
    load: np.ndarray
    command: np.ndarray
    grasp: np.ndarray
    f_mer_n: np.ndarray
    f_mer_t: np.ndarray
    target: np.ndarray
    f_min: np.ndarray
    slip: np.ndarray
    beta: np.ndarray
    mu: float

    @property
    def n_slip(self) -> int:
        return int(self.slip.sum())

    @property
    def final_ratio(self) -> float:
        """Final grasp force over the final minimum force (the achieved safety margin)."""
        return float(self.grasp[-1] / self.f_min[-1]) if self.f_min[-1] > 0 else math.inf


def simulate_toy_loop(controller, *, mu: float = 0.5, mass: float = 0.2, preload: float = 0.4,
                      n_frames: int = 150, ramp_frames: int = 90, lag_frames: float = 2.0,
                      gel_gain: float = 1.05, noise: float = 0.0, f_saturation: float = 40.0,
                      seed=0) -> ToyLoopResult:
    """Run a controller on a pure-python toy plant of the load phase (no FEM, no pymunk).

    * load per finger: :func:`synthetic_load_ramp` to ``mass · 9.81 / 2`` over ``ramp_frames``;
    * gripper: first-order lag, ``grasp += (command - grasp)(1 - exp(-1/lag_frames))`` per frame,
      commands saturated to ``[0, f_saturation]`` (a non-finite command holds the previous one);
    * gel: ``F_MER,n = gel_gain · grasp`` (a curved contact gives ``F_MER,n`` a little above the grasp
      force), ``F_MER,t = min(load, mu · grasp)`` (friction saturates in slip), both plus Gaussian
      ``noise`` (N) and clipped at 0.

    The controller is reset with ``mu``, ``preload`` and ``mass``; frame ``k``'s observation carries
    ``frame_index = k``, the measured forces, the load, the contact factor and the last command.
    """
    mu = positive("mu", mu)
    mass = positive("mass", mass)
    preload = positive("preload", preload)
    n_frames = integer("n_frames", n_frames, 1)
    lag = positive("lag_frames", lag_frames)
    gel_gain = positive("gel_gain", gel_gain)
    noise = non_negative("noise", noise)
    f_sat = positive("f_saturation", f_saturation)
    if not callable(controller) or not hasattr(controller, "reset"):
        raise TypeError("controller must have reset(**episode_info) and __call__(obs)")
    gen = rng(seed)
    load = synthetic_load_ramp(n_frames, mass * 9.81 / 2.0, ramp_frames)
    alpha = 1.0 - math.exp(-1.0 / lag)
    controller.reset(mu=mu, preload=preload, mass=mass)
    out = {k: np.zeros(n_frames) for k in ("command", "grasp", "f_mer_n", "f_mer_t", "target", "beta")}
    slip = np.zeros(n_frames, dtype=bool)
    grasp = command = preload
    for k in range(n_frames):
        slip[k] = load[k] > mu * grasp
        fmn = max(0.0, gel_gain * grasp + noise * gen.standard_normal())
        fmt = max(0.0, min(load[k], mu * grasp) + noise * gen.standard_normal())
        cf = 1.0 - fmt / (mu * fmn) if fmn > 0 else 0.0
        obs = Observation(frame_index=k, time=k / FRAME_RATE, f_mer_n=fmn, f_mer_t=fmt,
                          grasp_force=grasp, load_force=float(load[k]), contact_factor=cf,
                          command=command)
        new = float(controller(obs))
        out["target"][k] = getattr(controller, "last_target", math.nan)
        beta_fn = getattr(controller, "beta", None)
        out["beta"][k] = beta_fn(k) if callable(beta_fn) else math.nan
        out["grasp"][k], out["f_mer_n"][k], out["f_mer_t"][k] = grasp, fmn, fmt
        if math.isfinite(new):
            command = min(max(new, 0.0), f_sat)
        out["command"][k] = command
        grasp += (command - grasp) * alpha
    return ToyLoopResult(t=np.arange(n_frames, dtype=float), load=load, command=out["command"],
                         grasp=out["grasp"], f_mer_n=out["f_mer_n"], f_mer_t=out["f_mer_t"],
                         target=out["target"], f_min=load / mu, slip=slip, beta=out["beta"], mu=mu)


def plot_toy_loop(result: ToyLoopResult, ax=None, *, title: str | None = None):
    """Plot load, minimum force, target, command and grasp force of a toy loop; returns the axes."""

    own = ax is None
    if own:
        _, ax = plotstyle.subplots(figsize=(8.5, 3.6))
    t = result.t
    ax.plot(t, result.load, color="tab:gray", label="load (tangential)")
    ax.plot(t, result.f_min, "--", color="tab:blue", label="F_min = load/μ")
    ax.plot(t, result.f_min * 1.6, ":", color="tab:red", label="1.6 F_min (safety boundary)")
    if np.any(np.isfinite(result.target)):
        ax.plot(t, result.target, color="tab:orange", alpha=0.7, label="target F_MER,n (eq. 12)")
    ax.plot(t, result.command, color="tab:green", alpha=0.6, label="command")
    ax.plot(t, result.grasp, color="k", label="grasp force")
    if result.n_slip:
        ax.plot(t[result.slip], result.grasp[result.slip], "rx", ms=4, label="slip")
    ax.set_xlabel("camera frame (30 Hz)")
    ax.set_ylabel("force (N)")
    ax.set_title(title or f"toy load phase: {result.n_slip} slip frames, final F_g/F_min = "
                 f"{result.final_ratio:.2f}")
    if own:   # beside the axes, where it covers no curve
        plotstyle.legend_outside(ax)
    else:
        ax.legend(loc="upper left")
    return ax
