"""Both readings of eq. 13 measured side by side on the teacher: the printed (rising) safety margin
and the text's decreasing one.

:func:`measure_readings` runs the teacher with each reading on objects 1-16 under each sensor profile and
load protocol, several seeds; the verdict (which reading gives Fig. 7(d)) is computed from the numbers.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from .. import _checks, plotstyle
from ..objects.grasp import SAFETY_FACTOR
from ..results import Result

__all__ = ["READINGS", "PROTOCOLS", "GROUPS", "PAPER_LOAD_TIME", "ReadingsResult", "measure_readings"]

#: the two readings of eq. 13 (:func:`~gentlegrasp_min.controllers.safety_margin`'s ``variant``)
READINGS = ("printed", "decreasing")
#: load protocols: ``run_episode`` keywords of each (``"online"``: the evaluation's defaults)
PROTOCOLS = {"online": {}, "demo": {"steady_tol": 0.0, "max_load_time": 3.5},
             "paper_time": {"steady_tol": 0.0, "max_load_time": 2.5}}
#: object groups: the training objects, the online objects of Fig. 7 and all unseen ones
GROUPS = {"train": tuple(range(1, 8)), "online": tuple(range(8, 13)), "unseen": tuple(range(8, 17))}
#: the safety boundary of Fig. 7 (final grasp force / F_min)
SAFETY = SAFETY_FACTOR
#: ``kind`` of a saved readings result (``python -m gentlegrasp_min study readings``)
READINGS_KIND = "gentlegrasp_min.study.readings"
#: s, the middle of the paper's online load phase ("within 2~3 seconds", section III-C)
PAPER_LOAD_TIME = 2.5


@dataclass
class ReadingsResult(Result):
    """What :func:`measure_readings` measured.

    ``rows``: one dict per (protocol, profile, reading, group) with ``trials`` (all seeds), ``seeds``,
    ``success_rate``/``gentle_rate`` (pooled) and their per-seed ``_mean``/``_std``,
    ``ratio_median``/``ratio_q25``/``ratio_q75`` (final ratio of the successful trials, pooled),
    ``at_most_1_6`` (fraction of the successful trials with ratio <= 1.6), ``within_band`` (in [1,
    1.6]); ``ratios[(protocol, profile, reading, group)]`` the pooled final ratios of the successful
    trials; ``params`` how it was run; ``verdict`` one sentence per profile, from the numbers.
    """

    KIND = READINGS_KIND

    rows: list = field(default_factory=list)
    ratios: dict = field(default_factory=dict)
    params: dict = field(default_factory=dict)

    @classmethod
    def from_dict(cls, d: dict) -> "ReadingsResult":
        """The result of a :meth:`to_dict` (the ratios' keys split back into tuples)."""
        return cls(d["rows"], {tuple(k.split("|")): v for k, v in d.get("ratios", {}).items()}, d["params"])

    def row(self, protocol: str, profile: str, reading: str, group: str) -> dict:
        for r in self.rows:
            if (r["protocol"], r["profile"], r["reading"], r["group"]) == (protocol, profile, reading, group):
                return r
        raise KeyError(f"no row for {(protocol, profile, reading, group)}")

    def matches(self, protocol: str = "online") -> dict:
        """``{reading: bool}``: under ``protocol``, most successful trials on objects 8-12 end at or
        below 1.6 F_min under every profile measured (None when that protocol or group was not run;
        False when no trial succeeded)."""
        out = {}
        for reading in self.params["readings"]:
            try:
                fr = [self.row(protocol, p, reading, "online")["at_most_1_6"] for p in self.params["profiles"]]
            except KeyError:
                out[reading] = None
                continue
            out[reading] = all(math.isfinite(f) and f > 0.5 for f in fr)
        return out

    def paper_protocol(self) -> str | None:
        """The protocol whose median load time on objects 8-12 (pooled over profiles and readings)
        lies closest to the paper's 2-3 s (:data:`PAPER_LOAD_TIME`); None if objects 8-12 were not run."""
        times = {}
        for pc in self.params["protocols"]:
            t = [r["load_time_s"] for r in self.rows if r["protocol"] == pc and r["group"] == "online"
                 and math.isfinite(r["load_time_s"])]
            if t:
                times[pc] = float(np.median(t))
        return min(times, key=lambda pc: abs(times[pc] - PAPER_LOAD_TIME)) if times else None

    @property
    def verdict(self) -> str:
        """Which reading matches Fig. 7(d) ("most within 1.6"), said from the measured numbers."""
        parts = []
        for pc in self.params["protocols"]:
            for reading, ok in self.matches(pc).items():
                if ok is None:
                    continue
                rows = [self.row(pc, p, reading, "online") for p in self.params["profiles"]]
                fr = ", ".join(f"{r['profile']} {r['at_most_1_6']:.0%}" if math.isfinite(r["at_most_1_6"])
                               else f"{r['profile']} no success" for r in rows)
                med = ", ".join(f"{r['ratio_median']:.2f}" for r in rows)
                load = ", ".join(f"{r['load_time_s']:.2f}" for r in rows)
                ids = rows[0]["objects"]
                parts.append(f"{pc} protocol (median load {load} s), {reading} reading: {fr} of the successful "
                             f"trials on objects {ids[0]}-{ids[-1]} at or below 1.6 F_min (median final ratio {med}): "
                             f"{'matches' if ok else 'does not match'} 'most within 1.6'")
        if not parts:
            return "Objects 8-12 were not run: no verdict."
        best = self.paper_protocol()
        winners = [rd for rd, ok in self.matches(best).items() if ok]
        per_profile = []
        for prof in self.params["profiles"]:   # the same test on each profile alone
            won = []
            for rd in self.params["readings"]:
                try:
                    f = self.row(best, prof, rd, "online")["at_most_1_6"]
                except KeyError:
                    continue
                if math.isfinite(f) and f > 0.5:
                    won.append(rd)
            per_profile.append(f"{prof}: {' and '.join(won) if won else 'neither'}")
        return ("; ".join(parts) + f". The {best} protocol's load time is the closest to the paper's 2-3 s; "
                f"under it {' and '.join(winners) if winners else 'neither reading'} "
                f"match{'' if len(winners) == 2 else 'es'} Fig. 7(d) under every profile "
                f"(each profile alone: {'; '.join(per_profile)}).")

    def to_markdown(self) -> str:
        """One table row per (protocol, profile, reading, group) (a group that ran the same objects as
        an earlier one is shown once), then the verdict."""
        lines = ["| protocol | profile | eq. 13 reading | objects | trials | success | gentle | "
                 "final / F_min median [q25, q75]* | ≤ 1.6* | load s |",
                 "|" + " --- |" * 10]

        def pm(r, key):
            return f"{r[key + '_mean']:.2f} ± {r[key + '_std']:.2f}"

        shown = set()
        for r in self.rows:
            same = (r["protocol"], r["profile"], r["reading"], tuple(r["objects"]))
            if same in shown:      # a group that ran the objects of an earlier one (e.g. only 8-12 run)
                continue
            shown.add(same)
            ratio = ("–" if not math.isfinite(r["ratio_median"]) else
                     f"{r['ratio_median']:.2f} [{r['ratio_q25']:.2f}, {r['ratio_q75']:.2f}]")
            frac = "–" if not math.isfinite(r["at_most_1_6"]) else f"{r['at_most_1_6']:.0%}"
            lo, hi = r["objects"][0], r["objects"][-1]
            objs = f"{lo}-{hi}" if hi != lo else f"{lo}"
            lines.append(f"| {r['protocol']} | {r['profile']} | {r['reading']} | {objs} | {r['trials']} | "
                         f"{pm(r, 'success_rate')} | {pm(r, 'gentle_rate')} | {ratio} | {frac} | "
                         f"{r['load_time_s']:.2f} |")
        p = self.params
        lines += ["", f"Teacher: DemoController (eqs. 12-15, guards, true mu); {p['trials']} trials per object "
                      f"and seed, seeds {list(p['seeds'])}; success and gentle rate: mean ± std over the "
                      f"seeds (gentle = lifted with 1 ≤ final/F_min ≤ 1.6, over all trials); * over the "
                      f"successful trials of all seeds.", "", self.verdict]
        return "\n".join(lines)

    def to_dict(self) -> dict:
        from ..io import jsonable

        return jsonable({"rows": self.rows, "params": self.params, "matches": self.matches(),
                         "verdict": self.verdict,
                         "ratios": {"|".join(k): v for k, v in self.ratios.items()}})

    def plot(self, protocol: str = "online", group: str = "online", axes=None):
        """Final grasp force / F_min of the successful trials, one box per reading, one panel per
        profile, with F_min (1) and the safety boundary (1.6) as lines (compare Fig. 7(d)); returns
        the axes."""
        profiles = list(self.params["profiles"])
        readings = list(self.params["readings"])
        if axes is None:
            _, axes = plotstyle.subplots(1, len(profiles), figsize=(3.6 * len(profiles) + 1.0, 3.4),
                                         squeeze=False, sharey=True)
            axes = axes[0]
        axes = list(np.ravel(axes))
        if len(axes) != len(profiles):
            raise ValueError(f"axes must have one axes per profile ({len(profiles)}), got {len(axes)}")
        ran = [o for o in GROUPS[group] if o in self.params["objects"]]
        lo, hi = (ran[0], ran[-1]) if ran else GROUPS[group][::len(GROUPS[group]) - 1]
        for ax, prof in zip(axes, profiles):
            data = [np.asarray(self.ratios.get((protocol, prof, rd, group), []), dtype=float) for rd in readings]
            for i, v in enumerate(data):
                jitter = np.random.default_rng(i).uniform(-0.15, 0.15, v.size)
                ax.scatter(i + jitter, v, s=8, alpha=0.5, zorder=3)
            ax.boxplot([v if v.size else [np.nan] for v in data], positions=range(len(readings)), widths=0.5,
                       showfliers=False)
            ax.axhline(1.0, color="tab:blue", ls="--", lw=1.0, label="F_min")
            ax.axhline(SAFETY, color="tab:red", ls="--", lw=1.0, label="1.6 F_min")
            ax.set_xticks(range(len(readings)))
            ax.set_xticklabels(readings)
            ax.set_xlabel("eq. 13 reading")
            ax.set_title(plotstyle.wrap(f"{prof}: objects {lo}-{hi}, {protocol} protocol", ax, fontsize=10))
        axes[0].set_ylabel("final grasp force / F_min")
        plotstyle.legend_outside(axes[-1])
        return axes


def _teacher(margin: str):
    from ..controllers import DemoController

    c = DemoController(margin=margin)
    c.name = f"teacher ({margin})"
    return c


def measure_readings(*, trials: int = 10, seeds=(0, 1, 2), profiles=("ideal", "tac3d"), readings=READINGS,
                     protocols=tuple(PROTOCOLS), objects=None, workers=1, progress: bool = True) -> ReadingsResult:
    """Measure the teacher's final-force distribution under both readings of eq. 13 (module docstring).

    ``trials`` per object and seed (>= 1); ``seeds`` master seeds of
    :func:`~gentlegrasp_min.evaluate.evaluate_controller` (>= 1 of them; 3 or more for a spread);
    ``profiles`` sensor profiles; ``readings`` a subset of :data:`READINGS`; ``protocols`` a subset
    of :data:`PROTOCOLS`; ``objects`` a subset of 1-16 to run (default all: the groups of
    :data:`GROUPS` are formed from the objects run); ``workers`` as for ``evaluate_controller``.
    ValueError for a bad argument, before anything runs."""
    from ..evaluate import EvalResult, evaluate_controller
    from ..sim.profiles import PROFILES

    trials = _checks.integer("trials", trials, 1)
    seeds = tuple(_checks.integer("seeds[]", s, 0) for s in (seeds if not isinstance(seeds, int) else (seeds,)))
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must list at least one distinct seed, got {seeds}")
    for name, given, known in (("profiles", profiles, PROFILES), ("readings", readings, READINGS),
                               ("protocols", protocols, tuple(PROTOCOLS))):
        if isinstance(given, str) or not given or len(set(given)) != len(given) or any(g not in known for g in given):
            raise ValueError(f"{name} must be a non-empty list of distinct names from {known}, got {given!r}")
    every = sorted(set(GROUPS["train"]) | set(GROUPS["unseen"]))
    objs = every if objects is None else sorted({_checks.integer("objects[]", o, 1, 16) for o in objects})
    if not objs:
        raise ValueError("objects is empty")
    result = ReadingsResult(params={"trials": trials, "seeds": list(seeds), "profiles": list(profiles),
                                    "readings": list(readings), "protocols": list(protocols), "objects": objs,
                                    "teacher": "DemoController (true mu, all guards)",
                                    "protocol_kwargs": {p: PROTOCOLS[p] for p in protocols}})
    from tqdm.auto import tqdm

    runs = [(pc, pf, rd) for pc in protocols for pf in profiles for rd in readings]
    with tqdm(total=len(runs) * len(seeds), desc="eq. 13 readings", unit="sweep", disable=not progress) as bar:
        for pc, pf, rd in runs:
            per_seed = []
            for s in seeds:
                per_seed.append(evaluate_controller(functools.partial(_teacher, rd), objs, trials, seed=s,
                                                    workers=workers, progress=False, keep_traces=False,
                                                    profile=pf, name=f"teacher ({rd})", **PROTOCOLS[pc]))
                bar.update(1)
            for group, ids in GROUPS.items():
                ids = [o for o in ids if o in objs]
                recs = [[r for r in res.records if r["object_id"] in ids] for res in per_seed]
                if not any(recs):
                    continue
                seed_sums = [EvalResult(f"teacher ({rd})", rs).overall() for rs in recs]
                pooled = EvalResult(f"teacher ({rd})", [r for rs in recs for r in rs]).overall()
                ratios = [float(r["final_ratio"]) for rs in recs for r in rs if r["success"]]
                row = {"protocol": pc, "profile": pf, "reading": rd, "group": group, "objects": list(ids),
                       "trials": pooled["trials"], "seeds": len(seeds),
                       "success_rate": pooled["success_rate"], "gentle_rate": pooled["gentle_rate"],
                       "ratio_median": pooled["final_force_ratio_median"],
                       "ratio_q25": pooled["final_force_ratio_q25"], "ratio_q75": pooled["final_force_ratio_q75"],
                       "within_band": pooled["within_safety_fraction"],
                       "at_most_1_6": float(np.mean([x <= SAFETY for x in ratios])) if ratios else math.nan,
                       "load_time_s": pooled["load_time_median_s"]}
                for key in ("success_rate", "gentle_rate"):
                    v = np.array([s_[key] for s_ in seed_sums], dtype=float)
                    row[key + "_mean"] = float(v.mean())
                    row[key + "_std"] = float(v.std(ddof=1)) if v.size > 1 else math.nan
                result.rows.append(row)
                result.ratios[(pc, pf, rd, group)] = ratios
    return result
