"""The validity range of the measured quantities (study/validity.py): the stated limits hold, and the
ring friction estimate does not report a number when the contact's edge is off the pad."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from gentlegrasp_min.evaluate import ring_friction_estimate
from gentlegrasp_min.objects import get_object
from gentlegrasp_min.sim import TactileSensor
from gentlegrasp_min.study.validity import (FLAT_MAX_GRIP, MIN_VALID_GRIP, contact_on_pad, max_valid_grip,
                                            measure_validity, valid_grip_range, validity_summary)

#: a heavy, slippery water bottle (F_min 8.4 N)
HEAVY_BOTTLE = get_object(12).replace(mass=0.6, mu=0.35)


@pytest.fixture(scope="module")
def sensor():
    return TactileSensor(seed=0)


@pytest.mark.parametrize("P", [10.0, 14.0, 20.0])
def test_ring_estimate_is_nan_when_the_contact_edge_is_off_the_pad(sensor, P):
    """Before: 0.16-0.24 for the true 0.35 (the truncated border sticks), read as a friction."""
    assert not contact_on_pad(HEAVY_BOTTLE, P)
    c = sensor.contact(HEAVY_BOTTLE, P, min(2.945, 0.6 * 0.35 * P))
    rho, g, n = ring_friction_estimate(sensor.sense_contact(c).forces)
    assert math.isnan(rho) and math.isnan(g) and n == 0


def test_ring_estimate_still_reads_mu_just_inside_the_pad(sensor):
    P = 0.95 * max_valid_grip(HEAVY_BOTTLE)
    rho = [ring_friction_estimate(sensor.sense_contact(sensor.contact(HEAVY_BOTTLE, P, 0.8 * 0.35 * P))
                                  .forces)[0] for _ in range(3)]
    assert np.all(np.abs(np.array(rho) / 0.35 - 1) < 0.1)


@pytest.fixture(scope="module")
def rows():
    """A cylinder, a sphere, a flat face and the low-friction sphere, each over its valid range and
    beyond (3 µm noise, seeded)."""
    out = []
    for oid in (2, 3, 6, 15):
        lo, hi = valid_grip_range(oid)
        grips = [lo, math.sqrt(lo * hi), hi, 20.0]
        out += measure_validity(get_object(oid), grips, (0.1, 0.6, 0.9), frames=2, seed=1)
    return out


def test_inside_the_valid_range_the_stated_limits_hold(rows):
    """The limits stated in study/validity.py, contact.mer_forces, ring_friction_estimate, slip_cue."""
    summary = validity_summary(rows)
    for oid, e in summary.items():
        d = e["in"]
        assert d["fmn_err"] <= 0.05, oid                     # |F_MER,n / P - 1| <= 5 %
        assert d["fmt_bias"] <= 0.06, oid                    # |F_MER,t - Q| <= 0.06 P
        assert d["ring_err"] <= 0.10 and d["ring_nan"] == 0, oid
        assert d["cue_low"][0] > 5e-6, oid                 # never under the noise of two frames
    # the slip cue separates near-slip from near-stick at every grip of the range: >= 2.5x
    for r in rows:
        lo, hi = r["valid_range"]
        if r["ratio"] == 0.1 and lo <= r["P"] <= hi:
            slip = next(x for x in rows if (x["object_id"], x["P"], x["ratio"]) == (r["object_id"], r["P"], 0.9))
            assert slip["cue"] >= 2.5 * r["cue"], (r["object_id"], r["P"])


def test_beyond_the_valid_range_the_limits_of_the_model_show(rows, sensor):
    summary = validity_summary(rows)
    assert summary[6]["above"]["fmt_bias"] > 0.2           # a flat face at 20 N: F_MER,t - Q > 0.2 P
    assert summary[2]["above"]["ring_nan"] > 0             # a cylinder's edge leaves the pad
    # the oracle frame: a 20 N grip holding the bottle's 2.945 N
    r = sensor.sense_contact(sensor.contact(HEAVY_BOTTLE, 20.0, 2.945))
    assert r.f_mer_t > 1.2 * 2.945 and abs(r.load_force - 2.945) < 0.03 and abs(r.f_mer_n / 20.0 - 1) < 0.03


def test_valid_grip_range_per_shape():
    assert valid_grip_range(6) == (MIN_VALID_GRIP, FLAT_MAX_GRIP) and max_valid_grip(6) == math.inf
    lo, hi = valid_grip_range(16)                          # the soft plush toy leaves the pad at 1.1 N
    assert lo > hi and 0.5 < hi < 2.0
    assert 5.0 < max_valid_grip(12) < 7.5 and 8.0 < max_valid_grip(10) < 13.0


@settings(max_examples=30, deadline=None)
@given(R=st.floats(0.01, 0.3), shape=st.sampled_from(["sphere", "cylinder"]))
def test_max_valid_grip_is_where_the_contact_reaches_the_outer_markers(R, shape):
    base = get_object(3 if shape == "sphere" else 2)
    obj = base.replace(curvature_radius=R, size=(R,) if shape == "sphere" else (R, base.size[1]))
    P = max_valid_grip(obj)
    assert 0 < P < math.inf
    assert contact_on_pad(obj, P * (1 - 1e-5)) and not contact_on_pad(obj, P * (1 + 1e-5))
    bigger = obj.replace(curvature_radius=1.5 * R, size=(1.5 * R,) + tuple(obj.size[1:]))
    assert max_valid_grip(bigger) < P                      # a flatter object spreads wider


def test_measure_validity_rejects_bad_input():
    with pytest.raises(ValueError, match="ratios"):
        measure_validity(2, [1.0], ratios=(1.5,))
    with pytest.raises(ValueError, match="grips"):
        measure_validity(2, [-1.0])
    with pytest.raises(ValueError, match="P"):
        contact_on_pad(2, 0.0)
