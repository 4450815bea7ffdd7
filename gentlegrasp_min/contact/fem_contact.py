"""Frictionless contact of a rigid sphere or cylinder on the package's FEM pad (Signorini conditions
on the surface compliance, solved exactly as non-negative least squares), its comparison with
half-space Hertz, and the fitted thin-layer correction of the Hertz contact size."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, Iterable

import numpy as np

from .._checks import finite_array, positive
from .analytic import effective_modulus

FEM_CONTACT_SHAPES = ("sphere", "cylinder")


@dataclass(frozen=True, eq=False)
class FemContact:
    """A frictionless contact solved on the FEM pad.

    ``load`` (rows, cols): normal load on each marker, N (>= 0; the nodal force on the gel is
    ``f_z = -load``); ``in_contact`` (rows, cols) bool; ``depth`` (m) the indentation of the indenter's
    lowest point; ``P`` = ``load.sum()`` (N); ``radius`` the area-equivalent contact radius
    ``sqrt(n pitch^2 / pi)`` (sphere) or the half-width ``n pitch / (2 L_pad)`` (cylinder), m;
    ``gap`` (rows, cols): the remaining separation ``w`` (m, 0 in contact).
    """

    shape: str
    R: float
    P: float
    depth: float
    load: np.ndarray
    in_contact: np.ndarray
    gap: np.ndarray
    radius: float
    pitch: float


class _Solver:
    """The pad's normal compliance factorised once, for many contacts."""

    def __init__(self, force_map: Any):
        pad = force_map.pad
        C = np.asarray(force_map.compliance)
        self.Czz = np.ascontiguousarray(C[2::3, 2::3])
        self.L = np.linalg.cholesky(0.5 * (self.Czz + self.Czz.T))
        self.rows, self.cols, self.pitch = pad.rows, pad.cols, pad.pitch
        x = (np.arange(pad.cols) - (pad.cols - 1) / 2.0) * pad.pitch
        y = (np.arange(pad.rows) - (pad.rows - 1) / 2.0) * pad.pitch
        self.x, self.y = np.meshgrid(x, y)          # (rows, cols)

    def gap0(self, shape: str, R: float, center: tuple[float, float]) -> np.ndarray:
        dx, dy = self.x - center[0], self.y - center[1]
        r2 = dx * dx + dy * dy if shape == "sphere" else dx * dx
        return (r2 / (2.0 * R)).ravel()

    def solve_depth(self, h: np.ndarray, depth: float) -> np.ndarray:
        from scipy.linalg import solve_triangular
        from scipy.optimize import nnls

        g = depth - h
        if np.all(g <= 0.0):
            return np.zeros_like(g)
        b = solve_triangular(self.L, g, lower=True)
        p, _ = nnls(self.L.T, b, maxiter=50 * len(g))
        return p


def _validated_shape(shape: str) -> str:
    if shape not in FEM_CONTACT_SHAPES:
        raise ValueError(f"shape must be one of {FEM_CONTACT_SHAPES}, got {shape!r}")
    return shape


def fem_contact(P: float, R: float, shape: str = "sphere", *, pad: Any = None, force_map: Any = None,
                center: Iterable[float] = (0.0, 0.0), rtol: float = 1e-6, _solver: _Solver | None = None) -> FemContact:
    """The frictionless contact of a rigid sphere (or a cylinder along y) of radius ``R`` (m) pressed
    with total load ``P`` (N) onto the FEM pad ``pad`` (default :class:`gentlegrasp_min.fem.GelPad` ())
    at ``center`` (m).  ``rtol`` is the relative tolerance on the total load."""
    from ..fem import GelPad, build_force_map

    P, R = positive("P", P), positive("R", R)
    shape = _validated_shape(shape)
    c = finite_array("center", center)
    if c.shape != (2,):
        raise ValueError(f"center must be (x, y) in m, got shape {c.shape}")
    if _solver is None:
        fmap = force_map if force_map is not None else build_force_map(pad if pad is not None else GelPad())
        _solver = _Solver(fmap)
    s = _solver
    h = s.gap0(shape, R, (float(c[0]), float(c[1])))

    def total(depth: float) -> float:
        return float(s.solve_depth(h, depth).sum())

    # bracket the depth: a flat punch over the whole pad gives the largest load per depth
    lo, hi = 0.0, max(1e-7, float(np.sort(h)[0]) + 1e-6)
    while total(hi) < P:
        lo, hi = hi, 2.0 * hi
        if hi > 1.0:
            raise ValueError(f"P = {P} N cannot be carried by the pad with R = {R} m")
    from scipy.optimize import brentq

    depth = brentq(lambda d: total(d) - P, lo, hi, rtol=rtol, xtol=1e-12)
    p = s.solve_depth(h, depth)
    w = depth - h - s.Czz @ p
    contact = p > 1e-9 * max(p.max(), 1e-300)
    n = int(contact.sum())
    if shape == "sphere":
        radius = math.sqrt(n * s.pitch ** 2 / math.pi)
    else:
        radius = n * s.pitch / (2.0 * s.rows)  # contact markers per row, times pitch, halved
    shp = (s.rows, s.cols)
    return FemContact(shape=shape, R=R, P=float(p.sum()), depth=float(depth), load=p.reshape(shp),
                      in_contact=contact.reshape(shp), gap=np.maximum(w, 0.0).reshape(shp),
                      radius=float(radius), pitch=s.pitch)


def hertz_reference(P: float, R: float, shape: str, pad: Any, *, E_object: float = 3.0e9,
                    nu_object: float = 0.35) -> dict[str, float]:
    """Half-space Hertz for the same contact: ``radius`` (a or b, m), ``depth`` (m), and the radius a
    marker grid of ``pad.pitch`` would see (``radius_on_grid``: area-equivalent radius of the markers
    inside the Hertz contact, to compare like with like)."""
    shape = _validated_shape(shape)
    E_star = effective_modulus(pad.E, pad.nu, E_object, nu_object)
    x = (np.arange(pad.cols) - (pad.cols - 1) / 2.0) * pad.pitch
    y = (np.arange(pad.rows) - (pad.rows - 1) / 2.0) * pad.pitch
    X, Y = np.meshgrid(x, y)
    if shape == "sphere":
        a = (3.0 * P * R / (4.0 * E_star)) ** (1.0 / 3.0)
        n = int(np.count_nonzero(X ** 2 + Y ** 2 < a * a))
        return {"radius": a, "depth": a * a / R, "radius_on_grid": math.sqrt(n * pad.pitch ** 2 / math.pi)}
    L = pad.rows * pad.pitch
    b = math.sqrt(4.0 * (P / L) * R / (math.pi * E_star))
    n = int(np.count_nonzero(np.abs(X) < b))
    # the depth of a line contact depends on the far field (no closed form on a half-space): not given
    return {"radius": b, "depth": float("nan"), "radius_on_grid": n * pad.pitch / (2.0 * pad.rows)}


def compare_with_hertz(radii: Iterable[float], loads: Iterable[float], shape: str = "sphere", *,
                       pad: Any = None, progress: bool = False) -> list[dict[str, float]]:
    """FEM contact against half-space Hertz for every (radius, load): one row each with ``R``, ``P``,
    ``radius_fem``, ``radius_hertz``, ``radius_hertz_on_grid``, ``radius_error`` (FEM over Hertz on the
    same grid, minus 1), ``depth_fem``, ``depth_hertz`` and ``markers`` in contact."""
    from ..fem import GelPad, build_force_map

    shape = _validated_shape(shape)
    pad = pad if pad is not None else GelPad()
    solver = _Solver(build_force_map(pad))
    pairs = [(positive("R", R), positive("P", P)) for R in radii for P in loads]
    if progress:
        from tqdm.auto import tqdm

        pairs = tqdm(pairs, desc=f"FEM contact ({shape})")
    rows = []
    for R, P in pairs:
        fc = fem_contact(P, R, shape, _solver=solver)
        hz = hertz_reference(P, R, shape, pad)
        rows.append({"shape": shape, "R": R, "P": P, "radius_fem": fc.radius, "radius_hertz": hz["radius"],
                     "radius_hertz_on_grid": hz["radius_on_grid"],
                     "radius_error": fc.radius / hz["radius_on_grid"] - 1.0 if hz["radius_on_grid"] > 0 else float("nan"),
                     "depth_fem": fc.depth, "depth_hertz": hz["depth"], "markers": int(fc.in_contact.sum())})
    return rows


# ----------------------------------------------------------------------------------------------------
# a thin-layer law fitted to the FEM contact
# ----------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class ThinLayerLaw:
    """Contact size on a thin bonded gel as a correction of half-space Hertz, fitted to the FEM contact.

    With ``x = a_H / h`` (Hertz radius or half-width over the gel thickness) the FEM contact is
    ``a = a_H (1 + (x / x0)^2)^(-gamma / 2)``: Hertz for a small contact, ``a ~ a_H x^-gamma`` for a large
    one.  Applied through the effective modulus ``E*_eff = E* (a_H / a)^3`` (:meth:`modulus`), so the
    pressure shape, load and Cattaneo-Mindlin traction stay Hertz's over the corrected size.
    """

    shape: str
    thickness: float
    x0: float
    gamma: float
    rms_error: float = float("nan")

    def ratio(self, x: Any) -> np.ndarray:
        """``a / a_H`` at ``x = a_H / h``."""
        x = np.asarray(x, dtype=np.float64)
        return (1.0 + (x / self.x0) ** 2) ** (-0.5 * self.gamma)

    def radius(self, a_hertz: float) -> float:
        """The corrected contact radius (or half-width) for a Hertz one, m."""
        return float(a_hertz * self.ratio(a_hertz / self.thickness))

    def modulus(self, E_star: float, a_hertz: float) -> float:
        """The effective modulus that makes Hertz give :meth:`radius`."""
        return float(E_star * self.ratio(a_hertz / self.thickness) ** -3)

    def modulus_for(self, P: float, R: float, E_star: float, length: float | None = None) -> float:
        """:meth:`modulus` for a contact of load ``P`` (N) and radius ``R`` (m) on a gel of Hertz
        modulus ``E_star`` (a cylinder needs its ``length`` in contact, m)."""
        from .kernels import hertz_cylinder_unchecked, hertz_sphere_unchecked

        if self.shape == "sphere":
            a, _ = hertz_sphere_unchecked(P, R, E_star)
        else:
            if length is None:
                raise ValueError("length: a cylinder's thin-layer modulus needs the length in contact (m)")
            a, _ = hertz_cylinder_unchecked(P, length, R, E_star)
        return self.modulus(E_star, a)


def fit_thin_layer(rows: list[dict], thickness: float) -> ThinLayerLaw:
    """Least-squares fit (in log ratio) of :class:`ThinLayerLaw` to rows of :func:`compare_with_hertz`."""
    from scipy.optimize import least_squares

    if not rows:
        raise ValueError("rows must hold at least one comparison")
    shapes = {r["shape"] for r in rows}
    if len(shapes) != 1:
        raise ValueError(f"rows must be of one shape, got {sorted(shapes)}")
    x = np.array([r["radius_hertz"] for r in rows]) / thickness
    y = np.log(np.array([r["radius_fem"] for r in rows]) / np.array([r["radius_hertz"] for r in rows]))

    def resid(p):
        x0, gamma = np.exp(p[0]), p[1]
        return -0.5 * gamma * np.log1p((x / x0) ** 2) - y

    sol = least_squares(resid, x0=[0.0, 0.4], bounds=([-5.0, 0.0], [5.0, 2.0]))
    return ThinLayerLaw(shape=rows[0]["shape"], thickness=float(thickness), x0=float(np.exp(sol.x[0])),
                        gamma=float(sol.x[1]), rms_error=float(np.sqrt(np.mean(sol.fun ** 2))))


#: the radii (m) and loads (N) over which :func:`thin_layer_law` fits: the catalog's curved objects
#: (radii 30-50 mm) and the grips of the course (0.2-12 N), with margin.
FIT_RADII = (0.02, 0.03, 0.045, 0.06)
FIT_LOADS = tuple(float(v) for v in np.geomspace(0.2, 12.0, 6))


def thin_layer_law(shape: str = "sphere", pad: Any = None, *, radii: Iterable[float] = FIT_RADII,
                   loads: Iterable[float] = FIT_LOADS) -> ThinLayerLaw:
    """:func:`fit_thin_layer` over :func:`compare_with_hertz` on ``pad``, memoised in the process."""
    from ..fem import GelPad

    pad = pad if pad is not None else GelPad()
    return _thin_layer_law(_validated_shape(shape), pad, tuple(float(r) for r in radii),
                           tuple(float(p) for p in loads))


@functools.lru_cache(maxsize=8)
def _thin_layer_law(shape: str, pad: Any, radii: tuple, loads: tuple) -> ThinLayerLaw:
    return fit_thin_layer(compare_with_hertz(radii, loads, shape, pad=pad), pad.thickness)
