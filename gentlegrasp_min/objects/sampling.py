"""Virtual training objects drawn from documented ranges of household objects (ids from 1000).

The ranges were set without looking at the evaluation objects 8-16: each comes from the source named
beside it, from the simulator's limits, or is labelled as our assumption.
"""

from __future__ import annotations

import math

import numpy as np

from .. import _checks
from .grasp import G
from .graspobject import GraspObject

#: Mass, kg, log-uniform.  Informed by the YCB object set (B. Calli et al., IEEE Robotics & Automation
#: Magazine 22(3):36-52, 2015); the bounds are OUR ASSUMPTION (what a parallel gripper lifts by friction).
VIRTUAL_MASS = (0.03, 0.6)

#: Pad-object friction coefficient, uniform.  ASSUMPTION: a silicone gel pad on dry household
#: surfaces (smooth plastic or glass at the low end, rubber at the high end).
VIRTUAL_MU = (0.3, 1.3)

#: Minimum grasp force ``m g / (2 mu)``, N: a draw outside is redrawn.  ASSUMPTION, from the
#: simulator's limits: below it the 0.4 N preload alone holds the object; above it the demonstration
#: law's commands leave the grips where the contact measures are valid and near the gripper's saturation.
VIRTUAL_MIN_GRASP_FORCE = (0.2, 5.0)

#: Bulk density (kg/m^3) mass / volume of the shape: a draw outside is redrawn.  ASSUMPTION: from a
#: packaged dry good (about 100) to a solid object or a metal-weighted one (2000).
VIRTUAL_DENSITY = (100.0, 2000.0)

#: Probability of each shape.  ASSUMPTION: equal thirds.
VIRTUAL_SHAPES = {"block": 1 / 3, "cylinder": 1 / 3, "sphere": 1 / 3}

#: Sizes (m), uniform, per shape in the order of ``GraspObject.size``.  ASSUMPTION, informed by the
#: YCB set's boxes, cans, bottles and balls (Calli et al. 2015): the width along the grasp axis stays
#: within a parallel gripper's opening (at most 90 mm).
VIRTUAL_SIZE = {
    "block": ((0.03, 0.09), (0.04, 0.20), (0.03, 0.12)),   # width (grasp axis), height, depth
    "cylinder": ((0.015, 0.045), (0.05, 0.20)),            # radius, length (standing upright)
    "sphere": ((0.02, 0.05),),                             # radius: golf ball to softball
}

#: A block's nominal ``curvature_radius`` (m), log-uniform: the catalog's convention for a flat face
#: (>= 0.5 m, ``data/objects.json``'s ``units``); the sensor model treats every block face as flat.
VIRTUAL_BLOCK_CURVATURE_RADIUS = (0.5, 5.0)

#: Centre-of-mass offset as a fraction of the half-extent, uniform in +-(x, y): block/cylinder
#: (along the grasp axis, up); sphere both relative to its radius.  ASSUMPTION (a handle, settled
#: liquid or a weight inside; the sphere's offset stays well inside it).
VIRTUAL_COM_FRACTION = {"block": (0.2, 0.3), "cylinder": (0.2, 0.3), "sphere": (0.2, 0.2)}

#: Surface materials, equally likely: E (Pa, log-uniform), nu (uniform), roughness Ra (m, log-uniform).
#: E and nu: M. F. Ashby, "Materials Selection in Mechanical Design", 4th ed., 2011 (rounded), except
#: paperboard (a box face's effective modulus, OUR ASSUMPTION).  Ra: ASSUMPTION, each finish's order.
VIRTUAL_MATERIALS = {
    "paperboard": {"E": (1e7, 1e8), "nu": (0.25, 0.35), "roughness": (1e-6, 6e-6)},
    "wood": {"E": (1e9, 2e10), "nu": (0.3, 0.4), "roughness": (2e-6, 1e-5)},
    "polymer": {"E": (2e8, 4e9), "nu": (0.35, 0.46), "roughness": (1e-7, 2e-6)},
    "glass or ceramic": {"E": (5e10, 1e11), "nu": (0.2, 0.26), "roughness": (1e-8, 3e-7)},
    "metal": {"E": (6.8e10, 2.1e11), "nu": (0.27, 0.34), "roughness": (1e-7, 1e-6)},
    "rubber": {"E": (1e6, 1e8), "nu": (0.45, 0.49), "roughness": (1e-6, 1e-5)},
}

#: The first id of :func:`sample_objects` (the shipped catalog uses 1-16).
VIRTUAL_FIRST_ID = 1000

_VIRTUAL_STREAM = 0x6A5C1E  # a fixed key that keeps these draws apart from the package's other seeds
_MAX_REDRAWS = 10_000


def _volume(shape: str, size: tuple[float, ...]) -> float:
    if shape == "block":
        return size[0] * size[1] * size[2]
    if shape == "cylinder":
        return math.pi * size[0] ** 2 * size[1]
    return 4.0 / 3.0 * math.pi * size[0] ** 3


def _loguniform(rng, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def _sample_one(seed: int, id: int, split: str | None) -> GraspObject:
    rng = np.random.default_rng([_VIRTUAL_STREAM, seed, id])
    shapes, weights = list(VIRTUAL_SHAPES), list(VIRTUAL_SHAPES.values())
    for _ in range(_MAX_REDRAWS):
        shape = shapes[int(rng.choice(len(shapes), p=weights))]
        size = tuple(float(rng.uniform(lo, hi)) for lo, hi in VIRTUAL_SIZE[shape])
        mass = _loguniform(rng, *VIRTUAL_MASS)
        mu = float(rng.uniform(*VIRTUAL_MU))
        density = mass / _volume(shape, size)
        f_min = mass * G / (2.0 * mu)
        if (VIRTUAL_DENSITY[0] <= density <= VIRTUAL_DENSITY[1]
                and VIRTUAL_MIN_GRASP_FORCE[0] <= f_min <= VIRTUAL_MIN_GRASP_FORCE[1]):
            break
    else:  # pragma: no cover - the ranges overlap widely; this guards a future edit of them
        raise RuntimeError(f"sample_objects: no object within the documented ranges after "
                           f"{_MAX_REDRAWS} draws (seed {seed}, id {id}); check the VIRTUAL_* ranges")
    material = list(VIRTUAL_MATERIALS)[int(rng.integers(len(VIRTUAL_MATERIALS)))]
    props = VIRTUAL_MATERIALS[material]
    E = _loguniform(rng, *props["E"])
    nu = float(rng.uniform(*props["nu"]))
    roughness = _loguniform(rng, *props["roughness"])
    if shape == "block":
        half = (size[0] / 2.0, size[1] / 2.0)
        curvature_radius = _loguniform(rng, *VIRTUAL_BLOCK_CURVATURE_RADIUS)
    elif shape == "cylinder":
        half = (size[0], size[1] / 2.0)
        curvature_radius = size[0]
    else:
        half = (size[0], size[0])
        curvature_radius = size[0]
    fx, fy = VIRTUAL_COM_FRACTION[shape]
    com = (float(rng.uniform(-fx, fx)) * half[0], float(rng.uniform(-fy, fy)) * half[1])
    return GraspObject(
        id=id, name=f"virtual {material} {shape} {id}", shape=shape, mass=mass, mu=mu, size=size,
        curvature_radius=curvature_radius, E=E, nu=nu, roughness=roughness, com_offset=com,
        split=split, notes=f"sample_objects(seed={seed}): {material}, bulk density {density:.0f} kg/m^3, "
                           f"F_min {f_min:.2f} N")


def sample_objects(n: int, seed: int = 0, *, first_id: int = VIRTUAL_FIRST_ID,
                   split: str | None = "virtual") -> tuple[GraspObject, ...]:
    """``n`` virtual training objects with ids ``first_id + i`` (1000, 1001, ...).

    Each draws a shape and size, a mass (log-uniform) and a friction, redrawn together until the bulk
    density lies in :data:`VIRTUAL_DENSITY` and ``F_min = m g / (2 mu)`` in
    :data:`VIRTUAL_MIN_GRASP_FORCE`; then a surface material (E, nu, roughness), a centre-of-mass offset
    and, for a block, a nominal ``curvature_radius``, all from the ``VIRTUAL_*`` ranges.  Object ``id``
    depends only on ``(seed, id)``, so ``sample_objects(10)[:5] == sample_objects(5)``.

    >>> objs = sample_objects(3, seed=0)
    >>> [o.id for o in objs], objs == sample_objects(3, seed=0)
    ([1000, 1001, 1002], True)
    """
    n = _checks.integer("n", n, 0)
    seed = _checks.integer("seed", seed, 0)
    first_id = _checks.integer("first_id", first_id, VIRTUAL_FIRST_ID)
    if split is not None and (not isinstance(split, str) or not split.strip()):
        raise ValueError(f"split must be a non-empty string or None, got {split!r}")
    return tuple(_sample_one(seed, first_id + i, split) for i in range(n))
