"""The sensor-profile parameter study (SI units): how one frame's errors move when one assumed or
measured parameter of a profile (gel spread, dome) takes a range of values.  Notebook 04.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _checks
from ..objects import get_object
from ..sim.profiles import get_profile
from ..sim.sensor import TactileSensor

__all__ = ["SWEEP_RANGES", "SWEEP_GRASPS", "sweep_parameter", "reconstruction_error", "fixed_grid_residual"]


def fixed_grid_residual(reading: Any, sensor: Any) -> np.ndarray:
    """``forces - mask(K (coords - grid))`` of one reading, ``(rows, cols, 3)`` N: what a reader who
    assumes one fixed, exactly known reference grid for every frame (the ideal sensor's) gets wrong.
    The grid is the sensor's undeformed surface (``sensor.reference``: flat, or the profile's dome).
    Zero to rounding for the ideal profile; for a sensor that captures its own reference it is
    ``K`` times the reference's error, masked."""
    grid = sensor.reference
    back = (sensor.force_map.stiffness @ (np.asarray(reading.positions) - grid).reshape(-1)).reshape(grid.shape)
    return np.asarray(reading.forces) - back * np.asarray(reading.mask)[..., None]


def reconstruction_error(reading: Any) -> float:
    """Relative error of the reconstructed (unmasked) force field against the true nodal forces,
    ``|f_rec - f_true| / |f_true|`` (Frobenius norms): noise for the ideal sensor, noise plus the
    forward gel's mismatch for a realistic one.  NaN for an idle frame."""
    true = np.asarray(reading.true_forces)
    norm = float(np.linalg.norm(true))
    return float(np.linalg.norm(np.asarray(reading.raw_forces) - true) / norm) if norm > 0 else float("nan")


#: The assumed or measured parameters :func:`sweep_parameter` can move, with a range to show each over
#: (the profile's value inside it).  They act on a single frame; the timing acts on the closed loop
#: (run episodes to see it).
SWEEP_RANGES = {"modulus_spread": (0.0, 0.05, 0.10, 0.20, 0.30),
                "thickness_spread": (0.0, 0.05, 0.10, 0.20, 0.30),
                "dome_radius": (20e-3, 25e-3, 30e-3, 40e-3, 60e-3)}

#: The fixed grasps of :func:`sweep_parameter`: (object id, P in N, Q in N) — a sphere, the grapefruit
#: and a bottle, light and firm.
SWEEP_GRASPS = ((3, 1.0, 0.3), (3, 4.0, 1.5), (10, 2.0, 0.8), (12, 3.0, 1.0))


def sweep_parameter(name: str, values: Any = None, *, profile: Any = "tac3d", sensor_seeds: Any = (0, 1, 2),
                    grasps: Any = SWEEP_GRASPS, seed: int = 0) -> dict:
    """How the frame measures move when one parameter of ``profile`` takes each of ``values``.

    ``name``: a key of :data:`SWEEP_RANGES` (``values`` defaults to its range).  For each value, one
    sensor per ``sensor_seeds`` (its own forward gel) reads every grasp of ``grasps`` (static
    contacts, noise seeded by ``seed``).  Returns ``values`` and, per value, the medians over sensors
    and grasps (``(len(values),)`` arrays) of: ``reconstruction_error`` (:func:`reconstruction_error`),
    ``residual`` (rms N over the contact of :func:`fixed_grid_residual`), ``fmer_n_error``
    (``F_MER,n / P - 1``, eq. 9 against the true load) and ``grasp_force_error`` (eq. 11's
    ``-sum f_z / P - 1``), with each quantity's 25th and 75th percentiles under ``<key>_q25`` /
    ``<key>_q75``."""
    if name not in SWEEP_RANGES:
        raise ValueError(f"name must be one of {sorted(SWEEP_RANGES)} (the timing acts on the closed loop: "
                         f"run episodes to sweep it), got {name!r}")
    values = SWEEP_RANGES[name] if values is None else tuple(values)
    if not values:
        raise ValueError("values must hold at least one value")
    base = get_profile(profile)
    profiles = [base.with_(**{name: v}) for v in values]       # validates every value before work starts
    seeds = [_checks.integer("sensor_seeds", s, minimum=0) for s in sensor_seeds]
    if not seeds:
        raise ValueError("sensor_seeds must hold at least one seed")
    grasps = [(get_object(int(i)), _checks.positive("P", P), _checks.real("Q", Q)) for i, P, Q in grasps]
    keys = ("reconstruction_error", "residual", "fmer_n_error", "grasp_force_error")
    rows = {k: [] for k in keys}
    for prof in profiles:
        got = {k: [] for k in keys}
        for s in seeds:
            sensor = TactileSensor(profile=prof, sensor_seed=s)
            for obj, P, Q in grasps:
                sensor.reset(seed)
                rd = sensor.sense_contact(sensor.contact(obj, P, Q))
                res = fixed_grid_residual(rd, sensor)[rd.mask]
                got["reconstruction_error"].append(reconstruction_error(rd))
                got["residual"].append(float(np.sqrt(np.mean(res ** 2))) if res.size else 0.0)
                got["fmer_n_error"].append(rd.f_mer_n / P - 1.0)
                got["grasp_force_error"].append(rd.grasp_force / P - 1.0)
        for k in keys:
            rows[k].append(np.percentile(got[k], [25, 50, 75]))
    out: dict = {"name": name, "values": np.asarray(values, dtype=float), "profile": base.name}
    for k in keys:
        q = np.asarray(rows[k])
        out[k], out[k + "_q25"], out[k + "_q75"] = q[:, 1], q[:, 0], q[:, 2]
    return out
