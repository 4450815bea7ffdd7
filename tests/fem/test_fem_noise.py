"""Noise amplification, the contact-region mask, the spectrum, plots and the demo of gentlegrasp_min.fem."""

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

from gentlegrasp_min.fem import (DEFAULT_FORCE_THRESHOLD, GelPad, build_force_map, contact_mask,
                                 describe, mask_forces, noise_amplification, normal_force_threshold,
                                 plot_force_field, plot_section, solve, stiffness_spectrum)

PAD = GelPad(rows=6, cols=6, layers=2)
FM = build_force_map(PAD, cache=False)


pytestmark = pytest.mark.usefixtures("fresh_cache")  # per-test cache folder and memo (conftest)


def test_noise_analytic_matches_monte_carlo():
    r = noise_amplification(FM, 5e-6, n_samples=4000, seed=3)
    assert r.force_std.shape == (6, 6, 3) and r.resultant_std.shape == (3,)
    np.testing.assert_allclose(r.mc_std, r.force_std, rtol=0.08)
    np.testing.assert_allclose(r.mc_resultant_std, r.resultant_std, rtol=0.08)
    np.testing.assert_allclose(r.gain, r.force_std / 5e-6)
    # the noise of the neighbours adds to a marker's own: std above sigma * K_ii
    diag = np.diag(FM.stiffness).reshape(6, 6, 3)
    assert np.all(r.force_std >= 5e-6 * diag) and np.median(r.force_std / (5e-6 * diag)) > 1.2
    # the resultant (a vector sum) averages it out: much less than the sum of per-marker stds
    assert np.all(r.resultant_std < 0.5 * r.force_std.sum(axis=(0, 1)))


def test_noise_is_seeded_and_linear_in_sigma():
    a = noise_amplification(FM, 1e-6, n_samples=200, seed=1)
    b = noise_amplification(FM, 1e-6, n_samples=200, seed=1)
    np.testing.assert_array_equal(a.mc_std, b.mc_std)
    c = noise_amplification(FM, 2e-6, n_samples=200, seed=1)
    np.testing.assert_allclose(c.force_std, 2 * a.force_std)
    with pytest.raises(ValueError, match="sigma"):
        noise_amplification(FM, 0.0)
    with pytest.raises(TypeError, match="force_map"):
        noise_amplification(np.eye(3), 1e-6)


def test_high_frequency_modes_are_stiffest():
    w, V = stiffness_spectrum(FM)
    assert np.all(np.diff(w) >= -1e-9 * w.max()) and w[0] > 0
    assert V.shape == (108, 6, 6, 3)

    def roughness(v):  # mean squared difference between neighbouring markers
        return (np.diff(v, axis=0) ** 2).sum() + (np.diff(v, axis=1) ** 2).sum()

    assert roughness(V[-1]) > 5 * roughness(V[0])
    assert w[-1] / w[0] > 10  # a rough pattern is amplified > 10 x more than the smoothest one


def test_threshold_interpretation():
    pad = GelPad()
    t = normal_force_threshold(pad)
    assert t == pytest.approx(pad.oedometric_modulus * 1e-5 / pad.thickness * pad.pitch ** 2)
    assert DEFAULT_FORCE_THRESHOLD == pytest.approx(t)
    assert 1e-3 < t < 1e-2
    with pytest.raises(ValueError, match="normal_displacement"):
        normal_force_threshold(pad, -1e-5)


def test_contact_mask_and_masked_forces():
    f = np.zeros((2, 6, 6, 3))
    f[0, 2:4, 2:4, 2] = -0.05
    f[..., 0] = 1e-3          # tangential noise everywhere
    f[1, 0, 0, 2] = 0.02      # pulling marker: |f_z| counts
    m = contact_mask(f, threshold=0.01)
    assert m.shape == (2, 6, 6) and m.dtype == bool
    assert m[0].sum() == 4 and m[1].sum() == 1 and m[1, 0, 0]
    g = mask_forces(f, threshold=0.01)
    assert g.shape == f.shape
    np.testing.assert_array_equal(g[0, 2:4, 2:4], f[0, 2:4, 2:4])
    assert np.all(g[0][~m[0]] == 0)
    np.testing.assert_array_equal(contact_mask(f), np.abs(f[..., 2]) > DEFAULT_FORCE_THRESHOLD)
    with pytest.raises(ValueError, match="threshold"):
        contact_mask(f, -1.0)
    with pytest.raises(ValueError, match="forces"):
        mask_forces(np.zeros((6, 6)), 0.01)


def test_mask_reduces_noise_outside_contact():
    """A pressed patch plus displacement noise: masking removes the noise where there is no contact."""
    f_true = np.zeros((6, 6, 3))
    f_true[2:4, 2:4, 2] = -0.05
    u = FM.displacements(f_true) + np.random.default_rng(0).normal(0, 2e-6, (6, 6, 3))
    f_rec = FM.forces(u)
    f_mask = mask_forces(f_rec)
    out = np.ones((6, 6), bool)
    out[2:4, 2:4] = False
    assert np.abs(f_mask - f_true)[out].sum() < 0.5 * np.abs(f_rec - f_true)[out].sum()
    assert contact_mask(f_rec)[2:4, 2:4].all()


def test_plots():
    f = np.zeros((6, 6, 3))
    f[2:4, 2:4, 2] = -0.05
    ax = plot_force_field(f, PAD, title="t")
    assert ax.get_title() == "t"
    sol = solve(PAD, f)
    ax = plot_section(sol, scale=50.0)
    assert ax.collections
    with pytest.raises(ValueError, match="forces"):
        plot_force_field(np.zeros((2, 6, 6, 3)))
    import matplotlib.pyplot as plt
    plt.close("all")


def test_describe_and_the_forcemap_command(capsys, monkeypatch):
    import gentlegrasp_min.fem as fem
    from gentlegrasp_min.cli.sensor import forcemap

    text = describe(FM)
    assert "condition number" in text and "patch test" in text and "not cached" in text
    small = GelPad(rows=4, cols=4, layers=1)
    monkeypatch.setattr(fem, "GelPad", lambda: small)  # keep the demo fast in tests
    assert forcemap() == 0
    out = capsys.readouterr().out
    assert "built" in out and "cache file" in out
    assert forcemap() == 0
    assert "memory" in capsys.readouterr().out
