"""Noise amplification from displacement (m) to force (N) through the force map (force covariance
``sigma^2 K K^T``), and the contact-region mask of the paper's Sec. III-B (its threshold read as a
normal displacement of 0.01 mm, :func:`normal_force_threshold`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._checks import field, integer, memory, non_negative, positive, rng
from .. import plotstyle
from .forcemap import ForceMap, GelPad

#: The paper's contact threshold read as a normal displacement (m).
PAPER_THRESHOLD_DISPLACEMENT = 1.0e-5
#: The paper's contact threshold read as a normal force (N): "0.01 mm" read as a misprint for N; the
#: ``tac3d`` sensor profile masks at it.
PAPER_THRESHOLD_NEWTON = 0.010


def normal_force_threshold(pad: GelPad | None = None,
                           normal_displacement: float = PAPER_THRESHOLD_DISPLACEMENT) -> float:
    """Per-marker normal force (N) that corresponds to a uniform normal displacement (m) of the pad
    (oedometric estimate ``M * u / h * pitch^2``); the default contact-mask threshold."""
    pad = GelPad() if pad is None else pad
    u = positive("normal_displacement", normal_displacement)
    return pad.oedometric_modulus * u / pad.thickness * pad.pitch ** 2


#: Default contact-mask threshold in N (the default pad, 0.01 mm), about 5.7e-3 N.
DEFAULT_FORCE_THRESHOLD = normal_force_threshold()


def contact_mask(forces, threshold: float | None = None) -> np.ndarray:
    """Boolean contact region (..., rows, cols): markers whose normal force ``|f_z|`` (N) exceeds
    ``threshold`` (N, default :data:`DEFAULT_FORCE_THRESHOLD`).  Paper, Section III-B."""
    f = field("forces", forces)
    t = DEFAULT_FORCE_THRESHOLD if threshold is None else non_negative("threshold", threshold)
    return np.abs(f[..., 2]) > t


def mask_forces(forces, threshold: float | None = None) -> np.ndarray:
    """The force field (..., rows, cols, 3) with every marker outside :func:`contact_mask` set to 0."""
    f = field("forces", forces)
    return np.where(contact_mask(f, threshold)[..., None], f, 0.0)


@dataclass(frozen=True)
class NoiseAmplification:
    """Force noise from Gaussian displacement noise of std ``sigma`` (m) on every component.

    ``force_std`` (rows, cols, 3) N, analytic ``sigma * ||K_i,:||``; ``mc_std`` the seeded Monte-Carlo
    estimate from ``n_samples`` noisy fields; ``resultant_std`` (3,) N, std of the summed force;
    ``gain`` (rows, cols, 3) N/m = force_std / sigma.
    """

    sigma: float
    force_std: np.ndarray
    mc_std: np.ndarray
    resultant_std: np.ndarray
    mc_resultant_std: np.ndarray
    n_samples: int

    @property
    def gain(self) -> np.ndarray:
        return self.force_std / self.sigma


def noise_amplification(force_map: ForceMap, sigma: float, *, n_samples: int = 2000,
                        seed=0) -> NoiseAmplification:
    """How displacement noise of std ``sigma`` (m) becomes force noise through ``force_map``."""
    if not isinstance(force_map, ForceMap):
        raise TypeError(f"force_map must be a ForceMap, got {type(force_map).__name__}")
    sigma = positive("sigma", sigma)
    n = integer("n_samples", n_samples, minimum=2)
    pad, K = force_map.pad, force_map.stiffness
    per_sample = 3 * 8 * 3 * pad.n_markers   # the noise fields, their forces and a temporary of std
    memory(f"noise_amplification with {n:,} samples", n * per_sample,
           lambda limit: f"n_samples may be at most {limit // per_sample:,} for this pad")
    std = sigma * np.sqrt((K ** 2).sum(axis=1)).reshape(pad.rows, pad.cols, 3)
    col = K.reshape(pad.n_markers, 3, -1).sum(axis=0)          # (3, 3M): rows of 1^T K per axis
    res_std = sigma * np.sqrt((col ** 2).sum(axis=1))
    noise = rng(seed).normal(0.0, sigma, (n, pad.rows, pad.cols, 3))
    f = force_map.forces(noise)
    return NoiseAmplification(sigma, std, f.std(axis=0, ddof=1), res_std,
                              f.sum(axis=(1, 2)).std(axis=0, ddof=1), n)


def stiffness_spectrum(force_map: ForceMap) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (3M,) in N/m, ascending, and eigen-fields (3M, rows, cols, 3) of the stiffness."""
    if not isinstance(force_map, ForceMap):
        raise TypeError(f"force_map must be a ForceMap, got {type(force_map).__name__}")
    w, V = np.linalg.eigh(force_map.stiffness)
    pad = force_map.pad
    return w, V.T.reshape(-1, pad.rows, pad.cols, 3)


def condition_number(force_map: ForceMap) -> float:
    """Spectral condition number of the (symmetric positive definite) force-map stiffness."""
    w = np.linalg.eigvalsh(force_map.stiffness)
    return float(w[-1] / w[0])


def plot_force_field(forces, pad: GelPad | None = None, *, ax=None, title: str | None = None,
                     cmap: str = "RdBu_r", quiver: bool = True, arrow_scale: float | None = None,
                     vmax: float | None = None):
    """Heat map of the pressing normal force ``-f_z`` (N) with arrows of the tangential force; axes in
    mm.  ``forces`` (rows, cols, 3).  The colour scale is centred on zero (:func:`plotstyle.diverging`):
    a marker without force (masked, or outside the contact) is white, pressing red, pulling blue.
    ``arrow_scale``: tangential force (N) drawn as an arrow one marker pitch long (default: the largest
    tangential force spans 1.5 pitches); pass the same value (and ``vmax``, N, the end of the colour
    scale, default the largest ``|f_z|``) to several panels to compare them.  Returns the axes."""

    f = field("forces", forces)
    if f.ndim != 3:
        raise ValueError(f"forces must be one field (rows, cols, 3), got {f.shape}")
    if vmax is not None:
        vmax = positive("vmax", vmax)
    rows, cols = f.shape[:2]
    pad = GelPad(rows=rows, cols=cols) if pad is None else pad
    if ax is None:
        _, ax = plotstyle.subplots(figsize=(5, 4.2))
    P = pad.marker_positions() * 1e3
    ext = [P[0, 0, 0] - pad.pitch * 5e2, P[0, -1, 0] + pad.pitch * 5e2,
           P[0, 0, 1] - pad.pitch * 5e2, P[-1, 0, 1] + pad.pitch * 5e2]
    cmap_, norm = plotstyle.diverging(-f[..., 2], vmax=vmax, cmap=cmap)
    im = ax.imshow(-f[..., 2], origin="lower", extent=ext, cmap=cmap_, norm=norm)
    ax.figure.colorbar(im, ax=ax, label="-f_z (N)", shrink=0.85)
    ft = np.hypot(f[..., 0], f[..., 1])
    if quiver and ft.max() > 0:
        per_pitch = ft.max() / 1.5 if arrow_scale is None else positive("arrow_scale", arrow_scale)
        ax.quiver(P[..., 0], P[..., 1], f[..., 0], f[..., 1], color="k", angles="xy", scale_units="xy",
                  scale=per_pitch / (pad.pitch * 1e3), width=0.004)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    if title:   # broken at spaces to the width of the panel (less its colour bar, taken already)
        ax.set_title(plotstyle.wrap(title, ax))
    return ax
