"""The gel's tangential (shear) stiffness under a stuck contact patch, N/m: exact from the FEM force
map (``k = d^T C_pp^{-1} d``), the bonded-layer closed form ``G A / h``, and the law
``k = (G / h)(A + c h s)`` (perimeter ``s``) with ``c`` fitted to the FEM; used by the simulator's world."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .. import _checks
from .forcemap import ForceMap, GelPad, build_force_map

__all__ = ["patch_shear_stiffness", "bonded_layer_shear_stiffness", "ShearStiffnessLaw",
           "shear_stiffness_law", "disc_patch"]

#: Disc radii (m) the default law is fitted on: 1.5-8 mm, the catalog's contact radii and more.
FIT_RADII = tuple(float(r) for r in np.linspace(1.5e-3, 8.0e-3, 14))


def _force_map(force_map) -> ForceMap:
    if force_map is None:
        return build_force_map()
    if isinstance(force_map, GelPad):
        return build_force_map(force_map)
    if not isinstance(force_map, ForceMap):
        raise TypeError(f"force_map must be a fem.ForceMap or a GelPad, got {type(force_map).__name__}")
    return force_map


def patch_shear_stiffness(force_map, mask, axis: int = 1) -> float:
    """Tangential stiffness (N/m) of the gel under the marker patch ``mask`` (FEM, module docstring).

    ``force_map``: a :class:`~gentlegrasp_min.fem.ForceMap` or a :class:`GelPad` (its cached map; None:
    the default pad).  ``mask``: bool ``(rows, cols)``, the markers that stick to the object (at least
    one).  ``axis``: 0 (x) or 1 (y), the in-plane direction of the displacement.
    """
    fm = _force_map(force_map)
    pad = fm.pad
    mask = np.asarray(mask)
    if mask.shape != (pad.rows, pad.cols) or mask.dtype != bool:
        raise ValueError(f"mask must be a bool array of shape ({pad.rows}, {pad.cols}), got "
                         f"{mask.dtype} {mask.shape}")
    if not mask.any():
        raise ValueError("mask: the patch must hold at least one marker")
    if axis not in (0, 1):
        raise ValueError(f"axis must be 0 (x) or 1 (y), got {axis!r}")
    return _patch_k(fm.compliance, mask, axis)


def _patch_k(C: np.ndarray, mask: np.ndarray, axis: int, numpy_lapack: bool = False) -> float:
    """``d^T C_pp^{-1} d`` on validated inputs."""
    markers = np.flatnonzero(mask.ravel())
    dofs = (3 * markers[:, None] + np.arange(3)).ravel()
    C_pp = C[np.ix_(dofs, dofs)]
    d = np.zeros(len(dofs))
    d[axis::3] = 1.0
    f = np.linalg.solve(C_pp, d) if numpy_lapack else scipy.linalg.solve(C_pp, d, assume_a="pos")
    return float(d @ f)


def bonded_layer_shear_stiffness(pad: GelPad | None, area: float) -> float:
    """``G A / h`` (N/m): a bonded layer sheared under a patch of ``area`` (m^2), edges ignored."""
    pad = GelPad() if pad is None else pad
    area = _checks.positive("area", area)
    return pad.shear_modulus * area / pad.thickness


def disc_patch(pad: GelPad, radius: float, center=(0.0, 0.0)) -> np.ndarray:
    """bool ``(rows, cols)``: the markers within ``radius`` (m) of ``center`` (m, pad frame)."""
    radius = _checks.positive("radius", radius)
    p = pad.marker_positions()
    return np.hypot(p[..., 0] - center[0], p[..., 1] - center[1]) <= radius


@dataclass(frozen=True)
class ShearStiffnessLaw:
    """``k = (G / h) (A + edge h s)`` (N/m) for a stuck patch of area ``A`` (m^2) and perimeter ``s``
    (m) on a pad of shear modulus ``G`` (Pa) and thickness ``h`` (m).

    ``edge`` is fitted to the FEM (:func:`shear_stiffness_law`); ``rms_error`` is the fit's relative
    rms error over the radii it was fitted on (the FEM's stiffness steps as whole markers join the
    patch; the law is the smooth curve through the steps).
    """

    shear_modulus: float
    thickness: float
    edge: float
    rms_error: float = float("nan")

    def stiffness(self, area: float, perimeter: float) -> float:
        """k (N/m) of a patch of ``area`` (m^2) and ``perimeter`` (m), unchecked (per-frame path)."""
        return self.shear_modulus / self.thickness * (area + self.edge * self.thickness * perimeter)

    def disc(self, radius: float) -> float:
        """k (N/m) of a disc-shaped patch of ``radius`` (m)."""
        r = _checks.positive("radius", radius)
        return self.stiffness(np.pi * r * r, 2.0 * np.pi * r)


def _disc_rows(fm: ForceMap, radii) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(area, perimeter, FEM stiffness) of disc patches (area = markers x pitch^2, perimeter of the
    disc of that area), computed on one BLAS thread so the law is the same whatever the thread count."""
    from ..blas import ONE_BLAS_THREAD

    pad = fm.pad
    with ONE_BLAS_THREAD:
        # numpy's LAPACK (numpy's OpenBLAS, which ONE_BLAS_THREAD governs; scipy brings its own)
        C = np.linalg.solve(fm.stiffness, np.eye(len(fm.stiffness)))
        C = 0.5 * (C + C.T)
        return _rows(C, pad, radii)


def _rows(C, pad, radii):
    area, perim, k = [], [], []
    for r in radii:
        mask = disc_patch(pad, r)
        a = np.count_nonzero(mask) * pad.pitch ** 2
        area.append(a)
        perim.append(2.0 * np.sqrt(np.pi * a))
        k.append(_patch_k(C, mask, 1, numpy_lapack=True))
    return np.array(area), np.array(perim), np.array(k)


@functools.lru_cache(maxsize=8)
def _law(pad: GelPad, radii: tuple) -> ShearStiffnessLaw:
    fm = build_force_map(pad)
    A, s, k = _disc_rows(fm, radii)
    G, h = pad.shear_modulus, pad.thickness
    # least squares in relative error: k h / G = A + c h s
    y = k * h / G
    w = 1.0 / y
    c = float(np.sum(w * w * h * s * (y - A)) / np.sum((w * h * s) ** 2))
    law = ShearStiffnessLaw(shear_modulus=G, thickness=h, edge=c)
    pred = np.array([law.stiffness(a, p) for a, p in zip(A, s)])
    rms = float(np.sqrt(np.mean((pred / k - 1.0) ** 2)))
    return ShearStiffnessLaw(shear_modulus=G, thickness=h, edge=c, rms_error=rms)


def shear_stiffness_law(pad: GelPad | None = None, *, radii=FIT_RADII) -> ShearStiffnessLaw:
    """The :class:`ShearStiffnessLaw` of ``pad`` (default pad) fitted to the FEM on centred disc patches
    of ``radii`` (m; each must hold a marker and stay on the pad), cached per pad and radii."""
    pad = GelPad() if pad is None else pad
    if not isinstance(pad, GelPad):
        raise TypeError(f"pad must be a GelPad, got {type(pad).__name__}")
    radii = tuple(float(_checks.positive("radii", r)) for r in radii)
    if len(radii) < 2:
        raise ValueError(f"radii: need at least two radii to fit the law, got {len(radii)}")
    half = min(pad.rows - 1, pad.cols - 1) * pad.pitch / 2.0
    if min(radii) < pad.pitch / 2.0 or max(radii) > half:
        raise ValueError(f"radii must lie in [{pad.pitch / 2:g}, {half:g}] m (a marker each, on the pad), "
                         f"got {min(radii):g}..{max(radii):g}")
    return _law(pad, radii)
