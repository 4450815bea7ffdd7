"""Checks for notebook 05 (demonstrations): the friction estimate and the time resampling."""

from __future__ import annotations

import numpy as np

from . import as_number, assert_close, exercise


def _trial(force, held, q, p):
    from ..demos import HoldTrial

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
    got = _indices(f, 100, 1.25)
    assert got.size == 80, f"resample_indices(100, 1.25) should keep 80 frames, got {got.size}"


@ex_rs.check("sorted, unique, inside the episode; an empty episode gives an empty array")
def _(f):
    for n, s in ((1, 1.3), (10, 3.7), (57, 1.01)):
        got = _indices(f, n, s)
        assert got.size and got[0] == 0, f"resample_indices({n}, {s}) must start at frame 0"
        assert np.all(np.diff(got) > 0), f"resample_indices({n}, {s}) must be strictly increasing"
        assert got[-1] < n, f"resample_indices({n}, {s}) must stay below {n}, got {got[-1]}"
    assert _indices(f, 0, 1.5).size == 0, "resample_indices(0, 1.5) must be empty"
