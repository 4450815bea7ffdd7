"""The baselines of the paper's Fig. 8: a constant force, online friction estimation from the
incipient-slip annulus [21] and slip detection.  Taught in notebook 07."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import _checks
from .._checks import positive
from .protocol import Controller, Observation

__all__ = ["CONSTANT_FORCE", "ConstantForce", "ring_friction_estimate", "OnlineFrictionController",
           "SlipDetectionController"]

#: The constant-force baseline's force (N): 3 N holds every online and comparison object (their
#: largest F_min is 2.6 N, object 10) — the "just squeeze hard" grasp that is safe but not gentle
#: (up to 6 x F_min on the light cereal-bar box).
CONSTANT_FORCE = 3.0


class ConstantForce(Controller):
    """Commands the same grasp force (N) at every frame."""

    name = "constant"

    def __init__(self, force: float):
        self.force = positive("force", force)

    def __call__(self, obs: Observation) -> float:
        return self.force

    def __repr__(self) -> str:
        return f"ConstantForce({self.force:g})"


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
    it, being a norm of a noisy vector; the edge is chosen by pressure, not by the ratio, which would
    select noise.  If fewer than 3 markers qualify, the
    boundary of the contact region (markers with a neighbour outside it) is used.

    ``rho`` underestimates mu while the stick zone reaches into the edge and equals it once the slip
    zone covers the edge.
    The global ratio ``g = |Σ f_xy| / Σ |f_z|`` over all contact markers equals ``Q / P``, so
    ``g / rho`` (about ``Q / (mu P)`` once the edge slips, 1 in gross slip) says how far slip has
    spread.

    **Validity** (:mod:`gentlegrasp_min.study.validity`): the estimate needs the contact's edge on the
    pad.  When the pressure on the pad's outermost markers exceeds ``edge_fraction`` of the peak, the
    contact is wider than the pad (:func:`~gentlegrasp_min.study.validity.max_valid_grip`), the slip
    annulus is off the sensor and what remains at the border sticks: the frame gives
    ``(nan, nan, 0)``.  The grip range where it holds is
    :func:`~gentlegrasp_min.study.validity.valid_grip_range`.

    ``forces`` : ``(rows, cols, 3)`` masked nodal forces (N).  Returns ``(rho, g, n_edge)``;
    ``(nan, nan, 0)`` without contact or with the contact's edge off the pad.  Taught in notebook 07.
    """
    f = np.asarray(forces, dtype=np.float64)
    if f.ndim != 3 or f.shape[-1] != 3:
        raise ValueError(f"forces must be one marker field (rows, cols, 3), got {f.shape}")
    edge_fraction = _checks.in_range("edge_fraction", edge_fraction, 0.0, 1.0, lo_open=True)
    fz = np.abs(f[..., 2])
    mask = fz > 0
    if mask.sum() < 3:
        return math.nan, math.nan, 0
    border = np.zeros_like(mask)
    border[0, :] = border[-1, :] = border[:, 0] = border[:, -1] = True
    if np.any(border & (fz > edge_fraction * fz.max())):
        return math.nan, math.nan, 0            # the contact's edge is off the pad: no slip annulus to see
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

    Parameters: ``preload`` (N, the paper's 0.5), ``beta`` (the safety factor, 1.3: inside the gentle
    band [1, 1.6]), ``ready_ratio`` (0.8), ``confirm`` (3 frames, so that one noisy frame early in the
    ramp does not decide), ``min_load`` (N, 0.05), ``max_force`` (N).

    Attributes after an episode: ``mu_hat`` (nan if never ready), ``ready_frame``, ``history`` (the
    ``(rho, g)`` of every frame until ready).

    ``mu_hat`` tends to be low (the stick zone has not left the edge entirely at ``g / rho = 0.8``):
    the safe side.  By design the force rises only once the slip has spread, so part of the load
    phase is spent at the stability boundary (Fig. 8c's "forces approaching the lower boundary"), and
    the command follows the *left* pad's load, which a pivoting object shares unevenly.
    """

    name = "online_friction"

    def __init__(self, *, preload: float = 0.5, beta: float = 1.3, ready_ratio: float = 0.8,
                 confirm: int = 3, min_load: float = 0.05, max_force: float = 20.0):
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
    moves with the object as one body and the cue is the camera noise of two frames; when the slip
    zone spreads, the edge lags behind the stuck centre and the cue grows.  The default ``threshold``
    sits just above the noise of two frames of the ideal sensor.  The reference is the first frame
    (just after the preload) and is taken again ``settle`` frames after every step (a new grasp force
    changes the indentation, which the cue would read as slip), so the cue measures slip since the
    last step.

    Law: preload until the cue exceeds ``threshold`` (m), then ``command += step`` (N, default 0.3) and
    wait ``settle`` frames (3, the gripper's lag) before the new reference; at most ``max_force``.
    No knowledge of the object is used, so the step is the same for a 60 g and a 420 g object (the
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
        from ..markers import slip_cue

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
