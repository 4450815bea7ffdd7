"""Table I as a study: learning curves, three splits, both sensor profiles, several seeds.

Run from the shell with ``python -m gentlegrasp_min study table1 [--fast]``; figures in
``notebooks/06_dual_cnn.ipynb`` (:func:`plot_table1_study`).

The paper gives Table I as one number per network.  :func:`run_table1_study` measures, for the
CoordCNN (deformation only) and the Dual-CNN (3 x 3 kernels):

* a **learning curve**: trained on a fraction (1, 3, 10, 30, 100 %) of the paper-scale
  demonstrations (objects 1-7 x 100 grasps, :func:`gentlegrasp_min.demos.generate_demos`).  Whole
  grasps are drawn, never frames: ``round(f x n)`` of each object's ``n`` available grasps (at least
  one), nested (the grasps of a smaller fraction are among those of a larger one, for a seed);
* three **splits**: ``"random"`` (the paper's: the drawn grasps' frames split 80/20 at random, so
  the test frames are neighbours of training frames), ``"grasp"`` (20 % of each object's grasps held
  out for the test, the fraction drawn from the rest: unseen grasps of the training objects) and
  ``"object:<id>"`` (leave one object out: the test is every frame of object ``id``, the fraction is
  drawn from the other six objects' grasps);
* both **sensor profiles** (``"ideal"`` and ``"tac3d"``, :mod:`gentlegrasp_min.sim.profiles`): the
  same seed generates the same grasps under both, so the profiles are compared on paired data;
* several **seeds** per point: the seed draws the grasps, the split, the weights and the shuffling.
  A point (model, split, profile, fraction) reports the test MSEs of its seeds, their mean and
  standard deviation (``ddof=1``), and the CoordCNN / Dual-CNN ratio is taken per seed (the two
  networks of a seed see the same frames) and summarised by its mean, standard deviation and range.

The other rows of Table I (Dual-CNN 5 x 5, one layer fewer, one more) are trained at full data only,
on the random split by default (``StudyScale.row_splits``): the paper's Table I is a random split, and
their leave-one-object-out folds alone would cost the full study about 110 CPU minutes
(``benchmarks/bench_study.py``), twice its 60-minute budget.
Validation (which picks the best epoch) is 10 % of the training grasps (whole grasps; for the random
split 10 % of its training frames, the paper's way).

Training (:class:`StudyScale`): Adam with the one-cycle schedule of
:func:`gentlegrasp_min.model.train`, ``epochs`` epochs at full data; a smaller set trains for more
epochs, ``ceil(min_samples / n_train)`` up to ``max_epochs``, so that a 1 % network is not judged
after a handful of steps.  Every training runs on one torch thread; ``workers`` of them run at once
in forked processes (:mod:`gentlegrasp_min.model.parallel`), with results bit-identical to a serial
run on the same machine.

Resumable: every finished training (model, split, profile, fraction, seed) is written into the
study's JSON as it completes (an all-or-nothing save of ``<out>.json`` and ``<out>.md``); a rerun with
the same settings and the same data skips the trainings it finds there, so Ctrl-C loses at most the
trainings that were running.  The demonstration sets are cached (``io.cache_dir()``) so a resumed
study does not regenerate them.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import DATA_DIR
from .. import __version__, _checks, plotstyle
from ..io import jsonable

__all__ = ["StudyScale", "FULL", "FAST", "FRACTIONS", "CURVE_MODELS", "STUDY_KIND", "Table1Study",
           "run_table1_study", "study_plan", "study_splits", "load_table1_study", "plot_table1_study",
           "STUDY_PATH"]

#: ``kind`` of a saved study JSON (it lists the markdown beside it)
STUDY_KIND = "gentlegrasp_min.study.table1"
#: the learning curve's fractions of the paper-scale demonstrations
FRACTIONS = (0.01, 0.03, 0.1, 0.3, 1.0)
#: the networks of the learning curves (ratio = first / second)
CURVE_MODELS = ("coord_cnn", "dual_3x3")
#: the study shipped with the package (``python -m gentlegrasp_min study table1``)
STUDY_PATH = DATA_DIR / "table1_study"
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


#: The paper-scale study (objects 1-7 x 100 grasps, all five fractions, 7 folds, both profiles, 3
#: seeds); ``benchmarks/bench_study.py`` estimates its time.
FULL = StudyScale("full")
#: Every kind of point, small: 5 grasps per object, one fold (object 4 held out), 2 epochs at full
#: data; within 5 min on 2 idle cores (``benchmarks/bench_study.py``).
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
    ``object_id`` and ``episode``) for one split and seed (module docstring)."""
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
    """Every training of the study as a task (for :func:`gentlegrasp_min.study.ablation.train_row`): its key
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


def _study_task(task: dict) -> dict:
    """One training of the study, in this process or a worker: the frames of the task (only those:
    :func:`~gentlegrasp_min.model.train` normalises its whole dataset) cut out of the shared set."""
    from .ablation import train_row
    from ..model import FrameData
    from ..model.parallel import shared_data

    d = shared_data(task["data"])
    tr, va, te = task["index"]
    idx = np.unique(np.concatenate([tr, va, te]))
    if idx.size == len(d.target):   # every frame: no copy
        sub, local = d, (tr, va, te)
    else:
        sub = FrameData(d.coords[idx], d.forces[idx], d.target[idx], d.episode[idx])
        local = tuple(np.searchsorted(idx, i) for i in (tr, va, te))
    t0 = time.perf_counter()
    row, _ = train_row(sub, {**task, "index": local})
    return {"mse": row["test_mse"], "rmse": row["rmse"], "mae": row["mae"], "accuracy": row["accuracy"],
            "n_train": row["n_train"], "n_val": row["n_val"], "n_test": row["n_test"],
            "n_grasps": task["n_grasps"], "epochs": row["epochs_run"], "best_epoch": row["best_epoch"],
            "train_s": time.perf_counter() - t0}


def _key(run) -> tuple:
    return (run["model"], run["split"], run["profile"], float(run["fraction"]), int(run["seed"]))


def _std(x) -> float:
    return float(np.std(x, ddof=1)) if len(x) > 1 else math.nan


@dataclass
class Table1Study:
    """The study: ``runs`` (one per finished training: ``model``, ``split``, ``profile``,
    ``fraction``, ``seed``, ``mse`` (N^2), ``rmse``, ``mae``, ``accuracy``, ``n_train``, ``n_grasps``,
    ``epochs``, ``train_s``, ...) and ``params`` (how it was made: the scale, the seed, the networks,
    the datasets' checksums, the command).  :attr:`points` and :attr:`ratios` summarise the runs."""

    runs: list = field(default_factory=list)
    params: dict = field(default_factory=dict)

    @property
    def points(self) -> list[dict]:
        """One per (model, split, profile, fraction): ``seeds`` (how many), ``mse`` (the list, in seed
        order), ``mse_mean``, ``mse_std`` (ddof=1; NaN for one seed), ``accuracy_mean``,
        ``n_train_mean`` (frames), ``n_grasps_mean`` (training grasps), ``train_s_mean``."""
        groups: dict = {}
        for r in sorted(self.runs, key=_key):
            groups.setdefault(_key(r)[:4], []).append(r)
        out = []
        for (m, s, p, f), rs in groups.items():
            mse = [r["mse"] for r in rs]
            out.append({"model": m, "split": s, "profile": p, "fraction": f, "seeds": len(rs),
                        "seed_values": [r["seed"] for r in rs], "mse": mse, "mse_mean": float(np.mean(mse)),
                        "mse_std": _std(mse), "accuracy_mean": float(np.mean([r["accuracy"] for r in rs])),
                        "n_train_mean": float(np.mean([r["n_train"] for r in rs])),
                        "n_grasps_mean": float(np.mean([r["n_grasps"] for r in rs])),
                        "train_s_mean": float(np.mean([r["train_s"] for r in rs]))})
        return out

    def point(self, model: str, split: str, profile: str, fraction: float) -> dict:
        for p in self.points:
            if (p["model"], p["split"], p["profile"]) == (model, split, profile) and \
                    math.isclose(p["fraction"], fraction):
                return p
        raise KeyError(f"no point ({model!r}, {split!r}, {profile!r}, {fraction})")

    @property
    def ratios(self) -> list[dict]:
        """CoordCNN / Dual-CNN test-MSE ratio per (split, profile, fraction): ``ratio`` the per-seed
        ratios (seeds where both networks finished), ``ratio_mean``, ``ratio_std``, ``ratio_min``,
        ``ratio_max``, ``ratio_of_means``; plus ``split="object:mean"`` (per seed the mean MSE over the
        folds of each network, then the ratio) when every fold of a seed is there."""
        by = {(r["split"], r["profile"], float(r["fraction"]), r["seed"], r["model"]): r["mse"] for r in self.runs}
        a, b = CURVE_MODELS
        cells: dict = {}
        for (s, p, f, seed, m) in by:
            if m == a and (s, p, f, seed, b) in by:
                cells.setdefault((s, p, f), []).append((seed, by[(s, p, f, seed, a)], by[(s, p, f, seed, b)]))
        folds = sorted({k[0] for k in by if k[0].startswith("object:")})
        if folds:   # the mean over the folds, per seed
            for (p, f, seed) in sorted({(k[1], k[2], k[3]) for k in by}):
                pairs = [(by.get((s, p, f, seed, a)), by.get((s, p, f, seed, b))) for s in folds]
                if all(x is not None and y is not None for x, y in pairs):
                    cells.setdefault(("object:mean", p, f), []).append(
                        (seed, float(np.mean([x for x, _ in pairs])), float(np.mean([y for _, y in pairs]))))
        out = []
        for (s, p, f), v in sorted(cells.items(), key=lambda kv: (kv[0][1], _split_order(kv[0][0]), kv[0][2])):
            v.sort()
            r = [x / y for _, x, y in v]
            out.append({"split": s, "profile": p, "fraction": f, "seeds": len(r), "ratio": r,
                        "ratio_mean": float(np.mean(r)), "ratio_std": _std(r), "ratio_min": float(min(r)),
                        "ratio_max": float(max(r)),
                        "ratio_of_means": float(np.mean([x for _, x, _ in v]) / np.mean([y for _, _, y in v]))})
        return out

    def object_mean(self) -> list[dict]:
        """Per (model, profile, fraction): the leave-one-object-out MSE averaged over the folds, per
        seed (seeds with every fold), then mean and std over the seeds."""
        folds = sorted({r["split"] for r in self.runs if r["split"].startswith("object:")})
        by: dict = {}
        for r in self.runs:
            if r["split"] in folds:
                by.setdefault((r["model"], r["profile"], float(r["fraction"]), r["seed"]), {})[r["split"]] = r["mse"]
        groups: dict = {}
        for (m, p, f, seed), per in sorted(by.items()):
            if len(per) == len(folds):
                groups.setdefault((m, p, f), []).append(float(np.mean(list(per.values()))))
        return [{"model": m, "split": "object:mean", "profile": p, "fraction": f, "folds": len(folds),
                 "seeds": len(v), "mse": v, "mse_mean": float(np.mean(v)), "mse_std": _std(v)}
                for (m, p, f), v in groups.items()]

    def to_dict(self) -> dict:
        return jsonable({"points": self.points, "ratios": self.ratios, "object_mean": self.object_mean(),
                         "runs": self.runs, "params": self.params, "package_version": __version__})

    # ------------------------------------------------------------------------------------ markdown
    def to_markdown(self) -> str:
        from ..model import TABLE1_LABELS, TABLE1_PAPER

        p = self.params
        sc = p.get("scale", {})
        lines = ["# Table I as a study", ""]
        if p.get("command"):
            lines += ["Made by", "", "```", p["command"], "```", ""]
        n_done, n_all = len(self.runs), p.get("n_trainings", len(self.runs))
        lines += [f"gentlegrasp_min {__version__}; scale `{sc.get('name', '?')}`: {sc.get('grasps', '?')} grasps "
                  f"per training object {sc.get('objects', '')}, {sc.get('seeds', '?')} seeds per point, "
                  f"{sc.get('epochs', '?')} epochs at full data (small sets up to {sc.get('max_epochs', '?')}, "
                  f"at least {sc.get('min_samples', '?')} samples), one torch thread per training, "
                  f"{p.get('workers', '?')} at once; {n_done} of {n_all} trainings"
                  + (" (**incomplete**: rerun the same command to finish it)" if n_done < n_all else "")
                  + f"; wall time {p.get('wall_s', math.nan):.0f} s"
                  + (f" in the last run, {p.get('wall_s', 0.0) + p['wall_s_before']:.0f} s over all runs"
                     if p.get("wall_s_before") else "")
                  + (f" on {p['machine']['cpu_count']} cores" if "machine" in p else "") + ".", ""]
        for prof, ds in p.get("datasets", {}).items():
            lines.append(f"- profile `{prof}`: {ds.get('n_frames')} frames, {ds.get('n_grasps')} grasps "
                         f"(generated in {ds.get('generate_s', math.nan):.0f} s)")
        lines += ["", "Test MSE (N², mean ± std over seeds) against the fraction of the demonstrations "
                  "(whole grasps drawn); `object` is the leave-one-object-out MSE averaged over the folds.", ""]
        pts = {(q["model"], q["split"], q["profile"], q["fraction"]): q for q in self.points}
        om = {(q["model"], q["profile"], q["fraction"]): q for q in self.object_mean()}
        rat = {(q["split"], q["profile"], q["fraction"]): q for q in self.ratios}
        profiles = list(dict.fromkeys(q["profile"] for q in self.points))
        fractions = sorted({q["fraction"] for q in self.points})
        kinds = [s for s in ("random", "grasp") if any(q["split"] == s for q in self.points)]
        has_obj = bool(om)

        def cell(q):
            if q is None:
                return "–"
            sd = "" if not math.isfinite(q["mse_std"]) else f" ± {q['mse_std']:.4f}"
            return f"{q['mse_mean']:.4f}{sd}"

        def rcell(q):
            if q is None:
                return "–"
            sd = "" if not math.isfinite(q["ratio_std"]) else f" ± {q['ratio_std']:.2f}"
            return f"{q['ratio_mean']:.2f}{sd} [{q['ratio_min']:.2f}, {q['ratio_max']:.2f}]"

        cols = kinds + (["object"] if has_obj else [])
        for prof in profiles:
            lines += [f"## Profile `{prof}`", "",
                      "| fraction | model | " + " | ".join(cols) + " |", "|" + " --- |" * (2 + len(cols))]
            for f in fractions:
                for m in CURVE_MODELS:
                    cells = [cell(pts.get((m, s, prof, f))) for s in kinds]
                    if has_obj:
                        cells.append(cell(om.get((m, prof, f))))
                    lines.append(f"| {f:g} | {TABLE1_LABELS[m].split(' (')[0] if m == 'coord_cnn' else 'Dual-CNN'} | "
                                 + " | ".join(cells) + " |")
                rc = [rcell(rat.get((s, prof, f))) for s in kinds] + ([rcell(rat.get(("object:mean", prof, f)))]
                                                                      if has_obj else [])
                lines.append(f"| {f:g} | ratio CoordCNN / Dual-CNN (mean ± std [min, max]) | " + " | ".join(rc) + " |")
            lines.append("")
            splits = [s for s in dict.fromkeys(q["split"] for q in self.points) if s.startswith("object:")]
            if splits:
                lines += ["Leave one object out at full data, per held-out object (MSE N², mean ± std; ratio):", "",
                          "| model | " + " | ".join(splits) + " |", "|" + " --- |" * (1 + len(splits))]
                top = max(fractions)
                for m in CURVE_MODELS:
                    lines.append(f"| {m} | " + " | ".join(cell(pts.get((m, s, prof, top))) for s in splits) + " |")
                lines.append("| ratio | " + " | ".join(rcell(rat.get((s, prof, top))) for s in splits) + " |")
                lines.append("")
            rows = [v for v in dict.fromkeys(q["model"] for q in self.points) if v not in CURVE_MODELS]
            if rows:
                splits_all = sorted(dict.fromkeys(q["split"] for q in self.points), key=_split_order)
                shown = [s for s in splits_all if not s.startswith("object:")] + (["object"] if has_obj else [])
                lines += ["All Table I rows at full data (MSE N², mean ± std over seeds; paper: random split):", "",
                          "| model | paper | " + " | ".join(shown) + " |", "|" + " --- |" * (2 + len(shown))]
                top = max(fractions)
                for v in (*CURVE_MODELS, *rows):
                    cells = [cell(pts.get((v, s, prof, top))) for s in shown if s != "object"]
                    if has_obj:
                        per = [pts.get((v, s, prof, top)) for s in splits_all if s.startswith("object:")]
                        cells.append("–" if any(q is None for q in per) else
                                     f"{np.mean([q['mse_mean'] for q in per]):.4f}")
                    lines.append(f"| {TABLE1_LABELS.get(v, v)} | {TABLE1_PAPER.get(v, math.nan):.4f} | "
                                 + " | ".join(cells) + " |")
                lines.append("")
        lines += ["The paper's Table I: CoordCNN 0.0236, Dual-CNN 0.0037 N², ratio 6.4 (one run, random split "
                  "of frames). std is the sample standard deviation over seeds (ddof=1); a seed draws the "
                  "grasps, the split, the weights and the shuffling; the ratio is taken per seed (both networks "
                  "of a seed see the same frames).", ""]
        return "\n".join(lines)

    def ratio_markdown(self) -> str:
        """The CoordCNN / Dual-CNN ratio alone, one row per (profile, split) and one column per fraction
        of the demonstrations: ``mean ± std`` over the seeds (``–`` where a point is missing), for the
        random and unseen-grasp splits and the mean over the held-out objects."""
        rat = {(q["split"], q["profile"], q["fraction"]): q for q in self.ratios}
        fractions = sorted({q["fraction"] for q in self.ratios})
        profiles = list(dict.fromkeys(q["profile"] for q in self.ratios))
        names = {"random": "random frames", "grasp": "unseen grasps", "object:mean": "object held out (mean)"}
        lines = ["| profile | split | " + " | ".join(f"{100 * f:g} %" for f in fractions) + " |",
                 "|" + " --- |" * (2 + len(fractions))]
        for prof in profiles:
            for split, label in names.items():
                qs = [rat.get((split, prof, f)) for f in fractions]
                if not any(qs):
                    continue
                cells = ["–" if q is None else f"{q['ratio_mean']:.2f}" +
                         ("" if not math.isfinite(q["ratio_std"]) else f" ± {q['ratio_std']:.2f}") for q in qs]
                lines.append(f"| {prof} | {label} | " + " | ".join(cells) + " |")
        return "\n".join(lines)

    # ------------------------------------------------------------------------------------ files
    @staticmethod
    def paths(path) -> tuple[Path, Path]:
        p = Path(path)
        p = p.with_suffix("") if p.suffix in (".md", ".json") else p
        return p.with_name(p.name + ".md"), p.with_name(p.name + ".json")

    def save(self, path, *, force: bool = False) -> tuple[Path, Path]:
        """``<path>.md`` and ``<path>.json`` as one all-or-nothing save, the JSON (``kind``
        :data:`STUDY_KIND`) listing the markdown's SHA-256; a file there that a save of the study did not
        write, or that was changed since, is refused (FileExistsError) unless ``force``."""
        from ..io import listing, write_group

        md, js = refuse_study_overwrite(path, force)
        md_file = [(md, (self.to_markdown() + "\n").encode())]
        files = md_file + [(js, listing(STUDY_KIND, md_file, body=self.to_dict()))]
        write_group([(p, lambda fh, b=b: fh.write(b)) for p, b in files])
        return md, js

    @classmethod
    def load(cls, path) -> "Table1Study":
        """Read ``<path>.json`` of :meth:`save`; ValueError naming what is wrong."""
        from ..io import recover

        md, js = cls.paths(path)
        recover(js, [md])   # a save killed after its commit point is completed
        try:
            d = json.loads(js.read_text())
        except json.JSONDecodeError as exc:
            raise ValueError(f"{js} is not valid JSON ({exc})") from None
        if not isinstance(d, dict) or d.get("kind") != STUDY_KIND or not isinstance(d.get("runs"), list):
            raise ValueError(f"{js} is not a Table I study (kind {STUDY_KIND!r} with runs)")
        return cls(d["runs"], d.get("params", {}))

    def plot(self, axes=None):
        """:func:`plot_table1_study` of this study."""
        return plot_table1_study(self, axes=axes)


def refuse_study_overwrite(path, force: bool) -> tuple[Path, Path]:
    """The ``(md, json)`` of a study at ``path``; FileExistsError for a file there that a save of the
    study did not write (or that was changed since), unless ``force``."""
    from ..io import listed_in, refuse_overwrite

    md, js = Table1Study.paths(path)
    for target in (md, js):
        refuse_overwrite(target, force=force, ours=listed_in(js, STUDY_KIND), flag="--force (force=True)")
    return md, js


def load_table1_study(path=None) -> Table1Study:
    """The study at ``path`` (default the shipped ``data/table1_study``); FileNotFoundError naming
    the command that makes it when there is none."""
    path = STUDY_PATH if path is None else path
    _, js = Table1Study.paths(path)
    if not js.exists():
        raise FileNotFoundError(f"{js} does not exist: make it with `python -m gentlegrasp_min study table1 "
                                f"--out {Table1Study.paths(path)[1].with_suffix('')}` (add --fast for a small one)")
    return Table1Study.load(path)


# ------------------------------------------------------------------------------------------ the run
#: the parts of the package whose code makes a demonstration set (a change to any of them makes a
#: cached set stale)
_SIMULATOR_SOURCES = ("sim", "contact", "fem", "controllers", "objects.py", "demos.py", "markers.py",
                      "control.py", "grasp.py", "runner.py")


def simulator_fingerprint() -> str:
    """12 hex digits of a SHA-256 over the source of the modules that make demonstrations
    (:data:`_SIMULATOR_SOURCES`): the demonstration cache's key, so a changed simulator or sensor
    model never reuses a set the old code made."""
    import hashlib

    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha256()
    for name in _SIMULATOR_SOURCES:
        path = root / name
        files = sorted(path.rglob("*.py")) if path.is_dir() else [path]
        for f in files:
            if f.is_file():
                h.update(str(f.relative_to(root)).encode())
                h.update(f.read_bytes())
    return h.hexdigest()[:12]


def _demo_cache(profile: str, scale: StudyScale, seed: int) -> Path:
    from ..io import cache_dir

    objs = "-".join(str(o) for o in scale.objects)
    return cache_dir() / (f"study-demos-{__version__}-{simulator_fingerprint()}-{profile}-obj{objs}-"
                          f"g{scale.grasps}-s{seed}-h{scale.friction_hold_time:g}.npz")


def _datasets(scale: StudyScale, seed: int, data, workers: int, progress: bool, say) -> tuple[dict, dict]:
    """``({profile: dataset}, {profile: info})``: given, cached, or generated (and cached)."""
    from ..demos import DemoDataset, generate_demos

    out, info = {}, {}
    for prof in scale.profiles:
        t0 = time.perf_counter()
        source = "given"
        if data is not None:
            if not isinstance(data, dict) or prof not in data:
                raise ValueError(f"data must be a dict {{profile: dataset}} with every profile of the scale "
                                 f"{scale.profiles}, got {type(data).__name__}"
                                 + (f" with {sorted(data)}" if isinstance(data, dict) else ""))
            ds = data[prof]
            ds = DemoDataset.load(ds) if isinstance(ds, (str, os.PathLike)) else ds
        else:
            cache = _demo_cache(prof, scale, seed)
            ds = None
            if cache.exists():
                try:
                    ds = DemoDataset.load(cache)
                    source = "cache"
                except (ValueError, OSError) as exc:
                    say(f"  the cached demonstrations {cache} do not load ({exc}); regenerating")
            if ds is None:
                say(f"generating the demonstrations, profile {prof}: objects {list(scale.objects)} x "
                    f"{scale.grasps} grasps, {workers} worker(s)")
                ds = generate_demos(list(scale.objects), scale.grasps, seed=seed, workers=workers,
                                    progress=progress, friction_hold_time=scale.friction_hold_time,
                                    episode_kwargs={"profile": prof})
                source = "generated"
                try:
                    ds.save(cache)
                except OSError as exc:   # a read-only cache: the study still runs
                    say(f"  could not cache the demonstrations at {cache} ({exc})")
        for name in ("coords", "forces", "target", "episode", "object_id"):
            if getattr(ds, name, None) is None:
                raise ValueError(f"data[{prof!r}] has no {name} (give DemoDatasets)")
        from ..model import data_checksum

        out[prof] = ds
        info[prof] = {"n_frames": len(ds.target), "n_grasps": int(np.unique(ds.episode).size),
                      "objects": sorted(int(o) for o in np.unique(ds.object_id)), "source": source,
                      "data_checksum": data_checksum(ds), "generate_s": time.perf_counter() - t0}
    return out, info


def run_table1_study(out=None, *, scale="full", seed: int = 0, workers: int = 1, data=None, variants=None,
                     progress: bool = True, force: bool = False, command: str | None = None,
                     log=print) -> Table1Study:
    """Run the study at ``scale`` (``"full"``, ``"fast"`` or a :class:`StudyScale`); returns a
    :class:`Table1Study`, written to ``out`` (a path stem: ``<out>.json``, ``<out>.md``) after every
    finished training.

    ``out`` may hold a study of the same settings and data (an interrupted run): its finished
    trainings are kept and not recomputed.  A study of other settings there, or a file the study did
    not write, is refused with FileExistsError before any work, unless ``force`` (which starts over).
    ``workers``: processes for the demonstrations and the trainings (one torch thread each).
    ``data``: ``{profile: DemoDataset or path}`` instead of generating (or loading from the cache) the
    demonstration sets.  ``variants``: ``{name: ArchConfig}`` replacing networks of
    :data:`~gentlegrasp_min.model.VARIANTS` (smaller networks for a test; the names label them).
    ``command``: the command line recorded in the files.  Ctrl-C (or SIGTERM) ends the running
    trainings and raises KeyboardInterrupt after the finished ones were saved.
    """
    from tqdm.auto import tqdm

    from ..model.parallel import run_trainings, shared
    from ..sim.profiles import PROFILES

    if isinstance(scale, str):
        if scale not in ("full", "fast"):
            raise ValueError(f"scale must be 'full', 'fast' or a StudyScale, got {scale!r}")
        scale = FULL if scale == "full" else FAST
    elif not isinstance(scale, StudyScale):
        raise TypeError(f"scale must be 'full', 'fast' or a StudyScale, got {type(scale).__name__}")
    seed = _checks.integer("seed", seed, 0)
    workers = _checks.integer("workers", workers, 1, 256)
    if variants is not None:
        from ..model import ArchConfig

        if not isinstance(variants, dict) or not all(isinstance(c, ArchConfig) for c in variants.values()):
            raise TypeError("variants must be a dict {name: ArchConfig}")
    say = log or (lambda *a, **k: None)
    if out is not None:
        refuse_study_overwrite(out, force)   # before any work
    t_run = time.perf_counter()
    datasets, info = _datasets(scale, seed, data, workers, progress, say)
    tasks = study_plan(scale, datasets, seed=seed, variants=variants)
    # The settings a resumed study must share.  The profiles and their demonstration sets are compared
    # per profile below: a profile whose demonstrations changed (a new sensor model) is redone alone,
    # and a study run for one profile keeps the other profile's finished trainings.
    scale_d = {k: v for k, v in dataclasses.asdict(scale).items() if k != "profiles"}
    settings = jsonable({"scale": scale_d, "seed": seed,
                         "networks": {t["variant"]: t["config"].to_dict() for t in tasks},
                         "package_version": __version__})
    checksums = {p: i["data_checksum"] for p, i in info.items()}
    per_profile = len(tasks) // len(scale.profiles)
    study = Table1Study(params={**settings, "scale": jsonable(dataclasses.asdict(scale)),
                                "data_checksums": checksums, "datasets": info, "workers": workers,
                                "command": command, "n_trainings": len(tasks),
                                "machine": {"cpu_count": os.cpu_count(), "python": platform.python_version(),
                                            "platform": platform.platform()}})
    kept = 0
    if out is not None and not force and Table1Study.paths(out)[1].exists():
        old = Table1Study.load(out)
        before = {k: old.params.get(k) for k in settings}
        before["scale"] = {k: v for k, v in (before.get("scale") or {}).items() if k != "profiles"}
        if jsonable(before) != settings:
            diff = sorted(k for k in settings if jsonable(before[k]) != settings[k])
            raise FileExistsError(f"{Table1Study.paths(out)[1]} holds a study made with other settings ({', '.join(diff)} "
                                  f"differ): pass --force (force=True) to start it over, or choose another --out")
        old_sums = old.params.get("data_checksums", {})
        changed = sorted(p for p in scale.profiles if p in old_sums and old_sums[p] != checksums[p]
                         and any(r["profile"] == p for r in old.runs))
        for p in changed:
            say(f"the {p} demonstrations differ from those of the study in {Table1Study.paths(out)[1]} (a changed "
                f"simulator or sensor model): its {sum(r['profile'] == p for r in old.runs)} finished {p} "
                f"trainings are redone")
        wanted = {t["key"] for t in tasks}
        others = sorted({r["profile"] for r in old.runs} - set(scale.profiles))
        study.runs = [r for r in old.runs
                      if (r["profile"] in others) or (r["profile"] not in changed and _key(r) in wanted)]
        for p in others:   # a study of one profile keeps the other's trainings, and says how they were made
            study.params["data_checksums"][p] = old_sums.get(p)
            study.params["datasets"][p] = old.params.get("datasets", {}).get(p, {})
        study.params["scale"]["profiles"] = [p for p in PROFILES if p in set(scale.profiles) | set(others)]
        study.params["n_trainings"] = per_profile * len(study.params["scale"]["profiles"])
        kept = len(study.runs)
        study.params["wall_s_before"] = float(old.params.get("wall_s", 0.0)) + \
            float(old.params.get("wall_s_before", 0.0))
    done = {_key(r) for r in study.runs}
    todo = [t for t in tasks if t["key"] not in done]
    if kept:
        mine = sum(r["profile"] in scale.profiles for r in study.runs)
        say(f"resuming {Table1Study.paths(out)[1]}: {mine} of {len(tasks)} trainings of {'/'.join(scale.profiles)} "
            f"already done" + (f" ({kept - mine} of other profiles kept)" if kept > mine else ""))

    def finished(i, result):
        m, s, p, f, sd = todo[i]["key"]
        study.runs.append({"model": m, "split": s, "profile": p, "fraction": f, "seed": sd, **result})
        study.params["wall_s"] = time.perf_counter() - t_run
        if out is not None:
            study.save(out, force=True)   # ours: checked above
        bar.set_postfix(model=m, split=s, profile=p, fraction=f"{f:g}", mse=f"{result['mse']:.4f}")
        bar.update(1)

    # the longest trainings first, so that the pool does not end on one long training
    order = sorted(range(len(todo)), key=lambda i: -todo[i]["train"]["epochs"] * todo[i]["index"][0].size)
    todo = [todo[i] for i in order]
    try:
        with tqdm(total=len(todo), desc="Table I study", unit="training", disable=not progress) as bar, \
                shared(**{f"study_{p}": d for p, d in datasets.items()}):
            run_trainings(_study_task, todo, finished, workers=workers)
    except KeyboardInterrupt as exc:
        from ..sim.runner import RunInterrupted

        where = f"; they are in {Table1Study.paths(out)[1]}: rerun the same command to go on" if out is not None \
            else " (out=None: nothing was saved)"
        raise RunInterrupted(f"the Table I study was interrupted ({str(exc) or 'Ctrl-C'}) with {len(study.runs)} "
                             f"of {study.params['n_trainings']} trainings finished{where}", partial=study) from None
    study.params["wall_s"] = time.perf_counter() - t_run
    if out is not None:
        study.save(out, force=True)
    return study


# ------------------------------------------------------------------------------------------ figures
def _split_order(s: str) -> tuple:
    return (0, 0) if s == "random" else (1, 0) if s == "grasp" else (3, 0) if s == "object:mean" else \
        (2, int(s.split(":")[1]))


def plot_table1_study(study, axes=None):
    """Learning curves: test MSE (N², log) against the fraction of the demonstrations (log), mean and
    ± one std band over seeds, CoordCNN and Dual-CNN, one row of panels per profile and one column per
    split (random frames, unseen grasps, unseen object = the mean over the folds), and a last column
    with the CoordCNN / Dual-CNN ratio (mean ± std; the paper's 6.4 dashed).  Returns the axes (2-D)."""
    from matplotlib.ticker import FixedLocator, NullLocator

    study = study if isinstance(study, Table1Study) else Table1Study.load(study)
    pts = study.points + study.object_mean()
    profiles = list(dict.fromkeys(q["profile"] for q in pts))
    kinds = [s for s in ("random", "grasp", "object:mean") if any(q["split"] == s for q in pts)]
    titles = {"random": "random frames (paper)", "grasp": "unseen grasps", "object:mean": "unseen object (mean of folds)"}
    if axes is None:
        _, axes = plotstyle.subplots(len(profiles), len(kinds) + 1, figsize=(3.0 * (len(kinds) + 1) + 1.0,
                                                                             2.6 * len(profiles) + 0.8),
                                     squeeze=False, sharex=True)
    axes = np.atleast_2d(axes)
    colors = {"coord_cnn": "C1", "dual_3x3": "C0"}
    names = {"coord_cnn": "CoordCNN", "dual_3x3": "Dual-CNN"}
    for i, prof in enumerate(profiles):
        for j, s in enumerate(kinds):
            ax = axes[i, j]
            for m in CURVE_MODELS:
                q = sorted((x for x in pts if (x["model"], x["split"], x["profile"]) == (m, s, prof)),
                           key=lambda x: x["fraction"])
                if not q:
                    continue
                f = np.array([x["fraction"] for x in q])
                mu = np.array([x["mse_mean"] for x in q])
                sd = np.nan_to_num(np.array([x["mse_std"] for x in q]))
                ax.plot(f, mu, "o-", color=colors[m], label=names[m], ms=4)
                ax.fill_between(f, np.clip(mu - sd, mu * 0.05, None), mu + sd, color=colors[m], alpha=0.2, lw=0)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_title(f"{titles[s]}\nprofile {prof}", fontsize=10)
            if j == 0:
                ax.set_ylabel("test MSE (N$^2$)")
            if i == len(profiles) - 1:
                ax.set_xlabel("fraction of demos")
            plotstyle.log_ticks(ax, "y")
        ax = axes[i, len(kinds)]
        for k, s in enumerate(kinds):
            q = sorted((x for x in study.ratios if (x["split"], x["profile"]) == (s, prof)), key=lambda x: x["fraction"])
            if not q:
                continue
            f = np.array([x["fraction"] for x in q])
            mu = np.array([x["ratio_mean"] for x in q])
            sd = np.nan_to_num(np.array([x["ratio_std"] for x in q]))
            ax.errorbar(f * (1.0 + 0.06 * (k - 1)), mu, yerr=sd, fmt="o-", ms=4, capsize=2,
                        label={"random": "random", "grasp": "grasps", "object:mean": "object"}[s])
        ax.axhline(6.4, color="0.4", ls="--", lw=1, label="paper 6.4")
        ax.axhline(1.0, color="0.6", ls=":", lw=1)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(f"CoordCNN / Dual-CNN\nprofile {prof}", fontsize=10)
        if i == len(profiles) - 1:
            ax.set_xlabel("fraction of demos")
        plotstyle.log_ticks(ax, "y")
    axes[0, 0].legend(fontsize=8, loc="best")
    plotstyle.legend_outside(axes[0, len(kinds)], fontsize=8)   # beside the panel: the ratios reach any height
    fr = [float(x) for x in study.params.get("scale", {}).get("fractions", FRACTIONS)] or list(FRACTIONS)
    for ax in axes.ravel():   # the study's fractions as the ticks, whatever part of it has run
        ax.set_xlim(min(fr) / 1.5, max(fr) * 1.5)
        ax.xaxis.set_major_locator(FixedLocator(fr))
        ax.xaxis.set_minor_locator(NullLocator())
        ax.xaxis.set_major_formatter(_fraction_formatter())
    return axes


def _fraction_formatter():
    from matplotlib.ticker import FuncFormatter

    return FuncFormatter(lambda x, _: f"{x:.0%}" if x >= 0.01 else f"{x:.1%}")
