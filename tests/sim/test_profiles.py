"""Sensor profiles: the ideal one and the Tac3D-like one, their parameters and where they come from."""

from __future__ import annotations

import numpy as np
import pytest

from gentlegrasp_min.contact import fem_contact as fc
from gentlegrasp_min.fem import GelPad
from gentlegrasp_min.sim.profiles import IDEAL, PROFILES, TAC3D, THIN_LAYER_LAWS, SensorProfile, get_profile


def test_profiles_by_name():
    assert get_profile("ideal") is IDEAL and get_profile("tac3d") is TAC3D and PROFILES == ("ideal", "tac3d")
    assert get_profile(TAC3D) is TAC3D
    with pytest.raises(ValueError, match="profile must be one of"):
        get_profile("tac4d")


def test_the_ideal_profile_is_ideal_and_the_tac3d_one_is_not():
    assert IDEAL.ideal and not TAC3D.ideal
    assert IDEAL.forward_pad(GelPad(), seed=3) == GelPad()


def test_every_tac3d_parameter_says_where_it_comes_from():
    for name in ("noise", "forward_element", "modulus_spread", "thickness_spread", "reference_capture", "thin_layer"):
        src = TAC3D.sources[name]
        assert src.startswith(("measured", "assumption", "the device")), (name, src)


def test_the_forward_gel_is_drawn_per_sensor():
    a, b = TAC3D.forward_pad(GelPad(), seed=1), TAC3D.forward_pad(GelPad(), seed=2)
    assert a != b and a.element == "hex8_bbar"
    assert a == TAC3D.forward_pad(GelPad(), seed=1)
    draws = np.array([[p.E, p.thickness] for p in (TAC3D.forward_pad(GelPad(), seed=s) for s in range(400))])
    np.testing.assert_allclose(draws.mean(axis=0), [GelPad().E, GelPad().thickness], rtol=0.02)
    np.testing.assert_allclose(draws.std(axis=0) / [GelPad().E, GelPad().thickness], 0.10, rtol=0.15)


def test_bad_profiles():
    with pytest.raises(ValueError, match="forward_element"):
        SensorProfile(name="x", forward_element="tet4")
    with pytest.raises(ValueError, match="modulus_spread"):
        SensorProfile(name="x", modulus_spread=0.9)
    with pytest.raises(TypeError, match="TrackingNoise"):
        SensorProfile(name="x", noise=3e-6)


@pytest.mark.parametrize("shape", ["sphere", "cylinder"])
def test_the_shipped_thin_layer_laws_are_fits_of_the_fem(shape):
    """Re-fitted on a smaller grid of radii and loads, the law gives the same contact sizes."""
    law = fc.thin_layer_law(shape, radii=(0.03, 0.05), loads=(0.5, 2.0, 8.0))
    shipped = THIN_LAYER_LAWS[shape]
    x = np.linspace(0.5, 5.0, 10)
    np.testing.assert_allclose(shipped.ratio(x), law.ratio(x), rtol=0.12)


def test_sweep_parameter_measures_each_value_and_rejects_bad_ones():
    from gentlegrasp_min.study.sensor_sweep import sweep_parameter

    r = sweep_parameter("dome_radius", (25e-3, 60e-3), sensor_seeds=(0,), grasps=((3, 2.0, 0.5),))
    assert r["values"].tolist() == [25e-3, 60e-3] and r["reconstruction_error"].shape == (2,)
    assert np.all(r["reconstruction_error"] > 0) and np.all(np.isfinite(r["fmer_n_error"]))
    assert not np.allclose(r["fmer_n_error"][0], r["fmer_n_error"][1])     # the dome moves eq. 9
    with pytest.raises(ValueError, match="name must be one of"):
        sweep_parameter("latency")
    with pytest.raises(ValueError, match="dome_radius must lie in"):
        sweep_parameter("dome_radius", (1e-3,))


# ------------------------------------------------------------------ the measured gel (TAC3D's pad)
@pytest.mark.parametrize("shape", ["sphere", "cylinder"])
def test_the_thin_layer_laws_hold_in_a_over_h_on_the_measured_gel(shape):
    """The laws are fits in x = a_H / h: re-fitted on the 6 mm pad they give the same sizes over the
    x its contacts reach (0.3-1.5), so the profile's laws carry over with the pad's thickness."""
    import dataclasses

    from gentlegrasp_min.sim.profiles import TAC3D_PAD

    law = fc.thin_layer_law(shape, TAC3D_PAD, radii=(0.03, 0.05), loads=(0.5, 2.0, 8.0))
    shipped = dataclasses.replace(THIN_LAYER_LAWS[shape], thickness=TAC3D_PAD.thickness)
    x = np.linspace(0.3, 1.5, 7)
    np.testing.assert_allclose(shipped.ratio(x), law.ratio(x), rtol=0.05)


def test_a_profile_brings_its_pad_and_contact_threshold():
    from gentlegrasp_min.sim import TactileSensor
    from gentlegrasp_min.fem import DEFAULT_FORCE_THRESHOLD, PAPER_THRESHOLD_NEWTON, normal_force_threshold
    from gentlegrasp_min.sim.profiles import TAC3D_2MM, TAC3D_GEL, TAC3D_PAD, world_kwargs_for

    # the default tac3d sensor is the gel measured on the recordings, masking at the paper's 0.01 N
    assert TAC3D_GEL is TAC3D and TAC3D.nominal_pad == TAC3D_PAD
    assert TAC3D.contact_threshold == PAPER_THRESHOLD_NEWTON == TAC3D.mask_threshold() == 0.010
    # the course's pad keeps the paper's 0.01 mm read as a displacement of that pad (5.7 mN)
    assert TAC3D_2MM.nominal_pad == GelPad() and TAC3D_2MM.contact_threshold is None
    assert TAC3D_2MM.mask_threshold() == IDEAL.mask_threshold() == DEFAULT_FORCE_THRESHOLD
    assert TAC3D_2MM.mask_threshold(TAC3D_PAD) == IDEAL.mask_threshold(TAC3D_PAD) == normal_force_threshold(TAC3D_PAD)
    assert TactileSensor(profile=TAC3D_2MM).contact_threshold == DEFAULT_FORCE_THRESHOLD
    assert TactileSensor(profile="ideal", pad=TAC3D_PAD).contact_threshold == normal_force_threshold(TAC3D_PAD)
    assert TAC3D_2MM.sources["pad"].startswith("assumption") and not TAC3D_2MM.ideal
    assert not TAC3D_GEL.ideal and not IDEAL.with_(pad=TAC3D_PAD).ideal
    assert not IDEAL.with_(contact_threshold=0.01).ideal
    assert TAC3D_GEL.sources["pad"].startswith("measured")
    assert TAC3D_GEL.sources["contact_threshold"].startswith("assumption: the paper's '0.01 mm' read as 0.01 N")
    s = TactileSensor(profile=TAC3D_GEL)
    assert s.pad == TAC3D_PAD and s.contact_threshold == 0.010
    assert s.forward_pad != TAC3D_PAD and s.forward_pad.element == "hex8_bbar"
    assert TactileSensor(profile=TAC3D_GEL, contact_threshold=0.03).contact_threshold == 0.03
    # the world's load path goes through the sensor's gel, unless the caller fixed it
    assert world_kwargs_for({}, TAC3D_GEL)["gel_pad"] == TAC3D_PAD
    assert "gel_pad" not in world_kwargs_for({"gel_stiffness": 1e4}, TAC3D_GEL)
    assert "gel_pad" not in world_kwargs_for({}, TAC3D_2MM) and "gel_pad" not in world_kwargs_for({}, IDEAL)
    with pytest.raises(TypeError, match="pad"):
        SensorProfile(name="x", pad="thick")
    with pytest.raises(ValueError, match="contact_threshold"):
        SensorProfile(name="x", contact_threshold=-1.0)


def test_the_measured_gel_needs_a_threshold_above_its_noise():
    """On the 6 mm gel the paper's 0.01 mm (read as a normal displacement) is a few mN, inside the
    tracking noise: on idle frames a mask at it holds a large part of the pad, the profile's 0.01 N
    (the paper's number read in N) almost nothing, a marker the tracking lost for a frame now and
    then (the numbers TAC3D_GEL's docstring states)."""
    import dataclasses

    from gentlegrasp_min.fem import normal_force_threshold
    from gentlegrasp_min.objects import get_object
    from gentlegrasp_min.sim import GraspWorld, TactileSensor
    from gentlegrasp_min.sim.profiles import TAC3D_GEL, TAC3D_PAD
    from gentlegrasp_min.sim.world import LEFT

    paper = normal_force_threshold(TAC3D_PAD)
    assert 2e-3 < paper < 3e-3
    obj = get_object(1)
    idle = dataclasses.replace(GraspWorld(obj).state, normal_force=np.zeros(2), tangential_force=np.zeros(2),
                               contact=np.array([False, False]))
    s = TactileSensor(profile=TAC3D_GEL)
    s.reset(0, frames=120)
    f = np.array([s.sense(idle, obj, LEFT).raw_forces for _ in range(120)])
    fz = np.abs(f[..., 2])
    assert np.mean(fz > paper) > 0.1                       # the paper's threshold: noise in the mask
    assert np.mean(fz > TAC3D_GEL.contact_threshold) < 2e-4  # a rare mis-tracked marker (outlier) only
    assert 3e-3 < np.quantile(np.linalg.norm(f, axis=-1), 0.999) < 0.02


def test_the_per_marker_reconstruction_error_is_the_forward_element():
    """On the measured gel the reconstructed field misses the true nodal forces by about 30 % marker
    by marker (notebook 04, section 6) while eq. 11's sum stays within a few per cent.  Nearly all of
    it is the forward gel's element (``hex8_bbar``) against the nominal FEM's (``hex8``, which
    locks at nu = 0.45): with the same element the error falls below 10 % (the modulus and thickness
    spread), with neither mismatch to about 1 % (the noise); the noise, the reference capture and the
    spread alone each leave it above 20 %."""
    import dataclasses

    from gentlegrasp_min.objects import get_object
    from gentlegrasp_min.study.sensor_sweep import SWEEP_GRASPS, reconstruction_error
    from gentlegrasp_min.sim.sensor import TactileSensor

    def error(**changes):
        sensor = TactileSensor(profile=TAC3D.with_(**changes), sensor_seed=0)
        out = []
        for oid, P, Q in SWEEP_GRASPS[:2]:
            sensor.reset(0)
            out.append(reconstruction_error(sensor.sense_contact(sensor.contact(get_object(oid), P, Q))))
        return float(np.median(out))

    quiet = dataclasses.replace(TAC3D.noise, white_std=(0.0,) * 3, common_std=(0.0,) * 3,
                                drift_step=(0.0,) * 3, outlier_rate=0.0)
    assert TAC3D.forward_element != TAC3D.pad.element
    assert error() > 0.2
    assert error(noise=quiet, reference_capture=False) > 0.2
    assert error(modulus_spread=0.0, thickness_spread=0.0) > 0.2
    same = error(forward_element=TAC3D.pad.element)
    assert same < 0.1
    assert error(forward_element=TAC3D.pad.element, modulus_spread=0.0, thickness_spread=0.0) < min(0.03, same)
