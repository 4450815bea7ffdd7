"""The two numbers of a gentle grasp (N): the slip threshold ``F_min = m g / (2 mu)`` of a two-finger
grasp (Coulomb on both pads), and the paper's gentle band (Fig. 7) between the stability boundary
``F_t / mu`` and the safety boundary ``1.6 F_min``.
"""

from __future__ import annotations

import numpy as np

from .. import _checks

#: Standard gravity, m/s^2.
G = 9.81

#: The paper's safety margin for the upper (safety) boundary, Fig. 7 and Fig. 8.
SAFETY_FACTOR = 1.6


def minimum_grasp_force(mass: float, mu: float, g: float = G) -> float:
    """Slip threshold ``F_min = m g / (2 mu)`` in N for a two-finger grasp (both pads with friction mu).

    ``mass`` in kg (> 0), ``mu`` > 0 (dimensionless), ``g`` in m/s^2 (> 0).
    """
    mass = _checks.positive("mass", mass)
    mu = _checks.positive("mu", mu)
    g = _checks.positive("g", g)
    return mass * g / (2.0 * mu)


def stability_boundary(load_force, mu: float):
    """Lowest grasp force that holds a per-pad tangential load ``load_force`` (N): ``F_t / mu``.

    Scalar or array in, same shape out; loads must be >= 0.
    """
    mu = _checks.positive("mu", mu)
    f = _checks.finite_array("load_force", load_force)
    if np.any(f < 0):
        raise ValueError("load_force must be >= 0 (the magnitude of the per-pad tangential force)")
    out = f / mu
    return float(out) if out.ndim == 0 else out


def safety_boundary(f_min: float, factor: float = SAFETY_FACTOR) -> float:
    """Highest acceptable grasp force ``factor * F_min`` (the paper uses 1.6)."""
    f_min = _checks.positive("f_min", f_min)
    factor = _checks.in_range("factor", factor, 1.0, np.inf, hi_open=True)
    return factor * f_min


def is_gentle(grasp_force, f_min: float, factor: float = SAFETY_FACTOR):
    """True where ``F_min <= grasp_force <= factor * F_min`` (scalar or array)."""
    upper = safety_boundary(f_min, factor)
    f = _checks.finite_array("grasp_force", grasp_force)
    out = (f >= f_min) & (f <= upper)
    return bool(out) if out.ndim == 0 else out
