"""The in-contact noise of a signal and of a recording's F_MER,t: runs of consecutive contact frames,
first- and second-difference estimators, never the SDK's all-zero frames."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from gentlegrasp_min.markers import Frame
from gentlegrasp_min.markers.tac3d import recording_from_frames
from gentlegrasp_min.study.tac3d import contact_runs, in_contact_mer_t_noise, signal_noise


@settings(max_examples=30, deadline=None)
@given(st.floats(1e-3, 0.1), st.floats(-2.0, 2.0), st.integers(0, 2**31 - 1))
def test_both_estimators_recover_white_noise_on_a_linear_trend(sigma, slope, seed):
    x = 1.0 + slope * np.arange(2000) / 30.0 + sigma * np.random.default_rng(seed).standard_normal(2000)
    est = signal_noise(x, [(0, 1000), (1000, 2000)])
    assert est["first"] == pytest.approx(sigma, rel=0.1) and est["second"] == pytest.approx(sigma, rel=0.1)
    assert (est["frames"], est["runs"]) == (2000, 2)


def test_the_second_difference_ignores_a_quadratic_trend_the_first_does_not():
    t = np.arange(200) / 30.0
    est = signal_noise(0.5 * t**2, [(0, 200)])
    assert est["second"] < 1e-12 and est["first"] > 1e-3


def test_runs_break_at_a_gap_and_at_a_frame_without_contact():
    valid = np.array([1, 1, 1, 1, 0, 1, 1, 1, 1, 1, 1, 1], bool)
    index = np.array([0, 1, 2, 3, 4, 5, 6, 8, 9, 10, 11, 12])
    assert contact_runs(valid, index, min_length=3) == [(0, 4), (7, 12)]
    assert contact_runs(valid, index, min_length=5) == [(7, 12)]
    with pytest.raises(ValueError, match="min_length"):
        contact_runs(valid, index, min_length=2)
    with pytest.raises(ValueError, match="same length"):
        contact_runs(valid, index[:-1])
    with pytest.raises(ValueError, match="runs"):
        signal_noise(np.zeros(5), [])


def _frame(k: int, load: float, rng) -> Frame:
    """A frame with a 4 x 4 contact patch pressed by ``load`` N and sheared by 0.1 of it (zero when 0)."""
    d = np.zeros((20, 20, 3))
    f = np.zeros((20, 20, 3))
    if load > 0:
        d[8:12, 8:12, 2] = -1e-4
        f[8:12, 8:12, 2] = -load / 16.0
        f[8:12, 8:12, 0] = 0.1 * load / 16.0 + 1e-3 * rng.standard_normal((4, 4))
    return Frame.from_fields(d, f, time=k / 30.0, index=k)


def test_a_recording_s_zero_frames_are_left_out():
    rng = np.random.default_rng(0)
    loads = [2.0] * 20 + [0.0] * 10 + [2.0] * 20
    rec = recording_from_frames([_frame(k, v, rng) for k, v in enumerate(loads)])
    est = in_contact_mer_t_noise(rec)
    assert (est["frames"], est["runs"]) == (40, 2)
    rec_zero = recording_from_frames([_frame(k, 0.0, rng) for k in range(20)])
    with pytest.raises(ValueError, match="no run of 8 consecutive contact frames"):
        in_contact_mer_t_noise(rec_zero)
