"""Training data of the networks: validation of a dataset's fields, the history inputs, the two
splits (``"random"`` over frames as in the paper, ``"grasp"`` whole grasps on one side) and the
checksum that identifies the data a model saw (``docs/design/demos-and-model.md``)."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from .. import _checks
from ..demos.dataset import dataset_profile
from ..io import array_checksum
from ..sim.profiles import PROFILES, SensorProfile, get_profile
from .networks import HISTORY_INPUTS, ArchConfig
from .normalise import CHUNK

__all__ = ["FrameData", "as_data", "training_threshold", "history_inputs", "split_random", "split_by_grasp",
           "split_frames", "check_indices", "data_checksum"]


@dataclass
class FrameData:
    """A validated dataset: ``coords``/``forces`` (N, rows, cols, 3), ``target`` (N,) N, ``episode`` (N,)
    integer grasp ids or None, ``scalars`` (N, 3) the :func:`history_inputs` (columns
    :data:`~gentlegrasp_min.model.HISTORY_INPUTS`) or None when the data lacks their columns
    (:func:`as_data`)."""

    coords: np.ndarray
    forces: np.ndarray | None
    target: np.ndarray
    episode: np.ndarray | None
    scalars: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.coords.shape[0])


def _field_array(name: str, a, rows: int, cols: int) -> np.ndarray:
    """A float field (N, rows, cols, 3) kept in its dtype (float32 datasets stay float32), finite."""
    if a is None:
        raise ValueError(f"the dataset has no {name}")
    a = np.asarray(a)
    if not np.issubdtype(a.dtype, np.floating):
        raise TypeError(f"{name} must be a float array, got dtype {a.dtype}")
    if a.ndim != 4 or a.shape[1:] != (rows, cols, 3):
        raise ValueError(f"{name} must have shape (N, {rows}, {cols}, 3), got {a.shape}")
    for lo in range(0, a.shape[0], CHUNK):
        if not np.all(np.isfinite(a[lo:lo + CHUNK])):
            bad = lo + int(np.argmax(~np.isfinite(a[lo:lo + CHUNK]).reshape(min(CHUNK, a.shape[0] - lo), -1)
                                     .all(axis=1)))
            raise ValueError(f"{name} contains NaN or inf (first at frame {bad})")
    return a


def as_data(data, config: ArchConfig | None = None, *, need_forces: bool = True) -> FrameData:
    """Accept a DemoDataset-like object (attributes coords, forces, target[, episode]), a mapping
    with those keys, or a tuple ``(coords, forces, target[, episode])``; validate shapes and values.

    ``scalars``: a ``scalars`` (N, k) attribute or key as given, else the :func:`history_inputs`
    when the data has ``frame_index``, ``f_mer_t``, ``command``, ``preload`` and ``episode``, else
    None; ValueError when ``config`` takes scalar inputs and the data has none, naming what is missing."""
    if isinstance(data, Mapping):
        get = data.get
    elif isinstance(data, (tuple, list)):
        if len(data) not in (3, 4):
            raise ValueError("data as a tuple must be (coords, forces, target) or (coords, forces, target, episode)")
        d = dict(zip(("coords", "forces", "target", "episode"), data))
        get = d.get
    elif hasattr(data, "coords") and hasattr(data, "target"):
        def get(k, default=None):
            return getattr(data, k, default)
    else:
        raise TypeError("data must be a DemoDataset, a mapping or a tuple (coords, forces, target[, episode]), "
                        f"got {type(data).__name__}")
    coords = get("coords")
    if coords is None:
        raise ValueError("the dataset has no coords")
    coords_arr = np.asarray(coords)
    rows, cols = (config.rows, config.cols) if config is not None else coords_arr.shape[1:3]
    coords = _field_array("coords", coords_arr, rows, cols)
    n = coords.shape[0]
    if n < 2:
        raise ValueError(f"the dataset must hold at least 2 frames, got {n}")
    forces = get("forces")
    if forces is not None or need_forces:
        forces = _field_array("forces", forces, rows, cols)
        if forces.shape[0] != n:
            raise ValueError(f"forces has {forces.shape[0]} frames, coords {n}")
    target = _checks.finite_array("target", get("target"))
    if target.shape != (n,):
        raise ValueError(f"target must have shape ({n},) like coords, got {target.shape}")
    episode = get("episode")
    if episode is not None:
        episode = np.asarray(episode)
        if episode.shape != (n,) or not np.issubdtype(episode.dtype, np.integer):
            raise ValueError(f"episode must be integer ids of shape ({n},), got {episode.shape} {episode.dtype}")
    return FrameData(coords, forces, target, episode, _scalars(get, n, episode, config))


_HISTORY_COLUMNS = ("frame_index", "f_mer_t", "command", "preload", "episode")


def _scalars(get, n: int, episode, config) -> np.ndarray | None:
    """The scalar inputs of :func:`as_data` (see there)."""
    want = tuple(config.scalars) if config is not None else ()
    given = get("scalars")
    if given is not None:
        s = _checks.finite_array("scalars", given, ndim=2)
        if s.shape[0] != n or (want and s.shape[1] != len(want)):
            raise ValueError(f"scalars must have shape ({n}, {len(want) or 'k'}), got {s.shape}")
        return s
    cols = {k: (episode if k == "episode" else get(k)) for k in _HISTORY_COLUMNS}
    missing = [k for k, v in cols.items() if v is None]
    if missing:
        if want:
            raise ValueError(f"a network with the scalar inputs {want} needs the dataset's columns "
                             f"{list(_HISTORY_COLUMNS)} (a DemoDataset has them) or a 'scalars' array; "
                             f"missing {missing}")
        return None
    s = history_inputs(**cols)
    return s if not want else s[:, [HISTORY_INPUTS.index(w) for w in want]]


def history_inputs(frame_index, f_mer_t, command, preload, episode) -> np.ndarray:
    """The history inputs (N, 3), columns :data:`~gentlegrasp_min.model.HISTORY_INPUTS`, of every frame,
    computed causally from the frames of its own episode at or before it:

    * ``frame_index`` — camera frames since the load phase began (eq. 13's t), as given;
    * ``f_mer_t_max`` — the largest ``f_mer_t`` (N) over the episode's frames with ``frame_index`` <=
      this one's (eq. 12's ``max(F_MER,t^k, F_m^{k-1})``);
    * ``previous_command`` — the ``command`` (N, the command issued after a frame) of the episode's
      latest earlier frame, i.e. the command in force at this frame (an Observation's ``command``);
      the episode's ``preload`` at its first frame.

    All arguments (N,); the rows may come in any order (a DemoDataset's are sorted by episode, then
    frame); compute them on whole grasps (a subset of a grasp's frames has other history inputs).
    ValueError for mismatched lengths, non-finite values, a negative or repeated (episode,
    frame_index) pair."""
    ep = np.asarray(episode)
    if ep.ndim != 1 or not np.issubdtype(ep.dtype, np.integer):
        raise ValueError(f"episode must be a 1-D array of integer ids, got {ep.shape} {ep.dtype}")
    n = ep.size
    k = _checks.finite_array("frame_index", frame_index, ndim=1)
    fmt = _checks.finite_array("f_mer_t", f_mer_t, ndim=1)
    cmd = _checks.finite_array("command", command, ndim=1)
    pre = _checks.finite_array("preload", preload, ndim=1)
    for name, a in (("frame_index", k), ("f_mer_t", fmt), ("command", cmd), ("preload", pre)):
        if a.size != n:
            raise ValueError(f"{name} has {a.size} rows, episode {n}")
    if np.any(k < 0):
        raise ValueError("frame_index must be >= 0 (frames since the load phase began)")
    order = np.lexsort((k, ep))
    e_s, k_s = ep[order], k[order]
    start = np.ones(n, dtype=bool)
    start[1:] = e_s[1:] != e_s[:-1]
    if np.any(~start[1:] & (k_s[1:] == k_s[:-1])):
        raise ValueError("two rows share an (episode, frame_index): the history of a frame is ambiguous")
    fmax = np.empty(n)
    bounds = np.append(np.flatnonzero(start), n)
    f_s = fmt[order]
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        fmax[lo:hi] = np.maximum.accumulate(f_s[lo:hi])
    prev = np.empty(n)
    prev[1:] = cmd[order][:-1]
    prev[start] = pre[order][start]
    out = np.empty((n, 3))
    out[order] = np.column_stack([k_s, fmax, prev])
    return out


def split_random(n: int, test_fraction: float = 0.2, *, seed=0) -> tuple[np.ndarray, np.ndarray]:
    """The paper's split: a random ``test_fraction`` of the ``n`` frames -> (train, test) indices,
    each sorted.  Neighbouring frames of one grasp land on both sides.  ValueError if a side is empty."""
    n = _checks.integer("n", n, 1)
    test_fraction = _checks.in_range("test_fraction", test_fraction, 0.0, 1.0, lo_open=True, hi_open=True)
    perm = _checks.rng(seed).permutation(n)
    n_test = int(round(test_fraction * n))
    if n_test == 0 or n_test == n:
        raise ValueError(f"a {test_fraction:g} split of {n} frames leaves an empty side "
                         f"({n - n_test} train, {n_test} test)")
    return np.sort(perm[n_test:]), np.sort(perm[:n_test])


def split_by_grasp(episode, test_fraction: float = 0.2, *, seed=0) -> tuple[np.ndarray, np.ndarray]:
    """Whole grasps on one side: a random ``test_fraction`` of the distinct episode ids -> (train,
    test) frame indices, each sorted.  ValueError if a side is empty (e.g. a single grasp)."""
    episode = np.asarray(episode)
    if episode.ndim != 1 or episode.size == 0 or not np.issubdtype(episode.dtype, np.integer):
        raise ValueError(f"episode must be a non-empty 1-D array of integer ids, got {episode.shape} {episode.dtype}")
    test_fraction = _checks.in_range("test_fraction", test_fraction, 0.0, 1.0, lo_open=True, hi_open=True)
    ids = np.unique(episode)
    perm = _checks.rng(seed).permutation(ids)
    n_test = int(round(test_fraction * ids.size))
    if n_test == 0 or n_test == ids.size:
        raise ValueError(f"a {test_fraction:g} split of {ids.size} grasp(s) leaves an empty side "
                         f"({ids.size - n_test} train, {n_test} test); use more grasps or split='random'")
    test = np.isin(episode, perm[:n_test])
    return np.flatnonzero(~test), np.flatnonzero(test)


def split_frames(kind: str, n: int, episode, fraction: float, seed, pool: np.ndarray | None = None):
    """Split the frames ``pool`` (default all) by frame (``kind="random"``, :func:`split_random`) or by
    grasp (``"grasp"``, :func:`split_by_grasp` on ``episode``); returns absolute (a, b) indices, the
    ``fraction`` on side b."""
    pool = np.arange(n) if pool is None else pool
    if kind == "random":
        a, b = split_random(pool.size, fraction, seed=seed)
    elif kind == "grasp":
        if episode is None:
            raise ValueError("split='grasp' needs per-frame episode ids (data.episode)")
        a, b = split_by_grasp(episode[pool], fraction, seed=seed)
    else:
        raise ValueError(f"split must be 'random' or 'grasp', got {kind!r}")
    return pool[a], pool[b]


def data_checksum(data) -> str:
    """SHA-256 over the training arrays (coords, forces, target): identifies the data a model saw."""
    d = data if isinstance(data, FrameData) else as_data(data, need_forces=False)
    h = hashlib.sha256()
    for name in ("coords", "forces", "target"):
        a = getattr(d, name)
        h.update(name.encode())
        h.update(b"-" if a is None else array_checksum(a).encode())
    return h.hexdigest()


def training_threshold(data) -> float | None:
    """N, the contact-mask threshold of the sensor whose demonstrations ``data`` holds (so a network
    masks a raw field where its training sensor did): ``mask_threshold()`` of the
    :class:`~gentlegrasp_min.sim.profiles.SensorProfile` in its metadata, or of the built-in profile it
    names (:func:`gentlegrasp_min.demos.dataset_profile`); None (the normaliser's default) otherwise."""
    meta = getattr(data, "metadata", None)
    if not isinstance(meta, Mapping):
        return None
    prof = ((meta.get("parameters") or {}).get("episode_kwargs") or {}).get("profile")
    if isinstance(prof, SensorProfile):
        return prof.mask_threshold()
    name = dataset_profile(data)
    return get_profile(name).mask_threshold() if name in PROFILES else None


def check_indices(name: str, idx, n: int) -> np.ndarray:
    """``idx`` as int64 frame indices into ``n`` frames: ValueError naming ``name`` if not 1-D integers,
    empty or out of range."""
    idx = np.asarray(idx)
    if idx.ndim != 1 or not (idx.size == 0 or np.issubdtype(idx.dtype, np.integer)):
        raise ValueError(f"{name} must be a 1-D array of frame indices, got {idx.shape} {idx.dtype}")
    if idx.size == 0:
        raise ValueError(f"{name} is empty: every split needs at least one frame")
    if idx.min() < 0 or idx.max() >= n:
        raise ValueError(f"{name} must index frames 0..{n - 1}, got {idx.min()}..{idx.max()}")
    return idx.astype(np.int64)
