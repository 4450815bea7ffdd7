"""Checks for notebook 03 (contact factor and safety margin): eq. 8 with eqs. 9-10, eq. 13, eq. 12."""

from __future__ import annotations

import math

import numpy as np

from . import as_number, assert_close, exercise




def _grid():
    from ..markers import marker_grid

    return marker_grid()


def _opposite_shear_field():
    """Two markers pressing 1 N each, dragged 0.3 N in opposite directions (a twist in miniature)."""
    f = np.zeros((20, 20, 3))
    f[10, 9] = [0.3, 0.0, -1.0]
    f[10, 10] = [-0.3, 0.0, -1.0]
    return f


def _bowl():
    """A curved, deformed pad (a bowl of radius 8 mm) with pressure along the local normals plus a
    tangential traction along the surface; returns (forces, points)."""
    from ..contact import surface_normals

    g = _grid()
    pts = g.copy()
    pts[..., 2] = (g[..., 0] ** 2 + g[..., 1] ** 2) / (2 * 8e-3) - 1e-3
    n = surface_normals(pts)
    r = np.hypot(g[..., 0], g[..., 1])
    p = 0.08 * np.clip(1 - (r / 5e-3) ** 2, 0, None)             # N per marker
    tx = np.cross(n, [0.0, 1.0, 0.0])                            # a unit tangent, roughly along x
    tx /= np.linalg.norm(tx, axis=-1, keepdims=True)
    f = -p[..., None] * n + 0.3 * p[..., None] * tx
    return f, pts


# ----------------------------------------------------------------------------------------------------
ex_cf = exercise("03.contact_factor", "Contact factor from the micro-element resultants (eqs. 8-10)",
                 "gentlegrasp_min.contact:contact_factor")


@ex_cf.check("two markers dragged in opposite directions: sums of norms, not vector resultants")
def _(f):
    cf = as_number(f(_opposite_shear_field(), _grid(), 0.5), "contact_factor(...)")
    if math.isclose(cf, 1.0, abs_tol=1e-6):
        raise AssertionError("got cf = 1: the tangential forces cancelled. F_MER,t is the sum of the "
                             "per-marker norms |f_t^i| (eq. 10), not the norm of the summed vector")
    assert_close(cf, 1 - 0.6 / (0.5 * 2.0), "contact factor of the two-marker field (expected 0.4)", rtol=1e-9)


@ex_cf.check("on a curved surface the normals are the deformed surface's, per marker (eq. 1)")
def _(f):
    from ..contact import contact_factor

    forces, pts = _bowl()
    want = contact_factor(forces, pts, 0.5)
    got = as_number(f(forces, pts, 0.5), "contact_factor(...)")
    flat = pts.copy()
    flat[..., 2] = 0.0
    if math.isclose(got, contact_factor(forces, flat, 0.5), rel_tol=1e-6):
        raise AssertionError("your result equals the flat-pad value: use the normals of the deformed "
                             "surface, e.g. gentlegrasp_min.contact.surface_normals(points)")
    assert_close(got, want, "contact factor on the curved surface", rtol=1e-9)


@ex_cf.check("mu divides the tangential term; the result is a plain number for one frame")
def _(f):
    from ..contact import analytic_contact

    for mu, ratio in ((0.8, 0.25), (0.4, 0.7)):
        r = analytic_contact("sphere", 2.0, ratio * mu * 2.0, mu)
        got = as_number(f(r.forces, r.grid, mu), f"contact_factor(..., mu={mu})")
        assert_close(got, 1 - ratio, f"contact factor of a Hertz-Mindlin contact with Q/(mu P) = {ratio}",
                     atol=5e-3)


# ----------------------------------------------------------------------------------------------------
ex_beta = exercise("03.safety_margin", "The time-dependent safety margin, eq. 13 as printed",
                   "gentlegrasp_min.control:safety_margin")

_T = np.array([0.0, 10.0, 20.0, 60.0, 179.0, 180.0, 400.0])


@ex_beta.check("the paper's defaults: about 1.295 at t = 0, 1.6 at t = t_bias, beta_max from t_m on")
def _(f):
    got = np.array([as_number(f(t), f"safety_margin({t:g})") for t in _T])
    sig = 1 / (1 + np.exp(-0.1 * (_T - 20)))
    want = np.where(_T >= 180, 2.0, 1.2 + 0.8 * sig)
    if np.allclose(got, np.where(_T >= 180, 1.2, 2.0 - 0.8 * sig)):
        raise AssertionError("your margin decreases (the paper's text, or beta_max and beta_min "
                             "swapped); eq. 13 as printed rises from beta_min toward beta_max and equals "
                             "beta_max for t >= t_m")
    if not math.isclose(got[5], 2.0):
        raise AssertionError(f"safety_margin(180) should be beta_max = 2 (t >= t_m), got {got[5]:.6g}")
    assert_close(got, want, "safety_margin at t = " + ", ".join(f"{t:g}" for t in _T), rtol=1e-9)


@ex_beta.check("the parameters are used: beta_max=3, beta_min=1, k=0.5, t_bias=10, t_m=50")
def _(f):
    kw = dict(beta_max=3.0, beta_min=1.0, k=0.5, t_bias=10.0, t_m=50)
    got = np.array([as_number(f(t, **kw), f"safety_margin({t:g}, ...)") for t in _T])
    want = np.where(_T >= 50, 3.0, 1.0 + 2.0 / (1 + np.exp(-0.5 * (_T - 10))))
    assert_close(got, want, "safety_margin with custom parameters", rtol=1e-9)


@ex_beta.check("an array of frames gives an array of the same shape")
def _(f):
    t = np.array([[0.0, 20.0], [179.0, 180.0]])
    got = np.asarray(f(t), dtype=float)
    if got.shape != t.shape:
        raise AssertionError(f"safety_margin(t) with t of shape {t.shape} returned shape {got.shape}; use "
                             "numpy operations (np.exp, np.where) instead of if/else on t")
    want = np.where(t >= 180, 2.0, 1.2 + 0.8 / (1 + np.exp(-0.1 * (t - 20))))
    assert_close(got, want, "safety_margin on an array", rtol=1e-9)


# ----------------------------------------------------------------------------------------------------
ex_target = exercise("03.target_normal_force", "Target normal force for the next frame, eq. 12",
                     "gentlegrasp_min.control:target_normal_force")


@ex_target.check("beta / mu times the larger of F_MER,t and its running maximum")
def _(f):
    cases = [((0.5, 0.3, 0.5, 1.6), 1.6), ((0.2, 0.3, 0.5, 2.0), 1.2), ((0.9, 0.0, 0.6, 1.2), 1.8)]
    for args, want in cases:
        got = as_number(f(*args), f"target_normal_force{args}")
        fmt, fm, mu, beta = args
        if math.isclose(got, beta / mu * min(fmt, fm)) and not math.isclose(want, beta / mu * min(fmt, fm)):
            raise AssertionError(f"target_normal_force{args} = {got:.4g}: use max(F_MER,t, F_m), not min — "
                                 "the target never falls below what the largest load so far needed")
        if math.isclose(got, beta * mu * max(fmt, fm)) and not math.isclose(want, beta * mu * max(fmt, fm)):
            raise AssertionError(f"target_normal_force{args} = {got:.4g}: divide by mu (F_n >= F_t / mu)")
        assert_close(got, want, f"target_normal_force{args}", rtol=1e-9)
