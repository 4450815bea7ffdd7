"""Every claim of the reproduction gets a verdict by a stated rule; note and spread say different
things; the failed-trials list names seed, object and trial once each."""

from __future__ import annotations

from gentlegrasp_min.evaluate import EvalResult
from gentlegrasp_min.study.claims import (BELOW_RULE, MOST_RULE, NUMERIC_RULE, RATE_RULE, VERDICTS, claims,
                                           claims_table)
from gentlegrasp_min.study.report import _failures

METHODS = ("dual_cnn", "online_friction", "slip_detection")


def _seed(gentle, success=1.0, load=2.0):
    return {"trials": 150, "gentle_rate": gentle, "success_rate": success, "drop_rate": 1 - success, "above_rate": 0.0,
            "below_rate": max(0.0, success - gentle), "load_time_median_s": load}


def _profile(ratios, online_gentle, cmp):
    """A ``report["by_profile"][p]`` with the per-seed fields ``claims`` reads."""
    return {"table1_ratio": ratios[0], "table1_ratio_seeds": [{"ratio": r} for r in ratios],
            "online": {"8": {"success_rate": 1.0}, "9": {"success_rate": 0.9}},
            "online_seeds": [_seed(g) for g in online_gentle],
            "comparison_seeds": [{m: _seed(cmp[m][k], load=3.5 if m == "online_friction" else 2.0) for m in METHODS}
                                 for k in range(len(online_gentle))]}


def _by(cid, out):
    return next(c for c in out if c["id"] == cid)


def test_every_claim_has_a_verdict_with_its_rule_and_no_repeated_spread():
    by = {"ideal": _profile([6.3, 6.5, 6.4], [0.8, 0.7, 0.9],
                            {"dual_cnn": [0.8, 0.9, 0.85], "online_friction": [0.2, 0.3, 0.25],
                             "slip_detection": [0.85, 0.8, 0.9]}),
          "tac3d": _profile([1.0, 1.2, 1.1], [0.2, 0.5, 0.8],
                            {"dual_cnn": [0.1, 0.2, 0.15], "online_friction": [0.6, 0.7, 0.65],
                             "slip_detection": [0.1, 0.3, 0.2]})}
    out = claims(by)
    for c in out:
        assert set(c["verdict"]) == {"rule", "profiles"} and set(c["verdict"]["profiles"]) == {"ideal", "tac3d"}
        assert all(v in VERDICTS for v in c["verdict"]["profiles"].values())
        assert c["spread"] not in c["note"] and not c["note"].startswith("Spread")
    assert _by("table1_ratio", out)["verdict"] == {"rule": NUMERIC_RULE,
                                                   "profiles": {"ideal": "agrees", "tac3d": "disagrees"}}
    gentle = _by("online_gentle", out)["verdict"]
    assert gentle["rule"] == MOST_RULE and gentle["profiles"] == {"ideal": "agrees", "tac3d": "undecided"}
    assert _by("fig8_gentle_dual_cnn", out)["verdict"]["profiles"] == {"ideal": "agrees", "tac3d": "disagrees"}
    friction = _by("fig8_gentle_online_friction", out)["verdict"]
    assert friction["rule"] == BELOW_RULE and friction["profiles"] == {"ideal": "agrees", "tac3d": "disagrees"}
    assert _by("fig8_gentle_slip_detection", out)["verdict"]["profiles"]["ideal"] == "undecided"
    assert _by("fig8_load_time", out)["verdict"]["profiles"] == {"ideal": "agrees", "tac3d": "agrees"}
    md = claims_table(out, ["ideal", "tac3d"])
    assert "(agrees)" in md and "(disagrees)" in md and MOST_RULE in md and md.count(NUMERIC_RULE) == 2
    # every seed lifted everything: 100 % against the paper's 149 / 150 is within counting's resolution
    success = _by("online_success", out)["verdict"]
    assert success["rule"] == RATE_RULE and success["profiles"] == {"ideal": "agrees", "tac3d": "agrees"}


def test_a_rate_far_from_the_papers_disagrees_even_with_one_seed():
    by = {"tac3d": _profile([6.4], [0.8], {"dual_cnn": [0.9], "online_friction": [0.2], "slip_detection": [0.9]})}
    by["tac3d"]["online_seeds"][0]["success_rate"] = 0.9
    assert _by("online_success", claims(by))["verdict"]["profiles"] == {"tac3d": "disagrees"}


def test_one_seed_decides_a_numeric_claim_never_and_a_worded_one_by_its_mean():
    by = {"tac3d": _profile([6.4], [0.8], {"dual_cnn": [0.9], "online_friction": [0.2], "slip_detection": [0.9]})}
    out = claims(by)
    assert _by("table1_ratio", out)["verdict"]["profiles"] == {"tac3d": "undecided"}
    assert _by("online_gentle", out)["verdict"]["profiles"] == {"tac3d": "agrees"}
    assert _by("fig8_gentle_online_friction", out)["verdict"]["profiles"] == {"tac3d": "agrees"}
    assert _by("fig8_gentle_slip_detection", out)["verdict"]["profiles"] == {"tac3d": "undecided"}


def test_failed_trials_name_seed_object_and_trial_once_each():
    def rec(seed, trial, ok):
        return {"object_id": 9, "trial": trial, "success": ok, "failure": "" if ok else "dropped at frame 40",
                "eval_seed": seed}

    pooled = EvalResult("dual_cnn", [rec(s, 0, False) for s in (0, 3, 6)] + [rec(0, 1, True)], meta={"seed": 0})
    fl = _failures(pooled)
    assert [(f["seed"], f["object_id"], f["trial"]) for f in fl] == [(0, 9, 0), (3, 9, 0), (6, 9, 0)]
    one = EvalResult("ood", [{"object_id": 15, "trial": 2, "success": False, "failure": "dropped"}], meta={"seed": 2})
    assert _failures(one) == [{"seed": 2, "object_id": 15, "trial": 2, "reason": "dropped"}]

