"""Kinematic displacement fields (m) of an elastic half-space: Hertz indentation, shear, twist, noise.

Teaching models of notebook 01 (closed-form surface displacements, no forces); the FEM of the
finite bonded gel is notebook 02.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from .. import _checks
from .grid import _center, _polar


def _hertz_profile(r: np.ndarray, a: float) -> np.ndarray:
    """Hertz's surface-displacement shape ``B(r; a)`` (m^2) for a contact of radius ``a``:
    ``(pi / 2)(2 a^2 - r^2)`` inside, ``(2 a^2 - r^2) asin(a / r) + a sqrt(r^2 - a^2)`` outside; ``B(r; 0) = 0``.
    """
    if a <= 0.0:
        return np.zeros_like(r)
    inside = r <= a
    r_out = np.where(inside, a, r)  # keep the outside branch finite where it is not used
    outside = (2 * a * a - r_out**2) * np.arcsin(np.clip(a / r_out, 0.0, 1.0)) + a * np.sqrt(
        np.maximum(r_out**2 - a * a, 0.0))
    return np.where(inside, 0.5 * np.pi * (2 * a * a - r**2), outside)


def _in_plane(name: str, value: Any) -> np.ndarray:
    """A validated in-plane displacement ``(dx, dy)`` in m."""
    v = _checks.finite_array(name, value)
    if v.shape != (2,):
        raise ValueError(f"{name} must be an in-plane (dx, dy) pair in m, got shape {v.shape}")
    return v


def hertz_contact_radius(depth: float, radius: float) -> float:
    """Hertz contact radius ``a = sqrt(R d)`` (m) of a sphere of radius ``R`` pressed ``d`` into a half-space."""
    depth = _checks.non_negative("depth", depth)
    radius = _checks.positive("radius", radius)
    return math.sqrt(radius * depth)


def indentation_field(grid: Any, depth: float, radius: float, center: Sequence[float] = (0.0, 0.0), *,
                      nu: float = 0.5) -> np.ndarray:
    """Displacement field ``(..., rows, cols, 3)`` in m of a rigid sphere (radius ``radius`` = R, m)
    pressed ``depth`` = d (m) into an elastic half-space at ``center`` (x, y in m); Hertz, frictionless.

    ``u_z(r) = -d B(r; a) / (pi a^2)`` with ``a = sqrt(R d)`` (:func:`_hertz_profile`): ``-(d - r^2 / 2R)``
    inside the contact, back to 0 like ``1/r`` outside.  The radial part
    ``u_r = -2(1 - 2 nu) / (3 pi (1 - nu)) (d a / r) [1 - (1 - r^2/a^2)^(3/2)]`` (``[...] = 1`` outside)
    vanishes for an incompressible gel (``nu = 0.5``, the default).  ``grid`` is a reference field (x, y used).
    """
    grid = _checks.field("grid", grid)
    depth = _checks.non_negative("depth", depth)
    radius = _checks.positive("radius", radius)
    nu = _checks.in_range("nu", nu, 0.0, 0.5)
    c = _center(center)
    u = np.zeros_like(grid)
    if depth == 0.0:
        return u
    a = math.sqrt(radius * depth)
    d_xy, r = _polar(grid, c)
    u[..., 2] = -depth / (np.pi * a * a) * _hertz_profile(r, a)
    if nu < 0.5:
        k = 2.0 * (1.0 - 2.0 * nu) / (3.0 * np.pi * (1.0 - nu))
        rr = np.maximum(r, 1e-300)
        shape = np.where(r < a, 1.0 - np.clip(1.0 - (r / a) ** 2, 0.0, 1.0) ** 1.5, 1.0)
        u_r = -k * depth * a / rr * shape  # u_r -> 0 linearly as r -> 0
        u[..., :2] = (u_r / rr)[..., None] * d_xy
    return u


def shear_field(grid: Any, displacement: Sequence[float], contact_radius: float,
                center: Sequence[float] = (0.0, 0.0), *, stick_ratio: float = 1.0) -> np.ndarray:
    """In-plane displacement field ``(..., rows, cols, 3)`` in m of a contact of radius
    ``contact_radius`` = a (m) at ``center`` dragged by ``displacement`` = (dx, dy) (m); half-space, nu = 0.

    Full stick (``stick_ratio = 1``): ``u = d`` for ``r <= a``, ``d (2/pi) asin(a / r)`` outside (rigid
    flat punch).  Partial slip (Cattaneo-Mindlin, ``stick_ratio = c / a`` in ``[0, 1)``): the stick disc
    ``r <= c`` moves with the object, ``u = d [B(r; a) - B(r; c)] / (pi (a^2 - c^2))`` with Hertz's ``B``.
    """
    grid = _checks.field("grid", grid)
    disp = _in_plane("displacement", displacement)
    a = _checks.positive("contact_radius", contact_radius)
    s = _checks.in_range("stick_ratio", stick_ratio, 0.0, 1.0)
    _, r = _polar(grid, _center(center))
    if 1.0 - s < 1e-6:  # full stick: the c -> a limit, written out to avoid 0/0
        r_out = np.maximum(r, a)
        g = np.where(r <= a, 1.0, (2.0 / np.pi) * np.arcsin(np.clip(a / r_out, 0.0, 1.0)))
    else:
        c = s * a
        g = (_hertz_profile(r, a) - _hertz_profile(r, c)) / (np.pi * (a * a - c * c))
    u = np.zeros_like(grid)
    u[..., :2] = g[..., None] * disp
    return u


def twist_field(grid: Any, angle: float, contact_radius: float,
                center: Sequence[float] = (0.0, 0.0)) -> np.ndarray:
    """In-plane displacement field ``(..., rows, cols, 3)`` in m of a contact twisted by ``angle`` (rad,
    counter-clockwise seen from +z) about ``center``.

    The stuck patch ``r <= a`` (``contact_radius``, m) rotates rigidly; outside, each marker turns by the
    Reissner-Sagoci angle ``phi(r) = angle (2/pi) [asin(a/r) - (a/r) sqrt(1 - a^2/r^2)]`` (like ``1/r^3``).
    """
    grid = _checks.field("grid", grid)
    theta = _checks.real("angle", angle)
    a = _checks.positive("contact_radius", contact_radius)
    d, r = _polar(grid, _center(center))
    r_out = np.maximum(r, a)
    q = np.clip(a / r_out, 0.0, 1.0)
    phi = np.where(r <= a, theta, theta * (2.0 / np.pi) * (np.arcsin(q) - q * np.sqrt(1.0 - q * q)))
    cs, sn = np.cos(phi), np.sin(phi)
    u = np.zeros_like(grid)
    u[..., 0] = (cs - 1.0) * d[..., 0] - sn * d[..., 1]
    u[..., 1] = sn * d[..., 0] + (cs - 1.0) * d[..., 1]
    return u


def combined_field(grid: Any, *, depth: float = 0.0, radius: float = 10e-3,
                   shear: Sequence[float] = (0.0, 0.0), twist: float = 0.0,
                   center: Sequence[float] = (0.0, 0.0), contact_radius: float | None = None,
                   stick_ratio: float = 1.0, nu: float = 0.5) -> np.ndarray:
    """Indentation + shear + twist of one contact (superposition, exact to first order in the strains),
    ``(..., rows, cols, 3)`` in m.  ``contact_radius`` defaults to the Hertz radius ``sqrt(radius * depth)``
    and must be given (> 0) when ``depth`` is 0 but a shear or twist is set."""
    grid = _checks.field("grid", grid)
    depth = _checks.non_negative("depth", depth)
    radius = _checks.positive("radius", radius)
    shear_v = _in_plane("shear", shear)
    twist = _checks.real("twist", twist)
    if contact_radius is None:
        contact_radius = math.sqrt(radius * depth)
        if contact_radius == 0.0 and (np.any(shear_v != 0.0) or twist != 0.0):
            raise ValueError("contact_radius must be given (> 0) when depth is 0 and shear or twist is set")
    u = indentation_field(grid, depth, radius, center, nu=nu)
    if np.any(shear_v != 0.0):
        u = u + shear_field(grid, shear_v, contact_radius, center, stick_ratio=stick_ratio)
    if twist != 0.0:
        u = u + twist_field(grid, twist, contact_radius, center)
    return u


def add_noise(field: Any, sigma: float | Sequence[float], seed: Any) -> np.ndarray:
    """``field`` plus independent Gaussian noise of std ``sigma`` (m; a scalar or per-axis ``(sx, sy, sz)``),
    a new array.  ``seed`` is an int or a ``numpy.random.Generator``: the same seed, the same noise."""
    f = _checks.field("field", field)
    if np.ndim(sigma) == 0:
        s = np.full(3, _checks.non_negative("sigma", sigma))
    else:
        s = _checks.finite_array("sigma", sigma)
        if s.shape != (3,):
            raise ValueError(f"sigma must be a scalar or a per-axis (3,) array, got shape {s.shape}")
        if np.any(s < 0):
            raise ValueError(f"sigma must be >= 0 on every axis, got {s.tolist()}")
    gen = _checks.rng(seed)
    return f + gen.standard_normal(f.shape) * s
