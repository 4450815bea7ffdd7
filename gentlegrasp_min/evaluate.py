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
"""

from __future__ import annotations

import copy
import math
from concurrent.futures import ProcessPoolExecutor
import numbers
import pickle
import sys
import time as _time
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from . import __version__, _checks
from .control import ConstantForce, Controller, DemoController, Observation
from .grasp import SAFETY_FACTOR
from .objects import GraspObject

__all__ = ["DualCNNController", "OnlineFrictionController", "SlipDetectionController",
           "ring_friction_estimate", "BASELINES", "make_controller", "CONSTANT_FORCE",
           "evaluate_controller", "EvalResult", "compare", "plot_comparison", "ranking",
           "ranking_key", "safety_distance", "trial_seed", "EVAL_TAG"]

#: Extra entropy word of the evaluation trials' seeds (keeps them apart from the demonstrations').
EVAL_TAG = 2 ** 31 - 3
#: The constant-force baseline's force (N): 3 N holds every online and comparison object (their
#: largest F_min is 2.6 N, object 10) — the "just squeeze hard" grasp that is safe but not gentle
#: (up to 6 x F_min on the light cereal-bar box).
CONSTANT_FORCE = 3.0


# ------------------------------------------------------------------------------------------------
# 1. the learned controller

class DualCNNController(Controller):
    """The paper's online force control (Fig. 4b): the Dual-CNN's prediction is the command.

    At every load-phase frame the measured deformed marker positions ``obs.positions`` and the
    reconstructed, contact-masked force field ``obs.forces`` (both ``(20, 20, 3)``, m and N) go through
    the network once (batch 1); its output, the target grasp force of the next frame (N), is the
    command, clipped to ``[0, max_force]`` when ``max_force`` is given (only to ``>= 0`` otherwise: a
    negative force is not a command).  The controller has no state across frames (the network sees one
    frame, section II-C).

    Parameters
    ----------
    model : a trained :class:`~gentlegrasp_min.model.TactileCNN` (default
        :func:`~gentlegrasp_min.model.load_pretrained`).  Validated once here; every frame then runs
        the normalisation and the forward pass without re-validation, under ``torch.inference_mode``,
        in eval mode.
    max_force : N, optional upper clip of the command.

    threads : torch intra-op threads for the per-frame inference (default 1), set process-wide by
        :meth:`reset` when different (``torch.set_num_threads``; None leaves torch alone): torch's pool
        runs batch-1 inference 20x *slower* than one thread on a loaded 2-core machine
        (``gentlegrasp_min.model``).  :func:`evaluate_controller` restores the previous count after
        its sweep; :func:`~gentlegrasp_min.model.train` sets its own.
    Copies (``copy.deepcopy``, one per trial) share the read-only network; the controller pickles
    (process workers get their own copy of the network).
    """

    name = "dual_cnn"

    def __init__(self, model=None, *, max_force: float | None = None, threads: int | None = 1):
        from .model import TactileCNN, load_pretrained

        model = load_pretrained() if model is None else model
        if not isinstance(model, TactileCNN):
            raise TypeError(f"model must be a trained gentlegrasp_min.model.TactileCNN, got {type(model).__name__}")
        norm = model.normaliser
        if norm is None:
            raise ValueError("model has no fitted normaliser: train() it or load a saved model")
        self.model = model.eval()
        self.max_force = None if max_force is None else _checks.positive("max_force", max_force)
        self.threads = None if threads is None else _checks.integer("threads", threads, 1)
        self._prepare_constants()
        self.last_target = math.nan

    def _prepare_constants(self) -> None:
        norm = self.model.normaliser
        self._off = np.ascontiguousarray(norm.coord_offset, dtype=np.float64)
        self._cscale = np.asarray(norm.coord_scale, dtype=np.float64)
        self._fscale = np.asarray(norm.force_scale, dtype=np.float64)
        self._thr = float(norm.force_threshold)
        self._tmean, self._tstd = float(norm.target_mean), float(norm.target_std)
        self._uses_coords, self._uses_forces = self.model.uses_coords, self.model.uses_forces
        self._shape = (self.model.config.rows, self.model.config.cols, 3)

    def reset(self, **episode_info: Any) -> None:
        super().reset(**episode_info)
        self.last_target = math.nan
        if self.threads is not None:
            import torch

            if torch.get_num_threads() != self.threads:
                torch.set_num_threads(self.threads)

    def predict(self, positions: np.ndarray, forces: np.ndarray) -> float:
        """The network's target (N) for one frame: ``positions``/``forces`` ``(rows, cols, 3)``.

        The same numbers as ``model.predict(positions, forces)[0]`` (the same float32 inputs and
        network), without its per-call validation."""
        import torch

        with torch.inference_mode():
            xc = xf = None
            if self._uses_coords:
                c = (positions - self._off) / self._cscale
                xc = torch.from_numpy(np.ascontiguousarray(c.transpose(2, 0, 1)[None], dtype=np.float32))
            if self._uses_forces:
                f = forces
                if self._thr > 0:
                    f = np.where((np.abs(f[..., 2]) > self._thr)[..., None], f, 0.0)
                f = f / self._fscale
                xf = torch.from_numpy(np.ascontiguousarray(f.transpose(2, 0, 1)[None], dtype=np.float32))
            z = float(self.model(xc, xf)[0])
        return z * self._tstd + self._tmean

    def __call__(self, obs: Observation) -> float:
        flds = obs.fields()
        if flds is None:
            raise ValueError("DualCNNController needs the tactile fields (obs.forces and obs.positions)")
        forces, positions = flds
        if positions.shape != self._shape or forces.shape != self._shape:
            raise ValueError(f"obs fields must have shape {self._shape}, got {positions.shape} and {forces.shape}")
        u = self.predict(positions, forces)
        self.last_target = u
        u = max(u, 0.0)
        if self.max_force is not None:
            u = min(u, self.max_force)
        return u

    def __deepcopy__(self, memo):
        new = copy.copy(self)      # shares the read-only network and its constants
        new.__dict__ = dict(self.__dict__)
        new.reset()
        return new

    def __repr__(self) -> str:
        mf = "" if self.max_force is None else f", max_force={self.max_force:g}"
        return f"DualCNNController({type(self.model).__name__}{mf})"


# ------------------------------------------------------------------------------------------------
# 2. baseline [21]: online friction estimation from the incipient-slip annulus

def _boundary(mask: np.ndarray) -> np.ndarray:
    """Markers of ``mask`` with at least one 4-neighbour outside it (or on the grid's edge)."""
    inner = mask.copy()
    inner[1:] &= mask[:-1]
    inner[:-1] &= mask[1:]
    inner[:, 1:] &= mask[:, :-1]
    inner[:, :-1] &= mask[:, 1:]
    inner[0, :] = inner[-1, :] = False
    inner[:, 0] = inner[:, -1] = False
    return mask & ~inner


def ring_friction_estimate(forces, *, edge_fraction: float = 0.5) -> tuple[float, float, int]:
    """Traction ratio of the contact's edge: the friction estimate of the incipient-slip phase.

    Physics (Cattaneo-Mindlin): under a tangential load ``Q < mu P`` the contact splits into a central
    stick zone and a slip zone that grows inward from the edge as ``Q / (mu P)`` rises; in the slip
    zone every element is at its friction limit, ``|f_t| = mu |f_n|``, and the traction points along
    the load.  So over markers inside the slip zone, the norm of the *vector* sum of the tangential
    nodal forces over the sum of the normal ones is mu.

    Estimator (ours): the *edge* = the contact markers (``f_z != 0``: the masked field) whose normal
    force is at most ``edge_fraction`` (default 0.5) of the largest one.  Pressure falls to zero at
    the contact's edge, where slip starts, for all three contact laws: for a Hertz sphere this is the
    annulus ``r > 0.87 a``, for the cylinder's line contact the two bands ``|s| > 0.87 b`` across the
    axis (and not the strip's ends, which stick), for the block the smooth rim.  Then
    ``rho = |Σ_edge f_xy| / Σ_edge |f_z|``.  Summing the *vectors* before taking the norm averages
    the reconstruction noise out: the per-marker ratio ``|f_t| / |f_n|`` (eq. 4) is biased upward by
    it, +10-30 % on the simulator's frames, being a norm of a noisy vector; the edge is chosen by
    pressure, not by the ratio, which would select noise.  If fewer than 3 markers qualify, the
    boundary of the contact region (markers with a neighbour outside it) is used.

    ``rho`` underestimates mu while the stick zone reaches into the edge and equals it once the slip
    zone covers the edge (analytic contacts: exact for ``Q / (mu P) >= 0.6``, 0.7-0.9 x mu at 0.3).
    The global ratio ``g = |Σ f_xy| / Σ |f_z|`` over all contact markers equals ``Q / P``, so
    ``g / rho`` (about ``Q / (mu P)`` once the edge slips, 1 in gross slip) says how far slip has
    spread.

    ``forces`` : ``(rows, cols, 3)`` masked nodal forces (N).  Returns ``(rho, g, n_edge)``;
    ``(nan, nan, 0)`` without contact.  Taught in notebook 07.
    """
    f = np.asarray(forces, dtype=np.float64)
    if f.ndim != 3 or f.shape[-1] != 3:
        raise ValueError(f"forces must be one marker field (rows, cols, 3), got {f.shape}")
    edge_fraction = _checks.in_range("edge_fraction", edge_fraction, 0.0, 1.0, lo_open=True)
    fz = np.abs(f[..., 2])
    mask = fz > 0
    if mask.sum() < 3:
        return math.nan, math.nan, 0
    ring = mask & (fz <= edge_fraction * fz.max())
    if ring.sum() < 3:
        ring = _boundary(mask)
    n = int(ring.sum())
    fzr = float(fz[ring].sum())
    fza = float(fz[mask].sum())
    if n == 0 or fzr <= 0:
        return math.nan, math.nan, n
    rho = math.hypot(float(f[..., 0][ring].sum()), float(f[..., 1][ring].sum())) / fzr
    g = math.hypot(float(f[..., 0][mask].sum()), float(f[..., 1][mask].sum())) / fza
    return rho, g, n


class OnlineFrictionController(Controller):
    """Baseline of the paper's Fig. 8(c), after [21]: estimate mu online, then ``beta F_t / mu_hat``.

    The paper's part: "plans the force by estimating the friction coefficient online during the
    incipient slip, according to [21] (with a preload force of 0.5 N)" — hold the preload while the
    load builds up and the slip annulus grows, estimate mu, then command the force that carries the
    measured load with a safety factor, ``F = beta F_t / mu_hat``.

    Our part (the paper gives no details of [21]'s estimator):

    * the estimate of every frame is :func:`ring_friction_estimate` (traction ratio of the contact's
      outer ring); it is *ready* when the slip has spread far enough that the ring is inside the slip
      annulus: ``g / rho >= ready_ratio`` (default 0.8, ``Q / (mu P)`` about 0.8) with a measured load
      of at least ``min_load`` N, on ``confirm`` consecutive frames; ``mu_hat`` is then the median of
      those frames' ``rho`` and is frozen (after the force rises the annulus shrinks and the estimate
      would drift low);
    * before that the command is the preload; after it, ``max(preload, beta max_k F_t^k / mu_hat)``
      with ``F_t`` the measured load force (``obs.load_force``, ``|Σ f_xy|``) and its running maximum,
      as eq. 12 uses one, and at most ``max_force``;
    * if the estimate is never ready (a light object whose weight stays far under ``mu x preload``),
      the preload is held: that is what the method does when the incipient slip is too small to fit.

    Attributes after an episode: ``mu_hat`` (nan if never ready), ``ready_frame``, ``history`` (the
    ``(rho, g)`` of every frame).  Known weakness (reported, not tuned away): the estimate needs the
    object to come close to gross slip at the preload, so heavy objects slip (below the stability
    boundary) before the force rises, and the estimate is biased low/high by a few per cent.
    """

    name = "online_friction"

    def __init__(self, *, preload: float = 0.5, beta: float = 1.3, ready_ratio: float = 0.8,
                 confirm: int = 2, min_load: float = 0.05, max_force: float = 20.0):
        self.preload = _checks.positive("preload", preload)
        self.beta = _checks.positive("beta", beta)
        self.ready_ratio = _checks.in_range("ready_ratio", ready_ratio, 0.0, 1.0, lo_open=True)
        self.confirm = _checks.integer("confirm", confirm, 1)
        self.min_load = _checks.non_negative("min_load", min_load)
        self.max_force = _checks.positive("max_force", max_force)
        if self.max_force < self.preload:
            raise ValueError(f"max_force must be >= preload, got {self.max_force} < {self.preload}")
        self.reset()

    def reset(self, **episode_info: Any) -> None:
        super().reset(**episode_info)
        self._preload = self.preload
        self.mu_hat = math.nan
        self.ready_frame: int | None = None
        self.history: list[tuple[float, float]] = []
        self._streak: list[float] = []
        self._ft_max = 0.0

    def __call__(self, obs: Observation) -> float:
        flds = obs.fields()
        if flds is None:
            raise ValueError("OnlineFrictionController needs the tactile force field (obs.forces)")
        forces = flds[0]
        load = obs.load_force
        if load is None:
            load = math.hypot(float(forces[..., 0].sum()), float(forces[..., 1].sum()))
        load = float(load)
        self._ft_max = max(self._ft_max, load)
        if self.ready_frame is None:
            rho, g, _ = ring_friction_estimate(forces)
            self.history.append((rho, g))
            ok = (math.isfinite(rho) and rho > 0 and load >= self.min_load
                  and g / rho >= self.ready_ratio)
            self._streak = self._streak + [rho] if ok else []
            if len(self._streak) >= self.confirm:
                self.mu_hat = float(np.median(self._streak))
                self.ready_frame = int(obs.frame_index)
        if self.ready_frame is None:
            return self._preload
        u = self.beta * self._ft_max / self.mu_hat
        return min(max(u, self._preload), self.max_force)

    def __repr__(self) -> str:
        return (f"OnlineFrictionController(preload={self.preload:g}, beta={self.beta:g}, "
                f"ready_ratio={self.ready_ratio:g})")


# ------------------------------------------------------------------------------------------------
# 3. slip-detection baseline

class SlipDetectionController(Controller):
    """Baseline of the paper's Fig. 8(d): raise the force by a fixed ``step`` whenever slip is seen.

    Slip cue (ours, after the marker-field detectors the paper cites [19], [20]):
    :func:`gentlegrasp_min.markers.slip_cue` — the RMS of the marker motion on the contact patch that
    no rigid motion explains — between a *reference* frame and the current one.  Under stick the patch
    moves with the object as one body (cue ~ the camera noise, about 5-8 µm with 3 µm noise); when the
    slip annulus spreads, the edge lags behind the stuck centre and the cue grows (measured on the
    grapefruit at constant force: 11 µm at ``Q/(mu P)`` = 0.56, 20 µm at 0.72, 32 µm at 0.89).  The
    reference is the first frame (just after the preload) and is taken again ``settle`` frames after
    every step (a new grasp force changes the indentation, which the cue would read as slip), so the
    cue measures slip since the last step.

    Law: preload until the cue exceeds ``threshold`` (m), then ``command += step`` (N) and wait
    ``settle`` frames for the gripper to follow before the new reference; at most ``max_force``.
    No knowledge of the object is used, so the step is the same for a 50 g and a 400 g object (the
    paper's point: too small a step lets it slip, too large overshoots the safety boundary).
    """

    name = "slip_detection"

    def __init__(self, *, step: float = 0.3, threshold: float = 10e-6, settle: int = 3,
                 preload: float = 0.4, max_force: float = 20.0):
        self.step = _checks.positive("step", step)
        self.threshold = _checks.positive("threshold", threshold)
        self.settle = _checks.integer("settle", settle, 0)
        self.preload = _checks.positive("preload", preload)
        self.max_force = _checks.positive("max_force", max_force)
        self.reset()

    def reset(self, **episode_info: Any) -> None:
        super().reset(**episode_info)
        self._command = _checks.positive("preload", episode_info.get("preload", self.preload))
        self._ref: np.ndarray | None = None
        self._wait = 0
        self.steps: list[int] = []
        self.last_cue = math.nan

    def slip_cue(self, positions: np.ndarray, forces: np.ndarray) -> float:
        """The cue (m) of this frame against the reference (nan without one or without contact)."""
        from .markers import slip_cue

        mask = forces[..., 2] != 0
        if self._ref is None or mask.sum() < 3:
            return math.nan
        try:
            return float(slip_cue(self._ref, positions, mask))
        except ValueError:  # collinear contact markers: no rigid motion to fit
            return math.nan

    def __call__(self, obs: Observation) -> float:
        flds = obs.fields()
        if flds is None:
            raise ValueError("SlipDetectionController needs the tactile fields (obs.forces and obs.positions)")
        forces, positions = flds
        if self._wait > 0:
            self._wait -= 1
            if self._wait == 0:
                self._ref = np.array(positions, dtype=np.float64)
            return self._command
        if self._ref is None:
            self._ref = np.array(positions, dtype=np.float64)
            self.last_cue = 0.0
            return self._command
        cue = self.slip_cue(positions, forces)
        self.last_cue = cue
        if math.isfinite(cue) and cue > self.threshold:
            self._command = min(self._command + self.step, self.max_force)
            self.steps.append(int(obs.frame_index))
            self._ref = None
            self._wait = self.settle
            if self.settle == 0:
                self._ref = np.array(positions, dtype=np.float64)
        return self._command

    def __repr__(self) -> str:
        return (f"SlipDetectionController(step={self.step:g}, threshold={self.threshold:g}, "
                f"settle={self.settle})")


# ------------------------------------------------------------------------------------------------
# 4. the registry

def _oracle(**kw) -> DemoController:
    """The demonstrations' law (eqs. 12-15 with guards) with the *true* mu: ``run_episode`` resets
    every controller with the object's true ``mu``, and ``DemoController`` uses it."""
    return DemoController(**kw)


def _constant(force: float = CONSTANT_FORCE, **kw) -> ConstantForce:
    return ConstantForce(force, **kw)


#: name -> factory of a fresh controller (keywords go to the constructor).
BASELINES: dict[str, Callable[..., Any]] = {
    "dual_cnn": DualCNNController,
    "online_friction": OnlineFrictionController,
    "slip_detection": SlipDetectionController,
    "oracle": _oracle,
    "constant": _constant,
}


def make_controller(name: str, **kw):
    """A fresh controller of the registry :data:`BASELINES` (``"dual_cnn"``, ``"online_friction"``,
    ``"slip_detection"``, ``"oracle"``, ``"constant"``); keywords go to its constructor."""
    if not isinstance(name, str):
        raise TypeError(f"name must be a string, one of {sorted(BASELINES)}, got {type(name).__name__}")
    if name not in BASELINES:
        raise ValueError(f"unknown controller {name!r}; known: {sorted(BASELINES)}")
    return BASELINES[name](**kw)


# ------------------------------------------------------------------------------------------------
# 5. the evaluation sweep

def trial_seed(seed: int, object_id: int, trial: int) -> np.random.SeedSequence:
    """The independent seed of evaluation trial ``trial`` of ``object_id`` under the master ``seed``
    (``SeedSequence([seed, object_id, trial, EVAL_TAG])``: never a demonstration's seed)."""
    return np.random.SeedSequence([_checks.integer("seed", seed, 0), _checks.integer("object_id", object_id, 0),
                                   _checks.integer("trial", trial, 0), EVAL_TAG])


def _is_controller(c) -> bool:
    """An instance with ``reset`` and ``__call__`` (a class is a factory, not a controller)."""
    return not isinstance(c, type) and callable(c) and callable(getattr(c, "reset", None))


def _controller_for_trial(spec):
    """A fresh controller: a deep copy of an instance, or a factory's product."""
    if _is_controller(spec):
        return copy.deepcopy(spec)
    made = spec()
    if not _is_controller(made):
        raise TypeError(f"the controller factory returned {type(made).__name__}, not a controller "
                        f"(reset(**info) + __call__(obs))")
    return made


_TRACE_KEYS = ("t", "phase", "command", "grasp_force", "load_force")


def _run_trial(spec, object_id: int, trial: int, seed: int, params: dict) -> dict:
    """One evaluation grasp; never raises (a failure is a failed record with its reason)."""
    from .demos import _int_seed, _thread_sensor
    from .objects import get_object
    from .sim.episode import run_episode, stability_violations
    from .trials import load_time

    obj = get_object(object_id)
    ss = trial_seed(seed, object_id, trial)
    gen = np.random.default_rng(ss)
    off = params["offset_range"]
    grasp_offset = float(gen.uniform(-off, off)) if off > 0 else 0.0
    dh = params["height_range"]
    grasp_height = obj.height / 2.0 + (float(gen.uniform(-dh, dh)) if dh > 0 else 0.0)
    ep_seed = int(gen.integers(0, 2 ** 63 - 1))
    rec = dict(object_id=object_id, trial=trial, seed=ep_seed, grasp_offset=grasp_offset,
               grasp_height=grasp_height, success=False, stop_reason="", final_force=math.nan,
               f_min=obj.minimum_grasp_force, mu=obj.mu, final_ratio=math.nan,
               below_stability_fraction=math.nan, load_time_s=math.nan, peak_force=math.nan,
               peak_overshoot=math.nan, peak_ratio=math.nan, slip_frames=0, frames=0,
               load_end_reason=None, controller_error=False, failure="")
    trace = None
    try:
        ctrl = _controller_for_trial(spec)
        kwargs = dict(params["episode_kwargs"])
        kwargs.setdefault("grasp_height", grasp_height)
        if "sensor" not in kwargs:
            kwargs["sensor"] = _thread_sensor(kwargs.pop("noise_sigma", None))
        preload = kwargs.pop("preload", None)
        if preload is None:
            p = getattr(ctrl, "preload", None)
            preload = float(p) if isinstance(p, numbers.Real) and not isinstance(p, bool) and p > 0 else 0.4
        ep = run_episode(obj, ctrl, preload=preload, seed=ep_seed, grasp_offset=grasp_offset, **kwargs)
    except Exception as exc:  # noqa: BLE001 - recorded, the sweep goes on
        rec.update(stop_reason=f"trial raised {type(exc).__name__}: {exc}", controller_error=True)
        rec["failure"] = rec["stop_reason"]
        return {"record": rec, "trace": None}
    final = ep.final_force
    peak = float(np.nanmax(ep.grasp_force)) if len(ep) else math.nan
    rec.update(success=bool(ep.success), stop_reason=str(ep.stop_reason), final_force=final,
               final_ratio=final / ep.f_min, below_stability_fraction=stability_violations(ep),
               load_time_s=load_time(ep), peak_force=peak, failure=_failure(ep),
               peak_overshoot=peak / final if final > 0 else math.inf,
               peak_ratio=peak / ep.f_min, slip_frames=int(ep.slip.sum()), frames=len(ep),
               load_end_reason=ep.load_end_reason, preload=float(preload),
               controller_error=ep.stop_reason.startswith("controller"))
    mu_hat = getattr(ctrl, "mu_hat", None)
    if isinstance(mu_hat, float):
        rec["mu_hat"] = mu_hat
    if params["keep_traces"]:
        trace = {k: np.asarray(getattr(ep, k)).copy() for k in _TRACE_KEYS}
        trace["command"] = trace["command"].astype(np.float64)
        trace["f_min"], trace["mu"], trace["object_id"], trace["trial"] = ep.f_min, ep.mu, object_id, trial
    return {"record": rec, "trace": trace}


#: controllers handed to forked workers by inheritance (token -> controller), see evaluate_controller
_SHARED: dict[int, Any] = {}


@dataclass(frozen=True)
class _Shared:
    token: int


def _share(controller) -> int:
    token = id(controller) ^ int(_time.perf_counter_ns())
    _SHARED[token] = controller
    return token


def _failure(ep) -> str:
    """Why a grasp failed, in words ("" for a success)."""
    if ep.success:
        return ""
    if ep.stop_reason != "completed":
        return ep.stop_reason
    h = float(ep.height[-1])
    if ep.slip.any() and h < ep.params.get("success_height", 5e-3):
        return (f"slipped: {int(ep.slip.sum())} slip frames, the object ended {h * 1e3:.1f} mm above the "
                f"ground (needs {ep.params.get('success_height', 5e-3) * 1e3:g} mm)")
    if h < ep.params.get("success_height", 5e-3):
        return f"not lifted: the object ended {h * 1e3:.1f} mm above the ground"
    return "lost contact with a pad"


def _trial_batch(spec, jobs: list, seed: int, params: dict) -> list[dict]:
    """Run several trials in one task, one torch thread (restored after)."""
    import torch

    if isinstance(spec, _Shared):
        spec = _SHARED[spec.token]

    prev = torch.get_num_threads()
    if prev != 1:
        torch.set_num_threads(1)
    try:
        return [dict(_run_trial(spec, oid, trial, seed, params), key=(i, trial)) for i, oid, trial in jobs]
    finally:
        if prev != 1:
            torch.set_num_threads(prev)


def _resolve_eval_objects(objects) -> list[GraspObject]:
    from .demos import _resolve_objects

    if isinstance(objects, str):
        from .objects import SPLITS

        if objects not in SPLITS:
            raise ValueError(f"objects: unknown group {objects!r}; known: {list(SPLITS)} or ids")
    return _resolve_objects(objects)


def evaluate_controller(controller, objects, trials: int, *, seed: int = 0, workers=1,
                        progress: bool = True, keep_traces: bool = True, offset_range: float = 3e-3,
                        height_range: float = 5e-3, name: str | None = None,
                        **episode_kwargs) -> "EvalResult":
    """Run ``trials`` closed-loop grasps per object with ``controller`` (paper, section III-C).

    Parameters
    ----------
    controller : a controller instance (``reset(**info)`` + ``__call__(obs)``), copied with
        ``copy.deepcopy`` for every trial, or a zero-argument factory called once per trial.  Either
        way every trial starts from a fresh controller, which ``run_episode`` then ``reset``\\ s with
        the episode's information (``mu`` the truth, ``preload``, ``mass``, ``object_id``).  A registry
        name is *not* accepted here (TypeError): use :func:`make_controller` or :func:`compare`.
    objects : a group name (``"online"``, ``"comparison"``, ``"ood"``, ``"train"``), an id, a
        :class:`~gentlegrasp_min.objects.GraspObject` or a list of them.
    trials : grasps per object, >= 1 (paper: 30).
    seed : master seed (int >= 0); trial ``t`` of object ``o`` runs from :func:`trial_seed`, so results
        are bit-identical whatever ``workers`` is.
    workers : 1 (in process), a number of processes, or a ``concurrent.futures.Executor``.
    progress : tqdm bar (off in tests; also off with ``TQDM_DISABLE=1``).
    keep_traces : keep per-trial ``t, phase, command, grasp_force, load_force`` (+ ``f_min``, ``mu``)
        for the plots.
    offset_range, height_range : m, grasp position randomisation as the demonstrations': along the
        pad's depth ~ U[-offset_range, offset_range], on the object's height ~ centre + U[-h, h].
    name : label of the result (default: the controller's ``name`` attribute or class name).
    episode_kwargs : go to :func:`~gentlegrasp_min.sim.run_episode`.  Defaults here:
        ``record_frames=False`` and ``sense_lift=False`` (the paper's sensor is off in the lift); the
        preload is the controller's ``preload`` attribute if it has one (0.5 N for the online-friction
        baseline), else 0.4 N, unless ``preload=`` is given.

    One failing trial (the controller raises or returns NaN/negative: ``stop_reason`` says so; or the
    trial itself raised) is a failed record, the sweep goes on.  Bad input raises: TypeError for a
    non-controller, ValueError for ``trials < 1`` or an unknown object.
    """
    from .demos import _completed, _executor

    if isinstance(controller, str):
        raise TypeError(f"controller must be a controller instance or a factory, got the string "
                        f"{controller!r}; use make_controller({controller!r}) for a registry name")
    if not callable(controller):
        raise TypeError(f"controller must have reset(**episode_info) and __call__(obs) -> float, or be a "
                        f"zero-argument factory of one; got {type(controller).__name__}")
    trials = _checks.integer("trials", trials, 1)
    seed = _checks.integer("seed", seed, 0)
    objs = _resolve_eval_objects(objects)
    offset_range = _checks.in_range("offset_range", offset_range, 0.0, 0.02)
    height_range = _checks.in_range("height_range", height_range, 0.0, 0.02)
    probe = controller
    if not _is_controller(controller):  # a factory: check once that it makes a controller
        probe = controller()
        if not _is_controller(probe):
            raise TypeError(f"controller: the factory returned {type(probe).__name__}, not a controller")
    label = name if name is not None else str(getattr(probe, "name", type(probe).__name__))
    episode_kwargs.setdefault("record_frames", False)
    episode_kwargs.setdefault("sense_lift", False)
    params = {"offset_range": offset_range, "height_range": height_range,
              "keep_traces": bool(keep_traces), "episode_kwargs": dict(episode_kwargs)}
    jobs = [(i, o.id, t) for i, o in enumerate(objs) for t in range(trials)]
    is_int = isinstance(workers, numbers.Integral) and not isinstance(workers, bool)
    multi = not (is_int and workers == 1)
    spec: Any = controller
    token = None
    if multi:
        import multiprocessing

        if is_int and sys.platform.startswith("linux") and "fork" in multiprocessing.get_all_start_methods():
            # our own forked pool: the workers inherit the controller (nothing is pickled, so local
            # factories and lambdas work, and a network is not sent with every batch)
            token = _share(controller)
            spec = _Shared(token)
        elif is_int:   # processes without fork: the controller travels by pickle
            try:
                pickle.dumps(controller)
            except Exception as exc:
                raise TypeError(f"controller must pickle to run on {workers} processes ({type(exc).__name__}: "
                                f"{exc}); use a top-level class or workers=1") from None
        elif not is_int and isinstance(workers, ProcessPoolExecutor):
            try:
                pickle.dumps(controller)
            except Exception as exc:
                raise TypeError(f"controller must pickle to run on {workers!r} ({type(exc).__name__}: "
                                f"{exc}); use a top-level class or workers=1") from None
    n_workers = workers if is_int else 4
    n_batches = 1 if not multi else max(1, min(len(jobs), 4 * int(n_workers)))
    batches = [jobs[b::n_batches] for b in range(n_batches)] if multi else [[j] for j in jobs]
    executor, owned = _executor(workers)
    from tqdm.auto import tqdm

    t0 = _time.perf_counter()
    out: list[dict] = []
    torch = sys.modules.get("torch")
    threads = torch.get_num_threads() if torch is not None else None
    try:
        bar_kwargs = {} if progress else {"disable": True}
        with tqdm(total=len(jobs), desc=f"evaluate {label}", unit="trial", **bar_kwargs) as bar:
            futs = {executor.submit(_trial_batch, spec, b, seed, params): b for b in batches}
            for fut in _completed(futs):
                try:
                    res = fut.result()
                except Exception as exc:  # e.g. a worker died: the batch's trials fail, with the reason
                    res = []
                    for i, oid, t in futs[fut]:
                        from .objects import get_object

                        o = get_object(oid)
                        res.append({"key": (i, t), "trace": None, "record": dict(
                            object_id=oid, trial=t, seed=None, success=False,
                            stop_reason=f"worker failed: {type(exc).__name__}: {exc}", final_force=math.nan,
                            f_min=o.minimum_grasp_force, mu=o.mu, final_ratio=math.nan,
                            below_stability_fraction=math.nan, load_time_s=math.nan, peak_force=math.nan,
                            peak_overshoot=math.nan, peak_ratio=math.nan, slip_frames=0, frames=0,
                            load_end_reason=None, controller_error=True,
                            failure=f"worker failed: {type(exc).__name__}: {exc}")})
                out.extend(res)
                bar.update(len(res))
    finally:
        if owned:
            executor.shutdown(wait=True)
        if token is not None:
            _SHARED.pop(token, None)
        torch = sys.modules.get("torch")
        if threads is not None and torch is not None and torch.get_num_threads() != threads:
            torch.set_num_threads(threads)
    out.sort(key=lambda r: r["key"])
    meta = {"controller": label, "controller_repr": repr(controller), "seed": seed, "trials": trials,
            "objects": [o.id for o in objs], "workers": repr(workers) if multi else 1,
            "offset_range": offset_range, "height_range": height_range,
            "episode_kwargs": {k: (v if isinstance(v, (int, float, str, bool, type(None))) else repr(v))
                               for k, v in episode_kwargs.items()},
            "package_version": __version__, "wall_time_s": _time.perf_counter() - t0}
    return EvalResult(name=label, records=[r["record"] for r in out],
                      traces=[r["trace"] for r in out] if keep_traces else None, meta=meta)


# ------------------------------------------------------------------------------------------------
# 6. the result

def safety_distance(ratio: float, lo: float = 1.0, hi: float = SAFETY_FACTOR) -> float:
    """How far a final-force ratio ``F/F_min`` lies outside the gentle band ``[lo, hi]`` (0 inside;
    nan stays nan)."""
    r = float(ratio)
    if math.isnan(r):
        return math.nan
    return max(lo - r, 0.0, r - hi)


def _stats(values) -> dict:
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    if v.size == 0:
        return {"median": math.nan, "q25": math.nan, "q75": math.nan, "iqr": math.nan, "mean": math.nan}
    q25, med, q75 = np.percentile(v, [25, 50, 75])
    return {"median": float(med), "q25": float(q25), "q75": float(q75), "iqr": float(q75 - q25),
            "mean": float(v.mean())}


def _summary(records: list[dict]) -> dict:
    n = len(records)
    ok = [r for r in records if r["success"]]
    ran = [r for r in records if not r.get("controller_error")]
    ratio = _stats(r["final_ratio"] for r in ran)
    load = _stats(r["load_time_s"] for r in ran)
    peak = _stats(r["peak_overshoot"] for r in ran)
    below = _stats(r["below_stability_fraction"] for r in ran)
    within = [1.0 <= r["final_ratio"] <= SAFETY_FACTOR for r in ran]
    dist = _stats(safety_distance(r["final_ratio"]) for r in ran)
    return {
        "trials": n, "successes": len(ok), "success_rate": len(ok) / n if n else math.nan,
        "final_force_ratio_median": ratio["median"], "final_force_ratio_q25": ratio["q25"],
        "final_force_ratio_q75": ratio["q75"], "final_force_ratio_iqr": ratio["iqr"],
        "load_time_median_s": load["median"], "load_time_iqr_s": load["iqr"],
        "below_stability_mean": below["mean"],
        "within_safety_fraction": float(np.mean(within)) if within else math.nan,
        "safety_distance_median": dist["median"],
        "peak_overshoot_median": peak["median"],
        "failures": n - len(ok), "controller_errors": sum(bool(r.get("controller_error")) for r in records),
        "failure_reasons": sorted({r["failure"].split(":")[0] for r in records if not r["success"]}),
    }


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


@dataclass
class EvalResult:
    """Result of :func:`evaluate_controller` (SI units).

    ``records`` — one dict per trial, sorted by (object order, trial): ``object_id``, ``trial``,
    ``seed`` (the episode's), ``grasp_offset``/``grasp_height`` (m), ``success`` (lifted 5 mm, held,
    no drop), ``stop_reason`` (``run_episode``'s), ``failure`` (why it failed, in words: the stop
    reason, ``"slipped: ..."``, ``"not lifted: ..."``; "" for a success), ``final_force`` (N, the command held in the lift), ``f_min``
    (``m g / (2 mu)``), ``final_ratio`` (= final / F_min: 1 slip threshold, 1.6 safety boundary),
    ``below_stability_fraction`` (fraction of load-phase frames with the grasp force at or below the
    stability boundary ``|F_t| / mu``, :func:`~gentlegrasp_min.sim.stability_violations`),
    ``load_time_s`` (duration of the load phase), ``peak_force`` (N, the largest actual grasp force of
    the episode), ``peak_overshoot`` (= peak / final force: 1 when the force never went above what it
    settled at), ``peak_ratio`` (= peak / F_min, compare with 1.6), ``slip_frames`` (macro-slip
    frames), ``frames``, ``load_end_reason``, ``controller_error`` (the controller failed: its
    final force is not a result and is left out of the statistics), ``mu_hat`` for controllers that
    estimate friction.

    ``traces`` — None or one dict per trial (same order): ``t``, ``phase``, ``command``,
    ``grasp_force``, ``load_force`` arrays and ``f_min``, ``mu``, ``object_id``, ``trial``.

    ``meta`` — controller, seed, trials, objects, parameters, package version, wall time.
    """

    name: str
    records: list
    traces: list | None = None
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.records)

    def __repr__(self) -> str:
        o = self.overall()
        return (f"EvalResult({self.name!r}: {o['trials']} trials on objects {self.object_ids}, success "
                f"{o['success_rate']:.0%}, median F/F_min {o['final_force_ratio_median']:.2f})")

    @property
    def object_ids(self) -> list[int]:
        seen: list[int] = []
        for r in self.records:
            if r["object_id"] not in seen:
                seen.append(r["object_id"])
        return seen

    def records_of(self, object_id: int) -> list[dict]:
        return [r for r in self.records if r["object_id"] == object_id]

    def per_object(self) -> dict[int, dict]:
        """``{object_id: summary}``; the summary has ``trials, success_rate, final_force_ratio_median,
        load_time_median_s`` (the keys of report.json's ``online`` block), the quartiles/IQRs,
        ``below_stability_mean``, ``within_safety_fraction`` (final ratio in [1, 1.6]),
        ``safety_distance_median``, ``peak_overshoot_median``, ``failures``, ``controller_errors``,
        ``failure_reasons``.  Statistics of forces and times leave out trials whose controller failed."""
        return {oid: {"object_id": oid, **_summary(self.records_of(oid))} for oid in self.object_ids}

    def overall(self) -> dict:
        """The same summary pooled over every trial, plus ``wall_time_s``."""
        return {**_summary(self.records), "wall_time_s": self.meta.get("wall_time_s", math.nan)}

    def to_dict(self, *, records: bool = True) -> dict:
        """JSON-safe dict (NaN/inf -> None): ``name``, ``meta``, ``per_object`` (string ids),
        ``overall`` and, with ``records``, the per-trial records (no traces)."""
        d = {"name": self.name, "meta": self.meta,
             "per_object": {str(k): v for k, v in self.per_object().items()}, "overall": self.overall()}
        if records:
            d["records"] = self.records
        return _jsonable(d)

    def to_markdown(self) -> str:
        """A markdown table: one row per object and an overall row."""
        head = ("| object | trials | success | F/F_min median [IQR] | in [1, 1.6] | below stability | "
                "load time (s) | peak / final |\n|---|---|---|---|---|---|---|---|\n")

        def row(label, s):
            return (f"| {label} | {s['trials']} | {s['success_rate']:.0%} | {s['final_force_ratio_median']:.2f} "
                    f"[{s['final_force_ratio_q25']:.2f}, {s['final_force_ratio_q75']:.2f}] | "
                    f"{s['within_safety_fraction']:.0%} | {s['below_stability_mean']:.1%} | "
                    f"{s['load_time_median_s']:.2f} | {s['peak_overshoot_median']:.2f} |\n")

        body = "".join(row(str(k), v) for k, v in self.per_object().items())
        return f"**{self.name}**\n\n" + head + body + row("all", self.overall())

    # ---------------------------------------------------------------------------- plots
    def _traces(self) -> list[dict]:
        if not self.traces:
            raise ValueError("this result has no traces: run evaluate_controller(..., keep_traces=True)")
        return [t for t in self.traces if t is not None]

    def _colours(self) -> dict:
        import matplotlib.pyplot as plt

        cmap = plt.get_cmap("tab10")
        return {oid: cmap(i % 10) for i, oid in enumerate(self.object_ids)}

    def plot_force_states(self, ax=None, *, normalise: bool = True, every: int = 1):
        """Fig. 7(b): load-phase force states, one colour per object, one point per frame.

        ``normalise=True`` (default) plots ``F_t / (m g / 2)`` (the fraction of the weight carried by
        one pad) against ``F_g / F_min``: the stability boundary ``F_g = F_t / mu`` is then the
        diagonal and the safety boundary ``1.6 F_min`` the line ``y = 1.6`` for every object.
        ``normalise=False`` plots N with each object's own boundaries.  Failed trials are marked x.
        Returns the axes."""
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(5.5, 4.2))
        col = self._colours()
        every = _checks.integer("every", every, 1)
        recs = {(r["object_id"], r["trial"]): r for r in self.records}
        labelled = set()
        for tr in self._traces():
            oid = tr["object_id"]
            load = tr["phase"] == "load"
            ft, fg = np.abs(tr["load_force"][load])[::every], tr["grasp_force"][load][::every]
            x, y = (ft / (tr["f_min"] * tr["mu"]), fg / tr["f_min"]) if normalise else (ft, fg)
            ok = recs[(oid, tr["trial"])]["success"]
            ax.scatter(x, y, s=4 if ok else 10, color=col[oid], alpha=0.5 if ok else 0.9,
                       marker="o" if ok else "x", label=None if oid in labelled else f"object {oid}",
                       linewidths=0.8)
            labelled.add(oid)
        if normalise:
            xs = np.array([0.0, 1.1])
            ax.plot(xs, xs, "--", color="tab:blue", lw=1.2, label="stability boundary F_g = F_t/μ")
            ax.axhline(SAFETY_FACTOR, ls="--", color="tab:red", lw=1.2, label="safety boundary 1.6 F_min")
            ax.set_xlabel("load force / (m g / 2)")
            ax.set_ylabel("grasp force / F_min")
        else:
            for oid in self.object_ids:
                r = self.records_of(oid)[0]
                xs = np.array([0.0, r["f_min"] * r["mu"] * 1.05])
                ax.plot(xs, xs / r["mu"], "--", color=col[oid], lw=1.0)
                ax.plot(xs, [SAFETY_FACTOR * r["f_min"]] * 2, ":", color=col[oid], lw=1.0)
            ax.set_xlabel("load force F_t (N)")
            ax.set_ylabel("grasp force F_g (N)")
            ax.plot([], [], "k--", lw=1.0, label="stability boundary F_t/μ")
            ax.plot([], [], "k:", lw=1.0, label="safety boundary 1.6 F_min")
        ax.set_title(f"{self.name}: load-phase force states", fontsize=9)
        ax.legend(fontsize=7, loc="upper left", markerscale=2)
        return ax

    def plot_force_curves(self, ax=None, n: int = 4, *, seed: int = 0):
        """Fig. 7(c): force curves of ``n`` trials (drawn reproducibly from ``seed``, objects round
        robin): F-tan (load force), F-target (the command), F-grasp (actual) and F-min against time,
        the stability boundary ``F_t/mu`` dashed and the lift shaded.  ``ax``: None (a new figure
        of ``n`` panels), one Axes (one trial) or a sequence of Axes (one trial each).  Returns the
        array of axes."""
        import matplotlib.pyplot as plt

        n = _checks.integer("n", n, 1)
        if ax is None:
            cols = min(n, 2)
            rows = int(math.ceil(n / cols))
            fig, axs = plt.subplots(rows, cols, figsize=(5.2 * cols, 3.0 * rows), squeeze=False)
            axes = list(axs.ravel())
            for a in axes[n:]:
                a.set_visible(False)
            axes = axes[:n]
        elif hasattr(ax, "plot"):
            axes = [ax]
        else:
            axes = list(np.ravel(ax))
        trs = self._traces()
        gen = np.random.default_rng(seed)
        by_obj = {oid: [t for t in trs if t["object_id"] == oid] for oid in self.object_ids}
        pick = []
        order = [o for o in self.object_ids if by_obj[o]]
        for i in range(len(axes)):
            lst = by_obj[order[i % len(order)]]
            pick.append(lst[int(gen.integers(len(lst)))])
        recs = {(r["object_id"], r["trial"]): r for r in self.records}
        for a, tr in zip(axes, pick):
            _plot_curve(a, tr, recs[(tr["object_id"], tr["trial"])])
        axes[0].legend(fontsize=6, loc="upper left")
        if ax is None:
            axes[0].figure.tight_layout()
        return np.array(axes, dtype=object)

    def plot_final_forces(self, ax=None):
        """Fig. 7(d): final grasp force / F_min per object (box and points; failed trials as x), the
        slip threshold 1 and the safety boundary 1.6 as lines.  Returns the axes."""
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(5.5, 3.4))
        col = self._colours()
        ids = self.object_ids
        data = []
        for i, oid in enumerate(ids):
            rs = [r for r in self.records_of(oid) if not r.get("controller_error")]
            v = np.array([r["final_ratio"] for r in rs], dtype=float)
            data.append(v[np.isfinite(v)])
            ok = np.array([r["success"] for r in rs], dtype=bool)
            jitter = np.random.default_rng(oid).uniform(-0.15, 0.15, len(v))
            ax.scatter(i + jitter[ok], v[ok], s=10, color=col[oid], alpha=0.7, zorder=3)
            if (~ok).any():
                ax.scatter(i + jitter[~ok], v[~ok], s=25, color="k", marker="x", zorder=4)
        ax.boxplot(data, positions=range(len(ids)), widths=0.5, showfliers=False)
        ax.axhline(1.0, color="tab:blue", ls="--", lw=1.0, label="F_min (slip threshold)")
        ax.axhline(SAFETY_FACTOR, color="tab:red", ls="--", lw=1.0, label="safety boundary 1.6 F_min")
        ax.set_xticks(range(len(ids)))
        ax.set_xticklabels([str(i) for i in ids])
        ax.set_xlabel("object")
        ax.set_ylabel("final grasp force / F_min")
        ax.set_title(f"{self.name}: final grasp force", fontsize=9)
        ax.legend(fontsize=7)
        return ax


def _plot_curve(ax, tr: dict, rec: dict, *, title: str | None = None) -> None:
    t = tr["t"]
    lift = np.flatnonzero(tr["phase"] == "lift")
    if len(lift):
        ax.axvspan(t[lift[0]], t[-1], color="0.93", zorder=0)
    ax.plot(t, np.abs(tr["load_force"]), color="tab:gray", lw=1.0, label="F-tan (load)")
    ax.step(t, tr["command"], where="post", color="tab:green", lw=1.0, alpha=0.8, label="F-target (command)")
    ax.plot(t, tr["grasp_force"], color="k", lw=1.4, label="F-grasp (actual)")
    ax.axhline(tr["f_min"], color="tab:purple", lw=0.9, ls=":", label="F-min")
    ax.plot(t, np.abs(tr["load_force"]) / tr["mu"], color="tab:blue", ls="--", lw=1.0,
            label="stability boundary F_t/μ")
    ax.axhline(SAFETY_FACTOR * tr["f_min"], color="tab:red", ls="--", lw=1.0, label="1.6 F_min")
    ok = "ok" if rec["success"] else "FAIL"
    ax.set_title(title or f"object {tr['object_id']} trial {tr['trial']}: {ok}, "
                 f"F/F_min = {rec['final_ratio']:.2f}", fontsize=8)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("force (N)")


# ------------------------------------------------------------------------------------------------
# 7. comparisons

def compare(controllers: Mapping[str, Any], objects, trials: int, **kw) -> dict[str, EvalResult]:
    """:func:`evaluate_controller` for each ``{name: controller}`` (an instance, a factory, or a
    registry name of :data:`BASELINES`), same objects, trials, seed and keywords; returns
    ``{name: EvalResult}`` in the given order (paper, section III-D, Fig. 8)."""
    if not isinstance(controllers, Mapping) or not controllers:
        raise TypeError("controllers must be a non-empty dict {name: controller}")
    out = {}
    for label, c in controllers.items():
        if isinstance(c, str):
            c = make_controller(c)
        out[str(label)] = evaluate_controller(c, objects, trials, name=str(label), **kw)
    return out


def plot_comparison(results: Mapping[str, EvalResult], obj_id: int, axes=None, *, trial: int = 0):
    """Fig. 8: one force-curve panel per method for trial ``trial`` of object ``obj_id``, with the
    stability boundary ``F_t/mu`` (blue dashed) and ``1.6 F_min`` (red dashed).  Returns the axes."""
    import matplotlib.pyplot as plt

    names = list(results)
    if axes is None:
        _, axs = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.2), squeeze=False, sharey=True)
        axes = list(axs.ravel())
    else:
        axes = list(np.ravel(axes))
    if len(axes) < len(names):
        raise ValueError(f"axes: need {len(names)} axes, got {len(axes)}")
    for a, nm in zip(axes, names):
        res = results[nm]
        trs = [t for t in res._traces() if t["object_id"] == obj_id]
        if not trs:
            raise ValueError(f"obj_id: result {nm!r} has no trace of object {obj_id}")
        tr = next((t for t in trs if t["trial"] == trial), trs[0])
        rec = next(r for r in res.records if r["object_id"] == obj_id and r["trial"] == tr["trial"])
        _plot_curve(a, tr, rec, title=f"{nm}: {'ok' if rec['success'] else 'FAIL'}, F/F_min = "
                    f"{rec['final_ratio']:.2f}, load {rec['load_time_s']:.1f} s")
    axes[0].legend(fontsize=6, loc="upper left")
    return np.array(axes, dtype=object)


def ranking_key(row: Mapping) -> tuple:
    """Sort key of :func:`ranking` (smaller ranks first): success rate (higher first), then the
    median distance of the final ratio from the gentle band [1, 1.6] (:func:`safety_distance`, 0
    inside; smaller first), then the median load time (shorter first).  NaN counts as worst."""
    def worst(x, bad):
        return bad if x is None or not math.isfinite(float(x)) else float(x)

    return (-worst(row["success_rate"], -1.0), worst(row["safety_distance_median"], math.inf),
            worst(row["load_time_median_s"], math.inf))


def ranking(results: Mapping[str, EvalResult]) -> list[dict]:
    """Controllers ranked by :func:`ranking_key` on their pooled results: a list of rows
    ``{rank, name, success_rate, final_force_ratio_median, safety_distance_median,
    within_safety_fraction, below_stability_mean, load_time_median_s, trials}``, best first."""
    rows = []
    for nm, res in results.items():
        o = res.overall()
        rows.append({"name": str(nm), "trials": o["trials"], "success_rate": o["success_rate"],
                     "final_force_ratio_median": o["final_force_ratio_median"],
                     "safety_distance_median": o["safety_distance_median"],
                     "within_safety_fraction": o["within_safety_fraction"],
                     "below_stability_mean": o["below_stability_mean"],
                     "load_time_median_s": o["load_time_median_s"]})
    rows.sort(key=ranking_key)
    for i, r in enumerate(rows, 1):
        r["rank"] = i
    return [{"rank": r.pop("rank"), **r} for r in rows]
