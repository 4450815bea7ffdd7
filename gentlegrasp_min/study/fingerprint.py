"""The simulator's fingerprint from its behaviour: a SHA-256 of a few short, seeded canonical grasps.

Hashed: per-episode statistics rounded to fixed quanta (:data:`QUANTUM`: 1 mN for forces, 1e-3 for
ratios, 0.1 um for heights and poses, 10 nm for marker shifts): coarse against the float32 rounding
of another BLAS kernel or CPU, fine against a real change of sensor, world, objects or teacher law.
"""

from __future__ import annotations

import functools
import hashlib

import numpy as np

from ..controllers import ConstantForce, DemoController, MeasuredMuController
from ..demos import hold_trial
from ..objects import get_object
from ..sim import run_episode

__all__ = ["simulator_fingerprint", "canonical_statistics", "QUANTUM"]

#: the quantum each kind of quantity is rounded to before hashing (SI units)
QUANTUM = {"force": 1e-3, "ratio": 1e-3, "length": 1e-7, "shift": 1e-8}
#: the canonical grasps: the catalog's tea box (a block) and its rubber-coated textured block
OBJECTS = (1, 11)
PROFILES = ("ideal", "tac3d")
SEED = 20240611
#: s, the canonical load (fixed length, as the demonstrations') and lift phases
LOAD_TIME, LIFT_TIME = 0.4, 0.6
#: the rows whose marker fields are summarised
FIELD_ROWS = (3, 11)
#: the per-frame columns summarised, with their kind of quantity
COLUMNS = {"command": "force", "grasp_force": "force", "measured_grasp_force": "force",
           "load_force": "force", "f_mer_n": "force", "f_mer_t": "force", "contact_factor": "ratio",
           "stick_ratio": "ratio", "height": "length"}


def canonical_episodes():
    """``(label, Episode)`` of the canonical grasps under each sensor profile: the paper's teacher
    (eqs. 12-15, the true mu, as the demonstrations run it) on each of :data:`OBJECTS`, and a
    constant grip of twice F_min on the first."""
    for profile in PROFILES:
        run = dict(profile=profile, max_load_time=LOAD_TIME, lift_time=LIFT_TIME, steady_tol=0.0)
        for oid in OBJECTS:
            obj = get_object(oid)
            teacher = MeasuredMuController(DemoController(), obj.mu, scalars=True)
            yield f"{profile}/teacher/{oid}", run_episode(
                obj, teacher, preload=0.4, seed=SEED + oid, grasp_offset=1e-3,
                grasp_height=obj.height / 2 + 1e-3, **run)
        obj = get_object(OBJECTS[0])
        yield f"{profile}/constant/{obj.id}", run_episode(
            obj, ConstantForce(2.0 * obj.minimum_grasp_force), preload=0.4, seed=SEED, **run)


def _column(x) -> list[float]:
    """Mean, index-weighted mean and last value of the finite entries of one per-frame column, and
    how many are finite (all 0 when none is)."""
    x = np.asarray(x, dtype=np.float64)
    k = np.flatnonzero(np.isfinite(x))
    if k.size == 0:
        return [0.0, 0.0, 0.0, 0.0]
    w = k + 1.0
    return [float(np.mean(x[k])), float(np.sum(w * x[k]) / np.sum(w)), float(x[k[-1]]), float(k.size)]


def _field(shift, force) -> tuple[list[float], list[float]]:
    """Summary of one marker field (rows, cols, 3): the mean and root-mean-square marker shift per axis
    (m), and the resultant, the sum of magnitudes and the first moments (along rows, cols) of the
    force (N)."""
    r, c = np.meshgrid(np.arange(force.shape[0]), np.arange(force.shape[1]), indexing="ij")
    mag = np.linalg.norm(force, axis=-1)
    forces = [*force.sum(axis=(0, 1)), mag.sum(), (r * mag).sum() / mag.size, (c * mag).sum() / mag.size]
    shifts = [*shift.mean(axis=(0, 1)), *np.sqrt((shift ** 2).mean(axis=(0, 1)))]
    return shifts, [float(v) for v in forces]


def canonical_statistics():
    """Yield ``(label, kind, values)``: every statistic the fingerprint hashes, in order; ``kind`` a
    key of :data:`QUANTUM`, or ``"exact"`` for outcomes (success, frame counts; not the reasons'
    wording, which is text)."""
    for label, ep in canonical_episodes():
        yield f"{label}/outcome", "exact", (ep.success, ep.load_end_frame, len(ep.t),
                                            int(np.sum(ep.phase == "load")), int(np.sum(ep.slip)))
        for name, kind in COLUMNS.items():
            yield f"{label}/{name}", kind, _column(getattr(ep, name))
        yield f"{label}/pose", "length", _column(ep.object_pose[:, 0]) + _column(ep.object_pose[:, 1])
        for k in FIELD_ROWS:
            shift = np.asarray(ep.coords[k], np.float64) - ep.reference
            shifts, forces = _field(shift, np.asarray(ep.forces[k], np.float64))
            yield f"{label}/row{k}/shift", "shift", shifts
            yield f"{label}/row{k}/force", "force", forces
    obj = get_object(OBJECTS[1])
    for factor in (2.0, 0.8):   # the friction measurement's hold: a grip that holds, one that fails
        trial = hold_trial(obj, factor * obj.minimum_grasp_force, hold_time=0.5, seed=SEED,
                           load_time=LOAD_TIME, lift_time=LIFT_TIME, measure="contact")
        yield f"friction/{factor:g}/outcome", "exact", (trial.held,)
        yield f"friction/{factor:g}/forces", "force", [*trial.normal_force, *trial.tangential_force]
        yield f"friction/{factor:g}/slip", "shift", [trial.slip]


def _quantised(values, kind: str) -> bytes:
    """``values`` as bytes: the ``repr`` of plain Python values for ``"exact"``, else rounded to
    ``QUANTUM[kind]`` as little-endian int64 (NaN and infinities kept apart)."""
    if kind == "exact":
        return repr(tuple(v.item() if isinstance(v, np.generic) else v for v in values)).encode()
    x = np.asarray(values, dtype=np.float64)
    finite = np.isfinite(x)
    q = np.rint(np.where(finite, x, 0.0) / QUANTUM[kind]).astype("<i8")
    return q.tobytes() + np.where(finite, 0, np.where(np.isnan(x), 1, 2)).astype("u1").tobytes()


@functools.lru_cache(maxsize=1)
def simulator_fingerprint() -> str:
    """12 hex digits of a SHA-256 over :func:`canonical_statistics`: the key of every study cache and
    the ``simulator`` field of a study's points, the same for the same behaviour whatever the source."""
    h = hashlib.sha256()
    for label, kind, values in canonical_statistics():
        data = _quantised(values, kind)
        h.update(label.encode() + b"\0" + len(data).to_bytes(8, "little") + data)
    return h.hexdigest()[:12]
