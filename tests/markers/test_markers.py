"""Tests of gentlegrasp_min.markers (notebook 01) and its exercise checks."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from gentlegrasp_min import markers as mk  # noqa: E402
from gentlegrasp_min.course.exercises import get_exercise, run_checks  # noqa: E402

A_R = 10e-3  # indenter radius, m
DEPTH = 0.5e-3  # indentation depth, m
A = mk.hertz_contact_radius(DEPTH, A_R)  # Hertz contact radius, ~2.24 mm


def rotation(axis, angle):
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx


# ---------------------------------------------------------------------------------------------- grid

def test_grid_shape_pitch_centring():
    g = mk.marker_grid()
    assert g.shape == (20, 20, 3) and g.dtype == np.float64
    np.testing.assert_allclose(g.reshape(-1, 3).mean(axis=0), 0, atol=1e-15)
    np.testing.assert_allclose(np.diff(g[..., 0], axis=1), 1e-3, rtol=1e-12)  # x along cols
    np.testing.assert_allclose(np.diff(g[..., 1], axis=0), 1e-3, rtol=1e-12)  # y along rows
    np.testing.assert_array_equal(np.diff(g[..., 0], axis=0), 0)
    assert np.all(g[..., 2] == 0)
    np.testing.assert_allclose(g[0, 0], [-9.5e-3, -9.5e-3, 0])
    g2 = mk.marker_grid(3, 5, 2e-3)
    assert g2.shape == (3, 5, 3)
    np.testing.assert_allclose(g2[2, 4], [4e-3, 2e-3, 0])


@pytest.mark.parametrize("kwargs, exc, name", [
    ({"pitch": -1e-3}, ValueError, "pitch"), ({"pitch": 0.0}, ValueError, "pitch"),
    ({"rows": 0}, ValueError, "rows"), ({"cols": 2.5}, TypeError, "cols"),
    ({"pitch": float("nan")}, ValueError, "pitch"),
])
def test_grid_bad_input(kwargs, exc, name):
    with pytest.raises(exc, match=name):
        mk.marker_grid(**kwargs)


# ---------------------------------------------------------------------------------------------- fields

def odd_grid():
    return mk.marker_grid(21, 21)  # has a marker at the origin


def test_field_shapes_for_batch_inputs():
    g = mk.marker_grid()
    batch = np.stack([g, g + [1e-4, 0, 0]])[None]  # (1, 2, 20, 20, 3)
    for fn in (lambda x: mk.indentation_field(x, DEPTH, A_R, nu=0.3),
               lambda x: mk.shear_field(x, (1e-4, 0), A, stick_ratio=0.5),
               lambda x: mk.twist_field(x, 0.05, A),
               lambda x: mk.combined_field(x, depth=DEPTH, shear=(1e-4, 2e-5), twist=0.02)):
        out = fn(batch)
        assert out.shape == batch.shape
        np.testing.assert_array_equal(out[0, 0], fn(g))
        assert np.all(np.isfinite(out))


def test_indentation_centre_depth_and_symmetry():
    g = odd_grid()
    u = mk.indentation_field(g, DEPTH, A_R)
    assert u[10, 10, 2] == pytest.approx(-DEPTH, rel=1e-12)
    uz = u[..., 2]
    np.testing.assert_allclose(uz, uz[::-1, :], atol=1e-18)
    np.testing.assert_allclose(uz, uz[:, ::-1], atol=1e-18)
    np.testing.assert_allclose(uz, uz.T, atol=1e-18)
    assert np.all(uz < 0) and np.all(uz >= -DEPTH * (1 + 1e-12))
    # inside the contact the gel follows the sphere: u_z = -(d - r^2 / 2R)
    r = np.hypot(g[..., 0], g[..., 1])
    inside = r <= A
    np.testing.assert_allclose(uz[inside], -(DEPTH - r[inside] ** 2 / (2 * A_R)), rtol=1e-12)
    np.testing.assert_array_equal(u[..., :2], 0)  # nu = 0.5: no in-plane motion
    # offset centre: the deepest point moves with it
    u2 = mk.indentation_field(g, DEPTH, A_R, center=(2e-3, -3e-3))
    assert u2[7, 12, 2] == pytest.approx(-DEPTH)


def test_indentation_profile_is_continuous_and_decays():
    r = np.linspace(0, 9e-3, 2001)
    line = np.zeros((1, r.size, 3))
    line[0, :, 0] = r
    uz = mk.indentation_field(line, DEPTH, A_R)[0, :, 2]
    assert np.max(np.abs(np.diff(uz))) < 2e-6  # no jump at r = a
    assert np.all(np.diff(uz) >= -1e-18)  # rises monotonically back towards 0
    far = uz[-1]
    assert far == pytest.approx(-4 * DEPTH * A / (3 * np.pi * r[-1]), rel=0.05)  # ~ 1/r far field
    ur = mk.indentation_field(line, DEPTH, A_R, nu=0.3)[0, :, 0]
    assert ur[0] == 0 and np.all(ur[1:] < 0)  # Hertz: radial motion towards the centre
    assert np.all(mk.indentation_field(line, 0.0, A_R) == 0)


def test_shear_stuck_region_moves_with_object():
    g = odd_grid()
    d = np.array([0.2e-3, -0.1e-3])
    u = mk.shear_field(g, d, A)
    stuck = mk.disc_mask(g, A)
    assert stuck.sum() > 5
    np.testing.assert_allclose(u[stuck][:, :2], np.broadcast_to(d, (stuck.sum(), 2)), rtol=1e-14)
    assert np.all(u[..., 2] == 0)
    mag = np.linalg.norm(u[..., :2], axis=-1)
    assert np.all(mag[~stuck] < np.linalg.norm(d)) and mag[0, 0] < 0.2 * np.linalg.norm(d)
    # partial slip: the stick disc still moves rigidly, the annulus lags; stick_ratio -> 1 is continuous
    u_ps = mk.shear_field(g, d, A, stick_ratio=0.5)
    r = np.hypot(g[..., 0], g[..., 1])
    stick = r <= 0.5 * A
    np.testing.assert_allclose(u_ps[stick][:, :2], np.broadcast_to(d, (stick.sum(), 2)), rtol=1e-12)
    annulus = (r > 0.5 * A) & (r <= A)
    assert np.all(np.linalg.norm(u_ps[annulus][:, :2], axis=-1) < np.linalg.norm(d) * 0.999)
    np.testing.assert_allclose(mk.shear_field(g, d, A, stick_ratio=1 - 1e-9),
                               mk.shear_field(g, d, A, stick_ratio=0.999999), atol=1e-3 * np.linalg.norm(d))


def test_twist_is_a_rotation_in_the_stuck_region():
    g = odd_grid()
    theta = 0.1
    u = mk.twist_field(g, theta, A, center=(1e-3, 0))
    stuck = mk.disc_mask(g, A, center=(1e-3, 0))
    p = g[stuck]
    q = p + u[stuck]
    dist = lambda x: np.linalg.norm(x[:, None, :] - x[None, :, :], axis=-1)  # noqa: E731
    np.testing.assert_allclose(dist(q), dist(p), atol=1e-15)
    rot, t = mk.best_fit_rigid_motion(p, q)
    np.testing.assert_allclose(rot, rotation([0, 0, 1], theta), atol=1e-13)
    # outside the patch markers turn by less, and the motion stays in-plane
    assert np.all(u[..., 2] == 0)
    far = np.linalg.norm(u[0, 0, :2])
    assert far < 0.05 * np.linalg.norm(u[stuck][:, :2], axis=-1).max()


def test_superposition():
    g = mk.marker_grid()
    d, sh, tw = DEPTH, np.array([1e-4, 5e-5]), 0.03
    total = mk.combined_field(g, depth=d, radius=A_R, shear=sh, twist=tw, nu=0.4, stick_ratio=0.7)
    parts = (mk.indentation_field(g, d, A_R, nu=0.4) + mk.shear_field(g, sh, A, stick_ratio=0.7)
             + mk.twist_field(g, tw, A))
    np.testing.assert_allclose(total, parts, rtol=0, atol=1e-18)
    np.testing.assert_array_equal(mk.combined_field(g), np.zeros_like(g))
    with pytest.raises(ValueError, match="contact_radius"):
        mk.combined_field(g, shear=(1e-4, 0))


@pytest.mark.parametrize("call, exc, name", [
    (lambda g: mk.indentation_field(g, -1e-4, A_R), ValueError, "depth"),
    (lambda g: mk.indentation_field(g, DEPTH, -1.0), ValueError, "radius"),
    (lambda g: mk.indentation_field(g, DEPTH, A_R, nu=0.7), ValueError, "nu"),
    (lambda g: mk.indentation_field(g, DEPTH, A_R, center=(0, 0, 0)), ValueError, "center"),
    (lambda g: mk.indentation_field(g[..., :2], DEPTH, A_R), ValueError, "grid"),
    (lambda g: mk.shear_field(g, (1e-4,), A), ValueError, "displacement"),
    (lambda g: mk.shear_field(g, (1e-4, 0), 0.0), ValueError, "contact_radius"),
    (lambda g: mk.shear_field(g, (1e-4, 0), A, stick_ratio=1.5), ValueError, "stick_ratio"),
    (lambda g: mk.twist_field(g, "a", A), TypeError, "angle"),
    (lambda g: mk.twist_field(g, float("inf"), A), ValueError, "angle"),
    (lambda g: mk.indentation_field(np.where(g == 0, np.nan, g), DEPTH, A_R), ValueError, "grid"),
    (lambda g: mk.disc_mask(g, -1e-3), ValueError, "radius"),
])
def test_fields_bad_input(call, exc, name):
    with pytest.raises(exc, match=name):
        call(mk.marker_grid())


# ---------------------------------------------------------------------------------------------- noise

def test_noise_is_seeded_and_has_the_right_std():
    g = np.zeros((50, 50, 3))
    a = mk.add_noise(g, 1e-5, seed=3)
    np.testing.assert_array_equal(a, mk.add_noise(g, 1e-5, seed=3))
    assert not np.array_equal(a, mk.add_noise(g, 1e-5, seed=4))
    assert np.std(a) == pytest.approx(1e-5, rel=0.05)
    b = mk.add_noise(g, [1e-6, 2e-6, 1e-5], seed=np.random.default_rng(0))
    np.testing.assert_allclose(b.reshape(-1, 3).std(axis=0), [1e-6, 2e-6, 1e-5], rtol=0.05)
    np.testing.assert_array_equal(mk.add_noise(g, 0.0, seed=1), g)
    assert np.all(g == 0)  # the input is not modified


@pytest.mark.parametrize("sigma, seed, exc, name", [
    (-1e-5, 0, ValueError, "sigma"), ([1e-5, -1e-6, 0], 0, ValueError, "sigma"),
    ([1e-5, 1e-5], 0, ValueError, "sigma"), ("x", 0, TypeError, "sigma"),
    (1e-5, None, TypeError, "seed"), (1e-5, -2, ValueError, "seed"), (1e-5, 1.5, TypeError, "seed"),
])
def test_noise_bad_input(sigma, seed, exc, name):
    with pytest.raises(exc, match=name):
        mk.add_noise(mk.marker_grid(), sigma, seed)


# ---------------------------------------------------------------------------------------------- rigid motion

unit = st.floats(-1, 1, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(axis=st.tuples(unit, unit, unit).filter(lambda v: np.linalg.norm(v) > 0.1),
       angle=st.floats(-np.pi, np.pi), t=st.tuples(*[st.floats(-0.02, 0.02)] * 3), flat=st.booleans())
def test_best_fit_recovers_random_rigid_motion(axis, angle, t, flat):
    g = mk.marker_grid()
    if not flat:
        g = g + mk.indentation_field(g, DEPTH, A_R)
    rot_true = rotation(axis, angle)
    q = mk.apply_rigid_motion(rot_true, t, g)
    rot, tt = mk.best_fit_rigid_motion(g, q)
    np.testing.assert_allclose(rot, rot_true, atol=1e-12)
    np.testing.assert_allclose(tt, t, atol=1e-14)
    assert np.linalg.det(rot) == pytest.approx(1.0, abs=1e-12)
    assert np.max(np.abs(mk.remove_rigid_motion(g, q))) < 1e-15
    assert mk.slip_cue(g, q) < 1e-15


def test_best_fit_weights_batches_and_point_sets():
    g = mk.marker_grid()
    rot_true = rotation([0, 0, 1], 0.2)
    q = mk.apply_rigid_motion(rot_true, [1e-3, 0, 0], g)
    junk = q.copy()
    junk[:5] += 1e-3  # corrupt some markers, then give them zero weight
    w = np.ones((20, 20))
    w[:5] = 0
    rot, t = mk.best_fit_rigid_motion(g, junk, w)
    np.testing.assert_allclose(rot, rot_true, atol=1e-12)
    rot_b, t_b = mk.best_fit_rigid_motion(g, np.stack([q, junk]), w)
    assert rot_b.shape == (2, 3, 3) and t_b.shape == (2, 3)
    np.testing.assert_allclose(rot_b, np.stack([rot_true] * 2), atol=1e-12)
    rot_p, _ = mk.best_fit_rigid_motion(g.reshape(-1, 3), q.reshape(-1, 3))
    np.testing.assert_allclose(rot_p, rot_true, atol=1e-12)
    assert mk.remove_rigid_motion(g, np.stack([q, junk]), w).shape == (2, 20, 20, 3)
    cues = mk.slip_cue(g, np.stack([q, junk]))
    assert cues.shape == (2,) and cues[0] < 1e-15 < 1e-5 < cues[1]


def test_best_fit_handles_a_mirror_image():
    gen = np.random.default_rng(0)
    p = gen.normal(size=(40, 3)) * [4e-3, 3e-3, 1e-3]
    q = p * [1, 1, -1]
    rot, _ = mk.best_fit_rigid_motion(p, q)
    assert np.linalg.det(rot) == pytest.approx(1.0)
    np.testing.assert_allclose(rot @ rot.T, np.eye(3), atol=1e-12)


def test_slip_cue_stick_versus_partial_slip():
    g = mk.marker_grid()
    ref = g + mk.indentation_field(g, DEPTH, A_R)  # the frame after the preload
    patch = mk.disc_mask(g, A)
    stick = ref + mk.shear_field(g, (0.2e-3, 0), A) + mk.twist_field(g, 0.05, A)
    slip = ref + mk.shear_field(g, (0.2e-3, 0), A, stick_ratio=0.4)
    assert mk.slip_cue(ref, stick, patch) < 1e-15
    assert np.max(np.abs(mk.remove_rigid_motion(ref, stick, patch)[patch])) < 1e-15
    assert mk.slip_cue(ref, slip, patch) > 1e-5  # tens of micrometres
    # with noise, slip still stands out clearly against stick
    noisy = lambda x, s: mk.add_noise(x, 2e-6, seed=s)  # noqa: E731
    assert mk.slip_cue(ref, noisy(slip, 1), patch) > 3 * mk.slip_cue(ref, noisy(stick, 2), patch)


@pytest.mark.parametrize("args, exc, name", [
    ((np.zeros((20, 20, 3)), np.zeros((20, 20, 3))), ValueError, "not determined"),
    ((mk.marker_grid(), mk.marker_grid(10, 40)), ValueError, "same markers"),
    ((mk.marker_grid(), mk.marker_grid(), np.ones((20, 19))), ValueError, "weights"),
    ((mk.marker_grid(), mk.marker_grid(), -np.ones((20, 20))), ValueError, "weights"),
    ((mk.marker_grid(), mk.marker_grid(), np.zeros((20, 20))), ValueError, "weights"),
    ((mk.marker_grid(), np.full((20, 20, 3), np.nan)), ValueError, "deformed"),
    ((np.zeros((20, 20, 2)), np.zeros((20, 20, 2))), ValueError, "reference"),
])
def test_rigid_motion_bad_input(args, exc, name):
    with pytest.raises(exc, match=name):
        mk.best_fit_rigid_motion(*args)


# ---------------------------------------------------------------------------------------------- resultants

def test_resultants_hand_computed():
    f = np.zeros((2, 2, 3))
    p = np.zeros((2, 2, 3))
    f[0, 0] = [0, 0, -1.0]
    p[0, 0] = [1e-3, 2e-3, 0]
    f[1, 1] = [0.5, 0, -2.0]
    p[1, 1] = [0, -1e-3, 0]
    np.testing.assert_allclose(mk.resultant_force(f), [0.5, 0, -3.0])
    # p x f: (1e-3, 2e-3, 0) x (0, 0, -1) = (-2e-3, 1e-3, 0); (0, -1e-3, 0) x (0.5, 0, -2) = (2e-3, 0, 5e-4)
    np.testing.assert_allclose(mk.resultant_moment(f, p), [0, 1e-3, 5e-4], atol=1e-18)


def test_moment_of_a_couple_is_independent_of_origin():
    f = np.zeros((1, 2, 3))
    p = np.zeros((1, 2, 3))
    f[0, 0], f[0, 1] = [1.0, 0, 0], [-1.0, 0, 0]
    p[0, 0], p[0, 1] = [0, 1e-3, 0], [0, -1e-3, 0]
    np.testing.assert_allclose(mk.resultant_force(f), 0)
    for shift in ([0, 0, 0], [5e-3, -2e-3, 1e-3]):
        np.testing.assert_allclose(mk.resultant_moment(f, p + shift), [0, 0, -2e-3], atol=1e-18)


def test_resultants_batch_and_bad_input():
    gen = np.random.default_rng(1)
    f = gen.normal(size=(4, 20, 20, 3))
    p = mk.marker_grid()
    assert mk.resultant_force(f).shape == (4, 3)
    m = mk.resultant_moment(f, p)
    assert m.shape == (4, 3)
    np.testing.assert_allclose(m[2], mk.resultant_moment(f[2], p))
    with pytest.raises(ValueError, match="forces"):
        mk.resultant_force(np.zeros((20, 20)))
    with pytest.raises(ValueError, match="positions"):
        mk.resultant_moment(f[0], np.full((20, 20, 3), np.nan))
    with pytest.raises(ValueError, match="same grid"):
        mk.resultant_moment(f[0], mk.marker_grid(10, 10))


# ---------------------------------------------------------------------------------------------- Frame

def make_frame(index=3, time=0.1):
    g = mk.marker_grid()
    u = mk.combined_field(g, depth=DEPTH, shear=(1e-4, 0), twist=0.02)
    gen = np.random.default_rng(5)
    forces = np.zeros_like(g)
    forces[..., 2] = np.where(mk.disc_mask(g, A), -0.05, 0.0)
    forces[..., :2] = gen.normal(size=(20, 20, 2)) * 1e-3
    return mk.Frame.from_fields(u, forces, time=time, index=index), g, u, forces


def test_frame_from_fields():
    fr, g, u, forces = make_frame()
    np.testing.assert_allclose(fr.positions, g + u)
    np.testing.assert_allclose(fr.reference, g, atol=1e-18)
    np.testing.assert_allclose(fr.resultant_force, forces.sum(axis=(0, 1)))
    np.testing.assert_allclose(fr.resultant_moment, mk.resultant_moment(forces, g + u))
    assert fr.resultant_force[2] < 0 and (fr.rows, fr.cols) == (20, 20)
    assert fr.index == 3 and fr.time == 0.1
    with pytest.raises(ValueError):
        fr.positions[0, 0, 0] = 1.0  # read-only
    u[0, 0, 0] = 1.0
    assert fr.displacements[0, 0, 0] != 1.0  # copied


def test_frame_tac3d_round_trip():
    fr, *_ = make_frame()
    d = fr.to_tac3d_dict()
    for key in mk.TAC3D_KEYS[:3]:
        assert d[key].shape == (400, 3)
    assert d["3D_ResultantForce"].shape == (1, 3) and d["3D_ResultantMoment"].shape == (1, 3)
    assert d["index"] == 3 and d["SN"] == mk.SIM_SERIAL
    np.testing.assert_array_equal(d["3D_Positions"][2 * 20 + 7], fr.positions[2, 7])  # m = row*cols + col
    back = mk.Frame.from_tac3d_dict(d)
    for name in ("positions", "displacements", "forces", "resultant_force", "resultant_moment"):
        np.testing.assert_array_equal(getattr(back, name), getattr(fr, name))
    assert back.index == fr.index and back.time == fr.time
    sdk = fr.to_tac3d_dict(units="sdk")
    # the SDK's layout: mm and N mm, markers listed towards -y (rows) and -x (columns)
    np.testing.assert_allclose(sdk["3D_Displacements"], mk.grid_to_sdk(fr.displacements) * 1e3)
    np.testing.assert_allclose(sdk["3D_Displacements"][0], fr.displacements[-1, -1] * 1e3)
    np.testing.assert_array_equal(sdk["3D_Forces"][1], fr.forces[-1, -2])
    np.testing.assert_allclose(sdk["3D_ResultantMoment"], d["3D_ResultantMoment"] * 1e3)
    back2 = mk.Frame.from_tac3d_dict(sdk, units="sdk")
    np.testing.assert_allclose(back2.positions, fr.positions, rtol=1e-15, atol=1e-18)
    np.testing.assert_allclose(back2.resultant_moment, fr.resultant_moment, rtol=1e-15, atol=1e-18)
    np.testing.assert_array_equal(back2.forces, fr.forces)
    d["3D_Forces"][0, 0] = 99.0  # the dict holds copies
    assert fr.forces[0, 0, 0] != 99.0
    small = mk.Frame.from_fields(np.zeros((4, 5, 3)), np.zeros((4, 5, 3)))
    assert mk.Frame.from_tac3d_dict(small.to_tac3d_dict(), rows=4, cols=5).positions.shape == (4, 5, 3)


def test_stack_frames():
    frames = [make_frame(index=i, time=i / 30)[0] for i in range(3)]
    s = mk.stack_frames(frames)
    assert s["positions"].shape == (3, 20, 20, 3) and s["resultant_force"].shape == (3, 3)
    np.testing.assert_array_equal(s["index"], [0, 1, 2])
    with pytest.raises(ValueError, match="frames"):
        mk.stack_frames([])
    with pytest.raises(TypeError, match="frames"):
        mk.stack_frames([frames[0], "x"])


def test_frame_bad_input():
    z = np.zeros((20, 20, 3))
    with pytest.raises(ValueError, match="forces"):
        mk.Frame.from_fields(z, np.zeros((20, 19, 3)))
    with pytest.raises(ValueError, match="displacements"):
        mk.Frame.from_fields(np.full((20, 20, 3), np.nan), z)
    with pytest.raises(ValueError, match="displacements"):
        mk.Frame.from_fields(np.zeros((2, 20, 20, 3)), np.zeros((2, 20, 20, 3)))
    with pytest.raises(ValueError, match="reference"):
        mk.Frame.from_fields(z, z, reference=mk.marker_grid(10, 10))
    with pytest.raises(ValueError, match="index"):
        mk.Frame.from_fields(z, z, index=-1)
    with pytest.raises(TypeError, match="index"):
        mk.Frame.from_fields(z, z, index=1.5)
    with pytest.raises(ValueError, match="time"):
        mk.Frame.from_fields(z, z, time=float("nan"))
    with pytest.raises(ValueError, match="resultant_force"):
        mk.Frame(0, 0.0, z, z, z, np.zeros(2), np.zeros(3))
    d = mk.Frame.from_fields(z, z).to_tac3d_dict()
    with pytest.raises(ValueError, match="units"):
        mk.Frame.from_fields(z, z).to_tac3d_dict(units="mm")
    with pytest.raises(ValueError, match="3D_Forces"):
        mk.Frame.from_tac3d_dict({k: v for k, v in d.items() if k != "3D_Forces"})
    with pytest.raises(ValueError, match="3D_Positions"):
        mk.Frame.from_tac3d_dict(d, rows=10, cols=10)
    with pytest.raises(TypeError, match="dict"):
        mk.Frame.from_tac3d_dict([1, 2])


# ---------------------------------------------------------------------------------------------- plots

def test_plot_helpers_run_on_agg():
    g = mk.marker_grid()
    u = mk.combined_field(g, depth=DEPTH, shear=(1e-4, 0), twist=0.05, nu=0.4)
    ax = mk.plot_quiver(u)
    assert ax.get_xlabel() == "x (mm)"
    mk.plot_quiver(np.zeros_like(g), scale=10.0)  # no arrows at all is fine
    ax3 = mk.plot_surface(g + u, z_exaggeration=5)
    assert hasattr(ax3, "get_zlabel")
    fig, axes = plt.subplots(1, 2)
    assert mk.plot_heatmap(u[..., 2] * 1e3, ax=axes[0], title="u_z", label="mm", symmetric=True) is axes[0]
    mk.plot_heatmap(np.linalg.norm(u, axis=-1), ax=axes[1], vmin=0.0, vmax=1e-3)
    with pytest.raises(TypeError, match="3D"):
        mk.plot_surface(g, ax=axes[0])
    with pytest.raises(ValueError, match="values"):
        mk.plot_heatmap(np.zeros((20, 20, 3)))
    plt.close("all")


# ---------------------------------------------------------------------------------------------- exercises

def test_exercise_checks_pass_on_reference():
    for ex_id in ("01.marker_grid", "01.best_fit_rigid_motion", "01.resultant_moment"):
        ex = get_exercise(ex_id)
        report = run_checks(ex, ex.reference_object())
        assert report.passed, str(report)


def _grid_swapped(rows=20, cols=20, pitch=1e-3):
    return mk.marker_grid(rows, cols, pitch)[..., [1, 0, 2]]  # x along rows, y along columns


def _grid_uncentred(rows=20, cols=20, pitch=1e-3):
    return mk.marker_grid(rows, cols, pitch) + [(cols - 1) / 2 * pitch, (rows - 1) / 2 * pitch, 0]


def _kabsch_variants(centre=True, guard=True, transpose=False):
    def fit(p, q):
        p = np.asarray(p).reshape(-1, 3)
        q = np.asarray(q).reshape(-1, 3)
        pc, qc = (p.mean(0), q.mean(0)) if centre else (np.zeros(3), np.zeros(3))
        u, _, vt = np.linalg.svd((p - pc).T @ (q - qc))
        d = np.sign(np.linalg.det(vt.T @ u.T)) if guard else 1.0
        rot = vt.T @ np.diag([1, 1, d]) @ u.T
        if transpose:
            rot = rot.T
        pc, qc = p.mean(0), q.mean(0)
        return rot, qc - rot @ pc
    return fit


def test_exercise_checks_fail_on_plausible_wrong_answers():
    wrong = {
        "01.marker_grid": [_grid_swapped, _grid_uncentred,
                           lambda rows=20, cols=20, pitch=1e-3: mk.marker_grid(rows, cols, pitch)[..., :2]],
        "01.best_fit_rigid_motion": [_kabsch_variants(centre=False), _kabsch_variants(guard=False),
                                     _kabsch_variants(transpose=True)],
        "01.resultant_moment": [lambda f, p: -mk.resultant_moment(f, p),  # f x p
                                lambda f, p: np.cross(np.asarray(p), np.asarray(f)),  # no sum
                                lambda f, p: mk.resultant_moment(f, np.zeros_like(np.asarray(p))
                                                                 + mk.marker_grid(*np.shape(p)[:2]))],
    }
    assert _kabsch_variants()(np.eye(3), np.eye(3))[0].shape == (3, 3)
    assert run_checks(get_exercise("01.best_fit_rigid_motion"), _kabsch_variants()).passed
    for ex_id, fns in wrong.items():
        ex = get_exercise(ex_id)
        for fn in fns:
            report = run_checks(ex, fn)
            assert not report.passed, f"{ex_id}: a wrong answer passed\n{report}"
