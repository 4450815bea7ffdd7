"""The result of an evaluation sweep: per-trial records, tables, JSON, plots (Figs. 7 b-d, 8), ranking."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from .. import _checks
from .. import plotstyle
from ..objects import grasp
from ..objects.grasp import SAFETY_FACTOR
from .._equality import deep_equal
from ..io import jsonable
from ..results import Result

def safety_distance(ratio: float, lo: float = 1.0, hi: float = SAFETY_FACTOR) -> float:
    """How far a final-force ratio ``F/F_min`` lies outside the gentle band ``[lo, hi]`` (0 inside;
    nan stays nan)."""
    r = float(ratio)
    if math.isnan(r):
        return math.nan
    return max(lo - r, 0.0, r - hi)


def _stats(values) -> dict:
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    if v.size == 0:
        return {"median": math.nan, "q25": math.nan, "q75": math.nan, "iqr": math.nan, "mean": math.nan}
    q25, med, q75 = np.percentile(v, [25, 50, 75])
    return {"median": float(med), "q25": float(q25), "q75": float(q75), "iqr": float(q75 - q25),
            "mean": float(v.mean())}


def is_gentle(record: Mapping) -> bool:
    """The paper's property of one trial: lifted and held (``success``) with the final *applied* grip
    in the gentle band, ``1 <= final_ratio <= 1.6`` (both inclusive, :func:`gentlegrasp_min.objects.grasp.is_gentle`)."""
    r = record.get("final_ratio")
    return bool(record["success"]) and r is not None and math.isfinite(float(r)) and grasp.is_gentle(float(r), 1.0)


#: what the ratio statistics of a summary are computed over (said in every summary and table)
RATIOS_OVER = "successful trials"

#: the note under every results table
TABLE_NOTE = ("gentle: lifted with the final applied grip in [1, 1.6] F_min, over all trials. "
              "* over the successful trials only. Forces are the applied ones (after the gripper's lag, "
              "capped at its max_force); saturated: trials whose final grip is at max_force (the gripper "
              "or the controller clipped it).")


def _summary(records: list[dict]) -> dict:
    n = len(records)
    ok = [r for r in records if r["success"]]
    ran = [r for r in records if not r.get("controller_error")]
    ratio = _stats(r["final_ratio"] for r in ok)
    peak_ratio = _stats(r["peak_ratio"] for r in ok)
    load = _stats(r["load_time_s"] for r in ran)
    peak = _stats(r["peak_overshoot"] for r in ok)
    below = _stats(r["below_stability_fraction"] for r in ran)
    within = [is_gentle(r) for r in ok]
    dist = _stats(safety_distance(r["final_ratio"]) for r in ok)
    gentle = sum(is_gentle(r) for r in records)
    saturated = sum(bool(r.get("saturated")) for r in records)
    return {
        "trials": n, "successes": len(ok), "success_rate": len(ok) / n if n else math.nan,
        "gentle": gentle, "gentle_rate": gentle / n if n else math.nan,
        "ratios_over": RATIOS_OVER,
        "final_force_ratio_median": ratio["median"], "final_force_ratio_q25": ratio["q25"],
        "final_force_ratio_q75": ratio["q75"], "final_force_ratio_iqr": ratio["iqr"],
        "peak_ratio_median": peak_ratio["median"], "peak_ratio_q25": peak_ratio["q25"],
        "peak_ratio_q75": peak_ratio["q75"], "peak_ratio_iqr": peak_ratio["iqr"],
        "load_time_median_s": load["median"], "load_time_iqr_s": load["iqr"],
        "below_stability_mean": below["mean"],
        "within_safety_fraction": float(np.mean(within)) if within else math.nan,
        "safety_distance_median": dist["median"], "safety_distance_mean": dist["mean"],
        "peak_overshoot_median": peak["median"],
        "saturated": saturated,
        "failures": n - len(ok), "controller_errors": sum(bool(r.get("controller_error")) for r in records),
        "failure_reasons": sorted({r["failure"].split(":")[0] for r in records if not r["success"]}),
    }


@dataclass
class EvalResult(Result):
    """Result of :func:`evaluate_controller` (SI units).

    ``records`` — one dict per trial, sorted by (object order, trial): ``object_id``, ``trial``,
    ``seed``, ``grasp_offset``/``grasp_height`` (m), ``success`` (lifted and held), ``stop_reason``
    (``run_episode``'s), ``failure`` ("" for a success), ``final_command`` (N, the last load-phase
    command), ``final_grasp_force`` (= ``final_force``, N, applied: after the gripper's lag, capped at
    ``max_force``), ``saturated`` (the final grip at ``max_force``, whoever clipped it), ``max_force``,
    ``f_min`` (``m g / (2 mu)``), ``mu``, ``final_ratio``
    (``final_grasp_force / f_min``), ``below_stability_fraction`` (load frames at or below ``|F_t| / mu``),
    ``load_time_s``, ``peak_force`` (N, largest applied in the load phase), ``peak_overshoot`` (peak /
    final), ``peak_ratio`` (peak / F_min), ``slip_frames``, ``frames``, ``load_end_reason``,
    ``controller_error`` (left out of the statistics), ``mu_hat`` for controllers that estimate it.
    ``traces`` — None or one dict per trial: ``t``, ``phase``, ``command``, ``grasp_force``,
    ``load_force`` and ``f_min``, ``mu``, ``object_id``, ``trial``.  ``meta`` — how it was run.
    ``a == b`` compares ``name``, ``records`` and ``traces`` (NaN equals NaN); ``a.equals(b, meta=True)``
    compares ``meta`` too.
    """

    name: str
    records: list
    traces: list | None = None
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.records)

    def __repr__(self) -> str:
        o = self.overall()
        return (f"EvalResult({self.name!r}: {o['trials']} trials on objects {self.object_ids}, success "
                f"{o['success_rate']:.0%}, gentle {o['gentle_rate']:.0%}, median F/F_min "
                f"{o['final_force_ratio_median']:.2f} of the successful trials)")

    def equals(self, other, *, meta: bool = False) -> bool:
        """True when ``other`` is an EvalResult with the same name, records and traces (NaN equals
        NaN; arrays compared element by element and by dtype); ``meta=True`` compares ``meta`` too."""
        if not isinstance(other, EvalResult):
            return False
        fields_ = ("name", "records", "traces") + (("meta",) if meta else ())
        return all(deep_equal(getattr(self, f), getattr(other, f)) for f in fields_)

    def __eq__(self, other):
        if not isinstance(other, EvalResult):
            return NotImplemented
        return self.equals(other)

    __hash__ = None  # mutable, compared by value

    @property
    def object_ids(self) -> list[int]:
        seen: list[int] = []
        for r in self.records:
            if r["object_id"] not in seen:
                seen.append(r["object_id"])
        return seen

    def records_of(self, object_id: int) -> list[dict]:
        return [r for r in self.records if r["object_id"] == object_id]

    def per_object(self) -> dict[int, dict]:
        """``{object_id: summary}``: ``trials``, ``successes``, ``success_rate``, ``gentle``/``gentle_rate``
        (:func:`is_gentle`, over *all* trials); over the successful trials only (``ratios_over``): the
        final and peak ``F/F_min`` medians with quartiles and IQR, ``within_safety_fraction``,
        ``safety_distance_median``/``_mean``, ``peak_overshoot_median``; over the trials whose
        controller did not fail: ``load_time_median_s``/``_iqr_s``, ``below_stability_mean``; and
        ``saturated``, ``failures``, ``controller_errors``, ``failure_reasons``."""
        return {oid: {"object_id": oid, **_summary(self.records_of(oid))} for oid in self.object_ids}

    def overall(self) -> dict:
        """The same summary pooled over every trial, plus ``wall_time_s``."""
        return {**_summary(self.records), "wall_time_s": self.meta.get("wall_time_s", math.nan)}

    def to_dict(self, *, records: bool = True) -> dict:
        """JSON-safe dict (NaN/inf -> None): ``name``, ``meta``, ``per_object`` (string ids),
        ``overall`` and, with ``records``, the per-trial records (no traces)."""
        d = {"name": self.name, "meta": self.meta,
             "per_object": {str(k): v for k, v in self.per_object().items()}, "overall": self.overall()}
        if records:
            d["records"] = self.records
        return jsonable(d)

    def to_markdown(self) -> str:
        """A markdown table: one row per object and an overall row."""
        head = ("| object | trials | success | gentle | F/F_min median [IQR]* | peak F/F_min median* | "
                "in [1, 1.6]* | saturated | below stability | load time (s) |\n"
                "|---|---|---|---|---|---|---|---|---|---|\n")

        def num(x, fmt):   # a statistic of no trial (e.g. no successful one) is a dash, not "nan"
            return "–" if x is None or not math.isfinite(float(x)) else format(float(x), fmt)

        def row(label, s):
            return (f"| {label} | {s['trials']} | {num(s['success_rate'], '.0%')} | {num(s['gentle_rate'], '.0%')} | "
                    f"{num(s['final_force_ratio_median'], '.2f')} [{num(s['final_force_ratio_q25'], '.2f')}, "
                    f"{num(s['final_force_ratio_q75'], '.2f')}] | {num(s['peak_ratio_median'], '.2f')} | "
                    f"{num(s['within_safety_fraction'], '.0%')} | {s['saturated']} | "
                    f"{num(s['below_stability_mean'], '.1%')} | {num(s['load_time_median_s'], '.2f')} |\n")

        body = "".join(row(str(k), v) for k, v in self.per_object().items())
        return (f"**{self.name}**\n\n" + head + body + row("all", self.overall()) + "\n" + TABLE_NOTE + "\n")

    # ---------------------------------------------------------------------------- plots
    def _traces(self) -> list[dict]:
        if not self.traces:
            raise ValueError("this result has no traces: run evaluate_controller(..., keep_traces=True)")
        return [t for t in self.traces if t is not None]

    def _colours(self) -> dict:
        import matplotlib.pyplot as plt

        cmap = plt.get_cmap("tab10")
        return {oid: cmap(i % 10) for i, oid in enumerate(self.object_ids)}

    def plot_force_states(self, ax=None, *, normalise: bool = True, every: int = 1):
        """Fig. 7(b): load-phase force states, one colour per object, one point per frame.

        ``normalise=True`` (default) plots ``F_t / (m g / 2)`` (the fraction of the weight carried by
        one pad) against ``F_g / F_min``: the stability boundary ``F_g = F_t / mu`` is then the
        diagonal and the safety boundary ``1.6 F_min`` the line ``y = 1.6`` for every object.
        ``normalise=False`` plots N with each object's own boundaries.  Failed trials are marked x.
        Returns the axes."""

        if ax is None:
            _, ax = plotstyle.subplots(figsize=(5.5, 4.2))
        col = self._colours()
        every = _checks.integer("every", every, 1)
        recs = {(r["object_id"], r["trial"]): r for r in self.records}
        labelled = set()
        for tr in self._traces():
            oid = tr["object_id"]
            load = tr["phase"] == "load"
            ft, fg = np.abs(tr["load_force"][load])[::every], tr["grasp_force"][load][::every]
            x, y = (ft / (tr["f_min"] * tr["mu"]), fg / tr["f_min"]) if normalise else (ft, fg)
            ok = recs[(oid, tr["trial"])]["success"]
            ax.scatter(x, y, s=4 if ok else 10, color=col[oid], alpha=0.5 if ok else 0.9,
                       marker="o" if ok else "x", label=None if oid in labelled else f"object {oid}",
                       linewidths=0.8)
            labelled.add(oid)
        if normalise:
            xs = np.array([0.0, 1.1])
            ax.plot(xs, xs, "--", color="tab:blue", lw=1.2, label="stability boundary F_g = F_t/μ")
            ax.axhline(SAFETY_FACTOR, ls="--", color="tab:red", lw=1.2, label="safety boundary 1.6 F_min")
            ax.set_xlabel("load force / (m g / 2)")
            ax.set_ylabel("grasp force / F_min")
        else:
            for oid in self.object_ids:
                r = self.records_of(oid)[0]
                xs = np.array([0.0, r["f_min"] * r["mu"] * 1.05])
                ax.plot(xs, xs / r["mu"], "--", color=col[oid], lw=1.0)
                ax.plot(xs, [SAFETY_FACTOR * r["f_min"]] * 2, ":", color=col[oid], lw=1.0)
            ax.set_xlabel("load force F_t (N)")
            ax.set_ylabel("grasp force F_g (N)")
            ax.plot([], [], "k--", lw=1.0, label="stability boundary F_t/μ")
            ax.plot([], [], "k:", lw=1.0, label="safety boundary 1.6 F_min")
        ax.set_title(f"{self.name}: load-phase force states")
        plotstyle.legend_outside(ax, markerscale=2)
        return ax

    def plot_force_curves(self, ax=None, n: int = 4, *, seed: int = 0):
        """Fig. 7(c): force curves of ``n`` trials (drawn reproducibly from ``seed``, objects round
        robin): load force, command, grasp force (actual) and F_min against time,
        the stability boundary ``F_t/mu`` and the lift shaded.  ``ax``: None (a new figure
        of ``n`` panels), one Axes (one trial) or a sequence of Axes (one trial each).  Returns the
        array of axes."""

        n = _checks.integer("n", n, 1)
        if ax is None:
            cols = min(n, 2)
            rows = int(math.ceil(n / cols))
            fig, axs = plotstyle.subplots(rows, cols, figsize=(5.2 * cols, 3.0 * rows), squeeze=False)
            axes = list(axs.ravel())
            for a in axes[n:]:
                a.set_visible(False)
            axes = axes[:n]
        elif hasattr(ax, "plot"):
            axes = [ax]
        else:
            axes = list(np.ravel(ax))
        trs = self._traces()
        gen = np.random.default_rng(seed)
        by_obj = {oid: [t for t in trs if t["object_id"] == oid] for oid in self.object_ids}
        pick = []
        order = [o for o in self.object_ids if by_obj[o]]
        for i in range(len(axes)):
            lst = by_obj[order[i % len(order)]]
            pick.append(lst[int(gen.integers(len(lst)))])
        recs = {(r["object_id"], r["trial"]): r for r in self.records}
        for a, tr in zip(axes, pick):
            _plot_curve(a, tr, recs[(tr["object_id"], tr["trial"])])
        plotstyle.legend_outside(axes[-1] if ax is None else axes[0])
        return np.array(axes, dtype=object)

    def plot_final_forces(self, ax=None):
        """Fig. 7(d): final grasp force / F_min per object (box and points; failed trials as x), the
        slip threshold 1 and the safety boundary 1.6 as lines.  Returns the axes."""

        if ax is None:
            _, ax = plotstyle.subplots(figsize=(5.5, 3.4))
        col = self._colours()
        ids = self.object_ids
        data = []
        for i, oid in enumerate(ids):
            rs = [r for r in self.records_of(oid) if not r.get("controller_error")]
            v = np.array([r["final_ratio"] for r in rs], dtype=float)
            data.append(v[np.isfinite(v)])
            ok = np.array([r["success"] for r in rs], dtype=bool)
            jitter = np.random.default_rng(oid).uniform(-0.15, 0.15, len(v))
            ax.scatter(i + jitter[ok], v[ok], s=10, color=col[oid], alpha=0.7, zorder=3)
            if (~ok).any():
                ax.scatter(i + jitter[~ok], v[~ok], s=25, color="k", marker="x", zorder=4)
        ax.boxplot(data, positions=range(len(ids)), widths=0.5, showfliers=False)
        ax.axhline(1.0, color="tab:blue", ls="--", lw=1.0, label="F_min (slip threshold)")
        ax.axhline(SAFETY_FACTOR, color="tab:red", ls="--", lw=1.0, label="safety boundary 1.6 F_min")
        ax.set_xticks(range(len(ids)))
        ax.set_xticklabels([str(i) for i in ids])
        ax.set_xlabel("object")
        ax.set_ylabel("final grasp force / F_min")
        ax.set_title(f"{self.name}: final grasp force")
        plotstyle.legend_outside(ax, where="below", ncol=2)   # the points reach any height: never over them
        return ax


def _plot_curve(ax, tr: dict, rec: dict, *, title: str | None = None) -> None:
    t = tr["t"]
    lift = np.flatnonzero(tr["phase"] == "lift")
    if len(lift):
        ax.axvspan(t[lift[0]], t[-1], color="0.93", zorder=0)
    # the names and colours of sim.plots.plot_forces: one name per quantity in every plot
    ax.plot(t, np.abs(tr["load_force"]), color="tab:gray", lw=1.0, label="load force F_t (per pad)")
    ax.step(t, tr["command"], where="post", color="tab:green", lw=1.0, alpha=0.8, label="command")
    ax.plot(t, tr["grasp_force"], color="k", lw=1.4, label="grasp force (actual)")
    ax.axhline(tr["f_min"], color="tab:blue", lw=0.9, ls="--", label="F_min = mg/(2μ)")
    ax.plot(t, np.abs(tr["load_force"]) / tr["mu"], color="tab:blue", lw=1.2, label="stability boundary F_t/μ")
    ax.axhline(SAFETY_FACTOR * tr["f_min"], color="tab:red", ls=":", lw=1.2,
               label=f"safety boundary {SAFETY_FACTOR:g} F_min")
    ok = "ok" if rec["success"] else "FAIL"
    ax.set_title(title or f"object {tr['object_id']} trial {tr['trial']}: {ok}, "
                 f"F/F_min = {rec['final_ratio']:.2f}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("force (N)")


def plot_comparison(results: Mapping[str, EvalResult], obj_id: int, axes=None, *, trial: int = 0):
    """Fig. 8: one force-curve panel per method for trial ``trial`` of object ``obj_id``, with the
    stability boundary ``F_t/mu`` (blue dashed) and ``1.6 F_min`` (red dashed).  Returns the axes."""

    names = list(results)
    if axes is None:
        _, axes = plotstyle.grid(len(names), max_cols=3, panel=(3.3, 2.9), sharey=True)
    else:
        axes = list(np.ravel(axes))
    if len(axes) < len(names):
        raise ValueError(f"axes: need {len(names)} axes, got {len(axes)}")
    for a, nm in zip(axes, names):
        res = results[nm]
        trs = [t for t in res._traces() if t["object_id"] == obj_id]
        if not trs:
            raise ValueError(f"obj_id: result {nm!r} has no trace of object {obj_id}")
        tr = next((t for t in trs if t["trial"] == trial), trs[0])
        rec = next(r for r in res.records if r["object_id"] == obj_id and r["trial"] == tr["trial"])
        _plot_curve(a, tr, rec, title=f"{nm}: {'ok' if rec['success'] else 'FAIL'}\nF/F_min = "
                    f"{rec['final_ratio']:.2f}, load {rec['load_time_s']:.1f} s")
    # one legend for all panels, under them where it covers no curve (needs a constrained layout,
    # the course style's; plotstyle.subplots gives one)
    handles, labels = axes[0].get_legend_handles_labels()
    axes[0].figure.legend(handles, labels, loc="outside lower center", ncol=min(4, len(labels)))
    return np.array(axes, dtype=object)


def ranking_key(row: Mapping) -> tuple:
    """Sort key of :func:`ranking` (smaller ranks first): the gentle rate (the paper's property:
    lifted with the final applied grip in [F_min, 1.6 F_min], over all trials; higher first), then
    the success rate (higher first), then the *mean* distance of the successful trials' final ratio
    ``F/F_min`` from the gentle band [1, 1.6] (:func:`safety_distance`, 0 inside; smaller first: the
    mean, not the median, so that squeezing one object at 6 x F_min is not hidden by four gentle
    ones).  Load time is no tie-breaker (on one object it is set by the object, and a slipping grasp
    ends its load phase early).  ``row`` needs ``gentle_rate``, ``success_rate`` and
    ``safety_distance_mean``; NaN or None counts as worst."""
    def worst(x, bad):
        return bad if x is None or not math.isfinite(float(x)) else float(x)

    return (-worst(row["gentle_rate"], -1.0), -worst(row["success_rate"], -1.0),
            worst(row["safety_distance_mean"], math.inf))


def ranking(results: Mapping[str, EvalResult]) -> list[dict]:
    """Controllers ranked by :func:`ranking_key` on their pooled results: a list of rows
    ``{rank, name, trials, gentle_rate, success_rate, safety_distance_mean, final_force_ratio_median,
    peak_ratio_median, within_safety_fraction, saturated, below_stability_mean, load_time_median_s}``,
    best first (the ratio statistics and the safety distance over the successful trials).
    Notebook 08 ranks a student's controller against the baselines with it."""
    rows = []
    for nm, res in results.items():
        o = res.overall()
        rows.append({"name": str(nm), "trials": o["trials"], "gentle_rate": o["gentle_rate"],
                     "success_rate": o["success_rate"],
                     "safety_distance_mean": o["safety_distance_mean"],
                     "final_force_ratio_median": o["final_force_ratio_median"],
                     "peak_ratio_median": o["peak_ratio_median"],
                     "within_safety_fraction": o["within_safety_fraction"],
                     "saturated": o["saturated"],
                     "below_stability_mean": o["below_stability_mean"],
                     "load_time_median_s": o["load_time_median_s"]})
    rows.sort(key=ranking_key)
    return [{"rank": i, **r} for i, r in enumerate(rows, 1)]


def ranking_table(rows: Sequence[dict]) -> str:
    """A markdown table of ranking rows (``gentlegrasp_min.evaluate.ranking``'s output): rank, name,
    gentle rate (lifted with the final applied grip in [1, SAFETY_FACTOR] F_min, over all trials), success rate,
    and over the successful trials the median final and peak force / F_min and the share in the
    gentle band; the trials whose final grip is at ``max_force``, the mean share of load frames at
    the stability boundary, the median load time; a note says what each is computed over."""
    def num(x, fmt):
        return "–" if x is None or not math.isfinite(float(x)) else format(float(x), fmt)

    out = ["| rank | controller | gentle | success | median F/F_min* | median peak F/F_min* | "
           f"in [1, {SAFETY_FACTOR:g}]* "
           "| saturated | frames at stability boundary | median load time (s) | trials |",
           "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        out.append(f"| {r['rank']} | {r['name']} | {num(r['gentle_rate'], '.0%')} | "
                   f"{num(r['success_rate'], '.0%')} | {num(r['final_force_ratio_median'], '.2f')} | "
                   f"{num(r['peak_ratio_median'], '.2f')} | {num(r['within_safety_fraction'], '.0%')} | "
                   f"{r['saturated']} | {num(r['below_stability_mean'], '.1%')} | "
                   f"{num(r['load_time_median_s'], '.2f')} | {r['trials']} |")
    return "\n".join(out) + "\n\n" + TABLE_NOTE


def plot_ranking(results, ax=None, *, highlight: Sequence[str] = ()):
    """The ranking as a picture: one row per controller, best first (``evaluate.ranking``), every
    trial's final force / F_min as a dot (green: lifted, red cross: dropped), the median as a bar,
    the gentle band [1, SAFETY_FACTOR] shaded; the rates at the right, the legend below; names in
    ``highlight`` in bold.  ``results``: ``{name: EvalResult}`` (:func:`~gentlegrasp_min.evaluate.compare`).
    Returns the axes."""

    rows = ranking(results)
    if ax is None:
        _, ax = plotstyle.subplots(figsize=(plotstyle.COLUMN_IN, 0.42 * len(rows) + 1.9))
    ax.axvspan(1.0, SAFETY_FACTOR, color="tab:green", alpha=0.12, label=f"gentle band [1, {SAFETY_FACTOR:g}] F_min")
    ax.axvline(1.0, color="tab:blue", ls="--", lw=0.9)
    ax.axvline(SAFETY_FACTOR, color="tab:red", ls="--", lw=0.9)
    gen = np.random.default_rng(0)                     # vertical jitter of the dots, for legibility
    for i, r in enumerate(rows):
        recs = [e for e in results[r["name"]].records if e["final_ratio"] is not None
                and math.isfinite(e["final_ratio"]) and e["final_ratio"] > 0]
        ok = np.array([e["success"] for e in recs], dtype=bool)
        x = np.array([e["final_ratio"] for e in recs])
        y = i + gen.uniform(-0.18, 0.18, len(x))
        ax.plot(x[ok], y[ok], "o", ms=4, color="tab:green", alpha=0.7, label="lifted" if i == 0 else None)
        ax.plot(x[~ok], y[~ok], "x", ms=6, color="tab:red", label="dropped" if i == 0 else None)
        med = r["final_force_ratio_median"]
        if med is not None and math.isfinite(med):
            ax.plot([med, med], [i - 0.32, i + 0.32], color="k", lw=2, label="median" if i == 0 else None)
    ax.set_yticks(range(len(rows)), [f"#{r['rank']} {r['name']}" for r in rows])
    ax.set_ylim(len(rows) - 0.5, -0.5)                 # best first, at the top
    rates = ax.secondary_yaxis("right")               # the ranking's numbers beside each row
    rates.set_yticks(range(len(rows)), [f"gentle {r['gentle_rate']:.0%}, lifted {r['success_rate']:.0%}"
                                        for r in rows])
    rates.tick_params(length=0)
    for labels in (ax.get_yticklabels(), rates.get_yticklabels()):
        for lab, r in zip(labels, rows):
            if r["name"] in highlight:
                lab.set_fontweight("bold")
    ax.set_xscale("log")
    plotstyle.log_ticks(ax, "x")     # plain 0.5, 1, 2, 5: no 2x10^0 labels running into each other
    ax.set(xlabel="final grasp force / F_min (log)",
           title="ranking: gentle rate, then success rate, then distance from the gentle band")
    plotstyle.legend_outside(ax, where="below", ncol=4)
    return ax


def plot_rates_by_profile(rates: Mapping[str, Mapping[str, Sequence[float]]], ax=None, *,
                          objects: Sequence[int] = ()):
    """Success and gentle rates of one controller under several sensor profiles, as grouped bars
    (mean over seeds, error bar one standard deviation), each labelled with its value, 0 % included.
    ``rates``: ``{profile: {"success_rate": per-seed values, "gentle_rate": per-seed values}}``;
    ``objects`` names the objects for the axis label.  Returns the axes."""
    keys = ("success_rate", "gentle_rate")
    profiles = list(rates)
    if ax is None:
        _, ax = plotstyle.subplots(figsize=(6.4, 3.2))
    width = 0.8 / max(1, len(profiles))
    x = np.arange(len(keys))
    top = 0.0
    for j, prof in enumerate(profiles):
        vals = [np.asarray(rates[prof][k], dtype=float) for k in keys]
        means = np.array([v.mean() for v in vals])
        errs = np.array([v.std(ddof=1) if v.size > 1 else 0.0 for v in vals])
        pos = x + (j - (len(profiles) - 1) / 2) * width
        ax.bar(pos, means, width * 0.95, yerr=errs, capsize=4, label=f"sensor {prof}")
        for px, m, e in zip(pos, means, errs):
            ax.annotate(f"{m:.0%} ± {e:.0%}" if e else f"{m:.0%}", (px, m + e), xytext=(0, 3),
                        textcoords="offset points", ha="center", va="bottom", fontsize=9)
        top = max(top, float(np.max(means + errs)))
    ax.set_xticks(x, ["success (lifted)", f"gentle (in [1, {SAFETY_FACTOR:g}] F_min)"])
    ylim = min(1.2, max(0.2, 1.25 * top + 0.08))      # room for the labels, no empty half
    ax.set_ylim(0.0, ylim)
    step = 0.2 if ylim > 0.6 else 0.1
    ax.set_yticks(np.arange(0.0, min(ylim, 1.0) + 1e-9, step))   # no tick above 100 %
    ax.yaxis.set_major_formatter(lambda v, _pos: f"{v:.0%}")
    what = f", objects {', '.join(map(str, objects))}" if len(objects) else ""
    ax.set_ylabel(f"trials{what}")
    plotstyle.legend_outside(ax, where="right")
    return ax
