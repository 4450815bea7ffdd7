"""Checks for notebook 06 (Dual-CNN): the Fig. 6(d) confusion matrix and a split by whole grasps."""

from __future__ import annotations

import numpy as np

from . import exercise


def _counts(out, n_bins: int, what: str) -> np.ndarray:
    counts = getattr(out, "counts", out)  # the package returns a ConfusionMatrix, a student an array
    try:
        counts = np.asarray(counts)
    except Exception:
        raise AssertionError(f"{what} must return an ({n_bins}, {n_bins}) array of counts") from None
    if counts.shape != (n_bins, n_bins):
        raise AssertionError(f"{what} must return an ({n_bins}, {n_bins}) array of counts, got shape {counts.shape}")
    return counts


# ----------------------------------------------------------------------------------------------------
ex_cm = exercise("06.confusion_matrix", "The 10-interval confusion matrix of Fig. 6(d)",
                 "gentlegrasp_min.model:confusion_matrix")

_TRUE = np.array([0.0, 0.5, 1.0, 2.4, 3.0, 3.9, 4.0])
_PRED = np.array([0.2, 1.1, 0.9, 2.0, 3.5, 5.0, -1.0])


@ex_cm.check("rows are the true interval, columns the predicted one, on [0, max of the true values]")
def _(f):
    got = _counts(f(_TRUE[:5], _PRED[:5], 4), 4, "confusion_matrix(true, pred, 4)")
    want = np.zeros((4, 4), dtype=int)
    # max of true = 3.0: intervals of 0.75 N; true bins 0,0,1,3,3; pred bins 0,1,1,2,3 (3.5 clipped)
    for i, j in [(0, 0), (0, 1), (1, 1), (3, 2), (3, 3)]:
        want[i, j] += 1
    if np.array_equal(got, want.T):
        raise AssertionError("your matrix is transposed: counts[i, j] is true interval i, predicted interval j")
    if not np.array_equal(got, want):
        raise AssertionError(f"wrong counts for 5 frames in 4 intervals of [0, 3] N:\n{got}\nexpected\n{want}")


@ex_cm.check("the maximum itself and predictions above it fall in the last interval, below 0 in the first")
def _(f):
    got = _counts(f(_TRUE, _PRED, 4), 4, "confusion_matrix(true, pred, 4)")
    want = np.zeros((4, 4), dtype=int)
    for i, j in [(0, 0), (0, 1), (1, 0), (2, 2), (3, 3), (3, 3), (3, 0)]:
        want[i, j] += 1
    if got.sum() != _TRUE.size:
        raise AssertionError(f"the counts sum to {got.sum()}, not to the {_TRUE.size} frames: every frame must be "
                             "counted once (clip the interval index to 0 .. n_bins - 1)")
    if not np.array_equal(got, want):
        raise AssertionError(f"wrong counts:\n{got}\nexpected\n{want}")


@ex_cm.check("ten intervals by default, every frame counted once")
def _(f):
    g = np.random.default_rng(0)
    t = g.uniform(0, 6, 500)
    p = t + g.normal(0, 0.5, 500)
    got = _counts(f(t, p), 10, "confusion_matrix(true, pred)")
    if got.sum() != 500:
        raise AssertionError(f"the counts sum to {got.sum()}, expected 500")
    if np.trace(got) < 150:
        raise AssertionError("too few frames on the diagonal for predictions this close to the truth")


# ----------------------------------------------------------------------------------------------------
ex_split = exercise("06.split_by_grasp", "A test split that keeps every grasp whole",
                    "gentlegrasp_min.model:split_by_grasp")

_EPISODES = np.repeat(np.arange(20), np.arange(20) % 5 + 3)


def _split(f, episode, frac, seed):
    out = f(episode, frac, seed=seed)
    try:
        tr, te = (np.asarray(a) for a in out)
    except (TypeError, ValueError):
        raise AssertionError("split_by_grasp must return two arrays (train_index, test_index)") from None
    return tr, te


@ex_split.check("every frame on exactly one side, and no grasp on both")
def _(f):
    tr, te = _split(f, _EPISODES, 0.2, 0)
    if np.intersect1d(tr, te).size:
        raise AssertionError("some frames are in both the training and the test indices")
    if not np.array_equal(np.sort(np.concatenate([tr, te])), np.arange(_EPISODES.size)):
        raise AssertionError("train and test indices together must be every frame index exactly once")
    both = set(_EPISODES[tr]) & set(_EPISODES[te])
    if both:
        raise AssertionError(f"grasps {sorted(both)[:5]} have frames on both sides: split the episode ids, "
                             "not the frames")


@ex_split.check("test_fraction is the fraction of grasps; the same seed gives the same split")
def _(f):
    tr, te = _split(f, _EPISODES, 0.2, 0)
    n_test = len(set(_EPISODES[te]))
    if n_test != 4:
        raise AssertionError(f"{n_test} of the 20 grasps are in the test split, expected 0.2 x 20 = 4")
    tr2, te2 = _split(f, _EPISODES, 0.2, 0)
    if not np.array_equal(np.sort(te), np.sort(te2)):
        raise AssertionError("the same seed must give the same split (use numpy.random.default_rng(seed))")
    draws = {tuple(sorted(set(_EPISODES[_split(f, _EPISODES, 0.2, s)[1]]))) for s in range(6)}
    if len(draws) == 1:
        raise AssertionError("every seed gives the same test grasps: draw them at random")
