"""The slip threshold F_min = m g / (2 mu) and the gentle band."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, strategies as st

from gentlegrasp_min.objects import grasp


def test_hand_computed_threshold():
    assert grasp.minimum_grasp_force(0.2, 0.5) == pytest.approx(1.962)
    assert grasp.minimum_grasp_force(1.0, 1.0, g=10.0) == pytest.approx(5.0)


@given(m=st.floats(1e-3, 10), mu=st.floats(0.05, 2.0))
def test_two_pads_at_threshold_carry_exactly_the_weight(m, mu):
    f = grasp.minimum_grasp_force(m, mu)
    assert 2 * mu * f == pytest.approx(m * grasp.G)
    assert grasp.stability_boundary(m * grasp.G / 2, mu) == pytest.approx(f)


def test_boundaries_and_band():
    assert grasp.safety_boundary(2.0) == pytest.approx(3.2)
    np.testing.assert_allclose(grasp.stability_boundary([0.0, 0.5, 1.0], 0.5), [0.0, 1.0, 2.0])
    assert grasp.is_gentle(2.5, 2.0) and not grasp.is_gentle(1.9, 2.0) and not grasp.is_gentle(3.3, 2.0)
    assert grasp.is_gentle(np.array([1.0, 2.0, 3.0]), 2.0).tolist() == [False, True, True]


@pytest.mark.parametrize("call, match", [
    (lambda: grasp.minimum_grasp_force(0.2, 0.0), "mu must be > 0"),
    (lambda: grasp.minimum_grasp_force(-0.2, 0.5), "mass must be > 0"),
    (lambda: grasp.minimum_grasp_force(0.2, float("nan")), "mu must be finite"),
    (lambda: grasp.stability_boundary(-1.0, 0.5), "load_force must be >= 0"),
    (lambda: grasp.safety_boundary(1.0, factor=0.9), r"factor must lie in \[1.0, inf\)"),
])
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()
