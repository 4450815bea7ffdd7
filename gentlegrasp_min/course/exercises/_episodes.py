"""Hand-made :class:`~gentlegrasp_min.sim.episode.Episode` records for the exercise checks.

:func:`toy_episode` builds a real ``Episode`` from the few arrays a check prescribes and fills every
other field consistently, so a student who uses any documented attribute gets no ``AttributeError``.
"""

from __future__ import annotations

import numpy as np

FRAME_RATE = 30.0
G = 9.81


def toy_episode(*, grasp_force, load_force, phase, mu: float = 0.5, f_min: float | None = None,
                command=None, success: bool = True, stop_reason: str | None = None,
                t=None, object_id: int = 0, preload: float = 0.4):
    """A real ``Episode`` with the given per-frame arrays (N; ``phase`` of "load"/"lift").

    ``f_min`` defaults to ``m g / (2 mu)`` for a 0.1 kg object; the mass follows from ``f_min``.
    ``command`` defaults to the grasp force one frame ahead (the actual force lags the command).
    """
    from ...sim.episode import Episode

    fg = np.asarray(grasp_force, dtype=float)
    ft = np.asarray(load_force, dtype=float)
    phase = np.asarray(phase)
    n = len(phase)
    if not (fg.shape == ft.shape == (n,)):
        raise ValueError("toy_episode: grasp_force, load_force and phase must have the same length")
    mu = float(mu)
    f_min = 0.1 * G / (2.0 * mu) if f_min is None else float(f_min)
    command = np.r_[fg[1:], fg[-1:]] if command is None else np.asarray(command, dtype=float)
    t = np.arange(n) / FRAME_RATE if t is None else np.asarray(t, dtype=float)
    lift = np.flatnonzero(phase == "lift")
    load_end = int(lift[0]) if len(lift) else None
    with np.errstate(divide="ignore", invalid="ignore"):
        cf = np.where(fg > 0, 1.0 - np.abs(ft) / (mu * fg), 0.0)
    slip = fg <= np.abs(ft) / mu
    arm = np.where(phase == "lift", 1e-3 * (np.arange(n) - (load_end or 0)), 0.0)
    return Episode(
        object_id=object_id, mu=mu, mass=2.0 * mu * f_min / G, f_min=f_min, preload=preload, seed=0,
        t=t, frame_index=np.arange(n), phase=phase, command=command, grasp_force=fg,
        measured_grasp_force=fg.copy(), load_force=ft, measured_load_force=np.abs(ft),
        normal_force=fg.copy(), tangential_force=ft.copy(), f_mer_n=fg.copy(), f_mer_t=np.abs(ft),
        contact_factor=np.clip(cf, 0.0, 1.0), height=np.clip(arm, 0.0, None), slip=slip,
        stick_ratio=np.sqrt(np.clip(cf, 0.0, 1.0)), arm_height=arm, object_pose=np.zeros((n, 3)),
        pad_positions=np.zeros((n, 2, 2)), coords=None, forces=None, success=bool(success),
        stop_reason=stop_reason or ("completed" if success else "dropped"), load_end_frame=load_end,
        load_end_reason="steady" if load_end is not None else None)
