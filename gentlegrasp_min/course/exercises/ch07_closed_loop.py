"""Checks for notebook 07 (closed-loop grasping): the verdict of a trial, its load-phase duration, and
the fraction of the load phase spent between the stability and safety boundaries."""

from __future__ import annotations

import math
import numpy as np

from . import as_number, assert_close, exercise
from ._episodes import toy_episode

_DT = 1.0 / 30.0


def _episode(*, success=True, f_min=1.0, final=1.3, n_load=12, n_lift=5, mu=0.5, grasp_force=None,
             load_force=None, command=None):
    """A real :class:`Episode` made by hand: ``n_load`` load rows then ``n_lift`` lift rows at 30 Hz;
    the commands ramp from 0.4 N to ``final`` and then hold it (or are given); the actual grasp force
    lags the command by one frame (given grasp forces: the command is the next frame's force).  Every documented attribute is there (``load_mask``,
    ``final_force``, ``tangential_force``, ...)."""
    n = n_load + n_lift
    if command is None and grasp_force is None:
        command = np.concatenate([np.linspace(0.4, final, n_load), np.full(n_lift, final)]) if n_load else \
            np.full(n, final)
    if grasp_force is None:
        command = np.asarray(command, dtype=float)
        fg = np.concatenate([[0.4], command[:-1]])
    else:  # the command defaults to the grasp force one frame ahead
        fg = np.asarray(grasp_force, float)
    ft = np.linspace(0.0, 0.5 * 9.81 * 0.1, n) if load_force is None else np.asarray(load_force, float)
    phase = np.array(["load"] * n_load + ["lift"] * n_lift)
    return toy_episode(grasp_force=fg, load_force=ft, phase=phase, mu=mu, f_min=f_min, command=command,
                       success=success, stop_reason=None if success else "dropped at frame 9")


# ----------------------------------------------------------------------------------------------------
ex_verdict = exercise("07.grasp_verdict", "The Fig. 7(d) verdict of one trial: dropped, below F_min, "
                      "gentle or too firm", "gentlegrasp_min.evaluate.trials:grasp_verdict")


def _verdict(f, ep, what):
    got = f(ep)
    if not isinstance(got, str):
        raise AssertionError(f"{what} must return a string, got {type(got).__name__}")
    return got


@ex_verdict.check("a held grasp: 'below F_min' under 1, 'gentle' in [1, 1.6], 'too firm' above")
def _(f):
    for final, want in ((0.9, "below F_min"), (1.3, "gentle"), (2.2, "too firm")):
        got = _verdict(f, _episode(final=final), "grasp_verdict(episode)")
        if got != want:
            raise AssertionError(f"a held grasp ending at {final} F_min: expected {want!r}, got {got!r}")


@ex_verdict.check("both boundaries belong to 'gentle'; the ratio is final force / F_min, not the force")
def _(f):
    for final, f_min in ((1.0, 1.0), (1.6, 1.0), (3.2, 2.0), (2.5, 2.5)):
        got = _verdict(f, _episode(final=final, f_min=f_min), "grasp_verdict(episode)")
        if got != "gentle":
            hint = (" (compare final / F_min with 1.6, not the force in N)" if final > 1.6 else
                    " (the boundaries are inclusive: F_min <= F <= 1.6 F_min)")
            raise AssertionError(f"final force {final} N with F_min = {f_min} N (ratio {final / f_min:g}) "
                                 f"is 'gentle', got {got!r}{hint}")


@ex_verdict.check("a dropped trial is 'dropped' whatever its final force")
def _(f):
    for final in (0.8, 1.3, 2.0):
        got = _verdict(f, _episode(success=False, final=final), "grasp_verdict(episode)")
        if got != "dropped":
            raise AssertionError(f"episode.success is False (final force {final} F_min): expected "
                                 f"'dropped', got {got!r}; check success first")


@ex_verdict.check("the final force is the last command (held in the lift), not the peak of the load phase")
def _(f):
    # a gentle controller overshoots while the load builds and then settles: peak 2.0, final 1.3 F_min
    n_load, n_lift = 12, 5
    command = np.r_[np.linspace(0.4, 2.0, 6), np.linspace(2.0, 1.3, 6), np.full(n_lift, 1.3)]
    ep = _episode(n_load=n_load, n_lift=n_lift, command=command)
    got = _verdict(f, ep, "grasp_verdict(episode)")
    if got == "too firm":
        raise AssertionError("got 'too firm' for commands that peak at 2.0 F_min and end at 1.3 F_min: the "
                             "verdict uses the last load-phase command, held through the lift, "
                             "episode.final_command (= episode.command[-1]), not max(episode.command)")
    if got != "gentle":
        raise AssertionError(f"commands ending at 1.3 F_min (peak 2.0 F_min): expected 'gentle', got {got!r}")
    # the lift holds the last load-phase command, as in every simulated episode
    command = np.r_[np.linspace(0.4, 1.2, 8), np.linspace(1.2, 0.8, 4), np.full(n_lift, 0.8)]
    ep = _episode(n_load=n_load, n_lift=n_lift, command=command)
    got = _verdict(f, ep, "grasp_verdict(episode)")
    if got == "gentle":
        raise AssertionError("got 'gentle' for commands that peak at 1.2 F_min and end at 0.8 F_min: the "
                             "verdict uses the last load-phase command, episode.final_command, not the "
                             "largest one")
    if got != "below F_min":
        raise AssertionError(f"commands ending at 0.8 F_min: expected 'below F_min', got {got!r}")


#: simulated grasps whose sensor reading of the final grasp force gives another verdict than the command
_VERDICT_EPISODES = ((10, "ideal", None), (12, "tac3d", 1.02))


@ex_verdict.check("simulated grasps on both sensors: the final command, not the sensor's reading")
def _(f):
    from ...evaluate.trials import grasp_verdict
    from ._episodes import simulated_episode, with_arrays

    for object_id, profile, ratio in _VERDICT_EPISODES:
        ep = simulated_episode(object_id, profile, ratio)
        want = grasp_verdict(ep)
        how = "the demonstration law" if ratio is None else f"a constant {ratio:g} F_min"
        what = f"a grasp of object {object_id} by {how} on the {profile} sensor"
        got = _verdict(f, simulated_episode(object_id, profile, ratio), f"grasp_verdict({what})")
        if got == want:
            continue
        final = ep.final_command / ep.f_min
        if got == grasp_verdict(with_arrays(ep, command="measured_grasp_force")):
            raise AssertionError(f"{what}: got {got!r}, expected {want!r} (final command {final:.4g} F_min): "
                                 "episode.measured_grasp_force is the sensor's estimate of the grip; the "
                                 "verdict uses the force commanded, episode.final_command")
        raise AssertionError(f"{what}: got {got!r}, expected {want!r} (final command {final:.4g} F_min)")


@ex_verdict.check("the factor argument moves the safety boundary")
def _(f):
    ep = _episode(final=1.8)
    got = f(ep, factor=2.0)
    if got != "gentle":
        raise AssertionError(f"grasp_verdict(episode ending at 1.8 F_min, factor=2.0) should be 'gentle', got {got!r}")


# ----------------------------------------------------------------------------------------------------
ex_load = exercise("07.load_time", "How long the load phase lasted (s)", "gentlegrasp_min.evaluate.trials:load_time")


@ex_load.check("12 load frames at 30 Hz last 0.4 s (the first lift row's time minus the first row's)")
def _(f):
    got = as_number(f(_episode(n_load=12, n_lift=5)), "load_time(episode)")
    if math.isclose(got, 11 * _DT, rel_tol=1e-9):
        raise AssertionError(f"got {got:.4f} s = 11 frames: the load phase ends when the lift starts, "
                             "one frame after the last load row")
    if math.isclose(got, 12.0, rel_tol=1e-9):
        raise AssertionError("got 12: return seconds, not the number of frames")
    assert_close(got, 12 * _DT, "load time of 12 load frames + 5 lift frames", rtol=1e-9)


@ex_load.check("the 4 s timeout (120 load frames) gives 4 s; the time axis need not start at 0")
def _(f):
    ep = _episode(n_load=120, n_lift=30)
    assert_close(as_number(f(ep), "load_time(episode)"), 4.0, "load time at the timeout", rtol=1e-9)
    ep.t = ep.t + 7.0
    assert_close(as_number(f(ep), "load_time(episode with t starting at 7 s)"), 4.0,
                 "load time with t[0] = 7 s (subtract the first row's time)", rtol=1e-9)


@ex_load.check("an episode that stopped in the load phase lasted through its last load row")
def _(f):
    ep = _episode(success=False, n_load=9, n_lift=0)
    got = as_number(f(ep), "load_time(episode dropped in the load phase)")
    if math.isnan(got):
        raise AssertionError("got nan: with no lift row, the load phase lasted until the episode stopped")
    if math.isclose(got, 8 * _DT, rel_tol=1e-9):
        raise AssertionError(f"got {got:.4f} s = 8 frames: 9 load rows last 9 frame intervals (the last "
                             "row's time plus 1/30 s)")
    assert_close(got, 9 * _DT, "load time of an episode that stopped after 9 load rows", rtol=1e-9)


@ex_load.check("a simulated grasp: the load time equals load_end_frame / 30 Hz")
def _(f):
    from ...controllers import ConstantForce
    from ...objects import get_object
    from ...sim import run_episode

    obj = get_object(8)
    ep = run_episode(obj, ConstantForce(1.3 * obj.minimum_grasp_force), record_frames=False,
                     sense_lift=False)
    got = as_number(f(ep), "load_time(episode)")
    assert_close(got, ep.load_end_frame * _DT, f"load time of a constant-force grasp of object 8 "
                 f"({ep.load_end_frame} load frames)", rtol=1e-9)


# ----------------------------------------------------------------------------------------------------
ex_band = exercise("07.band_fraction", "Fraction of the load phase between the stability and safety "
                   "boundaries (Fig. 7b)", "gentlegrasp_min.evaluate.trials:band_fraction")


def _band_episode():
    """10 load frames (mu 0.5, F_min 1 N, so the safety boundary is 1.6 N) and 2 lift frames.

    frame:       0    1      2    3    4     5    6     7     8    9  | lift
    |F_t|/mu:  0.2  0.6    1.0  1.0  1.0   1.0  1.0   1.0   1.0  0.4 | 1.2  1.2
    F_t sign:    +    +      +    +    +     +    +     -     -    +  |  +    +
    F_g:       0.4  0.7  1.005  1.2  1.6  1.61  2.0   0.9   0.8  0.3 | 1.2  1.2
    in band:   yes  yes     no  yes  yes    no   no    no    no   no
    (frame 2 is within the 1 % tolerance of the stability boundary; frame 4 sits on the safety
    boundary, which counts; frames 7-8 have a negative load, whose magnitude counts).  The commands,
    which the grasp force lags, would put 7 frames in the band, a value no other mistake gives.
    """
    ft = 0.5 * np.array([0.2, 0.6, 1.0, 1.0, 1.0, 1.0, 1.0, -1.0, -1.0, 0.4, 1.2, 1.2])
    fg = np.array([0.4, 0.7, 1.005, 1.2, 1.6, 1.61, 2.0, 0.9, 0.8, 0.3, 1.2, 1.2])
    command = np.array([0.7, 1.005, 1.2, 1.6, 1.61, 2.0, 1.3, 1.1, 0.9, 1.2, 1.2, 1.2])
    return _episode(n_load=10, n_lift=2, f_min=1.0, mu=0.5, grasp_force=fg, load_force=ft, command=command)


@ex_band.check("a hand-made load phase: 4 of 10 frames lie between the boundaries")
def _(f):
    got = as_number(f(_band_episode()), "band_fraction(episode)")
    hints = {4.0: "return the fraction of load-phase frames, not the count",
             4 / 12: "only the load-phase rows count (phase == 'load')",
             5 / 10: "frame 2 is within 1 % of the stability boundary: count F_g > (1 + tol) |F_t| / mu",
             6 / 10: "a negative load force needs as much grip as a positive one: use |F_t| / mu",
             3 / 10: "the safety boundary itself is acceptable: F_g <= factor * F_min",
             2 / 10: "the stability boundary follows the current load, |F_t| / mu, not the constant F_min",
             7 / 10: "episode.command is what the controller asked for; the gripper lags it: use the "
                     "applied force episode.grasp_force"}
    for value, hint in hints.items():
        if math.isclose(got, value, rel_tol=1e-9):
            raise AssertionError(f"got {got:g}: {hint}")
    assert_close(got, 4 / 10, "fraction of the 10 load frames between the boundaries", rtol=1e-12)


@ex_band.check("the factor and tol arguments move the boundaries")
def _(f):
    ep = _band_episode()
    assert_close(as_number(f(ep, factor=2.0), "band_fraction(episode, factor=2.0)"), 6 / 10,
                 "with the safety boundary at 2 F_min (frames 5 and 6 join)", rtol=1e-12)
    assert_close(as_number(f(ep, tol=0.0), "band_fraction(episode, tol=0.0)"), 5 / 10,
                 "with tol = 0 (frame 2, 0.5 % above the boundary, joins)", rtol=1e-12)


@ex_band.check("the safety boundary is 1.6 F_min, not 1.6 N")
def _(f):
    fg = np.array([0.5, 1.0, 2.5, 3.3])
    ft = np.array([0.1, 0.2, 0.5, 0.5])      # |F_t|/mu = 0.2, 0.4, 1.0, 1.0 with mu = 0.5
    ep = _episode(n_load=4, n_lift=1, f_min=2.0, mu=0.5, grasp_force=np.r_[fg, 3.3], load_force=np.r_[ft, 0.5])
    got = as_number(f(ep), "band_fraction(episode)")
    if math.isclose(got, 0.25, rel_tol=1e-9):
        raise AssertionError("got 0.25: the safety boundary is factor * F_min = 3.2 N here")
    assert_close(got, 0.75, "F_min = 2 N, frames at 0.5, 1.0, 2.5, 3.3 N", rtol=1e-12)


#: simulated grasps by the demonstration law where the applied force, the command and the sensor's
#: readings give different fractions
_BAND_EPISODES = ((9, "ideal"), (12, "ideal"), (14, "tac3d"))


@ex_band.check("grasps by the demonstration law on both sensors: the same fraction as the reference")
def _(f):
    from ...evaluate.trials import band_fraction
    from ._episodes import check_on_simulated

    check_on_simulated(f, band_fraction, _BAND_EPISODES, "band_fraction")


# ----------------------------------------------------------------------------------------------------
ex_paired = exercise("07.paired_gain", "What N sampled training objects buy in gentle rate, paired by seed",
                     "gentlegrasp_min.study.virtual:paired_gain")


def _toy_point(profile, training, n, seed, gentle, success, *, group_15=(0.0, 0.0)):
    """One point of a virtual study, made by hand: its rates on objects 8-14 (and 15-16)."""
    from ...study.virtual import EVAL_GROUPS, TRAININGS

    rates = {"8-14": (gentle, success), "15-16": group_15}
    groups = {}
    for g, ids in EVAL_GROUPS.items():
        gr, sr = rates[g]
        trials = 30 * len(ids)
        groups[g] = {"object_ids": list(ids), "trials": trials, "successes": round(sr * trials),
                     "success_rate": sr, "gentle": round(gr * trials), "gentle_rate": gr,
                     "outside_count": 0, "per_object": {}}
    return {"profile": profile, "training": training, "n_objects": n, "seed": seed,
            "label": TRAININGS["catalog"] if training == "catalog" else f"{n} sampled objects",
            "object_ids": [], "grasps_per_object": 1, "demo_grasps": n, "skipped_grasps": 0, "frames": 1,
            "test_mse": 0.0, "epochs_run": 1, "training_stopped": "epochs", "groups": groups, "seconds": {}}


def _toy_study(points):
    from ...study.virtual import FULL, VirtualStudy

    return VirtualStudy(sizes=FULL.to_dict(), points=list(points))


def _same_values(values, expected) -> bool:
    """Whether ``values`` hold the numbers ``expected`` in some order (to 1e-9)."""
    a, b = sorted(values), sorted(expected)
    return len(a) == len(b) and all(math.isclose(x, y, abs_tol=1e-9) for x, y in zip(a, b))


def _gains(f, study, n, what, **kw):
    got = f(study, n, **kw)
    if not isinstance(got, dict):
        raise AssertionError(f"{what} must return a dict {{seed: difference}}, got {type(got).__name__}")
    return {int(k): as_number(v, f"{what}[{k}]") for k, v in got.items()}


@ex_paired.check("one seed: the gentle rate of the N-object row minus the catalog row's")
def _(f):
    study = _toy_study([_toy_point("tac3d", "catalog", 7, 0, gentle=0.25, success=0.8),
                        _toy_point("tac3d", "sampled", 30, 0, gentle=0.45, success=0.85)])
    got = _gains(f, study, 30, "paired_gain(study, 30)")
    if set(got) != {0}:
        raise AssertionError(f"the study holds seed 0 only: expected the key {{0}}, got {sorted(got)}")
    if math.isclose(got[0], -0.2, abs_tol=1e-9):
        raise AssertionError("got -0.2: the gain is the N-object row minus the catalog row, not the reverse")
    if math.isclose(got[0], 0.05, abs_tol=1e-9):
        raise AssertionError("got 0.05, the difference of the success rates: the gain asked for is in the gentle rate")
    assert_close(got[0], 0.2, "gentle rate 0.45 (30 sampled objects) minus 0.25 (the catalog)", atol=1e-12)


@ex_paired.check("the rows are paired by their seed, whatever order the points come in")
def _(f):
    pts = [_toy_point("tac3d", "sampled", 30, 2, gentle=0.50, success=0.8),
           _toy_point("tac3d", "catalog", 7, 0, gentle=0.20, success=0.8),
           _toy_point("tac3d", "sampled", 30, 0, gentle=0.30, success=0.8),
           _toy_point("tac3d", "catalog", 7, 2, gentle=0.40, success=0.8),
           _toy_point("tac3d", "sampled", 30, 1, gentle=0.35, success=0.8),
           _toy_point("tac3d", "catalog", 7, 1, gentle=0.30, success=0.8)]
    got = _gains(f, _toy_study(pts), 30, "paired_gain(study, 30)")
    want = {0: 0.10, 1: 0.05, 2: 0.10}
    if set(got) != set(want):
        raise AssertionError(f"expected one difference per seed, keys {sorted(want)}, got {sorted(got)}")
    if any(not math.isclose(got[s], want[s], abs_tol=1e-9) for s in want):
        by_place = (0.3, -0.1, 0.05)            # each N = 30 point minus the catalog point at its place
        hint = ""
        if _same_values(got.values(), by_place):
            hint = (": subtract the catalog row *of the same seed* (p['seed']), not the row that "
                    "comes at the same place in the list")
        elif all(math.isclose(v, 0.0, abs_tol=1e-12) for v in got.values()):
            hint = ": every success rate here is 0.8, so a difference of success rates is 0; use the gentle rate"
        raise AssertionError(f"expected {want}, got { {s: round(v, 4) for s, v in got.items()} }{hint}")


@ex_paired.check("only the asked profile, the asked N and the group of objects 8-14 count")
def _(f):
    pts = [_toy_point("tac3d", "catalog", 7, 0, gentle=0.2, success=0.8, group_15=(0.9, 0.9)),
           _toy_point("tac3d", "sampled", 30, 0, gentle=0.5, success=0.8, group_15=(0.1, 0.1)),
           _toy_point("tac3d", "sampled", 100, 0, gentle=0.9, success=0.8),
           _toy_point("ideal", "catalog", 7, 0, gentle=0.6, success=0.8),
           _toy_point("ideal", "sampled", 30, 0, gentle=0.7, success=0.8)]
    study = _toy_study(pts)
    got = _gains(f, study, 30, "paired_gain(study, 30, profile='tac3d')", profile="tac3d")
    if math.isclose(got.get(0, math.nan), 0.1, abs_tol=1e-9):
        raise AssertionError("got 0.1, the ideal sensor's gain: keep only the points whose p['profile'] is the asked one")
    if math.isclose(got.get(0, math.nan), 0.7, abs_tol=1e-9):
        raise AssertionError("got 0.7, the N = 100 row's gain: keep only the points with p['n_objects'] == n")
    if math.isclose(got.get(0, math.nan), -0.8, abs_tol=1e-9):
        raise AssertionError("got -0.8, the gain on objects 15-16: read p['groups']['8-14']")
    assert_close(got.get(0, math.nan), 0.3, "the tac3d gain of 30 sampled objects on objects 8-14", atol=1e-12)
    got = _gains(f, study, 30, "paired_gain(study, 30, profile='ideal')", profile="ideal")
    assert_close(got.get(0, math.nan), 0.1, "the ideal sensor's gain of 30 sampled objects", atol=1e-12)


@ex_paired.check("a seed that only one of the two rows holds has no pair and is left out")
def _(f):
    pts = [_toy_point("tac3d", "catalog", 7, 0, gentle=0.2, success=0.8),
           _toy_point("tac3d", "catalog", 7, 1, gentle=0.3, success=0.8),
           _toy_point("tac3d", "sampled", 30, 1, gentle=0.6, success=0.8),
           _toy_point("tac3d", "sampled", 30, 2, gentle=0.9, success=0.8)]
    try:
        got = _gains(f, _toy_study(pts), 30, "paired_gain(study, 30)")
    except KeyError as exc:
        raise AssertionError(f"KeyError {exc}: seed 0 has no N = 30 row and seed 2 no catalog row; "
                             "keep only the seeds both rows hold") from None
    if set(got) != {1}:
        raise AssertionError(f"only seed 1 is held by both rows: expected the key {{1}}, got {sorted(got)}")
    assert_close(got[1], 0.3, "the gain of seed 1", atol=1e-12)
