"""The paper, end to end, with one command: ``python -m gentlegrasp_min reproduce [--fast] [--sensor S] [--out DIR]``.

:func:`reproduce` runs every stage of the pipeline from nothing but the package and its object catalog,
under one sensor profile (:mod:`gentlegrasp_min.sim.profiles`; ``sensor="tac3d"``, the realistic
sensor, by default; ``"ideal"`` the exact-inverse sensor of the first course version; ``"both"`` runs
every stage under each and reports them side by side), and writes what it measured:

1. **generate** — the human-free demonstrations (:func:`gentlegrasp_min.demos.generate_demos`) on the
   training objects 1-7: each object's friction measured the paper's way, then the demonstration law
   (eqs. 12-15) on many grasps.
2. **train** — the Dual-CNN (3 x 3 kernels, the shipped model's recipe) on those frames, random 80/20
   split (:func:`gentlegrasp_min.model.train`); this is the network the closed loop uses.  Training
   runs on one torch thread: on a 2-core machine with anything else running, torch's 2-thread pool
   was measured 4-11x *slower* than one thread (model.py, "Threads").
3. **table1** — the five rows of Table I trained and tested on the same frames
   (:func:`gentlegrasp_min.study.ablation.run_table1`, the paper's random split; every row capped at the same
   time budget so the run fits its budget — ``data/table1_measured.md`` holds the uncapped reference),
   then the CoordCNN and the Dual-CNN again for the other training seeds of the ratio.  Every
   training starts in one place, ``_table1``: independent trainings run in ``scale.workers`` parallel
   processes, one thread each (``run_table1(workers=)``, results identical to one worker).
4. **online** — the trained Dual-CNN in closed loop on the unseen objects 8-12 (Fig. 7;
   :func:`gentlegrasp_min.evaluate.evaluate_controller`), for every evaluation seed.
5. **baselines** — online friction estimation, slip detection, the oracle demonstration law with the
   true mu and a constant force, next to the Dual-CNN, on the comparison objects 13-14 (Fig. 8), for
   every evaluation seed.
6. **ood** — the out-of-distribution objects of the paper's conclusion (frozen orange, plush toy).

**Seeds and spread** (``report["claims"]``, :func:`claims`): every claim of the paper is reported
with ``scale.seeds`` (3) repetitions, as mean and standard deviation (``ddof=1``) over them.  The
closed loop (online success and gentle rate, the Fig. 8 comparison) is repeated over evaluation
seeds: new trials (grasp pose, preload, sensor noise and, under ``tac3d``, each episode's captured
reference; the sensor's gel, one physical sensor, stays) of the *same* trained Dual-CNN on the
*same* demonstrations, so that spread is the trial sampling only, not the model's or the data's.
Table I's CoordCNN / Dual-CNN ratio is repeated over training seeds (network initialisation and the
random 80/20 frame split; with ``scale.ratio_grasps`` also which whole grasps per object are drawn)
on the one demonstration set of the profile.  Both profiles run the same seeds, so their difference is paired.

Outputs in ``DIR`` (default ``reproduction/``): ``report.md`` (the claims table, then per profile the
tables, figures, what matches the paper and what does not), ``report.json`` (machine-readable:
``sensor``, ``profiles``, ``claims``, ``by_profile`` (per profile: ``table1``, ``table1_ratio_seeds``,
``online``, ``online_seeds``, ``baselines``, ``comparison``, ``comparison_seeds``, ``ood``,
``envelope`` (each evaluated object's success next to the quantities of it outside the training
objects' range, :func:`training_envelope`), ``failures``, ``figures``, ``timings_s``); the first
profile's fields also at the top level, as a single-profile report had them; ``timings_s`` summed
over the profiles, ``version``, ``seed``, ``scale``), the figures as PNG (``*_<profile>.png``, and
``fig8_seeds.png`` for every profile), and the trained model of each profile (``dual_cnn_<profile>.pt``
+ ``.json``, whose sidecar records the profile).  Written atomically; nothing is downloaded.

Sizes (:class:`Scale`): ``FULL`` is the paper's (100 grasps per training object, 30 trials per online
object and evaluation seed; budget 10 min on 2 cores per profile), ``FAST`` a smaller run of every
stage (budget 3 min per profile) for a lab or a smoke test; tests pass a tiny custom :class:`Scale`.
The same seed gives the same report (timings aside).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import platform
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from .. import __version__, _checks
from .. import plotstyle
from ..io import jsonable

__all__ = ["Scale", "FULL", "FAST", "SENSORS", "DEFAULT_SENSOR", "sensor_profiles", "dataset_profile", "claims",
           "reproduce", "write_report"]

ONLINE_OBJECTS = (8, 9, 10, 11, 12)
COMPARISON_OBJECTS = (13, 14)
OOD_OBJECTS = (15, 16)
BASELINE_NAMES = ("online_friction", "slip_detection", "oracle", "constant")
#: the methods of the paper's Fig. 8, compared in ``claims``
FIG8_METHODS = ("dual_cnn", "online_friction", "slip_detection")
#: what ``sensor=`` accepts: a profile of :mod:`gentlegrasp_min.sim.profiles`, or both of them
SENSORS = ("ideal", "tac3d", "both")
#: the reproduction's sensor profile unless told otherwise (the realistic sensor, issue 15)
DEFAULT_SENSOR = "tac3d"


def sensor_profiles(sensor) -> tuple[str, ...]:
    """The profiles a run of ``sensor`` (one of :data:`SENSORS`) goes through: ``("ideal", "tac3d")``
    for ``"both"``.  ValueError naming the allowed values otherwise."""
    if not isinstance(sensor, str) or sensor not in SENSORS:
        raise ValueError(f"sensor must be one of {', '.join(map(repr, SENSORS))} (the sensor profile every "
                         f"stage runs under, or both), got {sensor!r}")
    return ("ideal", "tac3d") if sensor == "both" else (sensor,)


def dataset_profile(ds) -> str:
    """:func:`gentlegrasp_min.demos.dataset_profile` (imported when called: the CLI loads this module)."""
    from ..demos import dataset_profile as profile_of

    return profile_of(ds)


@dataclass(frozen=True)
class Scale:
    """How big each stage is.  ``grasps`` per training object; ``train_epochs`` is the length of the
    Dual-CNN's one-cycle learning-rate schedule (:func:`gentlegrasp_min.model.train`; early stopping
    may end it sooner) and ``train_minutes`` only a guard — a run cut by the clock stops before its
    rate has decayed, so the epochs, not the minutes, should set the cost; ``table1_epochs`` /
    ``table1_minutes`` the same for every Table I row alike; ``trials`` per online object, ``baseline_trials`` per comparison
    object and method (each per evaluation seed), ``ood_trials`` per out-of-distribution object; ``workers`` processes for the
    simulations (generation and closed loop).

    ``seeds``: repetitions of every claim (evaluation seeds of the closed loop, training seeds of
    Table I's CoordCNN / Dual-CNN ratio).  ``ratio_grasps``: whole grasps per object drawn afresh for
    each seed of the ratio (None: all the demonstrations, the seed's first run is then Table I's own
    row); ``ratio_epochs`` the ratio's trainings' epochs (None: ``table1_epochs``) — the full run
    measures the ratio's spread at the fast sizes, the paper-scale Table I once, to stay in budget.
    ``friction_hold_time``: s of each hold of the teacher's friction pre-measurement (the paper's 5 s;
    :func:`gentlegrasp_min.demos.generate_demos`), in [0.5, 60]."""

    name: str
    grasps: int
    train_epochs: int
    train_minutes: float
    table1_epochs: int
    table1_minutes: float
    trials: int
    baseline_trials: int
    ood_trials: int
    workers: int = 2
    seeds: int = 3
    ratio_grasps: int | None = None
    ratio_epochs: int | None = None
    friction_hold_time: float = 5.0

    def __post_init__(self):
        for f in ("grasps", "train_epochs", "table1_epochs", "trials", "baseline_trials", "ood_trials",
                  "workers", "seeds"):
            _checks.integer(f, getattr(self, f), 1)
        for f in ("ratio_grasps", "ratio_epochs"):
            if getattr(self, f) is not None:
                _checks.integer(f, getattr(self, f), 1)
        for f in ("train_minutes", "table1_minutes"):
            _checks.positive(f, getattr(self, f))
        _checks.in_range("friction_hold_time", self.friction_hold_time, 0.5, 60.0)


#: The paper's sizes: 7 objects x 100 grasps, 30 trials per online object (Fig. 7) and seed; the
#: ratio's spread at the fast sizes (12 grasps per object drawn per seed, 3 epochs).
FULL = Scale("full", grasps=100, train_epochs=12, train_minutes=6.0, table1_epochs=4, table1_minutes=2.5,
             trials=30, baseline_trials=10, ood_trials=10, ratio_grasps=12, ratio_epochs=3)
#: Every stage, smaller: budget 3 min on 2 cores.
FAST = Scale("fast", grasps=12, train_epochs=8, train_minutes=1.5, table1_epochs=3, table1_minutes=0.5,
             trials=6, baseline_trials=4, ood_trials=3)


def _per_object_fields(result) -> dict:
    """``{"<id>": {trials, success_rate, final_force_ratio_median, load_time_median_s, ...}}``."""
    return {str(k): dict(v) for k, v in result.per_object().items()}


def _save_fig(fig, path: Path, files: list) -> str:
    """Render ``fig`` as PNG into ``files`` (written with the report in one save)."""
    import io as _io

    import matplotlib.pyplot as plt

    buf = _io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    files.append((path, buf.getvalue()))
    return path.name


#: ``kind`` of ``MANIFEST.json``, the list of the files :func:`reproduce` wrote into its folder
MANIFEST_KIND = "gentlegrasp_min.study.reproduce"
MANIFEST = "MANIFEST.json"
#: the shared files every run writes into its folder; each profile adds :func:`profile_files`
REPORT_FILES = ("fig8_seeds.png", "report.json", "report.md", MANIFEST)


def profile_files(profile: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """``(model files, other files)`` that :func:`reproduce` writes for one sensor ``profile``."""
    model = (f"dual_cnn_{profile}.pt", f"dual_cnn_{profile}.json")
    return model, (f"table1_{profile}.md", f"table1_{profile}.json", f"fig7_online_{profile}.png",
                   *(f"fig8_object{o}_{profile}.png" for o in COMPARISON_OBJECTS), f"ood_{profile}.png",
                   f"fig6d_confusion_{profile}.png")


def _refuse_overwrite(out: Path, force: bool, profiles=(DEFAULT_SENSOR,)) -> None:
    """FileExistsError, before the run, naming a file in ``out`` that reproduce would replace and did
    not write (it is not in ``out/MANIFEST.json`` with the SHA-256 it has now), unless ``force``; a
    model there is also recognised by its own sidecar."""
    from ..io import listed_in, refuse_overwrite
    from ..model import is_saved_model

    if out.exists() and not out.is_dir():
        raise NotADirectoryError(f"out {str(out)!r} is a file; reproduce writes a folder of files (--out DIR)")
    listed = listed_in(out / MANIFEST, MANIFEST_KIND)
    models = [m for p in profiles for m in profile_files(p)[0]]
    others = [f for p in profiles for f in profile_files(p)[1]] + list(REPORT_FILES)
    for name in models + others:
        ours = (lambda p: listed(p) or is_saved_model(p)) if name in models else listed
        refuse_overwrite(out / name, force=force, ours=ours, flag="--force (force=True)")


def _resolve_scale(scale) -> Scale:
    if isinstance(scale, str):
        presets = {"full": FULL, "fast": FAST}
        if scale not in presets:
            raise ValueError(f"scale must be 'full', 'fast' or a Scale, got {scale!r}")
        return presets[scale]
    if not isinstance(scale, Scale):
        raise TypeError(f"scale must be 'full', 'fast' or a Scale, got {type(scale).__name__}")
    return scale


def _resolve_data(data, profiles) -> dict:
    """``{profile: DemoDataset or None}`` from ``reproduce``'s ``data``: one dataset (or path) for a
    one-profile run, or a mapping ``{profile: dataset or path}``; ValueError, before any work, for a
    dataset generated under another profile than the one it would stand for."""
    from ..demos import DemoDataset

    if data is None:
        return {p: None for p in profiles}
    if not isinstance(data, Mapping):
        if len(profiles) > 1:
            raise ValueError("data: a run of both profiles needs one dataset per profile, "
                             "data={'ideal': ..., 'tac3d': ...}")
        data = {profiles[0]: data}
    extra = sorted(set(data) - set(profiles))
    if extra:
        raise ValueError(f"data: datasets for {extra}, but the run's profiles are {list(profiles)}")
    out = {}
    for p in profiles:
        ds = data.get(p)
        if ds is not None and not isinstance(ds, DemoDataset):
            ds = DemoDataset.load(ds)
        if ds is not None and dataset_profile(ds) != p:
            raise ValueError(f"data: the dataset for the {p!r} run was generated under the "
                             f"{dataset_profile(ds)!r} sensor profile; pass sensor={dataset_profile(ds)!r} "
                             f"(--sensor {dataset_profile(ds)}) or a dataset of the {p!r} profile")
        out[p] = ds
    return out


def reproduce(out="reproduction", *, scale: Scale | str = "full", seed: int = 0, data=None,
              progress: bool = True, log=print, force: bool = False, sensor: str = DEFAULT_SENSOR) -> dict:
    """Run the whole pipeline at ``scale`` (``"full"``, ``"fast"`` or a :class:`Scale`) under the
    sensor profile ``sensor`` (``"tac3d"`` default, ``"ideal"``, or ``"both"``: every stage under each,
    reported side by side) and write the report into ``out``; returns the ``report.json`` content.

    ``data``: an existing :class:`~gentlegrasp_min.demos.DemoDataset` or a path to one (skips the
    generation stage; its timing is then reported as 0), or ``{profile: dataset}`` for ``"both"``; a
    dataset generated under another profile is refused.  ``log``: where progress lines go
    (``print``, or ``None`` for silence).

    ``out`` may hold an earlier reproduction: the files it wrote (listed in ``out/MANIFEST.json`` with
    their SHA-256) are replaced; any other file of the same name (yours, or one changed since) is
    refused with a FileExistsError before anything runs, unless ``force``.  Other files in ``out`` are
    never touched.  The models are saved at the end (one all-or-nothing save each), then the report,
    Table I, the figures and the manifest as another.
    """
    from ..model import save_model

    profiles = sensor_profiles(sensor)
    scale = _resolve_scale(scale)
    seed = _checks.integer("seed", seed, 0)
    datasets = _resolve_data(data, profiles)
    say = log or (lambda *a, **k: None)
    out = Path(out)
    _refuse_overwrite(out, force, profiles)   # before the (long) run, not after it
    out.mkdir(parents=True, exist_ok=True)
    t_all = time.perf_counter()
    say(f"sensor profile{'s' if len(profiles) > 1 else ''}: {', '.join(profiles)}; {scale.seeds} seed(s) per claim")
    runs = {p: _run_profile(p, datasets[p], scale, seed, say, progress) for p in profiles}

    t0 = time.perf_counter()
    files: list = []
    by_profile = {p: _profile_report(r, out, files) for p, r in runs.items()}
    files_fig8 = _fig8_seeds_figure(out, by_profile, files)
    t_figures = time.perf_counter() - t0
    timings = {k: sum(r["timings"][k] for r in runs.values()) for k in STAGES}
    timings["figures"] = t_figures
    timings["total"] = time.perf_counter() - t_all
    first = by_profile[profiles[0]]
    report = {
        "version": __version__, "seed": seed, "scale": dataclasses.asdict(scale),
        "sensor": sensor, "profiles": list(profiles),
        "machine": {"cpu_count": os.cpu_count(), "python": platform.python_version(),
                    "platform": platform.platform()},
        **{k: first[k] for k in LEGACY_FIELDS},
        "claims": claims(by_profile, scale),
        "by_profile": by_profile,
        "fig8_seeds": files_fig8,
        "timings_s": timings,
    }
    report = jsonable(report)
    from ..io import write_listed

    _refuse_overwrite(out, force, profiles)   # a file that appeared meanwhile
    for p, r in runs.items():
        save_model(r["model"], out / f"dual_cnn_{p}", result=r["result"],
                   metadata={"split": "random", "test_eval": r["eval"].summary(), "reproduce_scale": scale.name,
                             "profile": p, "data": {"data_checksum": r["result"].data_checksum,
                                                    "n_frames": r["data"]["n_frames"]}})
    for p, r in runs.items():
        files += r["table"].files(out / f"table1_{p}")
    files += _report_files(out, report, {p: r["tables"] for p, r in runs.items()})
    write_listed(out / MANIFEST, MANIFEST_KIND, files,
                 also=[out / n for p in profiles for n in profile_files(p)[0]])
    say(f"wrote {out / 'report.md'} and {out / 'report.json'} in {timings['total']:.0f} s")
    return report


#: the stages of one profile's run, timed (``report["timings_s"]`` sums them over the profiles)
STAGES = ("generate", "train", "table1", "online", "baselines", "ood")
#: the first profile's fields, also at the top of ``report.json`` (as a one-profile report had them)
LEGACY_FIELDS = ("data", "training", "table1", "table1_ratio", "online", "online_overall", "baselines",
                 "comparison", "ood", "envelope", "failures", "figures")


def _table1(ds, scale: Scale, *, seed: int, progress: bool, variants=None, epochs=None):
    """One :func:`~gentlegrasp_min.study.ablation.run_table1` of the reproduction (random split, every row
    capped alike); the one place its trainings are started, so that running them in parallel is one
    argument here."""
    from .ablation import run_table1
    from ..model import PAPER_VARIANTS

    return run_table1(ds, variants=tuple(PAPER_VARIANTS) if variants is None else variants, splits=("random",),
                      epochs=scale.table1_epochs if epochs is None else epochs, seed=seed,
                      max_time_per_model=60.0 * scale.table1_minutes, threads=1, progress=progress,
                      workers=scale.workers)


def _grasp_subset(ds, grasps: int, seed: int):
    """``grasps`` whole grasps per object of ``ds``, drawn with ``seed`` (all of an object's if it has
    fewer)."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 16]))
    keep = []
    for o in np.unique(ds.object_id):
        eps = np.unique(ds.episode[ds.object_id == o])
        keep += rng.choice(eps, size=min(grasps, eps.size), replace=False).tolist()
    return ds.subset(np.isin(ds.episode, keep))


def _ratio_seeds(ds, table, scale: Scale, seed: int, progress: bool) -> list[dict]:
    """Table I's CoordCNN / Dual-CNN ratio over ``scale.seeds`` training seeds: ``[{seed, coord_mse,
    dual_mse, ratio, n_frames}]``.  Without ``scale.ratio_grasps`` the first seed is ``table``'s own
    rows (same data, seed and epochs) and is not trained again."""
    rows = []
    for k in range(scale.seeds):
        s = seed + k
        if scale.ratio_grasps is None and scale.ratio_epochs in (None, scale.table1_epochs) and k == 0:
            t, n = table, len(ds)
        else:
            sub = ds if scale.ratio_grasps is None else _grasp_subset(ds, scale.ratio_grasps, s)
            t, n = _table1(sub, scale, seed=s, progress=progress, variants=("coord_cnn", "dual_3x3"),
                           epochs=scale.ratio_epochs), len(sub)
        c, d = t.row("random", "coord_cnn")["test_mse"], t.row("random", "dual_3x3")["test_mse"]
        rows.append({"seed": s, "coord_mse": c, "dual_mse": d, "ratio": c / d, "n_frames": n})
    return rows


def _seed_summary(result, seed: int) -> dict:
    """One evaluation seed's pooled summary (``EvalResult.overall``) with how its trials ended:
    ``drop_rate`` (failed), ``above_rate`` (held above 1.6 F_min), ``below_rate`` (held below F_min),
    all over every trial."""
    from ..objects.grasp import SAFETY_FACTOR

    n = max(len(result.records), 1)
    held = [r for r in result.records if r["success"]]
    return {"seed": seed, **result.overall(),
            "drop_rate": 1.0 - len(held) / n,
            "above_rate": sum(1 for r in held if r["final_ratio"] > SAFETY_FACTOR) / n,
            "below_rate": sum(1 for r in held if r["final_ratio"] < 1.0) / n}


def _pool(results: list, name: str | None = None):
    """One :class:`~gentlegrasp_min.evaluate.EvalResult` of the trials of several evaluation seeds
    (each record keeps its own trial ``seed``; ``eval_seed`` says which run it came from)."""
    from ..evaluate import EvalResult

    records, traces = [], []
    for r in results:
        records += [{**rec, "eval_seed": r.meta.get("seed")} for rec in r.records]
        traces += list(r.traces or [])
    return EvalResult(name or results[0].name, records, traces or None,
                      {**results[0].meta, "seeds": [r.meta.get("seed") for r in results],
                       "wall_time_s": sum(r.meta.get("wall_time_s", 0.0) for r in results)})


def _run_profile(prof: str, ds, scale: Scale, seed: int, say, progress: bool) -> dict:
    """Every stage of the reproduction under the sensor profile ``prof``; the results and timings."""
    from ..demos import generate_demos
    from ..evaluate import DualCNNController, evaluate_controller, make_controller
    from ..model import build_model, frame_metrics as eval_model, train, variant

    tag = f"[{prof}]"
    timings: dict[str, float] = {}

    # 1. demonstrations ---------------------------------------------------------------------------
    t0 = time.perf_counter()
    if ds is None:
        say(f"[1/6] {tag} generating demonstrations: objects 1-7 x {scale.grasps} grasps, {scale.workers} workers")
        ds = generate_demos("train", scale.grasps, seed=seed, workers=scale.workers, progress=progress,
                            friction_hold_time=scale.friction_hold_time, episode_kwargs={"profile": prof})
        timings["generate"] = time.perf_counter() - t0
    else:
        say(f"[1/6] {tag} demonstrations given: {len(ds)} frames")
        timings["generate"] = 0.0
    say(f"      {len(ds)} frames in {timings['generate']:.1f} s")

    # 2. the Dual-CNN of the closed loop ----------------------------------------------------------
    t0 = time.perf_counter()
    say(f"[2/6] {tag} training the Dual-CNN (at most {scale.train_epochs} epochs / {scale.train_minutes:g} min)")
    model = build_model(variant("dual_3x3"), seed=seed)
    res = train(model, ds, epochs=scale.train_epochs, split="random", seed=seed,
                max_time=60.0 * scale.train_minutes, threads=1, progress=progress)
    ev = eval_model(model, ds, res.test_index)
    timings["train"] = time.perf_counter() - t0
    training = {"test_mse": res.test_mse, "epochs_run": res.epochs_run, "best_epoch": res.best_epoch,
                "stopped": res.stopped, "train_s": res.elapsed, "accuracy": ev.confusion.accuracy,
                "n_frames": len(ds)}
    say(f"      test MSE {res.test_mse:.4g} N^2 after {res.epochs_run} epochs in {timings['train']:.0f} s")

    # 3. Table I, and its ratio over training seeds -----------------------------------------------
    t0 = time.perf_counter()
    say(f"[3/6] {tag} Table I: five networks, random split, each at most {scale.table1_epochs} epochs / "
        f"{scale.table1_minutes:g} min; the CoordCNN / Dual-CNN ratio over {scale.seeds} training seeds")
    table = _table1(ds, scale, seed=seed, progress=progress)
    ratio_seeds = _ratio_seeds(ds, table, scale, seed, progress)
    timings["table1"] = time.perf_counter() - t0
    say("      " + ", ".join(f"{r['variant']} {r['test_mse']:.4f}" for r in table.rows)
        + "; ratio " + ", ".join(f"{r['ratio']:.2f}" for r in ratio_seeds))

    # 4-6. closed loop, under the same profile, over the evaluation seeds --------------------------
    def controller():
        return DualCNNController(model)

    def evaluate(factory, objects, trials, s):
        return evaluate_controller(factory, objects, trials, seed=s, workers=scale.workers, progress=progress,
                                   profile=prof)

    seeds = [seed + 3 * k for k in range(scale.seeds)]   # online s, comparison s + 1, ood seed + 2: disjoint
    t0 = time.perf_counter()
    say(f"[4/6] {tag} online evaluation: Dual-CNN on objects 8-12 x {scale.trials} trials x {scale.seeds} seeds")
    online_runs = [evaluate(controller, ONLINE_OBJECTS, scale.trials, s) for s in seeds]
    timings["online"] = time.perf_counter() - t0
    online = _pool(online_runs)
    o = online.overall()
    say(f"      success {o['success_rate']:.2f}, gentle {o['gentle_rate']:.2f}, median final / F_min "
        f"{o['final_force_ratio_median']:.2f} (successful trials)")

    t0 = time.perf_counter()
    say(f"[5/6] {tag} comparison on objects 13-14 x {scale.baseline_trials} trials x {scale.seeds} seeds: "
        f"Dual-CNN and {', '.join(BASELINE_NAMES)}")
    factories = {"dual_cnn": controller, **{n: (lambda n=n: make_controller(n)) for n in BASELINE_NAMES}}
    comparison_runs = {name: [evaluate(f, COMPARISON_OBJECTS, scale.baseline_trials, s + 1) for s in seeds]
                       for name, f in factories.items()}
    timings["baselines"] = time.perf_counter() - t0
    comparison = {name: _pool(rs) for name, rs in comparison_runs.items()}

    t0 = time.perf_counter()
    say(f"[6/6] {tag} out of distribution: objects 15-16 x {scale.ood_trials} trials")
    ood = evaluate(controller, OOD_OBJECTS, scale.ood_trials, seed + 2)
    timings["ood"] = time.perf_counter() - t0

    data = {"n_frames": len(ds), "objects": sorted(int(i) for i in np.unique(ds.object_id)),
            "profile": dataset_profile(ds)}   # not the frames: a run of both profiles holds one set at a time
    return {"profile": prof, "data": data, "model": model, "result": res, "eval": ev, "training": training,
            "table": table, "ratio_seeds": ratio_seeds, "online": online,
            "online_seeds": [_seed_summary(r, s) for r, s in zip(online_runs, seeds)],
            "comparison": comparison,
            "comparison_seeds": [{name: _seed_summary(rs[k], seeds[k] + 1) for name, rs in comparison_runs.items()}
                                 for k in range(len(seeds))],
            "ood": ood, "timings": timings}


def _profile_report(run: dict, out: Path, files: list) -> dict:
    """``report["by_profile"][profile]`` of one :func:`_run_profile`; its figures go into ``files``
    and its markdown tables into ``run["tables"]``."""
    from ..evaluate import ranking
    from ..evaluate.result import ranking_table

    table, online, comparison, ood = run["table"], run["online"], run["comparison"], run["ood"]
    envelope_fields, envelope_md = training_envelope(run["data"]["objects"], (online, comparison["dual_cnn"], ood))
    figures = _figures(out, run["profile"], table, online, comparison, ood, files)
    run["tables"] = {"table1": table.to_markdown(), "online": online.to_markdown(),
                     "comparison": ranking_table(ranking(comparison)), "ood": ood.to_markdown(),
                     "envelope": envelope_md}
    return {
        "profile": run["profile"],
        "data": run["data"],
        "training": run["training"],
        "table1": [{"model": r["label"], "variant": r["variant"], "test_mse": r["test_mse"],
                    "paper_mse": r["paper_mse"], "accuracy": r["accuracy"], "epochs_run": r["epochs_run"],
                    "stopped": r["stopped"], "train_s": r["train_s"]} for r in table.rows],
        "table1_ratio": table.ratio("random"),
        "table1_ratio_seeds": run["ratio_seeds"],
        "online": _per_object_fields(online),
        "online_overall": online.overall(),
        "online_seeds": run["online_seeds"],
        "baselines": {name: _per_object_fields(comparison[name]) for name in BASELINE_NAMES},
        "comparison": {name: r.overall() for name, r in comparison.items()},
        "comparison_seeds": run["comparison_seeds"],
        "ood": _per_object_fields(ood),
        "envelope": envelope_fields,
        "failures": {name: _failures(r) for name, r in (("online", online), *comparison.items(), ("ood", ood))},
        "figures": figures,
        "timings_s": run["timings"],
    }


_METHOD_LABELS = {"dual_cnn": "Dual-CNN", "online_friction": "online friction estimation",
                  "slip_detection": "slip detection", "oracle": "oracle (true mu)", "constant": "constant force"}
#: what the paper says of each Fig. 8 method (it gives curves, no rates)
_FIG8_PAPER = {
    "dual_cnn": "Fig. 8(b): the proposed method's force curves stay between the lower limit and 1.6 F_min "
                "(curves only, no rate)",
    "online_friction": "Fig. 8(c): 'bias in the estimation of the frictional coefficient can lead to forces "
                       "approaching the lower boundary' (no rate)",
    "slip_detection": "Fig. 8(d): 'the force curve [falls] below the lower boundary at certain points'; "
                      "increments 'may cause the grasp force to exceed the safety boundary' (no rate)",
}


def _spread(values) -> dict:
    """``{mean, std, n, values}`` over seeds: ``std`` with ddof=1 (None for fewer than 2 finite
    values, where there is no spread to state); non-finite values are left out and counted out of ``n``."""
    vals = [float(v) for v in values]
    ok = [v for v in vals if v is not None and math.isfinite(v)]
    return {"mean": float(np.mean(ok)) if ok else None,
            "std": float(np.std(ok, ddof=1)) if len(ok) >= 2 else None, "n": len(ok), "values": vals}


def _pm(s: dict, pct: bool = False) -> str:
    """``"0.62 ± 0.08"`` (or ``"62 % ± 8 %"``) of a :func:`_spread`; ``"n/a"`` without a mean."""
    if s["mean"] is None:
        return "n/a"
    f = (lambda v: f"{100 * v:.0f}%") if pct else (lambda v: f"{v:.2f}")
    return f(s["mean"]) + ("" if s["std"] is None else f" ± {f(s['std'])}")


def _vs_paper(s: dict, paper: float, pct: bool = False) -> str:
    """Whether the paper's value lies within ours ± 2 std (the seeds' spread), in words."""
    if s["mean"] is None:
        return "not measured"
    if s["std"] is None:
        return "one seed, so no spread to judge the paper's value against"
    d = s["mean"] - paper
    dtext = f"{100 * d:+.1f} points" if pct else f"{d:+.2f}"
    if s["std"] == 0.0:
        return f"{dtext} from the paper's; every seed gave the same value"
    inside = abs(d) <= 2 * s["std"]
    return f"{dtext} from the paper's, " + ("within" if inside else "outside") + " 2 std of the seeds"


def claims(by_profile: Mapping[str, dict], scale: Scale | None = None) -> list[dict]:
    """``report["claims"]``: per claim of the paper ``{id, claim, paper, paper_says, ours: {profile:
    {mean, std, n, values}}, spread, note}``, computed from ``report["by_profile"]`` (the per-seed
    fields ``table1_ratio_seeds``, ``online_seeds``, ``comparison_seeds``).  ``paper`` is the paper's
    number, or None where it states the result in words only (``paper_says`` quotes it); ``note`` is
    what the difference means, from the numbers."""
    from ..model import TABLE1_PAPER

    profiles = list(by_profile)
    claims_out = []

    def add(cid, claim, paper, paper_says, per_seed, spread, note_fn, pct=False):
        ours = {p: _spread(per_seed(by_profile[p])) for p in profiles}
        claims_out.append({"id": cid, "claim": claim, "paper": paper, "paper_says": paper_says, "ours": ours,
                           "unit": "fraction" if pct else "ratio", "spread": spread,
                           "note": spread + " " + note_fn(ours)})

    seeds_of = {p: by_profile[p]["online_seeds"] for p in profiles}
    n_eval = min(len(v) for v in seeds_of.values())
    grasps = "" if scale is None or scale.ratio_grasps is None else \
        f", and which {scale.ratio_grasps} whole grasps per object are drawn (at {scale.ratio_epochs or scale.table1_epochs} epochs)"
    eval_spread = (f"Spread: std over {n_eval} evaluation seeds (new grasp poses, preloads, sensor noise and, "
                   f"under tac3d, each episode's captured reference; one physical sensor, so its gel is the "
                   f"same in every trial) of one trained Dual-CNN per profile; the model and data seeds are "
                   f"not varied.")

    # Table I's ratio ------------------------------------------------------------------------------
    paper_ratio = TABLE1_PAPER["coord_cnn"] / TABLE1_PAPER["dual_3x3"]

    def ratio_note(ours):
        parts = [f"{p} {_pm(ours[p])} ({_vs_paper(ours[p], paper_ratio)})" for p in profiles]
        why = ("; under ideal the frames are the exact inverse of their reconstruction (K C = I, "
               "sim/profiles.py), so the force branch holds nothing the coordinates lack") if "ideal" in profiles else ""
        if len(profiles) > 1 and all(ours[p]["mean"] is not None for p in profiles):
            d = ours["tac3d"]["mean"] - ours["ideal"]["mean"]
            why += f"; the tac3d sensor moves it by {d:+.2f}"
        if grasps:   # the seeds ran at smaller sizes than the run's own Table I
            why += "; this run's Table I on all its frames (one seed) gave " + ", ".join(
                f"{_fmt(by_profile[p]['table1_ratio'])} ({p})" for p in profiles)
        return "Ours: " + "; ".join(parts) + why + "."

    n_ratio = min(len(by_profile[p]["table1_ratio_seeds"]) for p in profiles)
    add("table1_ratio", "Table I: CoordCNN / Dual-CNN test-MSE ratio (random frame split)", paper_ratio,
        "Table I: 0.0236 / 0.0037 N^2", lambda b: [r["ratio"] for r in b["table1_ratio_seeds"]],
        f"Spread: std over {n_ratio} training seeds (network initialisation and the random 80/20 frame "
        f"split{grasps}) on one demonstration set per profile; the data seed is not varied.", ratio_note)

    # online success and gentle rate -----------------------------------------------------------------
    def worst_object(b):
        per = b["online"]
        oid = min(per, key=lambda o: (per[o]["success_rate"], o))
        env = b.get("envelope", {}).get("objects", {}).get(oid, {})
        out = env.get("outside") or []
        return (f"object {oid} held {per[oid]['success_rate']:.0%}"
                + (f" (outside the training envelope in {', '.join(out)})" if out else " (inside the training envelope)"))

    def success_note(ours):
        return "Ours: " + "; ".join(f"{p} {_pm(ours[p], True)} ({_vs_paper(ours[p], 149 / 150, True)}; "
                                    f"fewest lifts: {worst_object(by_profile[p])})" for p in profiles) + "."

    add("online_success", "Online success rate, Dual-CNN on the unseen objects 8-12 (Fig. 7)", 149 / 150,
        "30 trials on each of objects 8-12; 'only object 9 experienced a single drop case' (149 / 150)",
        lambda b: [s["success_rate"] for s in b["online_seeds"]], eval_spread, success_note, pct=True)

    def ends(b, key, method=None):
        rows = b["online_seeds"] if method is None else [s[method] for s in b["comparison_seeds"]]
        return float(np.mean([s[key] for s in rows]))

    def gentle_note(ours, method=None):
        return "Ours: " + "; ".join(
            f"{p} {_pm(ours[p], True)}, the rest {ends(by_profile[p], 'drop_rate', method):.0%} dropped, "
            f"{ends(by_profile[p], 'above_rate', method):.0%} held above 1.6 F_min and "
            f"{ends(by_profile[p], 'below_rate', method):.0%} below F_min" for p in profiles) + "."

    add("online_gentle", "Online gentle rate (lifted with the final force in [F_min, 1.6 F_min]), objects 8-12",
        None, "'Most tests meet the requirements for gentle and stable grasping or slightly exceed the "
              "safety margin' (Fig. 7(d); no rate given)",
        lambda b: [s["gentle_rate"] for s in b["online_seeds"]], eval_spread, gentle_note, pct=True)

    # Fig. 8 --------------------------------------------------------------------------------------------
    n_cmp = min(len(by_profile[p]["comparison_seeds"]) for p in profiles)
    cmp_spread = eval_spread.replace(f"{n_eval} evaluation seeds", f"{n_cmp} evaluation seeds")

    def paired(b, m, other):
        return float(np.mean([s[m]["gentle_rate"] - s[other]["gentle_rate"] for s in b["comparison_seeds"]]))

    for m in FIG8_METHODS:
        others = [o for o in FIG8_METHODS if o != m]

        def note(ours, m=m, others=others):
            diff = "; ".join(f"{p}: " + ", ".join(f"{100 * paired(by_profile[p], m, o):+.0f} points against "
                                                  f"{_METHOD_LABELS[o]}" for o in others) for p in profiles)
            return gentle_note(ours, m) + f" Paired by seed, its gentle rate is {diff}."

        add(f"fig8_gentle_{m}", f"Fig. 8: gentle rate of {_METHOD_LABELS[m]} on objects 13-14", None,
            _FIG8_PAPER[m], lambda b, m=m: [s[m]["gentle_rate"] for s in b["comparison_seeds"]], cmp_spread,
            note, pct=True)

    def time_note(ours):
        parts = []
        for p in profiles:
            s = ours[p]
            if s["mean"] is None:
                word = "not measured against"
            elif s["std"] is not None and abs(s["mean"] - 1.0) <= 2 * s["std"]:
                word = "as long, within 2 std of the seeds, as"
            else:
                word = "longer than" if s["mean"] > 1 else "shorter than"
            parts.append(f"{p} {_pm(s)}: the online-friction baseline's load phase is {word} the Dual-CNN's")
        return ("Ours: " + "; ".join(parts) + "; our baseline fits mu within the load phase from the incipient-"
                "slip ring (controllers/baselines.py), not [21]'s process of over 20 s the paper describes.")

    add("fig8_load_time", "Fig. 8: load-phase time of online friction estimation / Dual-CNN (medians, objects 13-14)",
        1.75, "'significantly longer (approximately 0.75 times) than that of the proposed method' (read as 1.75 x)",
        lambda b: [s["online_friction"]["load_time_median_s"] / s["dual_cnn"]["load_time_median_s"]
                   if s["dual_cnn"]["load_time_median_s"] else math.nan for s in b["comparison_seeds"]],
        cmp_spread, time_note)
    return claims_out


def claims_table(claims_list: list[dict], profiles) -> str:
    """The markdown table of ``report["claims"]`` (one column per profile), then each claim's note."""
    head = "| claim | paper | " + " | ".join(f"ours, {p}" for p in profiles) + " |"
    lines = [head, "|" + " --- |" * (2 + len(profiles))]
    for c in claims_list:
        pct = c["unit"] == "fraction"
        paper = "in words" if c["paper"] is None else (f"{100 * c['paper']:.1f}%" if pct else f"{c['paper']:.2f}")
        lines.append(f"| {c['claim']} | {paper} | " + " | ".join(_pm(c["ours"][p], pct) for p in profiles) + " |")
    lines += ["", "Mean ± standard deviation over seeds (ddof 1). What each number means:", ""]
    lines += [f"- **{c['claim']}** (paper: {c['paper_says']}). {c['note']}" for c in claims_list]
    return "\n".join(lines)


def _failures(result) -> list:
    """The failed trials with their reasons (a failed trial never aborts the sweep)."""
    return [{"object_id": int(r["object_id"]), "trial": int(r["trial"]), "reason": r["failure"]}
            for r in result.records if not r["success"]]


def training_envelope(train_ids, results) -> tuple[dict, str]:
    """``report["envelope"]`` and its markdown: each evaluated object's success and gentle rate (from
    the :class:`~gentlegrasp_min.evaluate.EvalResult` s ``results``) next to the quantities of it
    that lie outside the range of the training objects ``train_ids``
    (:func:`gentlegrasp_min.objects.envelope`).  A training id the catalog does not know (a dataset
    of unregistered objects) gives ``{"training_objects": ids, "error": ...}`` and says so."""
    from ..objects import envelope, get_object

    ids = [int(i) for i in train_ids]
    try:
        env = envelope([get_object(i) for i in ids])
    except ValueError as exc:
        return ({"training_objects": ids, "error": str(exc), "objects": {}},
                f"The training envelope is not available: {exc}")
    stats = {oid: st for res in results for oid, st in res.per_object().items()}
    objs = [get_object(oid) for oid in stats]

    def rate(x, n):
        return "–" if x is None or not math.isfinite(float(x)) else f"{float(x):.0%} of {n}"

    cols = {"Dual-CNN success": {o: rate(st["success_rate"], st["trials"]) for o, st in stats.items()},
            "gentle": {o: rate(st["gentle_rate"], st["trials"]) for o, st in stats.items()}}
    fields = {"training_objects": ids, "ranges": env.summary(),
              "objects": {str(o.id): {"name": o.name, "success_rate": stats[o.id]["success_rate"],
                                      "gentle_rate": stats[o.id]["gentle_rate"],
                                      "outside": env.outside(o),
                                      "deviations": [how for _, how in env.deviations(o)]} for o in objs}}
    md = ("```\n" + env.summary() + "\n```\n\n" + env.table(objs, cols))
    return fields, md


def _figures(out: Path, profile: str, table, online, comparison, ood, files: list) -> dict:
    from ..evaluate import plot_comparison

    figs = {}
    fig, axes = plotstyle.subplots(1, 3, figsize=(16, 4.5))
    online.plot_force_states(ax=axes[0])
    online.plot_force_curves(ax=axes[1])
    online.plot_final_forces(ax=axes[2])
    fig.suptitle(f"Fig. 7 (b-d): Dual-CNN closed loop on the unseen objects 8-12, sensor profile {profile}")
    figs["fig7"] = _save_fig(fig, out / f"fig7_online_{profile}.png", files)
    for obj in COMPARISON_OBJECTS:
        fig, axes = plotstyle.subplots(1, len(comparison), figsize=(4 * len(comparison), 3.6), sharey=True)
        plot_comparison(comparison, obj, axes=axes)
        fig.suptitle(f"Fig. 8: methods compared on object {obj}, sensor profile {profile}")
        figs[f"fig8_{obj}"] = _save_fig(fig, out / f"fig8_object{obj}_{profile}.png", files)
    fig, ax = plotstyle.subplots(figsize=(6, 4))
    ood.plot_final_forces(ax=ax)
    ax.set_title(f"out of distribution: frozen orange (15), plush toy (16); {profile}")
    figs["ood"] = _save_fig(fig, out / f"ood_{profile}.png", files)
    axes = table.plot_confusions("random")
    figs["fig6d"] = _save_fig(axes[0].figure, out / f"fig6d_confusion_{profile}.png", files)
    return figs


def _fig8_seeds_figure(out: Path, by_profile: Mapping[str, dict], files: list) -> str:
    """Fig. 8 over the evaluation seeds: each method's gentle and success rate on objects 13-14, mean
    and std over seeds, one panel per profile; written as ``fig8_seeds.png``."""
    profiles = list(by_profile)
    methods = list(by_profile[profiles[0]]["comparison_seeds"][0])
    fig, axes = plotstyle.subplots(1, len(profiles), figsize=(7 * len(profiles), 4.2), sharey=True, squeeze=False)
    x = np.arange(len(methods))
    for ax, p in zip(axes[0], profiles):
        seeds = by_profile[p]["comparison_seeds"]
        for k, (key, label) in enumerate((("gentle_rate", "gentle"), ("success_rate", "success"))):
            vals = np.array([[s[m][key] for s in seeds] for m in methods], dtype=float)
            err = vals.std(axis=1, ddof=1) if vals.shape[1] > 1 else None
            ax.bar(x + (k - 0.5) * 0.38, vals.mean(axis=1), 0.38, yerr=err, capsize=3, label=label)
        ax.set_xticks(x, [_METHOD_LABELS.get(m, m).replace(" ", "\n", 1) for m in methods])
        ax.set_ylim(0, 1.05)
        ax.set_title(f"sensor profile {p}: {len(seeds)} seeds (mean ± std)")
    axes[0][0].set_ylabel("fraction of trials, objects 13-14")
    axes[0][0].legend(loc="upper right")
    fig.suptitle("Fig. 8: Dual-CNN against the baselines, over evaluation seeds")
    return _save_fig(fig, out / "fig8_seeds.png", files)


def _fmt(v) -> str:
    return "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.3g}"


def write_report(out, report: dict, tables: Mapping) -> tuple[Path, Path]:
    """Write ``report.json`` and ``report.md`` (one all-or-nothing save) from a :func:`reproduce`
    report and the markdown ``tables`` of its results: ``{profile: {table1, online, comparison, ood,
    envelope (optional)}}``, or those keys alone for a report of one profile."""
    from ..io import write_group

    (md, md_bytes), (js, js_bytes) = _report_files(out, report, tables)
    write_group([(md, lambda fh: fh.write(md_bytes)), (js, lambda fh: fh.write(js_bytes))])
    return md, js


def _why_ratio(profile: str) -> str:
    if profile == "ideal":
        return ("Under the `ideal` sensor the reconstructed force field is a fixed linear map (the FEM stiffness) "
                "of the marker displacements, so the coordinate branch already carries the information of the "
                "force branch (notebook 06 measures what the force branch buys).")
    return ("Under the `tac3d` sensor the frames come from a forward gel other than the reconstructing FEM, "
            "against a reference measured per episode, with correlated noise (`sim/profiles.py`), so the "
            "force branch is no longer an exact function of the coordinates.")


def _profile_section(report: dict, b: dict, tables: Mapping[str, str]) -> list[str]:
    """report.md's sections of one profile (``b`` = ``report["by_profile"][profile]``)."""
    sc, tr, p = report["scale"], b["training"], b["profile"]
    clocked = [r["variant"] for r in b["table1"] if r.get("stopped") == "max_time"]
    ratios = ", ".join(f"{r['ratio']:.2f}" for r in b.get("table1_ratio_seeds", [])) or "–"
    return [
        f"## Sensor profile `{p}`",
        "",
        "### Demonstrations and training",
        "",
        f"{b['data']['n_frames']} load-phase frames from objects {b['data']['objects']} under the `{p}` sensor "
        f"(no human in the loop). The closed-loop Dual-CNN reached a test MSE of {tr['test_mse']:.4g} N² "
        f"(random 80/20 split of frames) after {tr['epochs_run']} epochs ({tr['stopped']}).",
        "",
        f"### Table I, `{p}` (random split, every row trained on the same frames with the same budget)",
        "",
        tables["table1"],
        "",
        f"Each row was trained for at most {sc['table1_epochs']} epochs (a one-cycle learning-rate schedule of "
        f"that length, with a guard of {sc['table1_minutes']:g} min"
        + (f"; stopped by the guard: {', '.join(clocked)}" if clocked else "")
        + "), fewer than the converged run on the paper-scale set in `data/table1_measured.md`. "
        f"CoordCNN / Dual-CNN test-MSE ratio of this table: {_fmt(b.get('table1_ratio'))}; over the training "
        f"seeds: {ratios}; the paper's is 6.4. " + _why_ratio(p),
        "",
        f"![Fig. 6(d) confusion matrices, {p}]({b['figures'].get('fig6d', '')})",
        "",
        f"### Online evaluation, objects 8-12 (Fig. 7), `{p}`, all evaluation seeds pooled",
        "",
        tables["online"],
        "",
        f"![Fig. 7, {p}]({b['figures'].get('fig7', '')})",
        "",
        "The paper reports one drop in 150 trials (object 9) and final forces mostly between F_min and "
        "the 1.6 F_min safety boundary.",
        "",
        f"### Comparison with the baselines, objects 13-14 (Fig. 8), `{p}`, all evaluation seeds pooled",
        "",
        "Ranked by the gentle rate (lifted with the final applied force in [F_min, 1.6 F_min], over all "
        "trials), then the success rate, then the mean distance of the successful trials' final force from "
        "[F_min, 1.6 F_min]; load time is shown, not ranked (`gentlegrasp_min.evaluate.ranking`):",
        "",
        tables["comparison"],
        "",
        *[f"![Fig. 8, object {o}, {p}]({b['figures'][f'fig8_{o}']})" for o in COMPARISON_OBJECTS
          if f"fig8_{o}" in b["figures"]],
        "",
        f"### Out of distribution: frozen orange (15), plush toy (16), `{p}`",
        "",
        tables["ood"],
        "",
        f"![out of distribution, {p}]({b['figures'].get('ood', '')})",
        "",
        *([f"### The training envelope, `{p}`",
           "",
           "Each evaluated object's success next to what of it lies outside the range of the training "
           "objects (`objects.envelope`: mass, per-pad load m g / 2, mu, E, shape, contact curvature "
           "compared within the shape); an object outside the envelope asks the network to extrapolate.",
           "",
           tables["envelope"].rstrip("\n"),
           ""] if tables.get("envelope") else []),
        f"### Failed trials, `{p}`",
        "",
        *([f"- {name}: " + "; ".join(f"object {f['object_id']} trial {f['trial']}: {f['reason']}" for f in fl)
           for name, fl in b["failures"].items() if fl] or ["none"]),
        "",
    ]


def _report_files(out, report: dict, tables: Mapping) -> list:
    """``[(report.md, bytes), (report.json, bytes)]`` of :func:`write_report`."""
    out = Path(out)
    js = out / "report.json"
    text = json.dumps(report, indent=2) + "\n"
    profiles = report.get("profiles") or [report.get("sensor", "ideal")]
    by_profile = report.get("by_profile") or {profiles[0]: {"profile": profiles[0], **report}}
    if "table1" in tables:   # the tables of a one-profile report
        tables = {profiles[0]: tables}
    sc, tm = report["scale"], report["timings_s"]
    parts = [
        "# Reproduction of *Learning Gentle Grasping from Human-Free Force Control Demonstration*",
        "",
        f"gentlegrasp_min {report['version']}, seed {report['seed']}, scale `{sc['name']}` "
        f"({sc['grasps']} grasps per training object, {sc['trials']} trials per online object and seed, "
        f"{sc.get('seeds', 1)} seeds), sensor profile{'s' if len(profiles) > 1 else ''} "
        f"{', '.join(f'`{p}`' for p in profiles)} (`sim/profiles.py`; every stage runs under it: "
        f"demonstrations, training, Table I, closed loop), "
        f"{report['machine']['cpu_count']} CPU cores, Python {report['machine']['python']}; "
        f"total {tm['total']:.0f} s.",
        "",
        *(["## The paper's claims, measured",
           "",
           claims_table(report["claims"], profiles),
           "",
           f"![Fig. 8 over seeds]({report['fig8_seeds']})" if report.get("fig8_seeds") else "",
           ""] if report.get("claims") else []),
    ]
    for p in profiles:
        parts += _profile_section(report, by_profile[p], tables[p])
    parts += [
        "## Timings (s)",
        "",
        "| " + " | ".join(tm) + " |",
        "|" + " --- |" * len(tm),
        "| " + " | ".join(f"{v:.1f}" for v in tm.values()) + " |",
        "",
    ]
    return [(out / "report.md", "\n".join(parts).encode()), (js, text.encode())]
