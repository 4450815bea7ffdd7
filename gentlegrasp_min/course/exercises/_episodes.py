"""Hand-made :class:`~gentlegrasp_min.sim.episode.Episode` records for the exercise checks.

:func:`toy_episode` builds a real ``Episode`` from the few arrays a check prescribes and fills every
other field consistently, so a student who uses any documented attribute gets no ``AttributeError``;
:func:`simulated_episode` gives realistic ones of both sensors.
"""

from __future__ import annotations

import copy
import functools
import math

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


@functools.lru_cache(maxsize=16)
def _simulated(object_id: int, profile: str, force_ratio: float | None):
    from ...controllers import ConstantForce, DemoController
    from ...objects import get_object
    from ...sim import run_episode

    obj = get_object(object_id)
    ctrl = DemoController() if force_ratio is None else ConstantForce(force_ratio * obj.minimum_grasp_force)
    return run_episode(obj, ctrl, record_frames=False, sense_lift=True, profile=profile)


def simulated_episode(object_id: int, profile: str, force_ratio: float | None = None):
    """A simulated grasp of a catalog object on the sensor ``profile`` by the demonstration law (or a
    constant force of ``force_ratio`` F_min); a fresh copy each time, so a student cannot change it."""
    return copy.deepcopy(_simulated(int(object_id), str(profile), force_ratio))


def with_arrays(episode, **arrays):
    """A copy of ``episode`` with some per-frame arrays replaced by others of the record, by name
    (``grasp_force="command"``): what an answer that reads the wrong array sees."""
    out = copy.deepcopy(episode)
    for target, source in arrays.items():
        setattr(out, target, np.array(getattr(episode, source), dtype=float))
    return out


#: answers that read another array of the record than the one the text names, and what to say
WRONG_ARRAYS = {
    "grasp_force=command": (dict(grasp_force="command"),
                            "episode.command is what the controller asked for; the gripper lags it: use "
                            "the applied force episode.grasp_force"),
    "grasp_force=measured": (dict(grasp_force="measured_grasp_force"),
                             "episode.measured_grasp_force is the sensor's estimate of it: use the applied "
                             "force episode.grasp_force"),
    "load_force=measured": (dict(load_force="measured_load_force"),
                            "episode.measured_load_force is the sensor's estimate; use the world's load "
                            "force episode.load_force"),
}


def wrong_array_hint(reference, episode, got, what: str) -> str:
    """The hint of the one :data:`WRONG_ARRAYS` swap that gives ``got`` through ``reference`` ('' when
    none does, or several do: then the answer does not tell which)."""
    found = []
    for arrays, hint in WRONG_ARRAYS.values():
        if math.isclose(got, reference(with_arrays(episode, **arrays)), rel_tol=1e-9, abs_tol=1e-12):
            swap = ", ".join(f"episode.{v} in place of episode.{k}" for k, v in arrays.items())
            found.append(f"{what}: got {got:.4g}, what {swap} gives: {hint}")
    return found[0] if len(found) == 1 else ""


def check_on_simulated(f, reference, episodes, what: str, *, atol: float = 1e-12) -> None:
    """Compare ``f`` with ``reference`` on :func:`simulated_episode` ``(object_id, profile)`` for each
    of ``episodes``; the first difference whose cause :func:`wrong_array_hint` names is reported, else
    the first difference."""
    from . import as_number, assert_close

    failures = []
    for object_id, profile in episodes:
        ep = simulated_episode(object_id, profile)
        where = f"object {object_id} on the {profile} sensor"
        got = as_number(f(simulated_episode(object_id, profile)), f"{what}({where})")
        want = reference(ep)
        if not math.isclose(got, want, rel_tol=0.0, abs_tol=atol):
            hint = wrong_array_hint(reference, ep, got, where)
            if hint:
                raise AssertionError(hint)
            failures.append((got, want, where))
    for got, want, where in failures[:1]:
        assert_close(got, want, f"{what} of the demonstration grasp of {where}", atol=atol)
