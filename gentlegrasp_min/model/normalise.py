"""Input and target normalisation of the networks and the contact mask of section II-C
(:class:`Normaliser`): fitted on the training split, stored in the state dict and the sidecar;
coordinates in m, forces in N, the target in N (``benchmarks/README.md``, "Normalisation")."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from .. import _checks
from ..fem import DEFAULT_FORCE_THRESHOLD, mask_forces

__all__ = ["Normaliser", "CHUNK"]

#: frames per chunk when normalising, validating or predicting large datasets
CHUNK = 8192


def _default_threshold() -> float:
    return float(DEFAULT_FORCE_THRESHOLD)


def _mask(forces: np.ndarray, threshold: float) -> np.ndarray:
    """:func:`gentlegrasp_min.fem.mask_forces` on a chunk, returned as float32."""
    if threshold <= 0:
        return np.asarray(forces, dtype=np.float32)
    return mask_forces(forces, threshold).astype(np.float32)


@dataclass(frozen=True)
class Normaliser:
    """Input/target normalisation, fitted on the training split.

    ``coord_offset`` (rows, cols, 3) m, the per-marker mean deformed field; ``coord_scale`` (3,) m,
    the per-axis std of ``coords - coord_offset``; ``force_scale`` (3,) N, the per-axis RMS of the
    masked forces; ``target_mean``/``target_std`` N; ``force_threshold`` N, the contact-mask
    threshold applied to the forces before scaling (0: no mask); ``scalar_mean``/``scalar_scale``
    (k,) the mean and std of each extra scalar input (empty (0,) without scalar inputs).
    """

    coord_offset: np.ndarray
    coord_scale: np.ndarray
    force_scale: np.ndarray
    target_mean: float
    target_std: float
    force_threshold: float
    scalar_mean: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    scalar_scale: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))

    def __post_init__(self):
        off = _checks.finite_array("coord_offset", self.coord_offset, ndim=3, shape_tail=(None, None, 3))
        object.__setattr__(self, "coord_offset", off)
        for name in ("coord_scale", "force_scale"):
            a = _checks.finite_array(name, getattr(self, name))
            if a.shape != (3,) or np.any(a <= 0):
                raise ValueError(f"{name} must be 3 positive numbers, got {a}")
            object.__setattr__(self, name, a)
        object.__setattr__(self, "target_mean", _checks.real("target_mean", self.target_mean))
        object.__setattr__(self, "target_std", _checks.positive("target_std", self.target_std))
        object.__setattr__(self, "force_threshold", _checks.non_negative("force_threshold", self.force_threshold))
        mean = np.asarray(self.scalar_mean, dtype=np.float64).reshape(-1)
        scale = np.asarray(self.scalar_scale, dtype=np.float64).reshape(-1)
        if mean.shape != scale.shape or not np.all(np.isfinite(mean)) or not np.all(np.isfinite(scale)) \
                or np.any(scale <= 0):
            raise ValueError(f"scalar_mean and scalar_scale must be finite of one length, the scales > 0, "
                             f"got {mean} and {scale}")
        object.__setattr__(self, "scalar_mean", mean)
        object.__setattr__(self, "scalar_scale", scale)

    @property
    def n_scalars(self) -> int:
        """Number of extra scalar inputs (0 for the paper's one-frame networks)."""
        return int(self.scalar_mean.size)

    @classmethod
    def fit(cls, coords, forces, target, *, index=None, force_threshold: float | None = None,
            scalars=None) -> "Normaliser":
        """Fit on the frames ``index`` (default: all) of fields (N, rows, cols, 3) and target (N,).

        ``forces`` may be None (a coordinate-only model): the force scale is then 1.  ``scalars``
        (N, k): the extra scalar inputs of a history model (None: none).  Large datasets are processed
        in chunks with float64 accumulators (no float64 copy of the fields).
        """
        thr = _default_threshold() if force_threshold is None else _checks.non_negative(
            "force_threshold", force_threshold)
        n = coords.shape[0]
        idx = np.arange(n) if index is None else np.asarray(index)
        if idx.size == 0:
            raise ValueError("cannot fit a normaliser on an empty training split")
        s1 = np.zeros(coords.shape[1:])
        s2 = np.zeros(coords.shape[1:])
        f2 = np.zeros(3)
        for lo in range(0, idx.size, CHUNK):
            sel = np.sort(idx[lo:lo + CHUNK])
            c = coords[sel].astype(np.float64)
            s1 += c.sum(axis=0)
            s2 += (c * c).sum(axis=0)
            if forces is not None:
                f = _mask(forces[sel], thr).astype(np.float64)
                f2 += (f * f).sum(axis=(0, 1, 2))
        m = idx.size
        offset = s1 / m
        var_marker = np.maximum(s2 / m - offset ** 2, 0.0)  # per-marker variance about its mean
        coord_std = np.sqrt(var_marker.mean(axis=(0, 1)))
        coord_std = np.where(coord_std > 1e-12, coord_std, 1.0)
        f_rms = np.sqrt(f2 / (m * coords.shape[1] * coords.shape[2]))
        f_rms = np.where(f_rms > 1e-12, f_rms, 1.0)
        t = np.asarray(target, dtype=np.float64)[idx]
        t_std = float(t.std())
        s_mean = s_std = np.zeros(0)
        if scalars is not None:
            s = np.asarray(scalars, dtype=np.float64)[idx]
            s_mean, s_std = s.mean(axis=0), s.std(axis=0)
            s_std = np.where(s_std > 1e-12, s_std, 1.0)
        return cls(offset, coord_std, f_rms, float(t.mean()), t_std if t_std > 1e-12 else 1.0, thr,
                   s_mean, s_std)

    def transform_coords(self, coords, *, nhwc: bool = False) -> np.ndarray:
        """(N, rows, cols, 3) m -> (N, 3, rows, cols) float32, normalised (``nhwc``: kept in the
        dataset's (N, rows, cols, 3) layout)."""
        c = (np.asarray(coords, dtype=np.float64) - self.coord_offset) / self.coord_scale
        return c.astype(np.float32) if nhwc else np.ascontiguousarray(c.transpose(0, 3, 1, 2), dtype=np.float32)

    def transform_forces(self, forces, *, nhwc: bool = False) -> np.ndarray:
        """(N, rows, cols, 3) N -> masked, scaled (N, 3, rows, cols) float32 (``nhwc``: kept in the
        dataset's (N, rows, cols, 3) layout)."""
        f = _mask(forces, self.force_threshold).astype(np.float64) / self.force_scale
        return f.astype(np.float32) if nhwc else np.ascontiguousarray(f.transpose(0, 3, 1, 2), dtype=np.float32)

    def transform_scalars(self, scalars) -> np.ndarray:
        """(N, k) extra scalar inputs in their units -> standardised (N, k) float32; ValueError for
        another k or non-finite values."""
        a = _checks.finite_array("scalars", scalars, ndim=2)
        if a.shape[1] != self.n_scalars:
            raise ValueError(f"scalars must have shape (N, {self.n_scalars}), got {a.shape}")
        return ((a - self.scalar_mean) / self.scalar_scale).astype(np.float32)

    def transform_target(self, target) -> np.ndarray:
        return ((np.asarray(target, dtype=np.float64) - self.target_mean) / self.target_std).astype(np.float32)

    def inverse_target(self, z) -> np.ndarray:
        """Network output (standardised) -> grasp force in N (float64)."""
        return np.asarray(z, dtype=np.float64) * self.target_std + self.target_mean

    def to_dict(self) -> dict:
        return {"coord_offset": self.coord_offset.tolist(), "coord_scale": self.coord_scale.tolist(),
                "force_scale": self.force_scale.tolist(), "target_mean": self.target_mean,
                "target_std": self.target_std, "force_threshold": self.force_threshold,
                **({"scalar_mean": self.scalar_mean.tolist(), "scalar_scale": self.scalar_scale.tolist()}
                   if self.n_scalars else {})}   # a one-frame network's dict as before: its hashes hold

    @classmethod
    def from_dict(cls, d: Mapping) -> "Normaliser":
        want = {f.name for f in dataclasses.fields(cls)}
        optional = {"scalar_mean", "scalar_scale"}
        if not isinstance(d, Mapping) or not (want - optional <= set(d) <= want):
            got = sorted(d) if isinstance(d, Mapping) else type(d).__name__
            raise ValueError(f"a normaliser needs the fields {sorted(want)}, got {got}")
        return cls(**d)

    def equals(self, other: "Normaliser") -> bool:
        return (np.array_equal(self.coord_offset, other.coord_offset)
                and np.array_equal(self.coord_scale, other.coord_scale)
                and np.array_equal(self.force_scale, other.force_scale)
                and self.target_mean == other.target_mean and self.target_std == other.target_std
                and self.force_threshold == other.force_threshold
                and np.array_equal(self.scalar_mean, other.scalar_mean)
                and np.array_equal(self.scalar_scale, other.scalar_scale))

