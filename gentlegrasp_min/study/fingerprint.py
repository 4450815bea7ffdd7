"""The simulator's fingerprint from its behaviour: a SHA-256 of small seeded demonstration sets.

Hashed: per-episode statistics rounded to fixed quanta (:data:`QUANTUM`: 1 mN for forces, 1e-3 for
ratios, 1 us for times, 0.1 um for marker positions): coarse against the float32 rounding of another
BLAS kernel or CPU, fine against a real change of sensor, world, objects, friction or teacher law.
"""

from __future__ import annotations

import functools
import hashlib

import numpy as np

from ..controllers import ConstantForce
from ..demos import generate_demos
from ..objects import get_object

__all__ = ["simulator_fingerprint", "canonical_sets", "canonical_statistics", "QUANTUM"]

#: the quantum each kind of quantity is rounded to before hashing (SI units)
QUANTUM = {"force": 1e-3, "ratio": 1e-3, "time": 1e-6, "shift": 1e-7}
#: the canonical grasps: the catalog's tea box (a block), soda can (a cylinder), rubber ball (a sphere)
#: and its rubber-coated textured block, whose friction is measured
OBJECTS = (1, 2, 3, 11)
PROFILES = ("ideal", "tac3d")
SEED = 20240611
#: s in the air per trial of the textured block's friction measurement
HOLD_TIME = 0.5
#: the per-frame columns of a demonstration set summarised, with their kind of quantity
COLUMNS = {"target": "force", "grasp_force": "force", "measured_grasp_force": "force",
           "load_force": "force", "f_mer_n": "force", "f_mer_t": "force", "contact_factor": "ratio",
           "stick_ratio": "ratio", "mu_measured": "ratio", "preload": "force", "speed_factor": "ratio",
           "time": "time"}


def canonical_sets():
    """``(label, DemoDataset)`` per sensor profile, made as a study makes them (one grasp per object):
    the paper's teacher (eqs. 12-15) on :data:`OBJECTS` with their true mu but the last one's, which
    the friction procedure measures, and a constant grip of twice F_min on the first."""
    block = get_object(OBJECTS[0])
    true_mu = {i: get_object(i).mu for i in OBJECTS[:-1]}
    for profile in PROFILES:
        run = dict(seed=SEED, workers=1, progress=False, friction_hold_time=HOLD_TIME, mu=true_mu,
                   episode_kwargs={"profile": profile})
        yield f"{profile}/teacher", generate_demos(list(OBJECTS), 1, **run)
        yield f"{profile}/constant", generate_demos([block.id], 1, controller=ConstantForce(
            2.0 * block.minimum_grasp_force), **run)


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
    key of :data:`QUANTUM`, or ``"exact"`` for counts and flags (not for text such as skip reasons)."""
    for label, ds in canonical_sets():
        yield f"{label}/size", "exact", (len(ds), len(ds.metadata.get("skipped", [])))
        for e in np.unique(ds.episode):
            rows = np.flatnonzero(ds.episode == e)
            at = f"{label}/episode{int(e)}"
            yield f"{at}/frames", "exact", (int(ds.object_id[rows[0]]), *ds.frame_index[rows].tolist(),
                                            int(np.sum(ds.slip[rows])))
            for name, kind in COLUMNS.items():
                yield f"{at}/{name}", kind, _column(getattr(ds, name)[rows])
            first = np.asarray(ds.coords[rows[0]], np.float64)
            yield f"{at}/markers", "shift", [*first.mean(axis=(0, 1)), *first.std(axis=(0, 1))]
            for k in (rows[len(rows) // 4], rows[-1]):
                shifts, forces = _field(np.asarray(ds.coords[k], np.float64) - first,
                                        np.asarray(ds.forces[k], np.float64))
                yield f"{at}/frame{int(ds.frame_index[k])}/shift", "shift", shifts
                yield f"{at}/frame{int(ds.frame_index[k])}/force", "force", forces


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
