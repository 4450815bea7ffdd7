"""The paper's claims, measured: each claim's value per sensor profile as mean and std over seeds.

:func:`claims` computes ``report["claims"]`` of :func:`~gentlegrasp_min.study.reproduce.reproduce` from its
per-seed fields; :func:`claims_table` writes them as markdown.
"""

from __future__ import annotations

import math
from typing import Mapping

import numpy as np

__all__ = ["FIG8_METHODS", "VERDICTS", "NUMERIC_RULE", "RATE_RULE", "MOST_RULE", "BELOW_RULE", "claims", "claims_table"]

#: the methods of the paper's Fig. 8, compared in ``claims``
FIG8_METHODS = ("dual_cnn", "online_friction", "slip_detection")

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


#: the verdicts a claim can get, per profile
VERDICTS = ("agrees", "disagrees", "undecided", "not measured")

#: the rule of a numeric claim (the paper states its numbers without a tolerance)
NUMERIC_RULE = ("the paper states no tolerance, so the seeds' spread is the tolerance: agrees when the "
                "paper's value lies within our mean ± 2 std over seeds, disagrees otherwise; with one seed "
                "(no spread), undecided")
#: the rule of a claimed rate (a fraction of trials): the seeds' spread, but never finer than counting allows
RATE_RULE = (NUMERIC_RULE.replace("; with one seed (no spread), undecided", "")
             + "; the tolerance is at least 2 binomial standard errors of the paper's rate p over our trials "
               "per seed n, 2 sqrt(p (1 - p) / n), which also decides with one seed")
#: the rule of a claim the paper makes in words, "most tests" gentle
MOST_RULE = ("the paper's 'most tests' read as more than half of the trials gentle: agrees when our mean "
             "minus 2 std over seeds is above 50 %, disagrees when the mean plus 2 std is below 50 %, "
             "otherwise undecided (with one seed the mean alone decides)")
#: the rule of a baseline's Fig. 8 claim, where the paper shows its curves leaving the band
BELOW_RULE = ("the paper shows this method's curves leaving the band where the Dual-CNN's stay, read as "
              "a gentle rate below the Dual-CNN's: on the Dual-CNN's minus this method's, paired by seed, "
              "agrees when the mean minus 2 std is above 0, disagrees when the mean plus 2 std is below 0, "
              "otherwise undecided (with one seed the difference alone decides)")


def _numeric_verdict(s: dict, paper: float, trials: float | None = None) -> str:
    """:data:`NUMERIC_RULE` on one profile's :func:`_spread`; with ``trials`` (per seed) the
    :data:`RATE_RULE` of a rate."""
    if s["mean"] is None:
        return "not measured"
    tol = None if s["std"] is None else 2 * s["std"]
    if trials:
        tol = max(tol or 0.0, 2 * math.sqrt(paper * (1 - paper) / trials))
    if tol is None:
        return "undecided"
    return "agrees" if abs(s["mean"] - paper) <= tol else "disagrees"


def _above_verdict(s: dict, level: float) -> str:
    """Whether the seeds' values lie above ``level`` (mean ± 2 std; the mean alone for one seed)."""
    if s["mean"] is None:
        return "not measured"
    half = 0.0 if s["std"] is None else 2 * s["std"]
    if s["mean"] - half > level:
        return "agrees"
    return "disagrees" if s["mean"] + half < level else "undecided"


def claims(by_profile: Mapping[str, dict], scale=None) -> list[dict]:
    """``report["claims"]``: per claim of the paper ``{id, claim, paper, paper_says, ours: {profile:
    {mean, std, n, values}}, verdict: {rule, profiles: {profile: one of VERDICTS}}, spread, note}``,
    computed from ``report["by_profile"]`` (the per-seed fields ``table1_ratio_seeds``, ``online_seeds``,
    ``comparison_seeds``).  ``paper`` is the paper's number, or None where it states the result in
    words only (``paper_says`` quotes it); ``verdict`` is the rule's outcome (:data:`NUMERIC_RULE`,
    :data:`RATE_RULE`, :data:`MOST_RULE`, :data:`BELOW_RULE`); ``spread`` says what the std is over, ``note`` what the
    numbers show (neither repeats the other)."""
    from ..model import TABLE1_PAPER

    profiles = list(by_profile)
    claims_out = []

    def add(cid, claim, paper, paper_says, per_seed, spread, note_fn, pct=False, verdict=None):
        ours = {p: _spread(per_seed(by_profile[p])) for p in profiles}
        rule, judge = verdict if verdict is not None else \
            (NUMERIC_RULE, lambda p, s: _numeric_verdict(s, paper))
        claims_out.append({"id": cid, "claim": claim, "paper": paper, "paper_says": paper_says, "ours": ours,
                           "unit": "fraction" if pct else "ratio",
                           "verdict": {"rule": rule, "profiles": {p: judge(p, ours[p]) for p in profiles}},
                           "spread": spread, "note": note_fn(ours)})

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
        lambda b: [s["success_rate"] for s in b["online_seeds"]], eval_spread, success_note, pct=True,
        verdict=(RATE_RULE, lambda p, s: _numeric_verdict(
            s, 149 / 150, float(np.mean([x["trials"] for x in by_profile[p]["online_seeds"]])))))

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
        lambda b: [s["gentle_rate"] for s in b["online_seeds"]], eval_spread, gentle_note, pct=True,
        verdict=(MOST_RULE, lambda p, s: _above_verdict(s, 0.5)))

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

        if m == "dual_cnn":
            verdict = (MOST_RULE, lambda p, s: _above_verdict(s, 0.5))
        else:   # below the Dual-CNN's, paired by seed
            verdict = (BELOW_RULE, lambda p, s, m=m: _above_verdict(
                _spread([x["dual_cnn"]["gentle_rate"] - x[m]["gentle_rate"]
                         for x in by_profile[p]["comparison_seeds"]]), 0.0))
        add(f"fig8_gentle_{m}", f"Fig. 8: gentle rate of {_METHOD_LABELS[m]} on objects 13-14", None,
            _FIG8_PAPER[m], lambda b, m=m: [s[m]["gentle_rate"] for s in b["comparison_seeds"]], cmp_spread,
            note, pct=True, verdict=verdict)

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
    head = "| claim | paper | " + " | ".join(f"ours, {p} (verdict)" for p in profiles) + " |"
    lines = [head, "|" + " --- |" * (2 + len(profiles))]
    for c in claims_list:
        pct = c["unit"] == "fraction"
        paper = "in words" if c["paper"] is None else (f"{100 * c['paper']:.1f}%" if pct else f"{c['paper']:.2f}")
        verdicts = c.get("verdict", {}).get("profiles", {})
        lines.append(f"| {c['claim']} | {paper} | " + " | ".join(
            _pm(c["ours"][p], pct) + (f" ({verdicts[p]})" if p in verdicts else "") for p in profiles) + " |")
    lines += ["", "Mean ± standard deviation over seeds (ddof 1). What each number means, and the rule of its "
              "verdict:", ""]
    lines += [f"- **{c['claim']}** (paper: {c['paper_says']}). {c['note']} {c['spread']}"
              + (f" Verdict rule: {c['verdict']['rule']}." if "verdict" in c else "") for c in claims_list]
    return "\n".join(lines)


def _fmt(v) -> str:
    return "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.3g}"
