"""The demonstration dataset (paper, section II-B): load-phase tactile frames, their next-frame
grasp-force targets (N) and per-frame columns; saved as a compressed npz with a JSON sidecar."""

from __future__ import annotations

import copy
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from .. import _checks, plotstyle
from .._equality import deep_equal
from ..io import jsonable, load_arrays, save_arrays

__all__ = ["DATASET_KIND", "FRAME_COLUMNS", "DemoDataset", "dataset_profile"]

#: ``kind`` of a saved dataset in its JSON sidecar (:func:`gentlegrasp_min.io.load_arrays`).
DATASET_KIND = "gentlegrasp_min.demos.DemoDataset"
#: per-frame columns of a :class:`DemoDataset` besides ``coords``/``forces``, with dtypes.
FRAME_COLUMNS = {
    "target": np.float64, "object_id": np.int32, "episode": np.int32, "grasp": np.int32,
    "frame_index": np.int32, "time": np.float64, "command": np.float64, "grasp_force": np.float64,
    "measured_grasp_force": np.float64, "load_force": np.float64, "f_mer_n": np.float64,
    "f_mer_t": np.float64, "contact_factor": np.float64, "stick_ratio": np.float64,
    "slip": np.bool_, "mu_measured": np.float64, "mu_true": np.float64, "f_min": np.float64,
    "preload": np.float64, "speed_factor": np.float64,
}


@dataclass
class DemoDataset:
    """A demonstration dataset: ``N`` load-phase tactile frames with their next-frame force targets.

    Arrays (first axis ``N`` frames, sorted by episode then frame):

    * ``coords`` (N, rows, cols, 3) float32, deformed marker positions (m) — the network's input;
    * ``forces`` (N, rows, cols, 3) float32, FEM-reconstructed nodal forces on the gel (N);
    * ``target`` (N,) the grasp-force command (N) issued after the frame: the label;
    * ``object_id``, ``episode`` (global index ``object position x grasps + grasp``), ``grasp``
      (within the object), ``frame_index`` (load-phase frame, eq. 13's t), ``time`` (s in the
      episode), ``command`` (= target), ``grasp_force`` (actual, N), ``measured_grasp_force``
      (eq. 11), ``load_force``, ``f_mer_n``, ``f_mer_t`` (eqs. 9-10), ``contact_factor`` (eq. 8 with
      the *true* mu, as ``Episode`` records it for plots; the controller never sees it),
      ``stick_ratio`` (analytic stick area fraction), ``slip`` (bool), ``mu_measured``, ``mu_true``, ``f_min``, ``preload``,
      ``speed_factor`` (the time-resampling factor of the episode).

    ``metadata``: seed, parameters, package version, the measured mu per object, one entry per
    episode (``episodes``) and the skipped episodes with their reasons (``skipped``).
    Built by :func:`~gentlegrasp_min.demos.generate_demos`; :meth:`save`/:meth:`load` store it.
    """

    coords: np.ndarray
    forces: np.ndarray
    target: np.ndarray
    object_id: np.ndarray
    episode: np.ndarray
    grasp: np.ndarray
    frame_index: np.ndarray
    time: np.ndarray
    command: np.ndarray
    grasp_force: np.ndarray
    measured_grasp_force: np.ndarray
    load_force: np.ndarray
    f_mer_n: np.ndarray
    f_mer_t: np.ndarray
    contact_factor: np.ndarray
    stick_ratio: np.ndarray
    slip: np.ndarray
    mu_measured: np.ndarray
    mu_true: np.ndarray
    f_min: np.ndarray
    preload: np.ndarray
    speed_factor: np.ndarray
    metadata: dict = field(default_factory=dict)

    FIELD_DTYPE = np.float32

    def __post_init__(self):
        self.validate()

    def equals(self, other) -> bool:
        """True when ``other`` is a DemoDataset with the same arrays (same shapes, dtypes and values,
        NaN equal to NaN) and the same metadata; ``==`` does the same."""
        return isinstance(other, DemoDataset) and deep_equal(self.arrays(), other.arrays()) and \
            deep_equal(self.metadata, other.metadata)

    def __eq__(self, other):
        if not isinstance(other, DemoDataset):
            return NotImplemented
        return self.equals(other)

    __hash__ = None  # mutable, compared by value

    # -------------------------------------------------------------- structure
    @classmethod
    def array_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls) if f.name != "metadata")

    def arrays(self) -> dict[str, np.ndarray]:
        """Every array by name."""
        return {k: getattr(self, k) for k in self.array_names()}

    def validate(self) -> None:
        """Check shapes, dtypes and finiteness; ValueError naming the array otherwise."""
        for name in ("coords", "forces"):
            a = getattr(self, name)
            if not isinstance(a, np.ndarray) or a.ndim != 4 or a.shape[-1] != 3:
                raise ValueError(f"{name} must be an array of shape (N, rows, cols, 3), got "
                                 f"{getattr(a, 'shape', type(a).__name__)}")
            if a.dtype not in (np.float32, np.float64):
                raise ValueError(f"{name} must be float32 or float64, got {a.dtype}")
        n = self.coords.shape[0]
        if self.forces.shape != self.coords.shape:
            raise ValueError(f"forces has shape {self.forces.shape}, coords {self.coords.shape}")
        for name, dt in FRAME_COLUMNS.items():
            a = getattr(self, name)
            if not isinstance(a, np.ndarray) or a.shape != (n,):
                raise ValueError(f"{name} must have shape ({n},) like coords, got "
                                 f"{getattr(a, 'shape', type(a).__name__)}")
            if a.dtype != np.dtype(dt):
                raise ValueError(f"{name} must have dtype {np.dtype(dt)}, got {a.dtype}")
        for name in ("target", "time", "grasp_force", "load_force", "f_mer_n", "f_mer_t",
                     "mu_measured"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(f"{name} contains NaN or inf")
        if not isinstance(self.metadata, dict):
            raise TypeError(f"metadata must be a dict, got {type(self.metadata).__name__}")

    def __len__(self) -> int:
        return int(self.coords.shape[0])

    @property
    def n_episodes(self) -> int:
        return int(np.unique(self.episode).size)

    @property
    def grid_shape(self) -> tuple[int, int]:
        return tuple(self.coords.shape[1:3])

    def __repr__(self) -> str:
        objs = sorted(set(self.object_id.tolist()))
        return (f"DemoDataset({len(self)} frames, {self.n_episodes} episodes, objects {objs}, "
                f"{len(self.metadata.get('skipped', []))} skipped)")

    def subset(self, index) -> "DemoDataset":
        """The frames selected by ``index`` (a boolean mask or integer indices), same metadata."""
        index = np.asarray(index)
        if index.dtype == bool and index.shape != (len(self),):
            raise ValueError(f"index: a mask must have shape ({len(self)},), got {index.shape}")
        return DemoDataset(**{k: v[index] for k, v in self.arrays().items()},
                           metadata=copy.deepcopy(self.metadata))

    def split(self, test_fraction: float = 0.2, *, by: str = "frame",
              seed=0) -> tuple["DemoDataset", "DemoDataset"]:
        """A random ``(train, test)`` split: ``by="frame"`` (the paper's 80/20 over frames) or
        ``by="episode"`` (whole grasps on one side, so the test frames come from unseen grasps)."""
        test_fraction = _checks.in_range("test_fraction", test_fraction, 0.0, 1.0, lo_open=True, hi_open=True)
        gen = _checks.rng(seed)
        if by == "frame":
            perm = gen.permutation(len(self))
            n_test = int(round(test_fraction * len(self)))
            test = np.zeros(len(self), dtype=bool)
            test[perm[:n_test]] = True
        elif by == "episode":
            eps = np.unique(self.episode)
            perm = gen.permutation(eps)
            n_test = max(1, int(round(test_fraction * eps.size))) if eps.size > 1 else 0
            test = np.isin(self.episode, perm[:n_test])
        else:
            raise ValueError(f"by must be 'frame' or 'episode', got {by!r}")
        return self.subset(~test), self.subset(test)

    def episode_frames(self, episode: int) -> "DemoDataset":
        """The frames of one episode (global index)."""
        mask = self.episode == _checks.integer("episode", episode)
        if not mask.any():
            raise ValueError(f"episode {episode} is not in the dataset (skipped or out of range)")
        return self.subset(mask)

    # -------------------------------------------------------------- statistics
    def summary(self) -> dict:
        """Per-object statistics (frames, episodes, mean frames per episode, target range, mu)."""
        per = {}
        for oid in sorted(set(self.object_id.tolist())):
            m = self.object_id == oid
            per[int(oid)] = {
                "frames": int(m.sum()), "episodes": int(np.unique(self.episode[m]).size),
                "frames_per_episode": float(m.sum() / max(1, np.unique(self.episode[m]).size)),
                "target_min": float(self.target[m].min()), "target_max": float(self.target[m].max()),
                "target_mean": float(self.target[m].mean()),
                "mu_measured": float(self.mu_measured[m][0]), "mu_true": float(self.mu_true[m][0]),
                "f_min": float(self.f_min[m][0]),
            }
        return {"frames": len(self), "episodes": self.n_episodes,
                "skipped": len(self.metadata.get("skipped", [])),
                "bytes": int(sum(a.nbytes for a in self.arrays().values())), "objects": per}

    def summary_text(self) -> str:
        """:meth:`summary` as a small table."""
        s = self.summary()
        lines = [f"{s['frames']} frames from {s['episodes']} episodes ({s['skipped']} skipped), "
                 f"{s['bytes'] / 1e6:.1f} MB in memory",
                 f"{'object':>6} {'frames':>7} {'grasps':>6} {'fr/gr':>6} {'mu_meas':>8} {'mu_true':>8} "
                 f"{'F_min':>6} {'target min-max (N)':>19}"]
        for oid, r in s["objects"].items():
            lines.append(f"{oid:>6} {r['frames']:>7} {r['episodes']:>6} {r['frames_per_episode']:>6.1f} "
                         f"{r['mu_measured']:>8.3f} {r['mu_true']:>8.3f} {r['f_min']:>6.2f} "
                         f"{r['target_min']:>9.2f} - {r['target_max']:<6.2f}")
        return "\n".join(lines)

    def plot_summary(self, axes=None):
        """Three panels: frames per object, target vs load force by object, target / F_min over
        the load phase; returns the axes."""

        if axes is None:
            _, axes = plotstyle.subplots(1, 3, figsize=(12, 3.4))
        s = self.summary()["objects"]
        ids = list(s)
        axes[0].bar([str(i) for i in ids], [s[i]["frames"] for i in ids], color="tab:blue")
        axes[0].set_xlabel("object")
        axes[0].set_ylabel("frames")
        for oid in ids:
            m = self.object_id == oid
            axes[1].plot(self.load_force[m], self.target[m], ".", ms=1.5, label=str(oid))
            axes[2].plot(self.frame_index[m], self.target[m] / self.f_min[m], ".", ms=1.5)
        axes[1].set_xlabel("load force (N)")
        axes[1].set_ylabel("target grasp force (N)")
        plotstyle.legend_outside(axes[2], source=axes[1], markerscale=4, title="object")  # off the data
        axes[2].axhline(1.0, color="k", ls=":", lw=0.8)
        axes[2].axhline(1.6, color="tab:red", ls=":", lw=0.8)
        axes[2].set_xlabel("load-phase frame")
        axes[2].set_ylabel("target / F_min")
        return axes

    # -------------------------------------------------------------- storage
    def save(self, path) -> Path:
        """Write ``path`` (.npz, compressed) and its JSON sidecar, atomically; returns the npz path."""

        meta = dict(self.metadata)
        meta["n_frames"] = len(self)
        meta["grid_shape"] = list(self.grid_shape)
        return save_arrays(path, DATASET_KIND, self.arrays(), jsonable(meta))

    @classmethod
    def load(cls, path) -> "DemoDataset":
        """Load what :meth:`save` wrote; ValueError for a truncated, modified or foreign file."""

        arrays, meta = load_arrays(path, DATASET_KIND)
        want = set(cls.array_names())
        if set(arrays) != want:
            raise ValueError(f"{path} holds arrays {sorted(arrays)}, a DemoDataset needs {sorted(want)}")
        try:
            return cls(**arrays, metadata=meta.get("metadata", {}))
        except (ValueError, TypeError) as exc:
            raise ValueError(f"{path} is not a valid DemoDataset: {exc}") from None


def dataset_profile(ds) -> str:
    """The name of the sensor profile a :class:`DemoDataset` was generated under (its
    ``episode_kwargs``); ``"ideal"`` for a dataset that names none."""
    kwargs = ds.metadata.get("parameters", {}).get("episode_kwargs", {}) or {}
    prof = kwargs.get("profile")
    return "ideal" if prof is None else str(getattr(prof, "name", prof))
