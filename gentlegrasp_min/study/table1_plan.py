"""The plan of the Table I study: its sizes (:class:`StudyScale`), splits and trainings.

A point draws whole grasps (``round(f x n)`` of each object's ``n``, nested over the fractions) and
splits them ``"random"`` (frames 80/20), ``"grasp"`` (unseen grasps) or ``"object:<id>"`` (one object out).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import _checks

__all__ = ["StudyScale", "FULL", "FAST", "FRACTIONS", "CURVE_MODELS", "study_splits", "study_plan"]

#: the learning curve's fractions of the paper-scale demonstrations
FRACTIONS = (0.01, 0.03, 0.1, 0.3, 1.0)
#: the networks of the learning curves (ratio = first / second)
CURVE_MODELS = ("coord_cnn", "dual_3x3")
_TEST_FRACTION = 0.2
_VAL_FRACTION = 0.1


@dataclass(frozen=True)
class StudyScale:
    """How big the study is.  ``grasps`` per training object (100: the paper's scale);
    ``fractions`` of the learning curve; ``seeds`` per point; ``epochs`` at full data, more for a
    smaller set (``ceil(min_samples / n_train)``, at most ``max_epochs``); ``profiles``;
    ``objects`` the training objects and ``folds`` those held out in turn (``object:<id>`` splits);
    ``rows`` the other Table I variants, trained at fraction 1 only, on the splits ``row_splits``
    (names of :func:`study_splits`; default the paper's ``"random"``); ``friction_hold_time`` of the
    demonstrations' friction measurement (s; the paper's 5)."""

    name: str
    grasps: int = 100
    fractions: tuple = FRACTIONS
    seeds: int = 3
    epochs: int = 3
    min_samples: int = 60_000
    max_epochs: int = 40
    batch_size: int = 256
    lr: float = 3e-3
    profiles: tuple = ("ideal", "tac3d")
    objects: tuple = (1, 2, 3, 4, 5, 6, 7)
    folds: tuple = (1, 2, 3, 4, 5, 6, 7)
    rows: tuple = ("dual_5x5", "dual_fewer", "dual_more")
    row_splits: tuple = ("random",)
    friction_hold_time: float = 5.0

    def __post_init__(self):
        for f in ("grasps", "seeds", "epochs", "max_epochs", "batch_size"):
            _checks.integer(f, getattr(self, f), 1)
        _checks.integer("min_samples", self.min_samples, 0)
        _checks.positive("lr", self.lr)
        _checks.positive("friction_hold_time", self.friction_hold_time)
        if not self.fractions or any(not (0.0 < float(f) <= 1.0) for f in self.fractions):
            raise ValueError(f"fractions must be a non-empty list of numbers in (0, 1], got {self.fractions!r}")
        if sorted(set(self.fractions)) != list(self.fractions):
            raise ValueError(f"fractions must be increasing without repeats, got {self.fractions!r}")
        from ..sim.profiles import PROFILES

        if not self.profiles or any(p not in PROFILES for p in self.profiles):
            raise ValueError(f"profiles must be a non-empty list of {PROFILES}, got {self.profiles!r}")
        if len(self.objects) < 2:
            raise ValueError(f"objects must name at least 2 training objects, got {self.objects!r}")
        bad = [f for f in self.folds if f not in self.objects]
        if bad:
            raise ValueError(f"folds {bad} are not among the training objects {self.objects}")
        from ..model import VARIANTS

        bad = [r for r in self.rows if r not in VARIANTS or r in CURVE_MODELS]
        if bad:
            raise ValueError(f"rows {bad}: the other Table I rows are among {[v for v in VARIANTS if v not in CURVE_MODELS]}")
        splits = ["random", "grasp"] + [f"object:{o}" for o in self.folds]   # study_splits(self)
        bad = [s for s in self.row_splits if s not in splits]
        if bad:
            raise ValueError(f"row_splits {bad}: the splits of this study are {splits}")

    def epochs_for(self, n_train: int) -> int:
        """The epochs of a training on ``n_train`` frames."""
        return int(min(self.max_epochs, max(self.epochs, math.ceil(self.min_samples / max(1, n_train)))))


#: The paper-scale study: objects 1-7 x 100 grasps, all five fractions, 7 folds, both profiles, 3 seeds.
FULL = StudyScale("full")
#: Every kind of point, small: 5 grasps per object, one fold (object 4 held out), 2 epochs at full data.
FAST = StudyScale("fast", grasps=5, epochs=2, min_samples=1_000, max_epochs=6, folds=(4,),
                  friction_hold_time=1.0)


def study_splits(scale: StudyScale) -> list[str]:
    """``["random", "grasp", "object:<id>", ...]`` of ``scale``."""
    return ["random", "grasp"] + [f"object:{o}" for o in scale.folds]


def _split_tag(split: str) -> int:
    return 0 if split == "random" else 1 if split == "grasp" else 100 + int(split.split(":")[1])


def _draw_grasps(episodes_by_object: dict, fraction: float, perms: dict) -> np.ndarray:
    """The first ``max(1, round(fraction x n))`` grasps of each object's permutation ``perms[o]``."""
    out = [perms[o][:max(1, int(round(fraction * len(perms[o]))))] for o in episodes_by_object]
    return np.sort(np.concatenate(out))


def _split_indices(d, split: str, seed: int, fractions) -> dict:
    """``{fraction: (train, val, test, n_grasps_train)}`` frame indices into the dataset ``d`` (which has
    ``object_id`` and ``episode``) for one split and seed (module docstring); validation is 10 % of the
    training grasps (of the training frames for the random split)."""
    from ..model import split_frames

    ss = np.random.SeedSequence([seed, _split_tag(split)])
    g_test, g_draw = (np.random.default_rng(c) for c in ss.spawn(2))
    n = len(d.target)
    objs = [int(o) for o in np.unique(d.object_id)]
    eps = {o: np.unique(d.episode[d.object_id == o]) for o in objs}
    if split.startswith("object:"):
        held = int(split.split(":")[1])
        if held not in eps:
            raise ValueError(f"split {split!r}: object {held} is not in the data (objects {objs})")
        test = np.flatnonzero(d.object_id == held)
        pool = {o: e for o, e in eps.items() if o != held}
    elif split == "grasp":
        pool, test_eps = {}, []
        for o, e in eps.items():
            if e.size < 2:
                raise ValueError(f"split 'grasp' needs at least 2 grasps of each object; object {o} has {e.size}")
            p = g_test.permutation(e)
            k = min(e.size - 1, max(1, int(round(_TEST_FRACTION * e.size))))
            test_eps.append(p[:k])
            pool[o] = p[k:]
        test = np.flatnonzero(np.isin(d.episode, np.concatenate(test_eps)))
    elif split == "random":
        pool, test = eps, None
    else:
        raise ValueError(f"split must be 'random', 'grasp' or 'object:<id>', got {split!r}")
    perms = {o: g_draw.permutation(e) for o, e in pool.items()}
    out = {}
    for f in fractions:
        grasps = _draw_grasps(pool, f, perms)
        frames = np.flatnonzero(np.isin(d.episode, grasps))
        s_test, s_val = np.random.SeedSequence([seed, _split_tag(split), int(round(f * 1e6))]).spawn(2)
        if split == "random":
            trval, te = split_frames("random", n, d.episode, _TEST_FRACTION, s_test, pool=frames)
            tr, va = split_frames("random", n, d.episode, _VAL_FRACTION, s_val, pool=trval)
        else:
            te = test
            # validation on whole training grasps; on frames when there are too few grasps for that
            by = "grasp" if int(round(_VAL_FRACTION * grasps.size)) >= 1 else "random"
            tr, va = split_frames(by, n, d.episode, _VAL_FRACTION, s_val, pool=frames)
        out[f] = (tr, va, te, int(np.unique(d.episode[tr]).size))
    return out


def study_plan(scale: StudyScale, datasets: dict, *, seed: int = 0, variants=None) -> list[dict]:
    """Every training of the study as a task (for :func:`gentlegrasp_min.study.table1.train_row`): its key
    ``(model, split, profile, fraction, seed)``, the frame indices, the network and the settings.
    ``datasets``: ``{profile: dataset}``; ``variants``: ``{name: ArchConfig}`` overriding
    :data:`~gentlegrasp_min.model.VARIANTS` (smaller networks for a quick run)."""
    from ..model import VARIANTS

    configs = {**{v: VARIANTS[v] for v in (*CURVE_MODELS, *scale.rows)}, **dict(variants or {})}
    tasks = []
    for profile in scale.profiles:
        d = datasets[profile]
        for split in study_splits(scale):
            for k in range(scale.seeds):
                s = seed + k
                idx = _split_indices(d, split, s, scale.fractions)
                for f in scale.fractions:
                    tr, va, te, n_grasps = idx[f]
                    full = f == scale.fractions[-1] == 1.0 and split in scale.row_splits
                    models = CURVE_MODELS + (tuple(scale.rows) if full else ())
                    for m in models:
                        tasks.append({
                            "key": (m, split, profile, float(f), s), "variant": m, "config": configs[m],
                            "split": split, "seed": s, "data": f"study_{profile}", "index": (tr, va, te),
                            "top": float(d.target[te].max()), "n_grasps": n_grasps,
                            "train": {"epochs": scale.epochs_for(tr.size), "batch_size": scale.batch_size,
                                      "lr": scale.lr, "schedule": "onecycle", "patience": "auto",
                                      "split": "random" if split == "random" else "grasp", "seed": s,
                                      "threads": 1, "max_time": None}})
    return tasks

