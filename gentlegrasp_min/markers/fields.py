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
    """``B(r; a)``: Hertz's surface-displacement shape for a contact of radius ``a`` (m^2).

    ``B = (pi / 2) (2 a^2 - r^2)`` inside (``r <= a``) and
    ``B = (2 a^2 - r^2) asin(a / r) + a sqrt(r^2 - a^2)`` outside; continuous with its slope at
    ``r = a``, ``B(0; a) = pi a^2``, decaying like ``4 a^3 / (3 r)``.  ``B(r; 0) = 0``.
    """
    if a <= 0.0:
        return np.zeros_like(r)
    inside = r <= a
    r_out = np.where(inside, a, r)  # keep the outside branch finite where it is not used
    outside = (2 * a * a - r_out**2) * np.arcsin(np.clip(a / r_out, 0.0, 1.0)) + a * np.sqrt(
        np.maximum(r_out**2 - a * a, 0.0))
    return np.where(inside, 0.5 * np.pi * (2 * a * a - r**2), outside)


def hertz_contact_radius(depth: float, radius: float) -> float:
    """Contact radius ``a = sqrt(R d)`` (m) of a sphere of radius ``R`` pressed ``d`` into a half-space.

    Hertz: the surface inside the contact follows the sphere, ``u_z = -(d - r^2 / (2 R))``, and the
    depth is ``d = a^2 / R``.  Taught in notebook 01.
    """
    depth = _checks.non_negative("depth", depth)
    radius = _checks.positive("radius", radius)
    return math.sqrt(radius * depth)


def indentation_field(grid: Any, depth: float, radius: float, center: Sequence[float] = (0.0, 0.0), *,
                      nu: float = 0.5) -> np.ndarray:
    """Displacement field ``(..., rows, cols, 3)`` in m of a spherical indenter pressed into the gel.

    Teaching model: Hertz's frictionless contact of a rigid sphere (radius ``radius`` = R, m) pressed
    ``depth`` = d (m) into an elastic half-space.  The contact radius is ``a = sqrt(R d)``; with
    ``r`` the in-plane distance of the reference marker from ``center`` (x, y in m)

    .. math::

        u_z(r) = -\\frac{d}{\\pi a^2} B(r; a), \\quad
        B = \\tfrac{\\pi}{2}(2a^2 - r^2) \\ (r \\le a), \\quad
        B = (2a^2 - r^2)\\arcsin\\tfrac{a}{r} + a\\sqrt{r^2 - a^2} \\ (r > a),

    so inside the contact ``u_z = -(d - r^2 / (2R))`` (the gel takes the sphere's shape; ``u_z = -d`` at
    the centre) and outside it rises smoothly back to 0 like ``1/r``.  The in-plane part is Hertz's
    radial displacement, ``u_r = -\\frac{2(1-2\\nu)}{3\\pi(1-\\nu)} \\frac{d a}{r}
    [1 - (1 - r^2/a^2)^{3/2}]`` inside and ``[...] = 1`` outside (towards the centre); it vanishes for an
    incompressible gel (``nu = 0.5``, the default; silicone is close to it).

    ``grid`` is a reference marker field ``(..., rows, cols, 3)`` (only x, y are used); the result has its
    shape.  A real gel is a finite layer bonded to a rigid base, so its far field decays faster than the
    half-space's; the FEM of notebook 02 captures that.  Taught in notebook 01.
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
    """In-plane displacement field ``(..., rows, cols, 3)`` in m of a contact dragged sideways.

    The object moves the contact patch (radius ``contact_radius`` = a, m, around ``center``) by
    ``displacement`` = (dx, dy) in m.  Teaching model of an elastic half-space (exact in-plane for
    Poisson's ratio 0, where tangential and normal problems are analogous; the weak anisotropy and the
    tangential-normal coupling of the general Cerruti solution are left out):

    * full stick (``stick_ratio = 1``, default): the whole patch moves with the object,
      ``u = d`` for ``r <= a``, and outside it decays like the rigid flat punch,
      ``u = d (2/pi) asin(a / r)``;
    * partial slip (Cattaneo-Mindlin, ``stick_ratio = c / a`` in ``[0, 1)``): only the central stick
      disc ``r <= c`` moves with the object; in the slip annulus ``c < r <= a`` the gel lags behind
      (the object slides over it), ``u = d [B(r; a) - B(r; c)] / (pi (a^2 - c^2))`` with Hertz's
      profile ``B`` (see :func:`indentation_field`).  ``stick_ratio -> 1`` recovers full stick.

    Slip starts at the edge because the full-stick traction is singular there: this is the
    *incipient slip* the slip cue of :func:`slip_cue` detects.  Taught in notebook 01.
    """
    grid = _checks.field("grid", grid)
    disp = _checks.finite_array("displacement", displacement)
    if disp.shape != (2,):
        raise ValueError(f"displacement must be an in-plane (dx, dy) pair in m, got shape {disp.shape}")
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
    """In-plane displacement field ``(..., rows, cols, 3)`` in m of a contact twisted about z.

    The stuck patch ``r <= a`` (``contact_radius`` = a, m, around ``center``) turns rigidly with the
    object by ``angle`` (rad, counter-clockwise seen from +z): ``u = (Rot(angle) - I)(p - center)``,
    an exact rotation, so distances between stuck markers are preserved.  Outside, each marker turns
    about the centre by the smaller angle of a rigid disc twisted on an elastic half-space
    (Reissner-Sagoci):

    .. math:: \\varphi(r) = \\theta \\, \\tfrac{2}{\\pi}
              \\left[\\arcsin\\tfrac{a}{r} - \\tfrac{a}{r}\\sqrt{1 - a^2/r^2}\\right],

    equal to ``angle`` at ``r = a`` and decaying like ``1/r^3`` (displacement like ``1/r^2``, as for
    a point torque).  Taught in notebook 01.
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
    """Indentation + shear + twist of one contact: the sum of the three fields, ``(..., rows, cols, 3)``.

    For small strains the gel is linear elastic, so the displacements caused by the normal load, the
    tangential load and the torque simply add (superposition).  Our twist is an exact finite rotation
    and the indentation's radial part is not rotated with it, so the sum is exact only to first order
    in the strains; at the sub-millimetre displacements of a gentle grasp the difference is
    negligible.  ``contact_radius`` defaults to the Hertz radius ``sqrt(radius * depth)``; it must be
    given when ``depth`` is 0 but a shear or twist is asked for.  Taught in notebook 01 (the slider).
    """
    grid = _checks.field("grid", grid)
    depth = _checks.non_negative("depth", depth)
    radius = _checks.positive("radius", radius)
    shear_v = _checks.finite_array("shear", shear)
    if shear_v.shape != (2,):
        raise ValueError(f"shear must be an in-plane (dx, dy) pair in m, got shape {shear_v.shape}")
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
    """``field`` plus independent Gaussian noise of standard deviation ``sigma`` (m), a new array.

    ``field`` is a marker field ``(..., rows, cols, 3)`` (positions or displacements); ``sigma`` is one
    value for all axes or three per-axis values ``(sx, sy, sz)`` (stereo depth is usually noisier than
    the in-plane coordinates).  ``seed`` is an int or a ``numpy.random.Generator``; the same seed gives
    bit-identical noise on the same machine and numpy version (numpy's ``Generator`` stream scaled
    and added elementwise: no BLAS product is involved).  Taught in notebook 01.
    """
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
