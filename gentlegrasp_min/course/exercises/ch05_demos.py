"""Checks for notebook 05 (demonstrations): the friction estimate and the time resampling."""

from __future__ import annotations

import numpy as np

from . import as_number, assert_close, exercise


def _trial(force, held, q, p):
    from ...demos import HoldTrial

    return HoldTrial(force=force, held=held, reason="" if held else "slipped",
                     normal_force=np.array(p, dtype=float), tangential_force=np.array(q, dtype=float),
                     slip=0.0 if held else 1e-3)


def _trials():
    """A bisection in miniature: the lowest holding force is 1.02 N (ratio 0.49 at the right pad)."""
    return [
        _trial(3.0, True, [0.50, 0.50], [3.0, 3.0]),
        _trial(1.5, True, [0.50, 0.51], [1.5, 1.5]),
        _trial(0.75, False, [np.nan, np.nan], [np.nan, np.nan]),
        _trial(1.125, True, [0.50, 0.505], [1.125, 1.125]),
        _trial(0.9375, False, [0.46, 0.46], [0.94, 0.94]),
        _trial(1.02, True, [0.49, 0.4998], [1.02, 1.02]),
        _trial(0.98, False, [0.48, 0.48], [0.98, 0.98]),
    ]




# ----------------------------------------------------------------------------------------------------
ex_mu = exercise("05.estimate_mu", "Friction coefficient from the hold trials (section II-B)",
                 "gentlegrasp_min.demos:estimate_mu")


@ex_mu.check("Q/P at the lowest force that held, at the pad with the larger ratio")
def _(f):
    got = as_number(f(_trials()), "estimate_mu(trials)")
    assert_close(got, 0.4998 / 1.02, "estimate_mu on the miniature bisection", rtol=1e-9)


def _sensor_trials():
    """Hold trials as the pads measure them: P is not the commanded force (the sensor reads 4-6 % more),
    and a noisy higher-force trial shows a LARGER Q/P (0.36/0.70) than the lowest holding force does."""
    return [
        _trial(2.0, True, [0.52, 0.51], [2.10, 2.12]),
        _trial(1.0, False, [np.nan, np.nan], [np.nan, np.nan]),
        _trial(1.5, True, [0.78, 0.80], [1.57, 1.58]),
        _trial(1.25, True, [0.55, 0.56], [1.31, 1.32]),
        _trial(1.125, False, [0.50, 0.50], [1.17, 1.17]),
    ]


@ex_mu.check("P is the measured normal force (not the commanded one); only the lowest holding force counts")
def _(f):
    trials = _sensor_trials()
    want = 0.56 / 1.32
    got = as_number(f(trials), "estimate_mu(trials)")
    if np.isclose(got, 0.56 / 1.25, rtol=1e-9):
        raise AssertionError(f"got {got:.6g} = Q / (the commanded force): P is the measured normal force "
                             "trial.normal_force (the pads read more than the command here); use trial.ratio "
                             "or max(Q / P) over the pads")
    if np.isclose(got, 0.80 / 1.58, rtol=1e-9):
        raise AssertionError(f"got {got:.6g}, the largest Q/P over all held trials: the estimate is Q/P at the "
                             "LOWEST force that held (1.25 N here), not the largest ratio")
    if np.isclose(got, 0.55 / 1.31, rtol=1e-9):
        raise AssertionError(f"got {got:.6g}, the ratio at the first pad: take the pad with the larger Q/P")
    assert_close(got, want, "Q/P at the lowest holding force (1.25 N), larger pad ratio", rtol=1e-9)


@ex_mu.check("the order of the trials does not matter")
def _(f):
    trials = _trials()
    got = as_number(f(trials[::-1]), "estimate_mu(reversed trials)")
    assert_close(got, 0.4998 / 1.02, "estimate_mu on the trials in reverse order", rtol=1e-9)


@ex_mu.check("slipping trials never count, even at a lower force")
def _(f):
    trials = [_trial(2.0, True, [0.5, 0.5], [2.0, 2.0]), _trial(1.0, False, [0.5, 0.5], [1.0, 1.0])]
    got = as_number(f(trials), "estimate_mu with one holding trial")
    assert_close(got, 0.25, "estimate_mu([held at 2 N with Q = 0.5 N, slipped at 1 N])", rtol=1e-9)


# ----------------------------------------------------------------------------------------------------
ex_rs = exercise("05.resample_indices", "Uniform time resampling of an episode (section II-B)",
                 "gentlegrasp_min.demos:resample_indices")


def _indices(f, n, s):
    out = np.asarray(f(n, s))
    if out.ndim != 1:
        raise AssertionError(f"resample_indices({n}, {s}) must be a 1D array, got shape {out.shape}")
    if out.size and not np.issubdtype(out.dtype, np.integer):
        raise AssertionError(f"resample_indices({n}, {s}) must hold integer indices, got {out.dtype}")
    return out.astype(int)


@ex_rs.check("speed factor 1 keeps every frame; 2 keeps every other frame")
def _(f):
    got = _indices(f, 6, 1.0)
    assert got.tolist() == [0, 1, 2, 3, 4, 5], f"resample_indices(6, 1.0) should be 0..5, got {got.tolist()}"
    got = _indices(f, 7, 2.0)
    assert got.tolist() == [0, 2, 4, 6], (f"resample_indices(7, 2.0) should be [0, 2, 4, 6], "
                                          f"got {got.tolist()}")


@ex_rs.check("a fractional factor: positions 0, s, 2s, ... rounded to the nearest frame, halves up")
def _(f):
    got = _indices(f, 7, 1.5)
    assert got.tolist() == [0, 2, 3, 5, 6], (f"resample_indices(7, 1.5): positions 0, 1.5, 3, 4.5, 6 "
                                             f"round (halves up) to [0, 2, 3, 5, 6], got {got.tolist()}")
    for n, s in ((11, 1.3), (20, 2.6)):
        pos = np.arange(0.0, n - 0.5, s)
        want = np.unique(np.minimum(np.floor(pos + 0.5), n - 1)).astype(int)
        got = _indices(f, n, s)
        if got.tolist() != want.tolist():
            rules = {"np.ceil": np.ceil, "np.floor": np.floor, "np.round (halves to even)": np.round}
            named = [name for name, rule in rules.items() for p in (pos, np.arange(0.0, n, s))
                     if np.unique(rule(p)).astype(int).tolist() == got.tolist()
                     or np.unique(np.minimum(rule(p), n - 1)).astype(int).tolist() == got.tolist()]
            raise AssertionError(f"resample_indices({n}, {s}): positions {np.round(pos, 2).tolist()} round to "
                                 f"the nearest frame as {want.tolist()}, got {got.tolist()}"
                                 + (f" (that is {named[0]}: use np.floor(pos + 0.5))" if named else ""))
    got = _indices(f, 100, 1.25)
    assert got.size == 80, f"resample_indices(100, 1.25) should keep 80 frames, got {got.size}"


@ex_rs.check("load phases of realistic lengths and speed factors in [1, 1.5] (the generator's range)")
def _(f):
    from ...demos import resample_indices

    for n, s in ((98, 1.135), (65, 1.322), (45, 1.05), (120, 1.5), (52, 1.2)):
        got, want = _indices(f, n, s), resample_indices(n, s)
        if np.array_equal(got, want):
            continue
        pos = np.arange(0.0, n, s)
        late = pos[pos >= n - 0.5]
        if late.size and np.array_equal(got, np.unique(np.minimum(np.floor(pos + 0.5), n - 1)).astype(int)):
            raise AssertionError(f"resample_indices({n}, {s}): position {late[0]:.3f} is not below n - 1/2 = "
                                 f"{n - 0.5:g}; it rounds to frame {n}, past the last one. Keep only the "
                                 f"positions below n - 1/2 (clipping it to frame {n - 1} adds a frame)")
        extra, missing = np.setdiff1d(got, want), np.setdiff1d(want, got)
        raise AssertionError(f"resample_indices({n}, {s}): {got.size} frames, expected {want.size}"
                             + (f"; frames {extra[:5].tolist()} should not be kept" if extra.size else "")
                             + (f"; frames {missing[:5].tolist()} are missing" if missing.size else ""))


@ex_rs.check("sorted, unique, inside the episode; an empty episode gives an empty array")
def _(f):
    for n, s in ((1, 1.3), (10, 3.7), (57, 1.01), (10, 1.3), (12, 1.7)):
        got = _indices(f, n, s)
        assert got.size and got[0] == 0, f"resample_indices({n}, {s}) must start at frame 0"
        assert np.all(np.diff(got) > 0), f"resample_indices({n}, {s}) must be strictly increasing"
        assert got[-1] < n, (f"resample_indices({n}, {s}) must stay below {n} (the last frame is {n - 1}), got "
                             f"{got[-1]}" + (": round to the NEAREST frame (np.floor(pos + 0.5)), not up "
                                             "(np.ceil)" if np.array_equal(got, np.unique(np.ceil(
                                                 np.arange(0.0, n, s)).astype(int))) else ""))
    assert _indices(f, 0, 1.5).size == 0, "resample_indices(0, 1.5) must be empty"
