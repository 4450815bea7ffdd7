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
    if not np.issubdtype(counts.dtype, np.integer):
        rows = counts.sum(axis=1)
        if np.allclose(rows[rows > 0], 1.0):
            raise AssertionError(f"{what}: every row sums to 1, a row-normalised matrix: return the COUNTS "
                                 "(integers); plot_confusion normalises the rows only for the figure")
        raise AssertionError(f"{what} must return integer counts, got dtype {counts.dtype} (start from "
                             "np.zeros((n_bins, n_bins), dtype=int))")
    return counts


def _bin_pairs(true, pred, n_bins, lo=0.0):
    top = true.max()
    b = lambda v: np.clip(np.floor((v - lo) / (top - lo) * n_bins).astype(int), 0, n_bins - 1)  # noqa: E731
    return b(true), b(pred)


def _named_count_mistake(got, true, pred, n_bins) -> str:
    """The usual mistakes of a confusion matrix, named (or "")."""
    i, j = _bin_pairs(true, pred, n_bins)
    want = np.zeros((n_bins, n_bins), dtype=int)
    np.add.at(want, (i, j), 1)
    once = (want > 0).astype(int)
    if np.array_equal(got, once) and not np.array_equal(want, once):
        return ("a repeated (true, predicted) pair is counted once: counts[i, j] += 1 with index arrays "
                "adds 1 per distinct pair; use np.add.at(counts, (i, j), 1) or a loop over the frames")
    i2, j2 = _bin_pairs(true, pred, n_bins, lo=true.min())
    minmax = np.zeros((n_bins, n_bins), dtype=int)
    np.add.at(minmax, (i2, j2), 1)
    if np.array_equal(got, minmax) and not np.array_equal(want, minmax):
        return ("the intervals split [min(true), max(true)]: the paper's run from 0 % to 100 % of the "
                "maximum, [0, max(true)]")
    return ""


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
    hint = _named_count_mistake(got, _TRUE, _PRED, 4)
    if hint:
        raise AssertionError(hint)
    if got.sum() != _TRUE.size:
        raise AssertionError(f"the counts sum to {got.sum()}, not to the {_TRUE.size} frames: every frame must be "
                             "counted once (clip the interval index to 0 .. n_bins - 1)")
    if not np.array_equal(got, want):
        raise AssertionError(f"wrong counts:\n{got}\nexpected\n{want}")


@ex_cm.check("intervals from 0 (not from the smallest target), repeated pairs all counted")
def _(f):
    true = np.array([2.0, 2.1, 2.2, 2.2, 3.0, 3.9, 4.0, 4.0])
    pred = np.array([2.1, 2.1, 2.3, 2.3, 3.1, 3.6, 4.2, 3.95])
    got = _counts(f(true, pred, 4), 4, "confusion_matrix(true, pred, 4)")
    i, j = _bin_pairs(true, pred, 4)
    want = np.zeros((4, 4), dtype=int)
    np.add.at(want, (i, j), 1)
    if not np.array_equal(got, want):
        hint = _named_count_mistake(got, true, pred, 4)
        raise AssertionError(f"targets between 2 and 4 N in 4 intervals of [0, 4] N: "
                             f"{hint or 'wrong counts'}:\n{got}\nexpected\n{want}")


@ex_cm.check("ten intervals by default, every frame counted once")
def _(f):
    g = np.random.default_rng(0)
    t = g.uniform(0.8, 6, 500)           # realistic targets: none near 0 N
    p = t + g.normal(0, 0.5, 500)
    got = _counts(f(t, p), 10, "confusion_matrix(true, pred)")
    hint = _named_count_mistake(got, t, p, 10)
    if hint:
        raise AssertionError(hint)
    if got.sum() != 500:
        raise AssertionError(f"the counts sum to {got.sum()}, expected 500")
    i, j = _bin_pairs(t, p, 10)
    want = np.zeros((10, 10), dtype=int)
    np.add.at(want, (i, j), 1)
    if not np.array_equal(got, want):
        raise AssertionError(f"{int(np.sum(got != want))} of the 100 cells differ from the counts of 500 "
                             "frames in 10 intervals of [0, max(true)]")


# ----------------------------------------------------------------------------------------------------
ex_split = exercise("06.split_by_grasp", "A test split that keeps every grasp whole",
                    "gentlegrasp_min.model:split_by_grasp")

_EPISODES = np.repeat(np.arange(20), np.arange(20) % 5 + 3)


def _split(f, episode, frac, seed):
    state = np.random.get_state()
    out = f(episode, frac, seed=seed)
    after = np.random.get_state()
    np.random.set_state(state)
    if not (after[0] == state[0] and np.array_equal(after[1], state[1]) and after[2:] == state[2:]):
        raise AssertionError("split_by_grasp changed numpy's global random state (np.random.seed, "
                             "np.random.permutation, ...): draw from a generator of its own, "
                             "rng = np.random.default_rng(seed), so a split never disturbs other code")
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


def _test_counts(f, episode, frac, seeds=range(12)) -> list[int]:
    """The number of test grasps for each seed; AssertionError naming a draw with replacement (the
    number then changes with the seed)."""
    counts = [len(set(episode[_split(f, episode, frac, seed)[1]])) for seed in seeds]
    want = int(round(frac * np.unique(episode).size))
    if len(set(counts)) > 1:
        raise AssertionError(f"test_fraction={frac} of {np.unique(episode).size} grasps: the number of test "
                             f"grasps changes with the seed ({min(counts)} to {max(counts)}, expected {want} "
                             "for every seed): a grasp was drawn twice. Draw without replacement: "
                             "rng.permutation(ids)[:k] or rng.choice(ids, k, replace=False)")
    return counts


@ex_split.check("test_fraction is the fraction of grasps; the same seed gives the same split")
def _(f):
    tr, te = _split(f, _EPISODES, 0.2, 0)
    n_test = _test_counts(f, _EPISODES, 0.2)[0]
    if n_test != 4:
        raise AssertionError(f"{n_test} of the 20 grasps are in the test split, expected 0.2 x 20 = 4")
    tr2, te2 = _split(f, _EPISODES, 0.2, 0)
    if not np.array_equal(np.sort(te), np.sort(te2)):
        raise AssertionError("the same seed must give the same split (use numpy.random.default_rng(seed))")
    draws = {tuple(sorted(set(_EPISODES[_split(f, _EPISODES, 0.2, s)[1]]))) for s in range(6)}
    if len(draws) == 1:
        raise AssertionError("every seed gives the same test grasps: draw them at random")


@ex_split.check("round(test_fraction x grasps) grasps, drawn from the episode ids that occur")
def _(f):
    for frac, want in ((0.33, 7), (0.27, 5), (0.5, 10)):   # 6.6 -> 7, 5.4 -> 5, 10
        n_test = _test_counts(f, _EPISODES, frac)[1]
        if n_test != want:
            raw = frac * 20
            how = (" (that is floor: use round)" if n_test == int(np.floor(raw)) else
                   " (that is ceil: use round)" if n_test == int(np.ceil(raw)) else "")
            raise AssertionError(f"test_fraction={frac} of 20 grasps: expected round({raw:g}) = {want} test "
                                 f"grasps, got {n_test}{how}")
    ids = 100 + 7 * np.arange(15)                       # real ids: not 0 .. G-1
    episode = np.repeat(ids, 4)
    _test_counts(f, episode, 0.2)
    tr, te = _split(f, episode, 0.2, 3)
    n_test = len(set(episode[te]))
    if n_test != 3 or tr.size + te.size != episode.size:
        raise AssertionError(f"episode ids {ids[0]}, {ids[1]}, ... {ids[-1]} (15 grasps): expected 3 test "
                             f"grasps and every frame once, got {n_test} test grasps and {tr.size + te.size} "
                             "frames: draw the test grasps from np.unique(episode), not from range(15)")
