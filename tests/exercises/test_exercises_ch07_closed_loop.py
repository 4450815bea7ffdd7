"""Notebook 07's exercises: the reference functions (gentlegrasp_min.evaluate.trials) and checks that fail on
plausible wrong answers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from gentlegrasp_min.evaluate import trials
from gentlegrasp_min.course.exercises import get_exercise, run_checks
from gentlegrasp_min.course.exercises.ch07_closed_loop import _band_episode, _episode


def _fails(exercise_id, fn):
    report = run_checks(get_exercise(exercise_id), fn)
    assert report.attempted and not report.passed, str(report)
    return report


# ------------------------------------------------------------------------------------- the references
def test_verdict_classes_and_bad_factor():
    assert trials.grasp_verdict(_episode(final=1.3)) == "gentle"
    assert trials.grasp_verdict(_episode(final=0.99)) == "below F_min"
    assert trials.grasp_verdict(_episode(final=1.61)) == "too firm"
    assert trials.grasp_verdict(_episode(final=1.3, success=False)) == "dropped"
    for bad in (0.9, float("nan"), "1.6"):
        with pytest.raises((ValueError, TypeError), match="factor"):
            trials.grasp_verdict(_episode(), factor=bad)
    assert set(trials.VERDICTS) == {"dropped", "below F_min", "gentle", "too firm"}


@settings(max_examples=60, deadline=None)
@given(ratio=st.floats(0.05, 5.0), factor=st.floats(1.0, 3.0))
def test_verdict_is_monotone_in_the_final_force(ratio, factor):
    """For a held grasp the verdict only moves up (below -> gentle -> too firm) as the force grows."""
    order = {"below F_min": 0, "gentle": 1, "too firm": 2}
    lo = trials.grasp_verdict(_episode(final=ratio, f_min=1.0), factor=factor)
    hi = trials.grasp_verdict(_episode(final=ratio * 1.1, f_min=1.0), factor=factor)
    assert order[lo] <= order[hi]
    assert (lo == "gentle") == (1.0 <= ratio <= factor)


def test_load_time_and_band_fraction_on_records():
    assert trials.load_time(_episode(n_load=30, n_lift=3)) == pytest.approx(1.0)
    assert trials.load_time(_episode(n_load=5, n_lift=0)) == pytest.approx(5 / 30)
    assert trials.load_time(_episode(n_load=0, n_lift=3)) == 0.0
    assert trials.band_fraction(_band_episode()) == pytest.approx(0.4)
    assert trials.band_fraction(_episode(n_load=0, n_lift=4)) == 0.0
    with pytest.raises(ValueError, match="tol"):
        trials.band_fraction(_band_episode(), tol=-0.1)


def test_on_a_simulated_grasp():
    from gentlegrasp_min.control import DemoController
    from gentlegrasp_min.sim import run_episode
    from gentlegrasp_min.sim.episode import stability_violations

    ep = run_episode(12, DemoController(), record_frames=False, sense_lift=False)
    assert trials.load_time(ep) == pytest.approx(ep.load_end_frame / 30.0)
    assert trials.grasp_verdict(ep) in trials.VERDICTS
    # a frame in the band is never on the stability boundary
    assert trials.band_fraction(ep) <= 1.0 - stability_violations(ep) + 1e-12


# ------------------------------------------------------------------------------------- wrong answers
def test_verdict_checks_catch_wrong_answers():
    def no_drop_check(ep, factor=1.6):
        r = ep.command[-1] / ep.f_min
        return "below F_min" if r < 1 else ("gentle" if r <= factor else "too firm")

    def newtons(ep, factor=1.6):                       # compares the force in N with 1.6
        if not ep.success:
            return "dropped"
        r = ep.command[-1]
        return "below F_min" if r < ep.f_min else ("gentle" if r <= factor else "too firm")

    def strict(ep, factor=1.6):
        if not ep.success:
            return "dropped"
        r = ep.command[-1] / ep.f_min
        return "below F_min" if r <= 1 else ("gentle" if r < factor else "too firm")

    def fixed_factor(ep, factor=1.6):
        return trials.grasp_verdict(ep)

    for wrong in (no_drop_check, newtons, strict, fixed_factor):
        _fails("07.grasp_verdict", wrong)


def test_load_time_checks_catch_wrong_answers():
    def last_load_row(ep):
        return float(ep.t[np.asarray(ep.phase) == "load"][-1] - ep.t[0])

    def frames(ep):
        return float(np.sum(np.asarray(ep.phase) == "load"))

    def absolute(ep):
        lift = np.flatnonzero(np.asarray(ep.phase) == "lift")
        return float(ep.t[lift[0]]) if len(lift) else math.nan

    def nan_without_lift(ep):
        lift = np.flatnonzero(np.asarray(ep.phase) == "lift")
        return float(ep.t[lift[0]] - ep.t[0]) if len(lift) else math.nan

    for wrong in (last_load_row, frames, absolute, nan_without_lift):
        _fails("07.load_time", wrong)
    assert "11 frames" in str(_fails("07.load_time", last_load_row))


def _band(ep, *, factor=1.6, tol=0.01, abs_=True, strict=False, load_only=True, fmin_stab=False,
          count=False):
    load = np.asarray(ep.phase) == "load" if load_only else np.ones(len(ep.phase), bool)
    fg = np.asarray(ep.grasp_force)[load]
    ft = np.asarray(ep.load_force)[load]
    ft = np.abs(ft) if abs_ else ft
    stab = (1 + tol) * (ep.f_min if fmin_stab else ft / ep.mu)
    up = factor * ep.f_min
    inside = (fg > stab) & ((fg < up) if strict else (fg <= up))
    return float(inside.sum() if count else inside.mean())


@pytest.mark.parametrize("mistake", [dict(abs_=False), dict(strict=True), dict(load_only=False),
                                     dict(fmin_stab=True), dict(count=True), dict(tol=0.0)])
def test_band_checks_catch_wrong_answers(mistake):
    fixed_tol = mistake.pop("tol", None)
    if fixed_tol is not None:  # ignores the tol argument
        report = _fails("07.band_fraction", lambda ep, factor=1.6, tol=0.01: _band(ep, factor=factor, tol=0.0))
    else:
        report = _fails("07.band_fraction",
                        lambda ep, factor=1.6, tol=0.01: _band(ep, factor=factor, tol=tol, **mistake))
    assert "got" in str(report)


def test_band_reference_matches_the_spelled_out_version():
    ep = _band_episode()
    assert trials.band_fraction(ep) == _band(ep)
    report = run_checks(get_exercise("07.band_fraction"),
                        lambda ep, factor=1.6, tol=0.01: _band(ep, factor=factor, tol=tol))
    assert report.passed, str(report)


# ------------------------------------------------------------------------------- 07.paired_gain
def _unpaired_gain(study, n, profile="tac3d"):
    """The usual slip: zip the two rows in list order instead of by seed."""
    a = [p for p in study.points if p["profile"] == profile and p["training"] == "sampled" and p["n_objects"] == n]
    b = [p for p in study.points if p["profile"] == profile and p["training"] == "catalog"]
    return {p["seed"]: p["groups"]["8-14"]["gentle_rate"] - q["groups"]["8-14"]["gentle_rate"] for p, q in zip(a, b)}


def _any_profile_gain(study, n, profile="tac3d"):
    a = {p["seed"]: p["groups"]["8-14"]["gentle_rate"] for p in study.points
         if p["training"] == "sampled" and p["n_objects"] == n}
    b = {p["seed"]: p["groups"]["8-14"]["gentle_rate"] for p in study.points if p["training"] == "catalog"}
    return {k: a[k] - b[k] for k in a if k in b}


@pytest.mark.parametrize("wrong, hint", [
    (_unpaired_gain, "of the same seed"),
    (_any_profile_gain, "p['profile']"),
    (lambda study, n, profile="tac3d": study.paired_difference(n, quantity="success", profile=profile),
     "success rates"),
    (lambda study, n, profile="tac3d": {s: -v for s, v in study.paired_difference(n, profile=profile).items()},
     "not the reverse"),
    (lambda study, n, profile="tac3d": study.paired_difference(n, group="15-16", profile=profile), "8-14"),
])
def test_paired_gain_wrong_answers_fail_with_their_hint(wrong, hint):
    report = _fails("07.paired_gain", wrong)
    assert any(hint in r.message for r in report.results), str(report)


def test_paired_gain_on_the_committed_study():
    """The reference on the committed study: one difference per seed, the difference of the two rows'
    gentle rates of that seed."""
    from gentlegrasp_min.study.virtual import DEFAULT_PATH, VirtualStudy, paired_gain

    study = VirtualStudy.load(DEFAULT_PATH)
    for profile in ("ideal", "tac3d"):
        got = paired_gain(study, 30, profile=profile)
        assert list(got) == [0, 1, 2]
        for s, v in got.items():
            want = (study.point("sampled", 30, s, profile)["groups"]["8-14"]["gentle_rate"]
                    - study.point("catalog", 7, s, profile)["groups"]["8-14"]["gentle_rate"])
            assert v == pytest.approx(want, abs=1e-15)
