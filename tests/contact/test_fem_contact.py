"""Frictionless contact solved on the FEM pad, against closed forms where they hold."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from gentlegrasp_min.contact import fem_contact as fc
from gentlegrasp_min.fem import GelPad


def _winkler_map(k=2.0e3, rows=15, cols=15, pitch=1e-3):
    """A fake force map whose markers are independent springs of stiffness k (N/m): a Winkler bed."""
    pad = SimpleNamespace(rows=rows, cols=cols, pitch=pitch)
    return SimpleNamespace(pad=pad, compliance=np.eye(3 * rows * cols) / k), k


def test_on_a_winkler_bed_the_solution_is_exact():
    fmap, k = _winkler_map()
    R, P = 0.02, 0.5
    c = fc.fem_contact(P, R, force_map=fmap)
    x = (np.arange(15) - 7) * 1e-3
    X, Y = np.meshgrid(x, x)
    h = (X ** 2 + Y ** 2) / (2 * R)
    want = k * np.maximum(c.depth - h, 0.0)            # each spring carries k (delta - h)+
    np.testing.assert_allclose(c.load, want, atol=1e-9 * P)
    assert c.P == pytest.approx(P, rel=1e-6)
    # Signorini: no load where there is a gap, no gap where there is load
    assert np.all(c.load[c.gap > 1e-12] < 1e-9)
    assert np.all(c.gap[c.in_contact] < 1e-12)


def test_a_cylinder_presses_a_band_along_y():
    fmap, k = _winkler_map()
    c = fc.fem_contact(0.5, 0.02, "cylinder", force_map=fmap)
    # every row is the same: the load does not depend on y
    np.testing.assert_allclose(c.load, np.broadcast_to(c.load[7], c.load.shape), atol=1e-12)
    assert c.in_contact[:, 7].all()


def test_on_a_thick_pad_the_depth_is_hertz():
    """A gel much thicker than the contact is a half-space: the depth approaches Hertz."""
    pad = GelPad(rows=16, cols=16, pitch=0.4e-3, thickness=6e-3, layers=6, element="hex8_bbar")
    R = 0.01
    small, large = fc.compare_with_hertz([R], [0.01, 0.04], pad=pad)
    for row in (small, large):
        assert row["depth_fem"] == pytest.approx(row["depth_hertz"], rel=0.15)
    # and it grows as P^(2/3), Hertz's law
    assert large["depth_fem"] / small["depth_fem"] == pytest.approx(4 ** (2 / 3), rel=0.1)


def test_on_the_thin_default_pad_hertz_overestimates_the_contact():
    rows = fc.compare_with_hertz([0.03], [0.5, 5.0])
    for row in rows:
        assert row["radius_fem"] < row["radius_hertz_on_grid"]
        assert row["depth_fem"] < row["depth_hertz"]
    # the thin layer's error grows with the contact's size relative to the thickness
    assert rows[1]["radius_error"] < rows[0]["radius_error"] < 0


def test_bad_input():
    with pytest.raises(ValueError, match="shape must be one of"):
        fc.fem_contact(1.0, 0.03, "block")
    with pytest.raises(ValueError, match="P"):
        fc.fem_contact(-1.0, 0.03)
    with pytest.raises(ValueError, match="center"):
        fc.fem_contact(1.0, 0.03, center=(0.0, 0.0, 0.0))


def test_the_thin_layer_law_fits_the_fem_and_beats_hertz():
    from gentlegrasp_min.contact import analytic_contact, effective_modulus

    law = fc.thin_layer_law("sphere", radii=(0.03, 0.045), loads=(0.5, 2.0, 8.0))
    assert law.rms_error < 0.1
    assert 0.2 < law.gamma < 0.7                     # between the Winkler (1/4) and incompressible (1/2) limits
    assert law.ratio(0.0) == pytest.approx(1.0)      # Hertz when the contact is small
    E = effective_modulus()
    for R, P in ((0.03, 1.0), (0.04, 5.0)):
        ref = fc.fem_contact(P, R).load
        hz = -analytic_contact("sphere", P, radius=R).forces[..., 2]
        tl = -analytic_contact("sphere", P, radius=R, E_star=law.modulus_for(P, R, E)).forces[..., 2]
        err_hz = np.linalg.norm(hz - ref) / np.linalg.norm(ref)
        err_tl = np.linalg.norm(tl - ref) / np.linalg.norm(ref)
        assert err_tl < 0.25 and err_tl < 0.5 * err_hz
        assert tl.sum() == pytest.approx(P, rel=0.01)    # the law keeps the total load


def test_the_effective_modulus_gives_the_corrected_radius():
    from gentlegrasp_min.contact import effective_modulus, hertz_sphere

    law = fc.ThinLayerLaw(shape="sphere", thickness=2e-3, x0=2.0, gamma=0.4)
    E = effective_modulus()
    a_h, _ = hertz_sphere(3.0, 0.03, E)
    a_eff, _ = hertz_sphere(3.0, 0.03, law.modulus_for(3.0, 0.03, E))
    assert a_eff == pytest.approx(law.radius(a_h), rel=1e-12)
    with pytest.raises(ValueError, match="length"):
        fc.ThinLayerLaw(shape="cylinder", thickness=2e-3, x0=1.4, gamma=0.5).modulus_for(1.0, 0.03, E)
