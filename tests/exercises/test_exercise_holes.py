"""Wrong answers that used to pass an exercise check (issue 13) and others found by probing every
exercise: each must now FAIL, with a hint that names the mistake.  Correct answers written with every
documented attribute of an Episode must pass."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gentlegrasp_min.evaluate import trials
from gentlegrasp_min.course.exercises import get_exercise, run_checks


def _fails(exercise_id, answer, hint):
    report = run_checks(get_exercise(exercise_id), answer)
    assert report.attempted and not report.passed, str(report)
    messages = " | ".join(r.message for r in report.results if r.status != "pass")
    assert hint in messages, f"hint {hint!r} not in the report:\n{report}"
    assert "AttributeError" not in messages, str(report)


def _passes(exercise_id, answer):
    report = run_checks(get_exercise(exercise_id), answer)
    assert report.passed, str(report)


# -------------------------------------------------------------------------------------------- 01
def test_kabsch_reflection_guard_on_the_wrong_axis():
    def wrong_axis(p, q):
        pc, qc = p.mean(0), q.mean(0)
        u, _s, vt = np.linalg.svd((p - pc).T @ (q - qc))
        d = np.sign(np.linalg.det(vt.T @ u.T))
        r = vt.T @ np.diag([d, 1.0, 1.0]) @ u.T           # flips the largest singular direction
        return r, qc - r @ pc

    _fails("01.best_fit_rigid_motion", wrong_axis, "SMALLEST singular value")


# -------------------------------------------------------------------------------------------- 02
def test_assemble_must_return_csr():
    from gentlegrasp_min.fem import assemble

    _fails("02.assemble", lambda *a: assemble(*a).toarray(), "return a scipy.sparse CSR matrix")
    _fails("02.assemble", lambda *a: assemble(*a).tocoo(), "convert it with .tocsr()")


def test_condense_must_return_a_dense_array():
    import scipy.sparse as sp

    from gentlegrasp_min.fem import condense

    _fails("02.condense", lambda *a: sp.csr_matrix(condense(*a)), "return a dense numpy.ndarray")


# -------------------------------------------------------------------------------------------- 03
def _margin(t, beta_max=2.0, beta_min=1.2, k=0.1, t_bias=20.0, t_m=180.0, *, branch=">=", sign=-1):
    t = np.asarray(t, dtype=float)
    smooth = beta_min + (beta_max - beta_min) / (1 + np.exp(sign * k * (t - t_bias)))
    if branch is None:
        return smooth
    return np.where(t >= t_m if branch == ">=" else t > t_m, beta_max, smooth)


@pytest.mark.parametrize("wrong, hint", [
    (dict(branch=None), "the sigmoid alone"),
    (dict(branch=">"), "not t > t_m"),
    (dict(sign=+1), "the sign in the exponent is flipped"),
])
def test_safety_margin_mistakes_are_named(wrong, hint):
    _fails("03.safety_margin", lambda t, *a, **kw: _margin(t, *a, **kw, **wrong), hint)


@pytest.mark.parametrize("rule, hint", [
    (lambda fmt, fm, mu, beta: beta / mu * fmt, "you ignored f_m_prev"),
    (lambda fmt, fm, mu, beta: beta / mu * fm, "you used only f_m_prev"),
    (lambda fmt, fm, mu, beta: beta / mu * min(fmt, fm), "you took min"),
    (lambda fmt, fm, mu, beta: mu / beta * max(fmt, fm), "you computed mu / beta"),
    (lambda fmt, fm, mu, beta: beta * mu * max(fmt, fm), "you multiplied by mu"),
])
def test_target_normal_force_mistakes_are_named(rule, hint):
    _fails("03.target_normal_force", rule, hint)


@pytest.mark.parametrize("transform, hint", [
    (lambda cf, mu: 1 - mu * mu * (1 - cf), "mu DIVIDES"),
    (lambda cf, mu: 1 - cf, "the contact factor is 1 minus it"),
])
def test_contact_factor_formula_mistakes_are_named(transform, hint):
    from gentlegrasp_min.contact import contact_factor

    _fails("03.contact_factor", lambda f, p, mu: transform(contact_factor(f, p, mu), mu), hint)


# -------------------------------------------------------------------------------------------- 04
@pytest.mark.parametrize("mistake, hint", [
    (dict(answer="hi"), "you returned hi"),
    (dict(answer="lo"), "you returned lo"),
    (dict(stop="absolute"), "an absolute width"),
    (dict(swapped=True), "halved on the wrong side"),
])
def test_slip_threshold_mistakes_are_named(mistake, hint):
    from gentlegrasp_min.course.exercises.ch04_simulator import _bisect  # the text's bisection, with a mistake

    _fails("04.slip_threshold", lambda holds, lo, hi, *, rtol=0.01, max_iter=40:
           _bisect(holds, lo, hi, rtol, **mistake), hint)


def test_stability_violations_accepts_the_documented_episode_attributes():
    def with_properties(episode, tol=0.01):
        load = episode.load_mask
        if not load.any():
            return 0.0
        return float(np.mean(episode.grasp_force[load] <= (1 + tol) * episode.stability_boundary[load]))

    def with_load_end_frame(episode, tol=0.01):
        n = episode.load_end_frame if episode.load_end_frame is not None else len(episode.t)
        fg, ft = episode.grasp_force[:n], np.abs(episode.load_force[:n])
        return float(np.mean(fg <= (1 + tol) * ft / episode.mu)) if n else 0.0

    _passes("04.stability_violations", with_properties)
    _passes("04.stability_violations", with_load_end_frame)


# -------------------------------------------------------------------------------------------- 05
def test_resample_indices_ceil_is_named():
    _fails("05.resample_indices", lambda n, s: np.unique(np.ceil(np.arange(0.0, n, s)).astype(int)),
           "np.ceil")


@pytest.mark.parametrize("rule, hint", [
    (lambda held: np.nanmax(min(held, key=lambda t: t.force).tangential_force) / min(held, key=lambda t: t.force).force,
     "the commanded force"),
    (lambda held: max(t.ratio for t in held), "the largest Q/P over all held trials"),
])
def test_estimate_mu_mistakes_are_named(rule, hint):
    _fails("05.estimate_mu", lambda trials_: rule([t for t in trials_ if t.held]), hint)


# -------------------------------------------------------------------------------------------- 06
def _cm(true, pred, n_bins=10, *, lo_min=False, dtype=int, fancy=False, normalise=False):
    true, pred = np.asarray(true, float), np.asarray(pred, float)
    lo = true.min() if lo_min else 0.0
    top = true.max()
    b = lambda v: np.clip(np.floor((v - lo) / (top - lo) * n_bins).astype(int), 0, n_bins - 1)  # noqa: E731
    c = np.zeros((n_bins, n_bins), dtype=dtype)
    if fancy:
        c[b(true), b(pred)] += 1
    else:
        np.add.at(c, (b(true), b(pred)), 1)
    if normalise:
        c = c / np.maximum(c.sum(axis=1, keepdims=True), 1)
    return c


@pytest.mark.parametrize("mistake, hint", [
    (dict(lo_min=True), "[0, max(true)]"),
    (dict(dtype=float), "integer counts"),
    (dict(fancy=True), "np.add.at"),
    (dict(normalise=True), "row-normalised"),
])
def test_confusion_matrix_mistakes_are_named(mistake, hint):
    _fails("06.confusion_matrix", lambda t, p, n_bins=10: _cm(t, p, n_bins, **mistake), hint)


def _split(episode, test_fraction=0.2, *, seed=0, count=round, ids_from_range=False, legacy=False):
    episode = np.asarray(episode)
    ids = np.unique(episode)
    pool = np.arange(ids.size) if ids_from_range else ids
    if legacy:
        np.random.seed(seed)
        perm = np.random.permutation(pool)
    else:
        perm = np.random.default_rng(seed).permutation(pool)
    test = np.isin(episode, perm[:int(count(test_fraction * ids.size))])
    return np.flatnonzero(~test), np.flatnonzero(test)


@pytest.mark.parametrize("mistake, hint", [
    (dict(count=math.floor), "that is floor"),
    (dict(count=math.ceil), "that is ceil"),
    (dict(ids_from_range=True), "np.unique(episode)"),
    (dict(legacy=True), "default_rng(seed)"),
])
def test_split_by_grasp_mistakes_are_named(mistake, hint):
    state = np.random.get_state()
    try:
        _fails("06.split_by_grasp", lambda e, f=0.2, *, seed=0: _split(e, f, seed=seed, **mistake), hint)
    finally:
        np.random.set_state(state)


def test_the_spelled_out_answers_pass():
    _passes("06.split_by_grasp", lambda e, f=0.2, *, seed=0: _split(e, f, seed=seed))
    _passes("06.confusion_matrix", lambda t, p, n_bins=10: _cm(t, p, n_bins))


# -------------------------------------------------------------------------------------------- 07
def test_verdict_with_the_peak_command_is_named():
    def peak(ep, factor=1.6):
        if not ep.success:
            return "dropped"
        r = max(ep.command) / ep.f_min
        return "below F_min" if r < 1 else ("gentle" if r <= factor else "too firm")

    _fails("07.grasp_verdict", peak, "not max(episode.command)")


def test_band_fraction_with_the_documented_tangential_force_passes():
    def documented(ep, factor=1.6, tol=0.01):
        load = ep.load_mask
        fg, ft = ep.grasp_force[load], np.abs(ep.tangential_force[load])
        return float(np.mean((fg > (1 + tol) * ft / ep.mu) & (fg <= factor * ep.f_min))) if load.any() else 0.0

    report = run_checks(get_exercise("07.band_fraction"), documented)
    assert "AttributeError" not in str(report)
    assert report.results[0].status == "pass", str(report)   # on the hand-made episodes P, Q are the world's


def test_verdict_with_final_force_property_passes():
    _passes("07.grasp_verdict", lambda ep, factor=1.6: "dropped" if not ep.success else (
        "below F_min" if ep.final_ratio < 1 else "gentle" if ep.final_ratio <= factor else "too firm"))
    assert trials.grasp_verdict is get_exercise("07.grasp_verdict").reference_object()


# -------------------------------------------------------------------------------------------- 08
def _controller(**mistake):
    import gentlegrasp_min.course.playground as pg

    class Wrong(pg.ContactFactorController):
        def __call__(self, obs):
            fg = self._fg if obs.command is None else float(obs.command)
            if mistake.get("world"):
                fmn, fmt = obs.grasp_force, obs.load_force
            else:
                fmn, fmt = obs.mer()
            mu = self.mu_estimate(obs)
            den = mu * fmn
            cf = 1.0 - fmt / den if den > 0 else mistake.get("no_contact", 0.0)
            new = fg + self.gain * (self.cf_target - cf) * fg
            rate = mistake.get("rate", "both")
            f_max = math.inf if mistake.get("no_f_max") else self.f_max
            box = lambda x: min(max(x, self._floor), f_max)  # noqa: E731
            lim = (lambda x: min(max(x, fg - self.max_rate), fg + self.max_rate)) if rate == "both" else \
                (lambda x: min(x, fg + self.max_rate)) if rate == "up" else (lambda x: x)
            new = lim(box(new)) if mistake.get("box_first") else box(lim(new))
            self.last_cf, self.last_mu, self._fg = cf, mu, new
            return new

    return Wrong


@pytest.mark.parametrize("mistake, hint", [
    (dict(rate="none"), "limit the change to max_rate"),
    (dict(rate="up"), "down as well as up"),
    (dict(no_f_max=True), "clip to the ceiling self.f_max"),
    (dict(no_contact=1.0), "take cf_hat = 0 (squeeze), not 1"),
    (dict(world=True), "obs.mer()"),
    (dict(box_first=True), "clip in the docstring's order"),
])
def test_contact_factor_controller_mistakes_are_named(mistake, hint):
    _fails("08.contact_factor_controller", _controller(**mistake), hint)
