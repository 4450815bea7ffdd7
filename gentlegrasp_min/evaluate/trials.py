"""Reading one closed-loop trial (Section III-C, Fig. 7): its verdict, its load time, its time in the band.

Functions of an :class:`~gentlegrasp_min.sim.Episode` (SI units: N, s), the reference solutions of
notebook 07's exercises ``07.grasp_verdict``, ``07.load_time`` and ``07.band_fraction``.
"""

from __future__ import annotations

import math

import numpy as np

from .. import _checks
from ..objects.grasp import SAFETY_FACTOR
from ..sim.world import FRAME_RATE

__all__ = ["VERDICTS", "grasp_verdict", "load_time", "band_fraction"]

#: The four verdicts of :func:`grasp_verdict`, from worst to best-but-firm.
VERDICTS = ("dropped", "below F_min", "gentle", "too firm")


def grasp_verdict(episode, factor: float = SAFETY_FACTOR) -> str:
    """The Fig. 7(d) class of one trial.

    ``"dropped"`` when the grasp did not succeed (``episode.success`` False: dropped, not lifted, or the
    controller failed); otherwise the final force held in the lift, ``F = episode.command[-1]`` (the
    last load-phase command), relative to ``F_min = episode.f_min``: ``"below F_min"`` if
    ``F < F_min`` (it held, but with less than the static slip threshold: luck or a short lift),
    ``"gentle"`` if ``F_min <= F <= factor F_min`` (both boundaries inclusive), ``"too firm"`` above.
    ``factor`` >= 1 (the paper's 1.6).  Exercise ``07.grasp_verdict``.
    """
    factor = _checks.in_range("factor", factor, 1.0, math.inf, hi_open=True)
    if not bool(episode.success):
        return "dropped"
    ratio = float(np.asarray(episode.command, dtype=float)[-1]) / float(episode.f_min)
    if ratio < 1.0:
        return "below F_min"
    return "gentle" if ratio <= factor else "too firm"


def load_time(episode) -> float:
    """Duration of the load phase in s: the time of the first lift row minus that of the first row.

    The rows of an episode are camera frames (``episode.t``, s; ``episode.phase`` ``"load"``/``"lift"``)
    and row 0 is the first load frame, so a load phase of ``n`` frames lasts ``n / 30`` s (the 4 s
    timeout is 120 frames).  An episode that stopped during the load phase (a drop or a failing
    controller) has no lift row: its load phase lasted through its last load row, one frame interval
    past that row's time.  0 without load rows.  Exercise ``07.load_time``.
    """
    phase = np.asarray(episode.phase)
    t = np.asarray(episode.t, dtype=float)
    lift = np.flatnonzero(phase == "lift")
    if len(lift):
        return float(t[lift[0]] - t[0])
    load = np.flatnonzero(phase == "load")
    return float(t[load[-1]] - t[0] + 1.0 / FRAME_RATE) if len(load) else 0.0


def band_fraction(episode, factor: float = SAFETY_FACTOR, tol: float = 0.01) -> float:
    """Fraction of the load-phase frames between the two boundaries of Fig. 7(b).

    A frame counts when ``(1 + tol) |F_t| / mu < F_g <= factor F_min`` with ``F_g`` the actual grasp
    force (``episode.grasp_force``) and ``F_t`` the per-pad load force (``episode.load_force``): above
    the stability boundary with the same 1 % tolerance as
    :func:`~gentlegrasp_min.sim.episode.stability_violations` (a slipping pad sits *on* the boundary),
    and not above the safety boundary.  Returns a float in [0, 1] (0 without load-phase frames).
    Exercise ``07.band_fraction``.
    """
    factor = _checks.in_range("factor", factor, 1.0, math.inf, hi_open=True)
    tol = _checks.non_negative("tol", tol)
    load = np.asarray(episode.phase) == "load"
    if not load.any():
        return 0.0
    fg = np.asarray(episode.grasp_force, dtype=float)[load]
    ft = np.abs(np.asarray(episode.load_force, dtype=float)[load])
    inside = (fg > (1.0 + tol) * ft / float(episode.mu)) & (fg <= factor * float(episode.f_min))
    return float(np.mean(inside))
