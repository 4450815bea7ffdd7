"""What the frame index and a short history buy the Dual-CNN, offline and in the closed loop.

:func:`measure_history` trains the one-frame Dual-CNN and the ``dual_history`` network on the same frames
per split and seed (test MSE, N^2) and runs the random-split models on objects 8-12 (success, gentle rate).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import _checks
from ..results import Result

__all__ = ["HISTORY_MODELS", "HISTORY_KIND", "HistoryStudy", "measure_history"]

#: ``kind`` of a saved history study JSON (``python -m gentlegrasp_min study history``)
HISTORY_KIND = "gentlegrasp_min.study.history"

#: the two networks compared: the paper's one-frame Dual-CNN and the one with time and history inputs
HISTORY_MODELS = ("dual_3x3", "dual_history")


@dataclass
class HistoryStudy(Result):
    """``offline``: one dict per (model, split, seed) with ``test_mse`` (N^2), ``n_test``, ``epochs``;
    ``online``: one dict per (model, seed) with ``success_rate``, ``gentle_rate``,
    ``ratio_median`` (final / F_min, successful trials), ``trials``; ``params`` how it was run."""

    KIND = HISTORY_KIND

    offline: list = field(default_factory=list)
    online: list = field(default_factory=list)
    params: dict = field(default_factory=dict)

    @classmethod
    def from_dict(cls, d: dict) -> "HistoryStudy":
        return cls(d["offline"], d["online"], d["params"])

    def summary(self) -> list[dict]:
        """Mean and standard deviation over the seeds: one dict per (kind, model, split or "online")."""
        out = []
        for kind, rows, keys in (("offline", self.offline, ("test_mse",)),
                                 ("online", self.online, ("success_rate", "gentle_rate"))):
            groups = dict.fromkeys((r["model"], r.get("split", "online")) for r in rows)
            for model, split in groups:
                sel = [r for r in rows if r["model"] == model and r.get("split", "online") == split]
                d = {"kind": kind, "model": model, "split": split, "seeds": len(sel)}
                for k in keys:
                    v = np.array([r[k] for r in sel], dtype=float)
                    d[k + "_mean"] = float(v.mean())
                    d[k + "_std"] = float(v.std(ddof=1)) if v.size > 1 else math.nan
                out.append(d)
        return out

    def to_dict(self) -> dict:
        """A JSON-ready dict: ``kind``, ``offline``, ``online``, ``summary``, ``params``."""
        from ..io import jsonable

        return jsonable({"kind": HISTORY_KIND, "offline": self.offline, "online": self.online,
                         "summary": self.summary(), "params": self.params})

    def to_markdown(self) -> str:
        lines = ["| model | offline test MSE / N² (random frames) | (unseen grasps) | online success | online gentle |",
                 "|" + " --- |" * 5]
        s = {(d["model"], d["split"]): d for d in self.summary()}

        def cell(key, stat, fmt):
            d = s.get(key)
            return "–" if d is None else f"{d[stat + '_mean']:{fmt}} ± {d[stat + '_std']:{fmt}}"

        for m in dict.fromkeys(r["model"] for r in self.offline + self.online):
            lines.append(f"| {m} | {cell((m, 'random'), 'test_mse', '.4f')} | {cell((m, 'grasp'), 'test_mse', '.4f')} | "
                         f"{cell((m, 'online'), 'success_rate', '.2f')} | {cell((m, 'online'), 'gentle_rate', '.2f')} |")
        p = self.params
        lines += ["", f"mean ± std over seeds {p.get('seeds')}; {p.get('n_frames')} frames from "
                      f"{p.get('grasps')} grasps per object of objects 1-7 (data seed {p.get('data_seed')}), "
                      f"{p.get('epochs')} epochs; online: objects {p.get('online_objects')}, {p.get('trials')} "
                      f"trials per object and seed, profile {p.get('profile')!r}, random-split models."]
        return "\n".join(lines)


def measure_history(data=None, *, grasps: int = 30, data_seed: int = 0, seeds=(0, 1, 2), epochs: int = 8,
                    splits=("random", "grasp"), online_objects=(8, 9, 10, 11, 12), trials: int = 10,
                    profile: str | None = None, threads: int = 1, workers=1, progress: bool = True) -> HistoryStudy:
    """Offline test MSE and closed-loop success/gentle rate of the one-frame Dual-CNN and the
    ``dual_history`` network (module docstring).

    ``data``: a :class:`~gentlegrasp_min.demos.DemoDataset` (default: generated, ``grasps`` per
    training object with ``data_seed``, under ``profile``); ``seeds`` seed the splits, the weights and
    the closed-loop trials (one run per seed); ``epochs`` per training; ``splits`` of the offline
    comparison; ``online_objects`` and ``trials`` per object of the closed loop (``trials=0`` or no
    objects: offline only); ``profile`` the sensor profile of generated data and the closed loop
    (None: the package default).  Returns a :class:`HistoryStudy`."""
    from ..demos import generate_demos
    from ..evaluate import evaluate_controller
    from ..evaluate import DualCNNController, HistoryDualCNNController
    from ..model import as_data, build_model, frame_metrics, split_frames, train, variant

    seeds = tuple(_checks.integer("seeds[]", s, 0) for s in seeds)
    if not seeds:
        raise ValueError("seeds is empty")
    epochs = _checks.integer("epochs", epochs, 1)
    trials = _checks.integer("trials", trials, 0)
    for s in splits:
        if s not in ("random", "grasp"):
            raise ValueError(f"splits must be 'random' or 'grasp', got {s!r}")
    prof = {} if profile is None else {"profile": profile}
    if data is None:
        data = generate_demos("train", _checks.integer("grasps", grasps, 1), seed=data_seed, workers=workers,
                              progress=progress, episode_kwargs=dict(prof))
    d = as_data(data, variant("dual_history"))
    n = len(d)
    study = HistoryStudy(params={"seeds": list(seeds), "epochs": epochs, "splits": list(splits), "n_frames": n,
                                 "grasps": grasps, "data_seed": data_seed, "online_objects": list(online_objects),
                                 "trials": trials, "profile": profile, "threads": threads})
    for seed in seeds:
        online_models = {}
        for s in splits:
            trval, te = split_frames(s, n, d.episode, 0.2, np.random.SeedSequence([seed, 1]))
            tr, va = split_frames(s, n, d.episode, 0.1, np.random.SeedSequence([seed, 2]), pool=trval)
            for name in HISTORY_MODELS:
                model = build_model(variant(name), seed=seed)
                res = train(model, d, epochs=epochs, seed=seed, threads=threads, train_index=tr, val_index=va,
                            test_index=te, split=s, progress=progress)
                ev = frame_metrics(model, d, te)
                study.offline.append({"model": name, "split": s, "seed": seed, "test_mse": ev.mse,
                                      "n_test": int(te.size), "epochs": res.epochs_run})
                if s == "random":
                    online_models[name] = model
        if trials and online_objects and online_models:
            for name, model in online_models.items():
                cls = HistoryDualCNNController if model.uses_scalars else DualCNNController
                r = evaluate_controller(cls(model), list(online_objects), trials, seed=seed, workers=workers,
                                        progress=False, keep_traces=False, **prof).overall()
                study.online.append({"model": name, "seed": seed, "success_rate": r["success_rate"],
                                     "gentle_rate": r["gentle_rate"], "ratio_median": r["final_force_ratio_median"],
                                     "trials": r["trials"]})
    return study
