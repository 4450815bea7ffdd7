"""The load phase the robot sees: the noise of its measured signal and how long the phase lasts.

The phase ends when the measured ``F_MER,t`` (eqs. 9-10) is steady within 0.2 s; its length is set by
the compliance between pad and object and by that tolerance.
``python -m gentlegrasp_min load-phase`` prints them for both profiles.  Here: the noise of ``F_MER,t``, the
load-phase length per object, and what moves it (the gel, the arm stiffness, the contact threshold).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import _checks
from ..objects.grasp import G
from ..fem import PAPER_THRESHOLD_NEWTON, normal_force_threshold
from ..objects import GraspObject, get_object
from ..sim.profiles import TAC3D, TAC3D_PAD
from ..sim.world import FRAME_RATE, LEFT, GraspWorld

__all__ = ["measure_mer_t_noise", "load_phase_lengths", "load_phase_sensitivity", "threshold_sensitivity",
           "SDK_GEL", "ARM_RANGE", "THRESHOLD_RANGE"]

OBJECTS = tuple(range(1, 17))

#: The gel the vendor's recordings imply (``thickness`` m, ``E`` Pa):
#: :data:`~gentlegrasp_min.sim.profiles.TAC3D_PAD`, fitted by :func:`gentlegrasp_min.study.tac3d.fit_gel`.
SDK_GEL = {"thickness": TAC3D_PAD.thickness, "E": TAC3D_PAD.E}

#: The stated range of the finger/arm stiffness (N/m, :data:`~gentlegrasp_min.sim.world.ARM_STIFFNESS`).
ARM_RANGE = (5.0e3, 1.0e5)

#: N: the contact thresholds (on ``|f_z|``) of :func:`threshold_sensitivity`: the paper's 0.01 mm read
#: as a normal displacement of the measured gel, its 0.01 read in N, and the vendor SDK's 0.020 and 0.030 N.
THRESHOLD_RANGE = (round(normal_force_threshold(TAC3D_PAD), 5), PAPER_THRESHOLD_NEWTON, 0.020, 0.030)


def _objects(objects) -> list[GraspObject]:
    out = []
    for o in objects:
        out.append(o if isinstance(o, GraspObject) else get_object(int(o)))
    if not out:
        raise ValueError("objects: need at least one object")
    return out


def measure_mer_t_noise(profile="ideal", objects=OBJECTS, *, frames: int = 120, grip_ratio: float = 1.5,
                        seed: int = 0) -> dict:
    """The frame-to-frame noise (N) of the measured ``F_MER,t`` on steady frames of ``profile``.

    Each object is held still at a grip of ``grip_ratio * F_min`` with its weight's share ``m g / 2``
    as load (the world's state after seating, with these forces), and the sensor reads ``frames``
    frames of that one contact state (noise only changes).  Per object: ``std(diff(F_MER,t)) /
    sqrt(2)``, the std of a white signal with those frame-to-frame changes.  Returns ``{"profile",
    "per_object": {id: sigma}, "sigma": the largest, "drift": the largest plain std over the frames}``.
    """
    from ..sim.sensor import TactileSensor

    frames = _checks.integer("frames", frames, 3)
    grip_ratio = _checks.positive("grip_ratio", grip_ratio)
    sensor = TactileSensor(profile=profile)
    per, drift = {}, {}
    for obj in _objects(objects):
        state = GraspWorld(obj).state
        P = grip_ratio * obj.minimum_grasp_force
        Q = obj.mass * G / 2.0
        state = dataclasses.replace(state, normal_force=np.array([P, P]), tangential_force=np.array([Q, Q]),
                                    contact=np.array([True, True]), slipping=np.array([False, False]))
        sensor.reset(np.random.default_rng((seed, obj.id)), frames=frames)
        v = np.array([sensor.sense(state, obj, LEFT).f_mer_t for _ in range(frames)])
        per[obj.id] = float(np.std(np.diff(v)) / math.sqrt(2.0))
        drift[obj.id] = float(np.std(v))
    return {"profile": sensor.profile.name, "per_object": per, "sigma": max(per.values()),
            "drift": max(drift.values())}


def load_phase_lengths(objects=OBJECTS, *, profile="ideal", controller=None, seeds=(0,),
                       **episode_kwargs) -> list[dict]:
    """The load-phase length of grasps of ``objects`` under ``profile`` (one row per object and seed).

    ``controller``: default the teacher (:class:`~gentlegrasp_min.control.DemoController`, the policy
    the demonstrations record).  Rows: ``object_id``, ``mass`` (kg), ``seed``, ``load_time`` (s, the
    load rows over 30 Hz; the full ``max_load_time`` when it timed out), ``reason``
    (``"steady"``/``"timeout"``/None when the episode stopped in the load phase), ``lift_off`` (s, the
    first load row the object is off the ground, NaN if it never was), ``success``.
    ``episode_kwargs`` go to :func:`~gentlegrasp_min.sim.run_episode`.
    """
    import copy

    from ..controllers import DemoController
    from ..sim.episode import run_episode

    base = DemoController() if controller is None else controller
    rows = []
    for obj in _objects(objects):
        for seed in seeds:
            ep = run_episode(obj, copy.deepcopy(base), seed=seed, profile=profile, record_frames=False,
                             **episode_kwargs)
            load = ep.load_mask
            n_load = int(load.sum())
            off = np.flatnonzero(load & (ep.height > 1e-4))   # 0.1 mm: off the ground
            rows.append(dict(object_id=obj.id, mass=obj.mass, seed=seed, load_time=n_load / FRAME_RATE,
                             reason=ep.load_end_reason, lift_off=float(ep.t[off[0]]) if len(off) else math.nan,
                             success=bool(ep.success)))
    return rows


def load_phase_sensitivity(objects=(2, 8, 10), *, profile="ideal", seeds=(0,)) -> dict:
    """What moves the load-phase length: the teacher's mean load time (s) over ``objects`` and
    ``seeds``, case by case: ``"nominal"``, ``"sdk_gel"`` (the world's load path through the gel of
    :data:`SDK_GEL`), ``"arm_soft"`` / ``"arm_stiff"`` (the ends of :data:`ARM_RANGE`) and
    ``"measured_gel_sensor"`` (the whole ``tac3d`` profile).  Returns ``{case: {"load_time",
    "success", "rows", "world_kwargs", "profile"}}``; defaults are not changed.
    """
    cases = {"nominal": (profile, {}),
             "sdk_gel": (profile, {"gel_pad": TAC3D_PAD}),
             "arm_soft": (profile, {"arm_stiffness": ARM_RANGE[0]}),
             "arm_stiff": (profile, {"arm_stiffness": ARM_RANGE[1]}),
             "measured_gel_sensor": (TAC3D, {})}
    out = {}
    for name, (prof, kw) in cases.items():
        rows = load_phase_lengths(objects, profile=prof, seeds=seeds, **kw)
        out[name] = {"load_time": float(np.mean([r["load_time"] for r in rows])),
                     "success": float(np.mean([r["success"] for r in rows])), "rows": rows,
                     "world_kwargs": kw, "profile": getattr(prof, "name", prof)}
    return out


def threshold_sensitivity(thresholds=THRESHOLD_RANGE, objects=OBJECTS, *, seeds=(0,),
                          noise_objects=OBJECTS) -> list[dict]:
    """The load phase of the ``tac3d`` sensor over a range of its contact threshold (N, default
    :data:`THRESHOLD_RANGE`): per threshold the noise of its F_MER,t (:func:`measure_mer_t_noise`), the
    steadiness tolerance it gives (:func:`~gentlegrasp_min.sim.protocol.steady_tolerance`) and the
    teacher's grasps with it (:func:`load_phase_lengths`).  Rows ``{"threshold", "sigma" (N),
    "steady_tol" (N), "load_time" (mean s), "success", "held", "grasps", "failed", "rows"}``.
    """
    from ..sim.protocol import steady_tolerance

    thresholds = [_checks.in_range("thresholds[]", t, 0.0, 1.0, lo_open=True) for t in thresholds]
    if not thresholds:
        raise ValueError("thresholds: need at least one threshold")
    objects, noise_objects = _objects(objects), _objects(noise_objects)
    out = []
    for t in thresholds:
        profile = TAC3D.with_(contact_threshold=t)
        sigma = measure_mer_t_noise(profile, noise_objects)["sigma"]
        tol = steady_tolerance(sigma=sigma)
        rows = load_phase_lengths(objects, profile=profile, seeds=seeds, steady_tol=tol)
        held = sum(r["success"] for r in rows)
        out.append({"threshold": t, "sigma": sigma, "steady_tol": tol,
                    "load_time": float(np.mean([r["load_time"] for r in rows])), "success": held / len(rows),
                    "held": held, "grasps": len(rows),
                    "failed": sorted({r["object_id"] for r in rows if not r["success"]}), "rows": rows})
    return out
