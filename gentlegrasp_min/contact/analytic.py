"""Analytic contact on the marker grid: Hertz pressure (sphere, cylinder; a smooth-edged flat block)
and Cattaneo-Mindlin partial-slip traction ``q = mu (p - p*)`` (Ciavarella-Jäger), sampled as nodal
forces by the object on the gel (N, ``f_z = -p dA``) for a load ``P``, ``Q`` (N) and friction ``mu``."""

from __future__ import annotations

import math
from dataclasses import dataclass, field as dc_field

import numpy as np

from .._checks import finite_array, integer, non_negative, positive, real
from .. import plotstyle
from ..markers import marker_grid
from .kernels import (contact_fields, contact_model, default_geometry, grid_geometry,
                      hertz_cylinder_unchecked, hertz_sphere_unchecked)

__all__ = ["ContactResult", "analytic_contact", "effective_modulus", "hertz_sphere", "hertz_cylinder",
           "mindlin_stick_ratio", "hertz_sphere_deflection", "default_grid", "plot_contact",
           "SHAPES", "E_GEL", "NU_GEL", "E_OBJECT", "NU_OBJECT"]

SHAPES = ("sphere", "cylinder", "block")
E_GEL, NU_GEL = 0.3e6, 0.45          # Pa, -  (same as fem.GelPad's defaults)
E_OBJECT, NU_OBJECT = 3.0e9, 0.35     # a rigid-ish plastic object


def default_grid(rows: int = 20, cols: int = 20, pitch: float = 1.0e-3) -> np.ndarray:
    """Reference marker positions ``(rows, cols, 3)`` (m) of the flat pad, centred on the origin
    (:func:`gentlegrasp_min.markers.marker_grid`)."""
    return marker_grid(rows=rows, cols=cols, pitch=pitch)


def effective_modulus(E_gel: float = E_GEL, nu_gel: float = NU_GEL, E_object: float = E_OBJECT,
                      nu_object: float = NU_OBJECT) -> float:
    """Hertz effective modulus ``E* = 1 / ((1 - nu_gel²)/E_gel + (1 - nu_object²)/E_object)`` (Pa)."""
    E_gel = positive("E_gel", E_gel)
    E_object = positive("E_object", E_object)
    nu_gel = real("nu_gel", nu_gel)
    nu_object = real("nu_object", nu_object)
    for name, nu in (("nu_gel", nu_gel), ("nu_object", nu_object)):
        if not -1.0 < nu < 0.5:
            raise ValueError(f"{name} must lie in (-1, 0.5), got {nu}")
    return 1.0 / ((1 - nu_gel ** 2) / E_gel + (1 - nu_object ** 2) / E_object)


def hertz_sphere(P: float, R: float, E_star: float) -> tuple[float, float]:
    """Hertz sphere on a flat: contact radius ``a = (3PR/(4E*))^(1/3)`` (m) and peak pressure
    ``p0 = 3P/(2πa²)`` (Pa) for normal load ``P`` (N), radius ``R`` (m) and effective modulus ``E*``."""
    P, R, E_star = positive("P", P), positive("R", R), positive("E_star", E_star)
    return hertz_sphere_unchecked(P, R, E_star)


def hertz_cylinder(P: float, L: float, R: float, E_star: float) -> tuple[float, float]:
    """Hertz line contact of a cylinder (radius ``R``, length ``L``) on a flat: half-width
    ``b = sqrt(4P'R/(πE*))`` (m) with ``P' = P/L``, and peak pressure ``p0 = 2P'/(πb)`` (Pa)."""
    P, L, R, E_star = positive("P", P), positive("L", L), positive("R", R), positive("E_star", E_star)
    return hertz_cylinder_unchecked(P, L, R, E_star)


def mindlin_stick_ratio(P: float, Q: float, mu: float, shape: str = "sphere") -> float:
    """Stick size over contact size under partial slip: ``c/a = (1 - Q/(mu P))^(1/3)`` for the sphere
    (and the course's block law), ``c/b = sqrt(1 - Q/(mu P))`` for the cylinder; 0 in macro slip."""
    P, Q, mu = positive("P", P), non_negative("Q", Q), positive("mu", mu)
    if shape not in SHAPES:
        raise ValueError(f"shape must be one of {SHAPES}, got {shape!r}")
    x = max(0.0, 1.0 - Q / (mu * P))
    return math.sqrt(x) if shape == "cylinder" else x ** (1.0 / 3.0)


@dataclass(frozen=True)
class ContactResult:
    """An analytic contact sampled on the marker grid (:func:`analytic_contact`).

    ``forces`` ``(rows, cols, 3)`` N by the object on the gel; ``pressure`` ``(rows, cols)`` Pa; ``traction``
    ``(rows, cols, 2)`` Pa; ``contact``, ``stick`` bool maps; ``stick_ratio`` stick over contact area of the
    analytic zones (``(c/a)²`` sphere, ``c/b`` cylinder, ``s²`` block; 0 in macro slip); ``contact_radius``
    (``a``, half-width ``b``, or half the smaller block side) and ``stick_radius`` in m; ``macro_slip``.
    """

    shape: str
    P: float
    Q: float
    mu: float
    center: np.ndarray
    direction: np.ndarray
    grid: np.ndarray
    forces: np.ndarray
    pressure: np.ndarray
    traction: np.ndarray
    contact: np.ndarray
    stick: np.ndarray
    stick_ratio: float
    contact_radius: float
    stick_radius: float
    macro_slip: bool
    params: dict = dc_field(default_factory=dict)

    @property
    def slip(self) -> np.ndarray:
        """``(rows, cols)`` bool — markers in the contact zone that slip."""
        return self.contact & ~self.stick

    @property
    def marker_stick_ratio(self) -> float:
        """Stick markers / contact markers on the grid (0 without contact markers)."""
        n = int(self.contact.sum())
        return float(self.stick.sum()) / n if n else 0.0


def _unit2(name, value) -> np.ndarray:
    d = finite_array(name, value, ndim=1)
    if d.shape != (2,):
        raise ValueError(f"{name} must be an in-plane 2-vector (x, y), got shape {d.shape}")
    n = np.linalg.norm(d)
    if n == 0:
        raise ValueError(f"{name} must be a non-zero vector")
    return d / n


def analytic_contact(shape: str, P: float, Q: float = 0.0, mu: float = 0.5, *, grid=None,
                     center=(0.0, 0.0), direction=(1.0, 0.0), radius: float | None = None,
                     length: float = 0.012, size=(0.010, 0.010), edge: float = 0.0015,
                     orientation: float = 0.0, E_gel: float = E_GEL, nu_gel: float = NU_GEL,
                     E_object: float = E_OBJECT, nu_object: float = NU_OBJECT,
                     n_sub: int = 8, E_star: float | None = None) -> ContactResult:
    """Nodal forces, stick/slip map and stick ratio of an analytic contact on the marker grid.

    ``shape``: ``"sphere"`` (Mindlin: ``a = (3PR/(4E*))^(1/3)``, ``p = p0 sqrt(1 - r²/a²)``, stick
    ``c/a = (1 - Q/(mu P))^(1/3)``), ``"cylinder"`` (line contact along its axis: ``b = sqrt(4P'R/(πE*))``,
    ``P' = P/L``, stick ``c/b = sqrt(1 - Q/(mu P))``) or ``"block"`` (flat face of ``size`` with smooth
    edges of width ``edge``, stick zone shrunk by ``s = (1 - Q/(mu P))^(1/3)``).  ``P`` > 0 and ``Q`` >= 0
    (N, along ``direction``); ``mu`` > 0; ``grid`` reference markers (m, default 20 x 20 at 1 mm);
    ``center`` (x, y) m; ``radius`` m (sphere 0.02, cylinder 0.015); ``length`` m; ``orientation`` rad of
    the footprint about z (cylinder axis along ``(-sin, cos)``); elastic constants (Pa) for ``E*`` or
    ``E_star`` itself; ``n_sub`` quadrature samples per cell and axis.  ``Q >= mu P`` is macro slip
    (traction saturates at ``mu p``).  Returns a :class:`ContactResult`.
    """
    if shape not in SHAPES:
        raise ValueError(f"shape must be one of {SHAPES}, got {shape!r}")
    P = positive("P", P)
    Q = non_negative("Q", Q)
    mu = positive("mu", mu)
    n_sub = integer("n_sub", n_sub, 1, 64)
    orientation = real("orientation", orientation)
    c_xy = finite_array("center", center, ndim=1)
    if c_xy.shape != (2,):
        raise ValueError(f"center must be an in-plane point (x, y), got shape {c_xy.shape}")
    d = _unit2("direction", direction)
    g, dx, dy = default_geometry() if grid is None else grid_geometry(grid)
    E_star = effective_modulus(E_gel, nu_gel, E_object, nu_object) if E_star is None else positive("E_star", E_star)
    R = L = hx = hy = w = None
    if shape == "sphere":
        R = positive("radius", 0.02 if radius is None else radius)
    elif shape == "cylinder":
        R = positive("radius", 0.015 if radius is None else radius)
        L = positive("length", length)
    else:
        sz = finite_array("size", size, ndim=1)
        if sz.shape != (2,) or np.any(sz <= 0):
            raise ValueError(f"size must be two positive side lengths (m), got {size!r}")
        hx, hy = float(sz[0]) / 2, float(sz[1]) / 2
        w = positive("edge", edge)
        if w > min(hx, hy):
            raise ValueError(f"edge must be <= half the smaller side ({min(hx, hy)} m), got {w}")
    model, macro, scal, extra = contact_model(shape, P, Q, mu, E_star, R, L, hx, hy, w)
    maps = contact_fields(model, g, dx, dy, c_xy, d, mu, macro, orientation, n_sub, maps=True)
    forces, pressure, traction, contact, stick = maps
    params = dict(E_star=E_star, n_sub=n_sub, orientation=orientation)
    params.update(extra)
    stick_ratio, contact_radius, stick_radius = scal
    return ContactResult(shape=shape, P=P, Q=Q, mu=mu, center=c_xy, direction=d, grid=g, forces=forces,
                         pressure=pressure, traction=traction, contact=contact, stick=stick,
                         stick_ratio=float(stick_ratio), contact_radius=float(contact_radius),
                         stick_radius=float(stick_radius), macro_slip=bool(macro), params=params)


def hertz_sphere_deflection(points_xy, P: float, R: float = 0.02, center=(0.0, 0.0),
                            E_star: float | None = None) -> np.ndarray:
    """Normal surface displacement ``u_z`` (m, negative = pressed in) under a Hertz sphere of load ``P``
    (N) and radius ``R`` (m), half-space (Johnson, *Contact Mechanics*, §3.4): ``-(2a² - r²)/(2R)`` inside,
    ``-[(2a² - r²) asin(a/r) + a sqrt(r² - a²)] / (πR)`` outside.  ``points_xy`` ``(..., 2 or 3)`` m;
    returns shape ``points_xy.shape[:-1]``."""
    pts = finite_array("points_xy", points_xy)
    if pts.ndim < 1 or pts.shape[-1] not in (2, 3):
        raise ValueError(f"points_xy must have shape (..., 2) or (..., 3), got {pts.shape}")
    c_xy = finite_array("center", center, ndim=1)
    if c_xy.shape != (2,):
        raise ValueError(f"center must be (x, y), got shape {c_xy.shape}")
    a, _ = hertz_sphere(P, R, effective_modulus() if E_star is None else E_star)
    r = np.hypot(pts[..., 0] - c_xy[0], pts[..., 1] - c_xy[1])
    inside = -(2 * a * a - r * r) / (2 * R)
    rr = np.maximum(r, a)
    outside = -((2 * a * a - rr * rr) * np.arcsin(a / rr) + a * np.sqrt(rr * rr - a * a)) / (math.pi * R)
    return np.where(r <= a, inside, outside)


def plot_contact(result: ContactResult, ax=None, *, arrows: bool = True, title: str | None = None):
    """Draw the marker grid with contact, stick and slip markers and the tangential nodal forces; returns the axes."""

    if ax is None:
        _, ax = plotstyle.subplots(figsize=(4.2, 4.2))
    g = result.grid * 1e3
    x, y = g[..., 0].ravel(), g[..., 1].ravel()
    free = ~result.contact.ravel()
    ax.scatter(x[free], y[free], s=6, c="0.8", label="no contact")
    st, sl = result.stick.ravel(), result.slip.ravel()
    ax.scatter(x[st], y[st], s=22, c="tab:blue", label="stick")
    ax.scatter(x[sl], y[sl], s=22, c="tab:red", label="slip")
    if arrows and np.any(result.forces[..., :2]):
        f = result.forces[..., :2].reshape(-1, 2)
        ax.quiver(x, y, f[:, 0], f[:, 1], color="k", width=0.004, alpha=0.7)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ratio = result.Q / (result.mu * result.P)
    ax.set_title(title or f"{result.shape}: Q/(μP) = {ratio:.2f}, stick ratio {result.stick_ratio:.2f}"
                 + (" — MACRO SLIP" if result.macro_slip else ""))
    plotstyle.legend_outside(ax, where="below")   # under the grid: inside it would cover markers
    return ax
