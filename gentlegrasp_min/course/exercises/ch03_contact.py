"""Checks for notebook 03 (contact factor and safety margin): eq. 8 with eqs. 9-10, eq. 13, eq. 12."""

from __future__ import annotations

import math

import numpy as np

from . import as_floats, as_number, assert_close, exercise




def _grid():
    from ...markers import marker_grid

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
    from ...contact import surface_normals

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
    from ...contact import contact_factor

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
    from ...contact import analytic_contact, contact_factor

    for mu, ratio in ((0.8, 0.25), (0.4, 0.7)):
        r = analytic_contact("sphere", 2.0, ratio * mu * 2.0, mu)
        got = as_number(f(r.forces, r.grid, mu), f"contact_factor(..., mu={mu})")
        x = 1.0 - contact_factor(r.forces, r.grid, mu)      # F_MER,t / (mu F_MER,n) of this field
        for wrong, hint in ((1 - mu * mu * x, "you computed 1 - mu F_MER,t / F_MER,n: mu DIVIDES, "
                                              "cf = 1 - F_MER,t / (mu F_MER,n)"),
                            (x, "you returned F_MER,t / (mu F_MER,n), the friction use: the contact "
                                "factor is 1 minus it (1 with no load, 0 at slip)"),
                            (1 - mu * x, "you left out mu: cf = 1 - F_MER,t / (mu F_MER,n)"),
                            (-x, "you left out the 1: cf = 1 - F_MER,t / (mu F_MER,n)")):
            if math.isclose(got, wrong, rel_tol=1e-6) and not math.isclose(wrong, 1 - x, rel_tol=1e-6):
                raise AssertionError(f"contact_factor(..., mu={mu}) = {got:.4g}: {hint}")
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
    if np.allclose(got, 1.2 + 0.8 / (1 + np.exp(0.1 * (_T - 20)))) or np.allclose(
            got, np.where(_T >= 180, 2.0, 1.2 + 0.8 / (1 + np.exp(0.1 * (_T - 20))))):
        raise AssertionError("the sign in the exponent is flipped: the sigmoid is 1 / (1 + exp(-k (t - "
                             "t_bias))), which rises with t")
    if not math.isclose(got[5], 2.0, rel_tol=1e-12):
        raise AssertionError(f"safety_margin(180) should be beta_max = 2 exactly (t >= t_m), got "
                             f"{got[5]:.12g}")
    assert_close(got, want, "safety_margin at t = " + ", ".join(f"{t:g}" for t in _T), rtol=1e-9)


@ex_beta.check("the parameters are used: beta_max=3, beta_min=1, k=0.5, t_bias=10, t_m=50")
def _(f):
    kw = dict(beta_max=3.0, beta_min=1.0, k=0.5, t_bias=10.0, t_m=50)
    got = np.array([as_number(f(t, **kw), f"safety_margin({t:g}, ...)") for t in _T])
    want = np.where(_T >= 50, 3.0, 1.0 + 2.0 / (1 + np.exp(-0.5 * (_T - 10))))
    assert_close(got, want, "safety_margin with custom parameters", rtol=1e-9)


@ex_beta.check("the jump to beta_max happens AT t_m (t >= t_m): t_m = 15 s before the sigmoid has risen")
def _(f):
    kw = dict(beta_max=2.0, beta_min=1.2, k=0.1, t_bias=20.0, t_m=15.0)
    t = np.array([14.0, 15.0, 16.0])
    got = np.array([as_number(f(x, **kw), f"safety_margin({x:g}, t_m=15, ...)") for x in t])
    smooth = 1.2 + 0.8 / (1 + np.exp(-0.1 * (t - 20.0)))
    want = np.where(t >= 15.0, 2.0, smooth)
    if np.allclose(got, smooth, rtol=1e-9):
        raise AssertionError(f"safety_margin at t = 14, 15, 16 with t_m = 15: got "
                             f"{', '.join(f'{v:.4f}' for v in got)}, the sigmoid alone: for t >= t_m the "
                             "margin is beta_max (eq. 13's second branch)")
    if np.allclose(got, np.where(t > 15.0, 2.0, smooth), rtol=1e-9):
        raise AssertionError(f"safety_margin(15, t_m=15) = {got[1]:.4f}: the branch is t >= t_m (t = t_m "
                             "already gives beta_max = 2), not t > t_m")
    assert_close(got, want, "safety_margin at t = 14, 15, 16 with t_m = 15 (expected "
                 f"{', '.join(f'{v:.4f}' for v in want)})", rtol=1e-9)


@ex_beta.check("an array of frames gives an array of the same shape")
def _(f):
    t = np.array([[0.0, 20.0], [179.0, 180.0]])
    got = as_floats(f(t))
    if got.shape != t.shape:
        raise AssertionError(f"safety_margin(t) with t of shape {t.shape} returned shape {got.shape}; use "
                             "numpy operations (np.exp, np.where) instead of if/else on t")
    want = np.where(t >= 180, 2.0, 1.2 + 0.8 / (1 + np.exp(-0.1 * (t - 20))))
    assert_close(got, want, "safety_margin on an array", rtol=1e-9)


# ----------------------------------------------------------------------------------------------------
ex_target = exercise("03.target_normal_force", "Target normal force for the next frame, eq. 12",
                     "gentlegrasp_min.control:target_normal_force")


_TARGET_MISTAKES = (  # (wrong rule, what was wrong)
    (lambda fmt, fm, mu, beta: beta / mu * fmt, "you ignored f_m_prev, the running maximum F_m: the target "
     "is beta / mu * max(F_MER,t, F_m), so it never falls when the load eases"),
    (lambda fmt, fm, mu, beta: beta / mu * fm, "you used only f_m_prev: the current F_MER,t counts too, "
     "beta / mu * max(F_MER,t, F_m)"),
    (lambda fmt, fm, mu, beta: beta / mu * min(fmt, fm), "you took min(F_MER,t, F_m): use the larger, "
     "max(F_MER,t, F_m), so the target never falls below what the largest load so far needed"),
    (lambda fmt, fm, mu, beta: beta * mu * max(fmt, fm), "you multiplied by mu: divide by it (F_n >= F_t / mu)"),
    (lambda fmt, fm, mu, beta: mu / beta * max(fmt, fm), "you computed mu / beta: the target is beta / mu "
     "times the load (a margin beta above the slip force F_t / mu)"),
    (lambda fmt, fm, mu, beta: max(fmt, fm) / mu, "you left out beta: the safety margin multiplies the "
     "slip force, beta / mu * max(F_MER,t, F_m)"),
)


@ex_target.check("beta / mu times the larger of F_MER,t and its running maximum")
def _(f):
    cases = [((0.5, 0.3, 0.5, 1.6), 1.6), ((0.2, 0.3, 0.5, 2.0), 1.2), ((0.9, 0.0, 0.6, 1.2), 1.8),
             ((0.1, 0.4, 0.8, 1.5), 0.75)]
    got = [as_number(f(*args), f"target_normal_force{args}") for args, _ in cases]
    if not all(math.isclose(g, w, rel_tol=1e-9) for g, (_, w) in zip(got, cases)):
        for rule, hint in _TARGET_MISTAKES:
            if all(math.isclose(g, rule(*args), rel_tol=1e-9) for g, (args, _) in zip(got, cases)):
                raise AssertionError(f"target_normal_force on {len(cases)} frames: {hint}")
    for g, (args, want) in zip(got, cases):
        assert_close(g, want, f"target_normal_force{args} (F_MER,t, F_m, mu, beta)", rtol=1e-9)
