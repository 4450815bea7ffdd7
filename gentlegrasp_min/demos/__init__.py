"""Human-free demonstrations (paper, section II-B): friction measurement, demo episodes, the dataset.

Taught in ``notebooks/05_demonstrations.ipynb``.

The paper builds its training set in two steps, both run here in the simulator:

1. **Measure each training object's friction** (:func:`measure_friction`): "the object is grasped with
   a constant force and lifted from the ground, then suspended in the air for 5 seconds.  If no
   noticeable slip is observed during this process, the grasp force is slightly reduced.  This process
   is repeated until the minimum grasping force is found.  The ratio of the tangential force to the
   normal force at this point is precisely defined as the measured friction coefficient."
2. **Grasp each object many times with the demonstration law** (:func:`generate_demos`): the
   :class:`~gentlegrasp_min.control.DemoController` (eqs. 12-15) given the *measured* mu, a preload
   drawn from U[0.3, 0.5] N, a grasp position varied by a few millimetres, and the time axis
   resampled "to eliminate the influence of the lifting speed"; every load-phase tactile frame becomes
   one training pair (deformed marker field, FEM force field) -> the force commanded for the next
   frame.  The result is a :class:`DemoDataset`, saved as a compressed npz with a JSON sidecar
   (:mod:`gentlegrasp_min.io`).

Choices we made (the paper does not say) and why
------------------------------------------------
* **Friction search.**  ``method="bisection"`` (default): start from a force that holds (3 x the force
  an initial guess mu = 0.5 would need, doubled until it holds), halve until a grasp slips, then
  bisect between the lowest holding and the highest slipping force until they are within ``rtol``
  (0.5 %) of each other: about 10 hold trials instead of the ~100 of a 1 % staircase from 3 F_min.
  ``method="steps"`` is the paper's literal staircase: lower the force by ``step`` (relative) per
  trial until the grasp slips.  Either way the estimate is ``Q / P`` at the **lowest holding force**,
  taken at the pad with the larger ratio (with a sideways centre of mass that pad carries more of the
  weight and slips first).  P and Q are what the robot sees: each pad's simulated Tac3D frame (eq.
  11's grasp force and the tangential resultant, with the sensor's noise) averaged over the last
  second of the hold; ``measure="contact"`` takes the world's noise-free contact forces instead.  As
  the lowest holding force lies at most ``rtol`` above the threshold, the contact-force estimate is
  at most ``rtol`` below the truth; the sensor adds up to about 1.5 % of reconstruction error.  A
  trial *holds* when the object is lifted, never dropped, touched by both pads at the end, and the
  pad-object slip accumulated during the hold stays below ``slip_tol`` (0.5 mm: "no noticeable slip").
* **Which frames.**  Only **load-phase** frames are kept: the lift phase replays the final command
  (the paper's Dual-CNN learns the load phase).  For the demonstrations the load phase has a fixed
  length drawn from U[3, 4] s (paper: "lifted slowly at a speed of 1 mm/s for 3 or 4 seconds"; the
  online protocol's 0.2 s steadiness stop is switched off), i.e. 90-120 frames as the paper's
  "90-120 tactile frames" per grasp; the 1 s lift at 10 mm/s then decides success.  Grasps that
  fail (drop, no lift, a controller error) are **skipped** and listed with their reason in
  ``metadata["skipped"]``; they are not demonstrations of the ideal law.
* **Diversity.**  Preload ~ U[0.3, 0.5] N (the paper's range); the grasp position varies by
  U[-3, 3] mm along the pad's depth axis (``grasp_offset``) and U[-5, 5] mm in height on the object
  (``grasp_height``, which changes the moment of an off-centre mass).
* **Label.**  ``target[i]`` is the command the controller issued after seeing frame ``i``: the
  grasp-force target of the next frame (eq. 15's ``F_g^{k+1}``).
* **Time resampling** (our reading of "we uniformly sample from the original data sequence to adjust
  the time intervals between adjacent data points"): per episode a speed factor ``s ~ U[1, 1.25]``
  is drawn and the frames at the uniformly spaced positions ``0, s, 2s, ...`` (rounded, duplicates
  removed) are kept, as if the arm had lifted ``s`` times faster and the camera had seen every
  ``s``-th state.  A single-frame model sees no time axis, so this thins the sequence evenly and
  decorrelates neighbouring frames; labels stay the commands of the kept frames.  ``resample=None``
  keeps every frame.  The per-frame ``speed_factor`` and the original ``time``/``frame_index`` are
  stored.
* **Precision.**  ``coords`` and ``forces`` are stored as float32 (``DemoDataset.FIELD_DTYPE``): a
  paper-scale set of ~80,000 frames is 2 x 80,000 x 1,200 x 4 B = 770 MB in memory instead of 1.5 GB
  (float32 is what the network trains on; the sensor's noise is far above float32 rounding).  All
  scalar columns are float64 or integers.  The dataset is generated, never committed.
* **Seeds.**  Every (object, grasp) pair draws from its own ``SeedSequence([seed, object_id,
  grasp])`` and each object's friction measurement from ``SeedSequence([seed, object_id,
  FRICTION_TAG])``; results are sorted by (object, grasp) before concatenation, so the dataset is
  bit-identical for a given seed whatever executes it (in process, processes, threads, a cluster)
  as long as every worker has the same CPU and OpenBLAS kernel; workers on other CPUs give frames
  equal within the float32 rounding of the sensor's products (README, "Determinism").

Paper scale.  The paper trained on 81,371 frames from 100 grasps of each of its 7 training objects
(:func:`paper_scale_spec`; the issue's "14 objects x 100 grasps" is loose).  With the choices above,
``generate_demos("train", 100)`` gives about 66,000 frames (94 per grasp: 90-120 load frames thinned
by the resampling; ``resample=None`` gives about 74,000).

Scaling out.  ``workers`` is 1 (in process), a number of processes, or any object with the
``concurrent.futures.Executor`` ``submit`` method, e.g. dask.distributed's ``client.get_executor()``;
the task function is a top-level function of plain arguments, so it pickles.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import numbers
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Sequence

import numpy as np

from .. import __version__, _checks
from .. import plotstyle
from ..controllers import DemoController, Observation, is_controller, not_a_controller
from ..controllers.paper import MeasuredMuController
from ..objects.grasp import G
from ..io import jsonable, load_arrays, save_arrays
from ..objects import GraspObject
from ..sim.runner import (RunInterrupted, WorkerDied, as_object, check_episode_kwargs, completed, copy_of,
                          crashed_tasks, make_executor, resolve_objects, sigterm_interrupts, stop_executor,
                          submit, thread_sensor)

__all__ = ["measure_friction", "measure_friction_details", "hold_trial", "HoldTrial", "estimate_mu",
           "FrictionMeasurement", "resample_indices", "run_demo_episode", "episode_seed", "generate_demos",
           "DemoDataset", "DATASET_KIND", "FRAME_COLUMNS", "paper_scale_spec", "RunInterrupted",
           "WorkerDied", "dataset_profile"]

#: ``kind`` of a saved dataset in its JSON sidecar (:func:`gentlegrasp_min.io.load_arrays`).
DATASET_KIND = "gentlegrasp_min.demos.DemoDataset"
#: Extra entropy word that separates the friction measurement's seeds from the grasps' seeds.
FRICTION_TAG = 2 ** 31 - 1
_FPS = 30.0


# ------------------------------------------------------------------------------------------------
# 1. friction measurement

@dataclass(frozen=True)
class HoldTrial:
    """One constant-force hold trial of the friction measurement (SI units).

    ``force`` the constant grasp force (N); ``held`` whether the object was lifted and held for the
    whole hold without noticeable slip; ``reason`` why not ("" when held); ``normal_force`` and
    ``tangential_force`` (2,) the pads' P and Q (N) averaged over the last second of the hold, as
    measured by the pads' tactile sensors (or the world's contact forces, see :func:`hold_trial`;
    NaN when the object did not reach the hold); ``slip`` the largest pad-object slip (m) during the
    hold; ``source`` ``"sensor"`` or ``"contact"``; ``states`` the world states of that last second.
    """

    force: float
    held: bool
    reason: str
    normal_force: np.ndarray
    tangential_force: np.ndarray
    slip: float
    source: str = "contact"
    states: tuple = field(default=(), repr=False, compare=False)

    @property
    def ratio(self) -> float:
        """``max over pads of Q / P`` (the friction estimate if this is the lowest holding force)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            r = self.tangential_force / self.normal_force
        return float(np.nanmax(r)) if np.any(np.isfinite(r)) else math.nan


def hold_trial(obj, force: float, *, hold_time: float = 5.0, seed=0, slip_tol: float = 5e-4,
               load_time: float = 4.0, lift_time: float = 1.0, measure: str = "sensor", sensor=None,
               **world_kwargs) -> HoldTrial:
    """Grasp ``obj`` with a constant ``force`` (N), lift it, hold it ``hold_time`` s in the air.

    The paper's trial of the friction measurement (section II-B): the pads press with ``force`` from
    the start (preload = force), the arm loads at 1 mm/s (until the load force is steady or
    ``load_time`` s), lifts at 10 mm/s for ``lift_time`` s, then stops for the hold.

    ``measure`` says where P and Q come from, averaged over the last second of the hold:
    ``"sensor"`` (default, what the robot sees): each pad's simulated Tac3D frame, P = eq. 11's grasp
    force and Q = the magnitude of the tangential resultant; ``"contact"``: the world's pad-object
    contact forces (the noise-free truth).  ``sensor``: a ``sim.sensor.TactileSensor`` to use
    (default: one private to the thread, its noise restarted from ``seed``).  Returns a
    :class:`HoldTrial`.  ``world_kwargs`` go to :class:`~gentlegrasp_min.sim.GraspWorld`.
    """
    from ..sim import GraspWorld, LoadLiftProtocol, simulate

    obj = as_object(obj)
    force = _checks.positive("force", force)
    hold_time = _checks.positive("hold_time", hold_time)
    slip_tol = _checks.positive("slip_tol", slip_tol)
    if measure not in ("sensor", "contact"):
        raise ValueError(f"measure must be 'sensor' or 'contact', got {measure!r}")
    world = GraspWorld(obj, preload=force, seed=seed, **world_kwargs)
    protocol = LoadLiftProtocol(max_load_time=load_time, lift_time=lift_time)
    traj = simulate(world, lambda state: force, protocol)
    nan2 = np.full(2, np.nan)
    if not traj.success:
        why = "dropped" if traj.ever_dropped else "not lifted"
        return HoldTrial(force, False, f"{why} during the lift", nan2, nan2, math.nan)
    world.set_arm_speed(0.0)
    start = world.state.slip_displacement.copy()
    n = max(1, int(round(hold_time * _FPS)))
    last = max(1, min(n, int(_FPS)))
    window = []
    for k in range(n):
        state = world.step_frame(force)
        if state.dropped or not state.contact.all():
            return HoldTrial(force, False, f"dropped after {state.t:.2f} s", nan2, nan2, math.nan)
        if k >= n - last:
            window.append(state)
    slip = float(np.max(np.abs(world.state.slip_displacement - start)))
    p = np.mean([s.normal_force for s in window], axis=0)
    q = np.mean([s.tangential_force for s in window], axis=0)
    if slip > slip_tol:  # no need to read the sensor: this force does not count
        return HoldTrial(force, False, f"slipped {slip * 1e3:.2f} mm in the hold", p, q, slip)
    trial = HoldTrial(force, True, "", p, q, slip, "contact", tuple(window))
    return _sensed(trial, obj, seed, sensor) if measure == "sensor" else trial


def _sensed(trial: HoldTrial, obj: GraspObject, seed, sensor=None) -> HoldTrial:
    """``trial`` with P and Q read from both pads' simulated tactile frames over its stored states:
    P = eq. 11's grasp force, Q = the magnitude of the tangential resultant, averaged."""
    from ..sim import LEFT, RIGHT

    if not trial.states:
        return trial
    sensor = thread_sensor() if sensor is None else sensor
    sensor.reset(seed if not isinstance(seed, np.random.Generator) else int(seed.integers(2 ** 63)),
                 frames=2 * len(trial.states))
    p, q = np.zeros(2), np.zeros(2)
    for state in trial.states:
        for pad in (LEFT, RIGHT):
            rd = sensor.sense(state, obj, pad)
            p[pad] += rd.grasp_force
            q[pad] += rd.load_force
    n = len(trial.states)
    return dataclasses.replace(trial, normal_force=p / n, tangential_force=q / n, source="sensor")


@dataclass(frozen=True)
class FrictionMeasurement:
    """Result of :func:`measure_friction_details`.

    ``mu`` the estimate (Q/P at the lowest holding force), ``mu_true`` the catalog's truth,
    ``force`` the lowest holding force (N), ``f_min`` the truth's ``m g / (2 mu)``, ``trials`` every
    :class:`HoldTrial` in the order run, ``method``/``hold_time``/``rtol`` as requested.
    """

    object_id: int
    mu: float
    mu_true: float
    force: float
    f_min: float
    trials: tuple
    method: str
    hold_time: float
    rtol: float

    @property
    def relative_error(self) -> float:
        """``(mu - mu_true) / mu_true``."""
        return (self.mu - self.mu_true) / self.mu_true

    def plot(self, ax=None):
        """The trials: force against trial number, holding (o) or slipping (x); returns the axes."""

        if ax is None:
            _, ax = plotstyle.subplots(figsize=(5, 3))
        k = np.arange(1, len(self.trials) + 1)
        f = np.array([t.force for t in self.trials])
        held = np.array([t.held for t in self.trials])
        ax.plot(k, f, color="0.7", lw=0.8)
        ax.plot(k[held], f[held], "o", color="tab:green", label="held 5 s" if self.hold_time == 5.0
                else f"held {self.hold_time:g} s")
        ax.plot(k[~held], f[~held], "x", color="tab:red", label="slipped")
        ax.axhline(self.f_min, color="k", ls=":", lw=0.8, label="true F_min")
        ax.set_xlabel("trial")
        ax.set_ylabel("grasp force (N)")
        ax.set_title(f"object {self.object_id}: mu = {self.mu:.3f} (truth {self.mu_true:.3f})")
        ax.legend()
        return ax


def estimate_mu(trials: Sequence[HoldTrial]) -> float:
    """The paper's friction estimate from hold trials: ``Q / P`` of the **lowest force that held**.

    ``trials`` are :class:`HoldTrial` objects (any order); at that trial the ratio is taken at the pad
    with the larger ``Q / P`` (:attr:`HoldTrial.ratio`).  ValueError if no trial held.  Exercise
    ``05.estimate_mu``.
    """
    held = [t for t in trials if t.held]
    if not held:
        raise ValueError("trials: no trial held the object, so there is no lowest holding force")
    return min(held, key=lambda t: t.force).ratio


def measure_friction_details(obj, *, seed=0, hold_time: float = 5.0, method: str = "bisection",
                             rtol: float = 0.005, step: float = 0.05, start: float | None = None,
                             mu_guess: float = 0.5, max_trials: int = 60, slip_tol: float = 5e-4,
                             measure: str = "sensor", profile=None, **world_kwargs) -> FrictionMeasurement:
    """The paper's friction measurement in the simulator, with every trial (see the module docstring).

    Parameters
    ----------
    obj : GraspObject or catalog id.
    seed : int or Generator, passed to every trial's world (only its optional force noise draws).
    hold_time : s in the air per trial (paper: 5 s; tests use less).
    method : ``"bisection"`` (default, ~10 trials) or ``"steps"`` (the paper's staircase: lower the
        force by the fraction ``step`` per trial until it slips).
    rtol : bisection stops when lowest-holding minus highest-slipping force < ``rtol`` x the former.
    start : first force (N); default 3 x ``m g / (2 mu_guess)`` (the robot can weigh the object, it
        does not know mu), doubled until it holds (up to the gripper's 20 N).
    max_trials : safety limit on the number of trials.
    profile : the sensor profile whose frames are read with ``measure="sensor"`` (default ``"ideal"``;
        :mod:`gentlegrasp_min.sim.profiles`).
    measure : ``"sensor"`` (default: P and Q from the pads' simulated tactile frames, what the robot
        sees) or ``"contact"`` (the world's contact forces), see :func:`hold_trial`.  Only the trial
        that decides (the lowest holding force) is read through the sensor; the others keep their
        contact forces (``HoldTrial.source``).

    Returns a :class:`FrictionMeasurement`; ``.mu`` is the estimate.
    """
    obj = as_object(obj)
    if measure not in ("sensor", "contact"):
        raise ValueError(f"measure must be 'sensor' or 'contact', got {measure!r}")
    if method not in ("bisection", "steps"):
        raise ValueError(f"method must be 'bisection' or 'steps', got {method!r}")
    hold_time = _checks.positive("hold_time", hold_time)
    rtol = _checks.in_range("rtol", rtol, 0.0, 0.5, lo_open=True)
    step = _checks.in_range("step", step, 0.0, 0.5, lo_open=True)
    mu_guess = _checks.positive("mu_guess", mu_guess)
    max_trials = _checks.integer("max_trials", max_trials, 2)
    from ..sim.episode import requested_profile
    from ..sim.profiles import world_gel

    world_kwargs = world_gel(world_kwargs, requested_profile(profile).nominal_pad)   # the load path of its gel
    f_max = float(world_kwargs.get("max_force", 20.0))
    force = 3.0 * obj.mass * G / (2.0 * mu_guess) if start is None else _checks.positive("start", start)
    force = min(force, f_max)
    trials: list[HoldTrial] = []

    def run(f: float) -> HoldTrial:
        if len(trials) >= max_trials:
            raise RuntimeError(f"measure_friction: no answer for {obj.name} within max_trials = "
                               f"{max_trials} trials; raise max_trials or rtol")
        t = hold_trial(obj, f, hold_time=hold_time, seed=seed, slip_tol=slip_tol, measure="contact",
                       **world_kwargs)
        trials.append(t)
        return t

    best = run(force)
    while not best.held:  # find a force that holds
        if force >= f_max:
            raise RuntimeError(f"measure_friction: {obj.name} slips even at the gripper's maximum "
                               f"{f_max:g} N ({best.reason})")
        force = min(2.0 * force, f_max)
        best = run(force)
    if method == "steps":
        while True:
            t = run(best.force * (1.0 - step))
            if not t.held:
                break
            best = t
    else:
        lo = best.force
        while True:  # halve until it slips
            t = run(0.5 * lo)
            if not t.held:
                lo = t.force
                break
            best = t
            lo = t.force
        while best.force - lo > rtol * best.force:
            t = run(0.5 * (lo + best.force))
            if t.held:
                best = t
            else:
                lo = t.force
    if measure == "sensor":  # read the tactile frames of the trial that decides (the lowest holding)
        i = next(j for j, t in enumerate(trials) if t is best)
        trials[i] = best = _sensed(best, obj, seed, thread_sensor(None, profile))
    return FrictionMeasurement(object_id=obj.id, mu=estimate_mu(trials), mu_true=obj.mu, force=best.force,
                               f_min=obj.minimum_grasp_force, trials=tuple(trials), method=method,
                               hold_time=hold_time, rtol=rtol)


def measure_friction(obj, *, seed=0, hold_time: float = 5.0, method: str = "bisection",
                     rtol: float = 0.005, **kwargs) -> float:
    """Estimated friction coefficient of ``obj`` by the paper's procedure (section II-B).

    Constant grasp force, lift, hold ``hold_time`` s (paper: 5 s), lower the force until the grasp
    slips; ``mu = Q / P`` at the lowest holding force.  Keywords as in
    :func:`measure_friction_details`, which also returns every trial.  By default P and Q are read
    from the pads' simulated tactile frames (what the robot sees): within 2 % of the truth for the
    catalog objects 1-15 except the pivoting object 9 (-2.2 %: it tilts between the pads before the
    heavier-loaded pad reaches Coulomb's limit); tested within the issue's 5 %.  The plush toy (16,
    softer than the gel, out of distribution) comes out about 30 % low through the sensor, the
    paper's failure case for soft objects; ``measure="contact"`` (the world's contact forces) gives
    it within 1 %.  A sideways centre of mass (objects 4, 5, 9) is handled by taking the pad with
    the larger Q/P.  Taught in notebook 05.
    """
    return measure_friction_details(obj, seed=seed, hold_time=hold_time, method=method, rtol=rtol,
                                    **kwargs).mu


# ------------------------------------------------------------------------------------------------
# 2. one demonstration episode

def episode_seed(seed: int, object_id: int, grasp: int) -> np.random.SeedSequence:
    """The independent seed of grasp ``grasp`` of object ``object_id`` under the master ``seed``."""
    seed = _checks.integer("seed", seed, 0)
    return np.random.SeedSequence([seed, _checks.integer("object_id", object_id, 0),
                                   _checks.integer("grasp", grasp, 0)])


def _int_seed(ss: np.random.SeedSequence) -> int:
    return int(ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


def resample_indices(n: int, speed_factor: float) -> np.ndarray:
    """Frame indices kept by the time resampling of one episode of ``n`` frames.

    The positions ``0, s, 2s, ...`` below ``n`` (``s = speed_factor >= 1``) rounded to the nearest
    frame, duplicates removed: a uniform subsample that makes the sequence look as if the arm lifted
    ``s`` times faster (section II-B, our reading); halves round up.  ``s = 1`` keeps every frame.

    >>> resample_indices(7, 1.5).tolist()
    [0, 2, 3, 5, 6]
    """
    n = _checks.integer("n", n, 0)
    s = _checks.in_range("speed_factor", speed_factor, 1.0, 100.0)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    pos = np.arange(0.0, n - 0.5, s)
    idx = np.minimum(np.floor(pos + 0.5).astype(np.int64), n - 1)
    return np.unique(idx)


def run_demo_episode(obj, *, mu: float | None = None, preload: float = 0.4, seed=0,
                     grasp_offset: float = 0.0, beta_max: float = 2.0, beta_min: float = 1.2,
                     k: float = 0.1, t_bias: float = 20.0, t_m: float = 180, margin: str = "printed",
                     **episode_kwargs):
    """One demonstration grasp: ``DemoController`` (eqs. 12-15) with the given margin parameters.

    ``mu`` is the friction the controller believes (default: the object's truth; pass the measured
    value as :func:`generate_demos` does).  ``episode_kwargs`` go to ``sim.run_episode`` (e.g.
    ``record_frames``); the defaults are the demonstrations' protocol: a fixed 4 s load phase
    (``max_load_time=4.0, steady_tol=0.0``) and a 1 s lift.  Returns the ``Episode``; notebook
    05's sliders call this and ``Episode.plot_forces``.
    """
    from ..sim.episode import run_episode

    obj = as_object(obj)
    mu = obj.mu if mu is None else _checks.positive("mu", mu)
    preload = _checks.positive("preload", preload)
    ctrl = DemoController(beta_max=beta_max, beta_min=beta_min, k=k, t_bias=t_bias, t_m=t_m,
                          margin=margin, preload=preload)
    episode_kwargs.setdefault("max_load_time", 4.0)
    episode_kwargs.setdefault("steady_tol", 0.0)
    episode_kwargs.setdefault("lift_time", 1.0)
    if "sensor" not in episode_kwargs:
        episode_kwargs["sensor"] = thread_sensor(episode_kwargs.pop("noise_sigma", None),
                                                  episode_kwargs.pop("profile", None))
    return run_episode(obj, MeasuredMuController(ctrl, mu, scalars=True), preload=preload, seed=seed,
                       grasp_offset=grasp_offset, **episode_kwargs)


#: per-frame columns of a :class:`DemoDataset` besides ``coords``/``forces``, with dtypes.
FRAME_COLUMNS = {
    "target": np.float64, "object_id": np.int32, "episode": np.int32, "grasp": np.int32,
    "frame_index": np.int32, "time": np.float64, "command": np.float64, "grasp_force": np.float64,
    "measured_grasp_force": np.float64, "load_force": np.float64, "f_mer_n": np.float64,
    "f_mer_t": np.float64, "contact_factor": np.float64, "stick_ratio": np.float64,
    "slip": np.bool_, "mu_measured": np.float64, "mu_true": np.float64, "f_min": np.float64,
    "preload": np.float64, "speed_factor": np.float64,
}
#: episode fields copied into the per-frame columns of the same name
_EPISODE_ARRAYS = ("frame_index", "t", "command", "grasp_force", "measured_grasp_force", "load_force",
                   "f_mer_n", "f_mer_t", "contact_factor", "stick_ratio", "slip")


def _demo_episode_task(obj: GraspObject, grasp: int, episode: int, seed: int, mu_measured: float,
                       controller, params: dict) -> dict:
    """Run one demonstration grasp of ``obj`` (a top-level function of plain arguments, so it pickles;
    the object travels by value, never looked up by id).

    Returns ``{"ok": True, "arrays": {...}, "info": {...}}`` or ``{"ok": False, "reason": ...}``;
    never raises for a failing episode (the dataset records it as skipped).
    """
    object_id = obj.id
    key = {"object_id": object_id, "grasp": grasp, "episode": episode}
    try:
        from ..sim.episode import run_episode

        gen = np.random.default_rng(episode_seed(seed, object_id, grasp))
        lo, hi = params["preload_range"]
        preload = float(gen.uniform(lo, hi))
        off = params["offset_range"]
        grasp_offset = float(gen.uniform(-off, off)) if off > 0 else 0.0
        resample = params["resample"]
        speed = float(gen.uniform(*resample)) if resample is not None else 1.0
        load_time = float(gen.uniform(*params["load_time"]))
        dh = params["height_range"]
        grasp_height = obj.height / 2.0 + (float(gen.uniform(-dh, dh)) if dh > 0 else 0.0)
        ep_seed = int(gen.integers(0, 2 ** 63 - 1))
        ctrl = MeasuredMuController(copy.deepcopy(controller), mu_measured, scalars=True)
        kwargs = dict(params.get("episode_kwargs") or {})
        kwargs.setdefault("steady_tol", 0.0)  # a fixed-length load phase, as in the paper's demos
        kwargs.setdefault("sense_lift", False)  # only load-phase frames are kept: skip the lift's sensor
        kwargs.setdefault("grasp_height", grasp_height)
        if "sensor" not in kwargs:  # one sensor per thread: run_episode's shared default is stateful
            kwargs["sensor"] = thread_sensor(kwargs.pop("noise_sigma", None), kwargs.pop("profile", None))
        ep = run_episode(obj, ctrl, preload=preload, seed=ep_seed, grasp_offset=grasp_offset,
                         record_frames=True, max_load_time=load_time, lift_time=params["lift_time"],
                         **kwargs)
        info = dict(key, preload=preload, grasp_offset=grasp_offset, grasp_height=kwargs["grasp_height"],
                    load_time=load_time, speed_factor=speed,
                    success=bool(ep.success), stop_reason=str(ep.stop_reason),
                    load_end_reason=str(ep.load_end_reason))
        if not ep.success and not params["keep_failed"]:
            return {"ok": False, **info, "reason": f"grasp failed: {ep.stop_reason}"}
        load = np.flatnonzero(np.asarray(ep.phase) == "load")
        if load.size == 0:
            return {"ok": False, **info, "reason": "no load-phase frames"}
        keep = load[resample_indices(load.size, speed)]
        coords = np.asarray(ep.coords)[keep].astype(np.float32)
        forces = np.asarray(ep.forces)[keep].astype(np.float32)
        if not (np.all(np.isfinite(coords)) and np.all(np.isfinite(forces))):
            return {"ok": False, **info, "reason": "non-finite tactile field"}
        n = keep.size
        cols = {}
        for name in _EPISODE_ARRAYS:
            cols["time" if name == "t" else name] = np.asarray(getattr(ep, name))[keep]
        cols["target"] = cols["command"]
        cols.update(object_id=np.full(n, object_id), episode=np.full(n, episode), grasp=np.full(n, grasp),
                    mu_measured=np.full(n, mu_measured), mu_true=np.full(n, obj.mu),
                    f_min=np.full(n, obj.minimum_grasp_force), preload=np.full(n, preload),
                    speed_factor=np.full(n, speed))
        arrays = {k: np.asarray(cols[k]).astype(dt) for k, dt in FRAME_COLUMNS.items()}
        if not np.all(np.isfinite(arrays["target"])):
            return {"ok": False, **info, "reason": "non-finite target"}
        arrays["coords"], arrays["forces"] = coords, forces
        info.update(n_load_frames=int(load.size), n_frames=int(n))
        return {"ok": True, **key, "arrays": arrays, "info": info}
    except Exception as exc:  # recorded as skipped, not fatal
        return {"ok": False, **key, "reason": f"{type(exc).__name__}: {exc}"}


def _friction_task(obj: GraspObject, seed: int, hold_time: float, rtol: float, profile=None) -> float:
    return measure_friction(obj, seed=seed, hold_time=hold_time, rtol=rtol, profile=profile)


# ------------------------------------------------------------------------------------------------
# 3. the dataset

@dataclass
class DemoDataset:
    """A demonstration dataset: ``N`` load-phase tactile frames with their next-frame force targets.

    Arrays (first axis ``N`` frames, sorted by episode then frame):

    * ``coords`` (N, rows, cols, 3) float32, deformed marker positions (m) — the network's input;
    * ``forces`` (N, rows, cols, 3) float32, FEM-reconstructed nodal forces on the gel (N);
    * ``target`` (N,) the grasp-force command (N) issued after the frame: the label;
    * ``object_id``, ``episode`` (global index ``object position x grasps + grasp``), ``grasp``
      (within the object), ``frame_index`` (load-phase frame, eq. 13's t), ``time`` (s in the
      episode), ``command`` (= target), ``grasp_force`` (actual, N), ``measured_grasp_force``
      (eq. 11), ``load_force``, ``f_mer_n``, ``f_mer_t`` (eqs. 9-10), ``contact_factor`` (eq. 8 with
      the *true* mu, as ``Episode`` records it for plots; the controller never sees it),
      ``stick_ratio`` (analytic stick area fraction), ``slip`` (bool), ``mu_measured``, ``mu_true``, ``f_min``, ``preload``,
      ``speed_factor`` (the time-resampling factor of the episode).

    ``metadata``: seed, parameters, package version, the measured mu per object, one entry per
    episode (``episodes``) and the skipped episodes with their reasons (``skipped``).
    Built by :func:`generate_demos`; :meth:`save`/:meth:`load` store it; taught in notebook 05.
    """

    coords: np.ndarray
    forces: np.ndarray
    target: np.ndarray
    object_id: np.ndarray
    episode: np.ndarray
    grasp: np.ndarray
    frame_index: np.ndarray
    time: np.ndarray
    command: np.ndarray
    grasp_force: np.ndarray
    measured_grasp_force: np.ndarray
    load_force: np.ndarray
    f_mer_n: np.ndarray
    f_mer_t: np.ndarray
    contact_factor: np.ndarray
    stick_ratio: np.ndarray
    slip: np.ndarray
    mu_measured: np.ndarray
    mu_true: np.ndarray
    f_min: np.ndarray
    preload: np.ndarray
    speed_factor: np.ndarray
    metadata: dict = field(default_factory=dict)

    FIELD_DTYPE = np.float32

    def __post_init__(self):
        self.validate()

    def equals(self, other) -> bool:
        """True when ``other`` is a DemoDataset with the same arrays (same shapes, dtypes and values,
        NaN equal to NaN) and the same metadata; ``==`` does the same."""
        from .._equality import deep_equal

        return isinstance(other, DemoDataset) and deep_equal(self.arrays(), other.arrays()) and \
            deep_equal(self.metadata, other.metadata)

    def __eq__(self, other):
        if not isinstance(other, DemoDataset):
            return NotImplemented
        return self.equals(other)

    __hash__ = None  # mutable, compared by value

    # -------------------------------------------------------------- structure
    @classmethod
    def array_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls) if f.name != "metadata")

    def arrays(self) -> dict[str, np.ndarray]:
        """Every array by name."""
        return {k: getattr(self, k) for k in self.array_names()}

    def validate(self) -> None:
        """Check shapes, dtypes and finiteness; ValueError naming the array otherwise."""
        for name in ("coords", "forces"):
            a = getattr(self, name)
            if not isinstance(a, np.ndarray) or a.ndim != 4 or a.shape[-1] != 3:
                raise ValueError(f"{name} must be an array of shape (N, rows, cols, 3), got "
                                 f"{getattr(a, 'shape', type(a).__name__)}")
            if a.dtype not in (np.float32, np.float64):
                raise ValueError(f"{name} must be float32 or float64, got {a.dtype}")
        n = self.coords.shape[0]
        if self.forces.shape != self.coords.shape:
            raise ValueError(f"forces has shape {self.forces.shape}, coords {self.coords.shape}")
        for name, dt in FRAME_COLUMNS.items():
            a = getattr(self, name)
            if not isinstance(a, np.ndarray) or a.shape != (n,):
                raise ValueError(f"{name} must have shape ({n},) like coords, got "
                                 f"{getattr(a, 'shape', type(a).__name__)}")
            if a.dtype != np.dtype(dt):
                raise ValueError(f"{name} must have dtype {np.dtype(dt)}, got {a.dtype}")
        for name in ("target", "time", "grasp_force", "load_force", "f_mer_n", "f_mer_t",
                     "mu_measured"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(f"{name} contains NaN or inf")
        if not isinstance(self.metadata, dict):
            raise TypeError(f"metadata must be a dict, got {type(self.metadata).__name__}")

    def __len__(self) -> int:
        return int(self.coords.shape[0])

    @property
    def n_episodes(self) -> int:
        return int(np.unique(self.episode).size)

    @property
    def grid_shape(self) -> tuple[int, int]:
        return tuple(self.coords.shape[1:3])

    def __repr__(self) -> str:
        objs = sorted(set(self.object_id.tolist()))
        return (f"DemoDataset({len(self)} frames, {self.n_episodes} episodes, objects {objs}, "
                f"{len(self.metadata.get('skipped', []))} skipped)")

    def subset(self, index) -> "DemoDataset":
        """The frames selected by ``index`` (a boolean mask or integer indices), same metadata."""
        index = np.asarray(index)
        if index.dtype == bool and index.shape != (len(self),):
            raise ValueError(f"index: a mask must have shape ({len(self)},), got {index.shape}")
        return DemoDataset(**{k: v[index] for k, v in self.arrays().items()},
                           metadata=copy.deepcopy(self.metadata))

    def split(self, test_fraction: float = 0.2, *, by: str = "frame",
              seed=0) -> tuple["DemoDataset", "DemoDataset"]:
        """A random ``(train, test)`` split: ``by="frame"`` (the paper's 80/20 over frames) or
        ``by="episode"`` (whole grasps on one side, so the test frames come from unseen grasps)."""
        test_fraction = _checks.in_range("test_fraction", test_fraction, 0.0, 1.0, lo_open=True, hi_open=True)
        gen = _checks.rng(seed)
        if by == "frame":
            perm = gen.permutation(len(self))
            n_test = int(round(test_fraction * len(self)))
            test = np.zeros(len(self), dtype=bool)
            test[perm[:n_test]] = True
        elif by == "episode":
            eps = np.unique(self.episode)
            perm = gen.permutation(eps)
            n_test = max(1, int(round(test_fraction * eps.size))) if eps.size > 1 else 0
            test = np.isin(self.episode, perm[:n_test])
        else:
            raise ValueError(f"by must be 'frame' or 'episode', got {by!r}")
        return self.subset(~test), self.subset(test)

    def episode_frames(self, episode: int) -> "DemoDataset":
        """The frames of one episode (global index)."""
        mask = self.episode == _checks.integer("episode", episode)
        if not mask.any():
            raise ValueError(f"episode {episode} is not in the dataset (skipped or out of range)")
        return self.subset(mask)

    # -------------------------------------------------------------- statistics
    def summary(self) -> dict:
        """Per-object statistics (frames, episodes, mean frames per episode, target range, mu)."""
        per = {}
        for oid in sorted(set(self.object_id.tolist())):
            m = self.object_id == oid
            per[int(oid)] = {
                "frames": int(m.sum()), "episodes": int(np.unique(self.episode[m]).size),
                "frames_per_episode": float(m.sum() / max(1, np.unique(self.episode[m]).size)),
                "target_min": float(self.target[m].min()), "target_max": float(self.target[m].max()),
                "target_mean": float(self.target[m].mean()),
                "mu_measured": float(self.mu_measured[m][0]), "mu_true": float(self.mu_true[m][0]),
                "f_min": float(self.f_min[m][0]),
            }
        return {"frames": len(self), "episodes": self.n_episodes,
                "skipped": len(self.metadata.get("skipped", [])),
                "bytes": int(sum(a.nbytes for a in self.arrays().values())), "objects": per}

    def summary_text(self) -> str:
        """:meth:`summary` as a small table."""
        s = self.summary()
        lines = [f"{s['frames']} frames from {s['episodes']} episodes ({s['skipped']} skipped), "
                 f"{s['bytes'] / 1e6:.1f} MB in memory",
                 f"{'object':>6} {'frames':>7} {'grasps':>6} {'fr/gr':>6} {'mu_meas':>8} {'mu_true':>8} "
                 f"{'F_min':>6} {'target min-max (N)':>19}"]
        for oid, r in s["objects"].items():
            lines.append(f"{oid:>6} {r['frames']:>7} {r['episodes']:>6} {r['frames_per_episode']:>6.1f} "
                         f"{r['mu_measured']:>8.3f} {r['mu_true']:>8.3f} {r['f_min']:>6.2f} "
                         f"{r['target_min']:>9.2f} - {r['target_max']:<6.2f}")
        return "\n".join(lines)

    def plot_summary(self, axes=None):
        """Three panels: frames per object, target vs load force by object, target / F_min over
        the load phase; returns the axes."""

        if axes is None:
            _, axes = plotstyle.subplots(1, 3, figsize=(12, 3.4))
        s = self.summary()["objects"]
        ids = list(s)
        axes[0].bar([str(i) for i in ids], [s[i]["frames"] for i in ids], color="tab:blue")
        axes[0].set_xlabel("object")
        axes[0].set_ylabel("frames")
        for oid in ids:
            m = self.object_id == oid
            axes[1].plot(self.load_force[m], self.target[m], ".", ms=1.5, label=str(oid))
            axes[2].plot(self.frame_index[m], self.target[m] / self.f_min[m], ".", ms=1.5)
        axes[1].set_xlabel("load force (N)")
        axes[1].set_ylabel("target grasp force (N)")
        plotstyle.legend_outside(axes[2], source=axes[1], markerscale=4, title="object")  # off the data
        axes[2].axhline(1.0, color="k", ls=":", lw=0.8)
        axes[2].axhline(1.6, color="tab:red", ls=":", lw=0.8)
        axes[2].set_xlabel("load-phase frame")
        axes[2].set_ylabel("target / F_min")
        return axes

    # -------------------------------------------------------------- storage
    def save(self, path) -> Path:
        """Write ``path`` (.npz, compressed) and its JSON sidecar, atomically; returns the npz path."""

        meta = dict(self.metadata)
        meta["n_frames"] = len(self)
        meta["grid_shape"] = list(self.grid_shape)
        return save_arrays(path, DATASET_KIND, self.arrays(), jsonable(meta))

    @classmethod
    def load(cls, path) -> "DemoDataset":
        """Load what :meth:`save` wrote; ValueError for a truncated, modified or foreign file."""

        arrays, meta = load_arrays(path, DATASET_KIND)
        want = set(cls.array_names())
        if set(arrays) != want:
            raise ValueError(f"{path} holds arrays {sorted(arrays)}, a DemoDataset needs {sorted(want)}")
        try:
            return cls(**arrays, metadata=meta.get("metadata", {}))
        except (ValueError, TypeError) as exc:
            raise ValueError(f"{path} is not a valid DemoDataset: {exc}") from None


def dataset_profile(ds) -> str:
    """The sensor profile a :class:`~gentlegrasp_min.demos.DemoDataset` was generated under (its
    ``episode_kwargs``; ``"ideal"`` for a dataset that names none: the only sensor before profiles)."""
    kwargs = ds.metadata.get("parameters", {}).get("episode_kwargs", {}) or {}
    prof = kwargs.get("profile")
    return "ideal" if prof is None else str(getattr(prof, "name", prof))


def _concatenate(results: list[dict], metadata: dict) -> DemoDataset:
    parts = [r["arrays"] for r in results]
    names = DemoDataset.array_names()
    arrays = {k: np.concatenate([p[k] for p in parts]) for k in names}
    return DemoDataset(**arrays, metadata=metadata)


# ------------------------------------------------------------------------------------------------
# 4. generation

def _range_pair(name: str, value, lo_bound: float) -> tuple[float, float]:
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a pair (low, high), got {value!r}") from None
    lo, hi = _checks.real(f"{name}[0]", lo), _checks.real(f"{name}[1]", hi)
    if not lo_bound <= lo <= hi:
        raise ValueError(f"{name} must satisfy {lo_bound} <= low <= high, got ({lo}, {hi})")
    return lo, hi


def _probe_controller(controller) -> None:
    """Call a copy of the controller once on a resting observation: a NaN command is a clear error
    before any simulation runs (other failures show up per episode)."""
    probe = copy_of(controller, "every grasp starts from a copy: make it copyable (e.g. __deepcopy__)")
    try:
        probe.reset(mu=0.5, preload=0.4, mass=0.1, object_id=0)
        u = float(probe(Observation(frame_index=0, time=0.0, f_mer_n=0.4, f_mer_t=0.0, grasp_force=0.4,
                                    load_force=0.0, contact_factor=1.0, command=0.4)))
    except Exception:  # e.g. a controller that needs the tactile fields: judged per episode
        return
    if not math.isfinite(u):
        raise ValueError(f"controller returned a non-finite grasp-force command ({u}) on a resting "
                         f"observation; a controller must return a finite force in N")


#: run_episode keywords that every demonstration grasp sets itself
_DEMO_SETS = ("obj", "controller", "preload", "seed", "grasp_offset", "record_frames", "max_load_time",
              "lift_time")


def _check_demo_episode_kwargs(objs, kwargs: dict, preload_range, load_time, lift_time) -> None:
    """Before any grasp: ``episode_kwargs`` names a keyword of run_episode/GraspWorld that the
    demonstrations do not set themselves, and every value is valid for every object at both ends of
    the preload range (``preload`` in (0, ``max_force``])."""
    from ..sim.episode import check_episode_args

    taken = sorted(set(kwargs) & set(_DEMO_SETS))
    if taken:
        raise TypeError(f"episode_kwargs: generate_demos sets {taken} itself (use preload_range=, "
                        f"load_time=, lift_time=, seed=, offset_range=)")
    check_episode_kwargs(kwargs)
    for o in objs:
        for p in preload_range:
            check_episode_args(o, preload=p, max_load_time=load_time[1], lift_time=lift_time, **kwargs)


def _worker_died(executor, tasks: dict, fut, lost: int) -> WorkerDied:
    """The error for a broken pool of :func:`generate_demos`: which task(s) were running in the process
    that died, and how many grasps were lost."""
    crashed = crashed_tasks(executor, [t["slot"] for t in tasks.values()]) \
        if getattr(executor, "_gg_track", None) is not None else {}
    what = []
    for t in tasks.values():
        if t["slot"] in crashed:
            name = f"the friction measurement of object {t['friction']}" if "friction" in t else \
                f"object {t['object_id']} grasp {t['grasp']} (episode {t['episode']})"
            what.append(f"{name}: {crashed[t['slot']][1]}")
    return WorkerDied(f"generate_demos: a worker process died while running {'; '.join(what) or 'a task'}; "
                      f"{lost} grasp(s) had not finished and were lost with the pool; the dataset was "
                      f"discarded (nothing was saved).  A crash is not an exception a task can catch (a "
                      f"segfault in native code, os._exit, the out-of-memory killer): run with workers=1 "
                      f"(--workers 1) to see it")


def _check_dataset_memory(n_objects: int, grasps: int, load_time: float, sensor=None) -> None:
    """ValueError, before any grasp, for a dataset that would not fit the memory limit
    (:func:`gentlegrasp_min._checks.memory`): every grasp keeps up to ``load_time`` s of frames, each
    two float32 fields and the per-frame columns, held twice at the end (the grasps' parts and the
    concatenated arrays)."""
    from ..markers import COLS, ROWS

    markers = sensor.pad.rows * sensor.pad.cols if hasattr(sensor, "pad") else ROWS * COLS
    per_frame = 2 * 3 * 4 * markers + sum(np.dtype(dt).itemsize for dt in FRAME_COLUMNS.values())
    per_grasp = 2 * (math.floor(load_time * _FPS) + 1) * per_frame
    _checks.memory(f"a dataset of {n_objects} object(s) x {grasps:,} grasps", n_objects * grasps * per_grasp,
                   lambda limit: f"grasps_per_object may be at most {limit // (n_objects * per_grasp):,} for "
                                 f"{n_objects} object(s) (about {_checks.nbytes_text(per_grasp)} a grasp)")


def generate_demos(objects, grasps_per_object: int, *, seed: int = 0, workers=1, progress: bool = True,
                   mu: dict | None = None, controller=None, preload_range=(0.3, 0.5),
                   offset_range: float = 3e-3, height_range: float = 5e-3, resample=(1.0, 1.25),
                   load_time=(3.0, 4.0), lift_time: float = 1.0, friction_hold_time: float = 5.0,
                   friction_rtol: float = 0.005,
                   keep_failed: bool = False, episode_kwargs: dict | None = None) -> DemoDataset:
    """Generate a demonstration dataset (paper, section II-B) in the simulator.

    Parameters
    ----------
    objects : a split name (``"train"`` = objects 1-7, the paper's training set), a catalog id, a
        :class:`GraspObject` or a list of ids/objects.
    grasps_per_object : int >= 1 (paper: 100).
    seed : master seed (int >= 0); the dataset is bit-identical for a given seed whatever runs it, on
        workers of the same CPU and OpenBLAS kernel (module docstring, "Seeds").
    workers : 1 (in process), a number of processes, or any ``concurrent.futures.Executor`` (e.g.
        ``client.get_executor()`` of dask.distributed); executors passed in are not shut down.
    progress : a tqdm progress bar (also off with ``TQDM_DISABLE=1``).
    mu : ``{object_id: mu}`` measured friction to use; objects missing from it are measured with
        :func:`measure_friction` (hold ``friction_hold_time`` s, ``friction_rtol``) on the executor.
    controller : the demonstration controller (default ``DemoController()`` with the paper's eq. 14
        parameters); copied for every grasp and reset with the *measured* mu and the drawn preload.
    preload_range : N, preload ~ U[low, high] (paper: 0.3-0.5 N).
    offset_range : m, grasp position along the pad's depth axis ~ U[-offset_range, offset_range]
        (``run_episode``'s ``grasp_offset``).
    height_range : m, grasp height on the object ~ centre + U[-height_range, height_range] (the
        world's ``grasp_height``; it changes the moment a centre-of-mass offset exerts).
    resample : ``(low, high)`` range of the time-resampling speed factor, or None (keep all frames).
    load_time : ``(low, high)`` s, each grasp's load phase lasts U[low, high] (paper: "lifted slowly
        at a speed of 1 mm/s for 3 or 4 seconds"; the steadiness stop is off, ``steady_tol=0``), so
        90-120 load frames as the paper's "90-120 tactile frames".
    lift_time : s of lift at 10 mm/s after the load phase (paper: 1 s); it only decides success, its
        frames are not kept.  Shorter lifts fail heavy objects that leave the ground late (< 5 mm).
    keep_failed : keep frames of failed grasps (default: skip them, with the reason in metadata).
    episode_kwargs : further keyword arguments for ``run_episode`` (e.g. ``noise_sigma``; by default
        every thread gets its own tactile sensor; a ``sensor`` passed here is shared, so do not
        combine it with a thread pool).

    Returns a :class:`DemoDataset`.  Raises ValueError/TypeError for bad input (a dataset too big for
    the memory limit among it, before any grasp), RuntimeError if every episode failed (with the first
    reasons) and :class:`WorkerDied` if a worker process died (naming the grasp it ran; nothing is
    returned).
    """
    objs = resolve_objects(objects)
    grasps = _checks.integer("grasps_per_object", grasps_per_object, 1)
    seed = _checks.integer("seed", seed, 0)
    preload_range = _range_pair("preload_range", preload_range, 1e-9)
    offset_range = _checks.in_range("offset_range", offset_range, 0.0, 0.02)
    if resample is not None:
        resample = _range_pair("resample", resample, 1.0)
    load_time = _range_pair("load_time", load_time, 1.0 / _FPS)
    height_range = _checks.in_range("height_range", height_range, 0.0, 0.02)
    lift_time = _checks.positive("lift_time", lift_time)
    friction_hold_time = _checks.positive("friction_hold_time", friction_hold_time)
    controller = DemoController() if controller is None else controller
    if not is_controller(controller):
        raise not_a_controller(controller)
    _probe_controller(controller)
    if mu is not None and not isinstance(mu, dict):
        raise TypeError(f"mu must be a dict {{object_id: mu}}, got {type(mu).__name__}")
    mu = {} if mu is None else dict(mu)
    for k, v in mu.items():
        if isinstance(k, bool) or not isinstance(k, numbers.Integral):
            raise TypeError(f"mu's keys must be object ids (int), got {k!r} ({type(k).__name__}); "
                            f"e.g. mu={{1: 0.3}}")
        _checks.positive(f"mu[{k}]", v)
    if episode_kwargs is not None and not isinstance(episode_kwargs, dict):
        raise TypeError("episode_kwargs must be a dict")
    _check_demo_episode_kwargs(objs, dict(episode_kwargs or {}), preload_range, load_time, lift_time)
    _check_dataset_memory(len(objs), grasps, load_time[1], (episode_kwargs or {}).get("sensor"))
    params = {"preload_range": preload_range, "offset_range": offset_range, "resample": resample,
              "load_time": load_time, "height_range": height_range, "lift_time": lift_time,
              "keep_failed": bool(keep_failed),
              "episode_kwargs": dict(episode_kwargs or {})}
    if isinstance(workers, numbers.Integral) and not isinstance(workers, bool) and workers > 1 and \
            "sensor" not in params["episode_kwargs"]:
        thread_sensor(params["episode_kwargs"].get("noise_sigma"),
                       params["episode_kwargs"].get("profile"))  # forked workers inherit it
    to_measure = [o for o in objs if o.id not in mu]
    executor, owned = make_executor(workers, tasks=len(to_measure) + len(objs) * grasps)
    from tqdm.auto import tqdm

    measured: dict[int, float] = {}
    results = []
    interrupted = False
    futs: dict = {}
    try:
        with sigterm_interrupts():
            total = len(to_measure) + len(objs) * grasps
            # progress=True leaves tqdm's default, so TQDM_DISABLE=1 still switches the bar off
            bar_kwargs = {} if progress else {"disable": True}
            with tqdm(total=total, desc="demonstrations", unit="task", **bar_kwargs) as bar:
                futs = {}
                for slot, o in enumerate(to_measure):
                    futs[submit(executor, slot, _friction_task, o, _int_seed(np.random.SeedSequence(
                        [seed, o.id, FRICTION_TAG])), friction_hold_time, friction_rtol,
                        params["episode_kwargs"].get("profile"))] = o.id
                for fut in completed(futs):
                    try:
                        measured[futs[fut]] = float(fut.result())
                    except BrokenProcessPool:
                        raise _worker_died(executor, {f: {"slot": i, "friction": o} for i, (f, o) in
                                                      enumerate(futs.items())}, fut, len(objs) * grasps) from None
                    except Exception as exc:
                        raise RuntimeError(f"generate_demos: the friction measurement of object {futs[fut]} "
                                           f"failed ({type(exc).__name__}: {exc}); pass mu={{id: value}} "
                                           f"to skip it") from exc
                    bar.update(1)
                mu_used = {o.id: float(mu.get(o.id, measured.get(o.id, math.nan))) for o in objs}
                futs = {}
                for i, o in enumerate(objs):
                    for g in range(grasps):
                        e = i * grasps + g
                        fut = submit(executor, len(to_measure) + e, _demo_episode_task, o, g, e, seed,
                                      mu_used[o.id], controller, params)
                        futs[fut] = {"object_id": o.id, "grasp": g, "episode": e}
                for fut in completed(futs):
                    try:
                        results.append(fut.result())
                    except BrokenProcessPool:
                        raise _worker_died(executor, {f: dict(k, slot=len(to_measure) + k["episode"])
                                                      for f, k in futs.items()}, fut,
                                           len(objs) * grasps - len(results)) from None
                    except Exception as exc:  # e.g. a controller that does not pickle for the workers
                        results.append({"ok": False, **futs[fut], "reason": f"{type(exc).__name__}: {exc}"})
                    bar.update(1)
    except WorkerDied:
        interrupted = True   # end what is left of the pool now
        raise
    except KeyboardInterrupt as exc:
        interrupted = True
        done = len(results)
        raise RunInterrupted(f"generate_demos interrupted ({str(exc) or 'Ctrl-C'}) after {done} of "
                             f"{len(objs) * grasps} grasps; the workers were ended and the partial "
                             f"dataset was discarded (nothing was saved)") from None
    finally:
        stop_executor(executor, owned, interrupted, futs)
    results.sort(key=lambda r: r["episode"])
    ok = [r for r in results if r["ok"]]
    skipped = [{k: v for k, v in r.items() if k != "ok"} for r in results if not r["ok"]]
    if not ok:
        reasons = "; ".join(f"object {s['object_id']} grasp {s['grasp']}: {s['reason']}" for s in skipped[:3])
        raise RuntimeError(f"generate_demos: every one of the {len(results)} episodes failed ({reasons})")
    metadata = {
        "seed": seed, "package_version": __version__, "objects": [o.id for o in objs],
        "grasps_per_object": grasps, "mu_measured": {str(k): v for k, v in mu_used.items()},
        "mu_true": {str(o.id): o.mu for o in objs},
        "mu_source": {str(o.id): ("given" if o.id in mu else "measured") for o in objs},
        "parameters": {**params, "friction_hold_time": friction_hold_time, "friction_rtol": friction_rtol,
                       "controller": repr(controller), "frames": "load phase only",
                       "target": "command issued after the frame (next frame's grasp force)"},
        "episodes": [r["info"] for r in ok], "skipped": skipped,
    }
    return _concatenate(ok, jsonable(metadata))


def paper_scale_spec() -> dict:
    """The paper-scale set: objects 1-7 (the training split) x 100 grasps (paper: 81,371 frames).

    The issue's "14 objects x 100 grasps" is loose: the paper trains on objects 1-7 only.
    """
    return {"objects": "train", "grasps_per_object": 100}
