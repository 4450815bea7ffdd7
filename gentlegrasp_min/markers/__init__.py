"""The marker grid of a Tac3D-like sensor, kinematic deformation fields, slip cues and :class:`Frame`.

This is the first stage of the pipeline (``markers -> fem -> contact -> ...``), taught in notebook 01
(``notebooks/01_marker_deformation.ipynb``).

What the real sensor measures
-----------------------------
Tac3D (paper, Sec. II-A) films a soft gel whose surface carries a 20 x 20 pattern of markers.  A virtual
binocular camera (one camera, two mirror paths) triangulates every marker 30 times a second, so each
frame is a set of 400 3D marker positions.  Subtracting the positions of the unloaded gel gives the
*displacement field*; the FEM stage (notebook 02) turns it into nodal forces.

Conventions (docs/architecture.md)
----------------------------------
SI units (m, N, s).  Sensor frame: origin at the centre of the undeformed pad surface, x/y in the pad
plane, z along the outward normal (gel -> object); the undeformed surface is z = 0.  A marker field has
shape ``(..., rows, cols, 3)``, float64; rows run along y, columns along x, so ``grid[row, col]`` has
x increasing with ``col`` and y increasing with ``row``.  Forces are exerted *by the object on the gel*
(a pressing contact has ``f_z < 0``).

The deformation fields here are *kinematic teaching models*: closed-form surface displacements of an
elastic half-space (Hertz, flat punch, Reissner-Sagoci torsion, Cattaneo-Mindlin partial slip).  They
are smooth, physically motivated and cheap, which makes them good for pictures and sliders; they are not
the FEM model of the finite, bonded gel (that is notebook 02) and they carry no forces.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

import numpy as np

from .. import _checks
from .. import plotstyle

#: Default grid of the Tac3D sensor: 20 x 20 markers (paper, Sec. II-A).
ROWS = 20
COLS = 20
#: Default marker pitch in m (the FEM stage's ``GelPad`` uses the same default).
PITCH = 1.0e-3
#: Camera frame rate of Tac3D in Hz (paper, Sec. II-A).
FRAME_RATE = 30.0

#: Keys of one frame as the Tac3D SDK delivers it.
TAC3D_KEYS = ("3D_Positions", "3D_Displacements", "3D_Forces", "3D_ResultantForce", "3D_ResultantMoment")
#: Serial number written into simulated frames (the SDK's ``"SN"`` field).
SIM_SERIAL = "SIM-GENTLEGRASP"


# ----------------------------------------------------------------------------------------------------
# the grid
# ----------------------------------------------------------------------------------------------------

def marker_grid(rows: int = ROWS, cols: int = COLS, pitch: float = PITCH) -> np.ndarray:
    """Reference (undeformed) marker positions, shape ``(rows, cols, 3)``, in m.

    The grid is centred on the sensor origin and lies in the plane z = 0:
    ``x = (col - (cols - 1) / 2) * pitch`` and ``y = (row - (rows - 1) / 2) * pitch``.
    Defaults are Tac3D's 20 x 20 markers at 1 mm pitch.  Taught in notebook 01.
    """
    rows = _checks.integer("rows", rows, minimum=1)
    cols = _checks.integer("cols", cols, minimum=1)
    pitch = _checks.positive("pitch", pitch)
    _checks.memory(f"marker_grid({rows}, {cols})", rows * cols * 3 * 8,
                   lambda limit: f"rows * cols may be at most {limit // 24:,}")
    x = (np.arange(cols) - (cols - 1) / 2.0) * pitch
    y = (np.arange(rows) - (rows - 1) / 2.0) * pitch
    grid = np.zeros((rows, cols, 3))
    grid[..., 0] = x[None, :]
    grid[..., 1] = y[:, None]
    return grid


@functools.lru_cache(maxsize=8)
def _default_grid(rows: int, cols: int) -> np.ndarray:
    """A read-only cached :func:`marker_grid` at the default pitch."""
    g = marker_grid(rows, cols)
    g.flags.writeable = False
    return g


def _center(center: Any) -> np.ndarray:
    c = _checks.finite_array("center", center)
    if c.shape != (2,):
        raise ValueError(f"center must be an (x, y) pair in m, got shape {c.shape}")
    return c


def _polar(grid: np.ndarray, center: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """In-plane offsets ``(..., rows, cols, 2)`` from ``center`` and their lengths ``(..., rows, cols)``."""
    d = grid[..., :2] - center
    return d, np.hypot(d[..., 0], d[..., 1])


def disc_mask(reference: Any, radius: float, center: Sequence[float] = (0.0, 0.0)) -> np.ndarray:
    """Boolean mask ``(..., rows, cols)`` of the markers within ``radius`` (m) of ``center`` (in-plane).

    Use it as the ``weights`` of :func:`best_fit_rigid_motion` / :func:`slip_cue` to fit only the
    contact patch.  Taught in notebook 01.
    """
    grid = _checks.field("reference", reference)
    radius = _checks.positive("radius", radius)
    _, r = _polar(grid, _center(center))
    return r <= radius * (1.0 + 1e-12)


# ----------------------------------------------------------------------------------------------------
# kinematic deformation fields (teaching models)
# ----------------------------------------------------------------------------------------------------

def _hertz_profile(r: np.ndarray, a: float) -> np.ndarray:
    """``B(r; a)``: Hertz's surface-displacement shape for a contact of radius ``a`` (m^2).

    ``B = (pi / 2) (2 a^2 - r^2)`` inside (``r <= a``) and
    ``B = (2 a^2 - r^2) asin(a / r) + a sqrt(r^2 - a^2)`` outside; continuous with its slope at
    ``r = a``, ``B(0; a) = pi a^2``, decaying like ``4 a^3 / (3 r)``.  ``B(r; 0) = 0``.
    """
    if a <= 0.0:
        return np.zeros_like(r)
    inside = r <= a
    r_out = np.where(inside, a, r)  # keep the outside branch finite where it is not used
    outside = (2 * a * a - r_out**2) * np.arcsin(np.clip(a / r_out, 0.0, 1.0)) + a * np.sqrt(
        np.maximum(r_out**2 - a * a, 0.0))
    return np.where(inside, 0.5 * np.pi * (2 * a * a - r**2), outside)


def hertz_contact_radius(depth: float, radius: float) -> float:
    """Contact radius ``a = sqrt(R d)`` (m) of a sphere of radius ``R`` pressed ``d`` into a half-space.

    Hertz: the surface inside the contact follows the sphere, ``u_z = -(d - r^2 / (2 R))``, and the
    depth is ``d = a^2 / R``.  Taught in notebook 01.
    """
    depth = _checks.non_negative("depth", depth)
    radius = _checks.positive("radius", radius)
    return math.sqrt(radius * depth)


def indentation_field(grid: Any, depth: float, radius: float, center: Sequence[float] = (0.0, 0.0), *,
                      nu: float = 0.5) -> np.ndarray:
    """Displacement field ``(..., rows, cols, 3)`` in m of a spherical indenter pressed into the gel.

    Teaching model: Hertz's frictionless contact of a rigid sphere (radius ``radius`` = R, m) pressed
    ``depth`` = d (m) into an elastic half-space.  The contact radius is ``a = sqrt(R d)``; with
    ``r`` the in-plane distance of the reference marker from ``center`` (x, y in m)

    .. math::

        u_z(r) = -\\frac{d}{\\pi a^2} B(r; a), \\quad
        B = \\tfrac{\\pi}{2}(2a^2 - r^2) \\ (r \\le a), \\quad
        B = (2a^2 - r^2)\\arcsin\\tfrac{a}{r} + a\\sqrt{r^2 - a^2} \\ (r > a),

    so inside the contact ``u_z = -(d - r^2 / (2R))`` (the gel takes the sphere's shape; ``u_z = -d`` at
    the centre) and outside it rises smoothly back to 0 like ``1/r``.  The in-plane part is Hertz's
    radial displacement, ``u_r = -\\frac{2(1-2\\nu)}{3\\pi(1-\\nu)} \\frac{d a}{r}
    [1 - (1 - r^2/a^2)^{3/2}]`` inside and ``[...] = 1`` outside (towards the centre); it vanishes for an
    incompressible gel (``nu = 0.5``, the default; silicone is close to it).

    ``grid`` is a reference marker field ``(..., rows, cols, 3)`` (only x, y are used); the result has its
    shape.  A real gel is a finite layer bonded to a rigid base, so its far field decays faster than the
    half-space's; the FEM of notebook 02 captures that.  Taught in notebook 01.
    """
    grid = _checks.field("grid", grid)
    depth = _checks.non_negative("depth", depth)
    radius = _checks.positive("radius", radius)
    nu = _checks.in_range("nu", nu, 0.0, 0.5)
    c = _center(center)
    u = np.zeros_like(grid)
    if depth == 0.0:
        return u
    a = math.sqrt(radius * depth)
    d_xy, r = _polar(grid, c)
    u[..., 2] = -depth / (np.pi * a * a) * _hertz_profile(r, a)
    if nu < 0.5:
        k = 2.0 * (1.0 - 2.0 * nu) / (3.0 * np.pi * (1.0 - nu))
        rr = np.maximum(r, 1e-300)
        shape = np.where(r < a, 1.0 - np.clip(1.0 - (r / a) ** 2, 0.0, 1.0) ** 1.5, 1.0)
        u_r = -k * depth * a / rr * shape  # u_r -> 0 linearly as r -> 0
        u[..., :2] = (u_r / rr)[..., None] * d_xy
    return u


def shear_field(grid: Any, displacement: Sequence[float], contact_radius: float,
                center: Sequence[float] = (0.0, 0.0), *, stick_ratio: float = 1.0) -> np.ndarray:
    """In-plane displacement field ``(..., rows, cols, 3)`` in m of a contact dragged sideways.

    The object moves the contact patch (radius ``contact_radius`` = a, m, around ``center``) by
    ``displacement`` = (dx, dy) in m.  Teaching model of an elastic half-space (exact in-plane for
    Poisson's ratio 0, where tangential and normal problems are analogous; the weak anisotropy and the
    tangential-normal coupling of the general Cerruti solution are left out):

    * full stick (``stick_ratio = 1``, default): the whole patch moves with the object,
      ``u = d`` for ``r <= a``, and outside it decays like the rigid flat punch,
      ``u = d (2/pi) asin(a / r)``;
    * partial slip (Cattaneo-Mindlin, ``stick_ratio = c / a`` in ``[0, 1)``): only the central stick
      disc ``r <= c`` moves with the object; in the slip annulus ``c < r <= a`` the gel lags behind
      (the object slides over it), ``u = d [B(r; a) - B(r; c)] / (pi (a^2 - c^2))`` with Hertz's
      profile ``B`` (see :func:`indentation_field`).  ``stick_ratio -> 1`` recovers full stick.

    Slip starts at the edge because the full-stick traction is singular there: this is the
    *incipient slip* the slip cue of :func:`slip_cue` detects.  Taught in notebook 01.
    """
    grid = _checks.field("grid", grid)
    disp = _checks.finite_array("displacement", displacement)
    if disp.shape != (2,):
        raise ValueError(f"displacement must be an in-plane (dx, dy) pair in m, got shape {disp.shape}")
    a = _checks.positive("contact_radius", contact_radius)
    s = _checks.in_range("stick_ratio", stick_ratio, 0.0, 1.0)
    _, r = _polar(grid, _center(center))
    if 1.0 - s < 1e-6:  # full stick: the c -> a limit, written out to avoid 0/0
        r_out = np.maximum(r, a)
        g = np.where(r <= a, 1.0, (2.0 / np.pi) * np.arcsin(np.clip(a / r_out, 0.0, 1.0)))
    else:
        c = s * a
        g = (_hertz_profile(r, a) - _hertz_profile(r, c)) / (np.pi * (a * a - c * c))
    u = np.zeros_like(grid)
    u[..., :2] = g[..., None] * disp
    return u


def twist_field(grid: Any, angle: float, contact_radius: float,
                center: Sequence[float] = (0.0, 0.0)) -> np.ndarray:
    """In-plane displacement field ``(..., rows, cols, 3)`` in m of a contact twisted about z.

    The stuck patch ``r <= a`` (``contact_radius`` = a, m, around ``center``) turns rigidly with the
    object by ``angle`` (rad, counter-clockwise seen from +z): ``u = (Rot(angle) - I)(p - center)``,
    an exact rotation, so distances between stuck markers are preserved.  Outside, each marker turns
    about the centre by the smaller angle of a rigid disc twisted on an elastic half-space
    (Reissner-Sagoci):

    .. math:: \\varphi(r) = \\theta \\, \\tfrac{2}{\\pi}
              \\left[\\arcsin\\tfrac{a}{r} - \\tfrac{a}{r}\\sqrt{1 - a^2/r^2}\\right],

    equal to ``angle`` at ``r = a`` and decaying like ``1/r^3`` (displacement like ``1/r^2``, as for
    a point torque).  Taught in notebook 01.
    """
    grid = _checks.field("grid", grid)
    theta = _checks.real("angle", angle)
    a = _checks.positive("contact_radius", contact_radius)
    d, r = _polar(grid, _center(center))
    r_out = np.maximum(r, a)
    q = np.clip(a / r_out, 0.0, 1.0)
    phi = np.where(r <= a, theta, theta * (2.0 / np.pi) * (np.arcsin(q) - q * np.sqrt(1.0 - q * q)))
    cs, sn = np.cos(phi), np.sin(phi)
    u = np.zeros_like(grid)
    u[..., 0] = (cs - 1.0) * d[..., 0] - sn * d[..., 1]
    u[..., 1] = sn * d[..., 0] + (cs - 1.0) * d[..., 1]
    return u


def combined_field(grid: Any, *, depth: float = 0.0, radius: float = 10e-3,
                   shear: Sequence[float] = (0.0, 0.0), twist: float = 0.0,
                   center: Sequence[float] = (0.0, 0.0), contact_radius: float | None = None,
                   stick_ratio: float = 1.0, nu: float = 0.5) -> np.ndarray:
    """Indentation + shear + twist of one contact: the sum of the three fields, ``(..., rows, cols, 3)``.

    For small strains the gel is linear elastic, so the displacements caused by the normal load, the
    tangential load and the torque simply add (superposition).  Our twist is an exact finite rotation
    and the indentation's radial part is not rotated with it, so the sum is exact only to first order
    in the strains; at the sub-millimetre displacements of a gentle grasp the difference is
    negligible.  ``contact_radius`` defaults to the Hertz radius ``sqrt(radius * depth)``; it must be
    given when ``depth`` is 0 but a shear or twist is asked for.  Taught in notebook 01 (the slider).
    """
    grid = _checks.field("grid", grid)
    depth = _checks.non_negative("depth", depth)
    radius = _checks.positive("radius", radius)
    shear_v = _checks.finite_array("shear", shear)
    if shear_v.shape != (2,):
        raise ValueError(f"shear must be an in-plane (dx, dy) pair in m, got shape {shear_v.shape}")
    twist = _checks.real("twist", twist)
    if contact_radius is None:
        contact_radius = math.sqrt(radius * depth)
        if contact_radius == 0.0 and (np.any(shear_v != 0.0) or twist != 0.0):
            raise ValueError("contact_radius must be given (> 0) when depth is 0 and shear or twist is set")
    u = indentation_field(grid, depth, radius, center, nu=nu)
    if np.any(shear_v != 0.0):
        u = u + shear_field(grid, shear_v, contact_radius, center, stick_ratio=stick_ratio)
    if twist != 0.0:
        u = u + twist_field(grid, twist, contact_radius, center)
    return u


# ----------------------------------------------------------------------------------------------------
# measurement noise
# ----------------------------------------------------------------------------------------------------

def add_noise(field: Any, sigma: float | Sequence[float], seed: Any) -> np.ndarray:
    """``field`` plus independent Gaussian noise of standard deviation ``sigma`` (m), a new array.

    ``field`` is a marker field ``(..., rows, cols, 3)`` (positions or displacements); ``sigma`` is one
    value for all axes or three per-axis values ``(sx, sy, sz)`` (stereo depth is usually noisier than
    the in-plane coordinates).  ``seed`` is an int or a ``numpy.random.Generator``; the same seed gives
    bit-identical noise on the same machine and numpy version (numpy's ``Generator`` stream scaled
    and added elementwise: no BLAS product is involved).  Taught in notebook 01.
    """
    f = _checks.field("field", field)
    if np.ndim(sigma) == 0:
        s = np.full(3, _checks.non_negative("sigma", sigma))
    else:
        s = _checks.finite_array("sigma", sigma)
        if s.shape != (3,):
            raise ValueError(f"sigma must be a scalar or a per-axis (3,) array, got shape {s.shape}")
        if np.any(s < 0):
            raise ValueError(f"sigma must be >= 0 on every axis, got {s.tolist()}")
    gen = _checks.rng(seed)
    return f + gen.standard_normal(f.shape) * s


# ----------------------------------------------------------------------------------------------------
# rigid motion and the slip cue
# ----------------------------------------------------------------------------------------------------

def _points(name: str, value: Any) -> tuple[np.ndarray, bool]:
    """A point set ``(N, 3)`` or a marker field ``(..., rows, cols, 3)`` flattened to ``(..., M, 3)``."""
    arr = _checks.finite_array(name, value)
    if arr.ndim == 2 and arr.shape[-1] == 3:
        return arr, False
    arr = _checks.field(name, arr)
    return arr.reshape(arr.shape[:-3] + (arr.shape[-3] * arr.shape[-2], 3)), True


def _weights(weights: Any, m: int, field_shape: tuple[int, int] | None) -> np.ndarray:
    """Validated weights ``(..., M)`` (all ones when ``weights`` is None)."""
    if weights is None:
        return np.ones((m,))
    w = _checks.finite_array("weights", np.asarray(weights, dtype=float))
    if field_shape is not None:
        if w.ndim < 2 or w.shape[-2:] != field_shape:
            raise ValueError(f"weights must have shape (..., {field_shape[0]}, {field_shape[1]}), got {w.shape}")
        w = w.reshape(w.shape[:-2] + (m,))
    elif w.shape != (m,):
        raise ValueError(f"weights must have shape ({m},), got {w.shape}")
    if np.any(w < 0):
        raise ValueError("weights must be >= 0")
    if np.any(w.sum(axis=-1) <= 0):
        raise ValueError("weights must have a positive sum (at least one marker with weight > 0)")
    return w


def _prepare(reference: Any, deformed: Any, weights: Any):
    """Flattened, broadcast ``p, q (..., M, 3)``, weights ``(..., M)`` and the field shape (or None)."""
    p, is_field = _points("reference", reference)
    q, is_field_q = _points("deformed", deformed)
    shape_p, shape_q = np.shape(reference), np.shape(deformed)
    same = is_field == is_field_q and (shape_p[-3:] == shape_q[-3:] if is_field else shape_p == shape_q)
    if not same:
        raise ValueError(f"reference and deformed must hold the same markers, got shapes {shape_p} and {shape_q}")
    field_shape = tuple(shape_p[-3:-1]) if is_field else None
    m = p.shape[-2]
    w = _weights(weights, m, field_shape)
    try:
        batch = np.broadcast_shapes(p.shape[:-2], q.shape[:-2], w.shape[:-1])
    except ValueError:
        raise ValueError(f"the batch shapes of reference {shape_p}, deformed {shape_q} and weights "
                         f"{np.shape(weights)} do not broadcast") from None
    p = np.broadcast_to(p, batch + (m, 3))
    q = np.broadcast_to(q, batch + (m, 3))
    w = np.broadcast_to(w, batch + (m,))
    return p, q, w, field_shape


def _kabsch(p: np.ndarray, q: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    wn = w / w.sum(axis=-1, keepdims=True)
    pc = np.einsum("...m,...mi->...i", wn, p)
    qc = np.einsum("...m,...mi->...i", wn, q)
    h = np.einsum("...m,...mi,...mj->...ij", wn, p - pc[..., None, :], q - qc[..., None, :])
    u, s, vt = np.linalg.svd(h)
    scale = np.maximum(s[..., 0], np.finfo(float).tiny)
    if np.any(s[..., 1] <= 1e-12 * scale):
        raise ValueError("the rigid motion is not determined: the weighted markers must include at "
                         "least 3 points that are not on one line")
    v = np.swapaxes(vt, -1, -2)
    ut = np.swapaxes(u, -1, -2)
    det = np.linalg.det(v @ ut)
    d = np.ones(s.shape)
    d[..., 2] = np.where(det < 0, -1.0, 1.0)  # the reflection guard: det(R) = +1
    rot = (v * d[..., None, :]) @ ut
    t = qc - np.einsum("...ij,...j->...i", rot, pc)
    return rot, t


def best_fit_rigid_motion(reference: Any, deformed: Any, weights: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """The rotation ``R`` (..., 3, 3) and translation ``t`` (..., 3) that best map reference onto deformed.

    Minimises ``sum_m w_m |R p_m + t - q_m|^2`` over rotations (``det R = +1``) and translations
    (Kabsch / Umeyama): subtract the weighted centroids ``p_c``, ``q_c``, form the 3 x 3 covariance
    ``H = sum_m w_m (p_m - p_c)(q_m - q_c)^T = U S V^T``, take ``R = V diag(1, 1, det(V U^T)) U^T``
    (the last factor is the reflection guard: without it a noisy or flat marker set can yield a mirror
    image) and ``t = q_c - R p_c``.

    ``reference`` and ``deformed`` are marker fields ``(..., rows, cols, 3)`` with broadcastable batch
    shapes, or two ``(N, 3)`` point sets; ``weights`` (``(..., rows, cols)`` or ``(N,)``, >= 0, e.g. a
    boolean contact mask from :func:`disc_mask`) selects the markers to fit.  The flat undeformed grid
    (all z = 0) is fine: three non-collinear markers determine a rigid motion.  Taught in notebook 01.
    """
    p, q, w, _ = _prepare(reference, deformed, weights)
    return _kabsch(p, q, w)


def apply_rigid_motion(rotation: Any, translation: Any, points: Any) -> np.ndarray:
    """``R p + t`` for every point of ``points`` (``(..., rows, cols, 3)`` or ``(N, 3)``), same shape.

    ``rotation`` is ``(3, 3)`` (or a batch ``(..., 3, 3)`` matching a batch of fields) and
    ``translation`` ``(3,)`` (or ``(..., 3)``).  Taught in notebook 01.
    """
    rot = _checks.finite_array("rotation", rotation, shape_tail=(3, 3))
    t = _checks.finite_array("translation", translation, shape_tail=(3,))
    pts = _checks.finite_array("points", points, shape_tail=(3,))
    if pts.ndim >= 3:  # a field: rotate over its (rows, cols)
        return np.einsum("...ij,...rcj->...rci", rot, pts) + t[..., None, None, :]
    return pts @ np.swapaxes(rot, -1, -2) + t


def remove_rigid_motion(reference: Any, deformed: Any, weights: Any = None) -> np.ndarray:
    """The residual ``deformed - (R reference + t)`` after removing the best-fit rigid motion.

    Same shape as the (broadcast) inputs: a field ``(..., rows, cols, 3)`` or ``(N, 3)`` in m.  The fit
    uses ``weights`` (see :func:`best_fit_rigid_motion`); the residual is returned for every marker.
    Taught in notebook 01.
    """
    p, q, w, field_shape = _prepare(reference, deformed, weights)
    rot, t = _kabsch(p, q, w)
    res = q - (np.einsum("...ij,...mj->...mi", rot, p) + t[..., None, :])
    if field_shape is not None:
        res = res.reshape(res.shape[:-2] + field_shape + (3,))
    return res


def slip_cue(reference: Any, deformed: Any, weights: Any = None) -> np.ndarray | float:
    """The simplest slip cue: weighted RMS (m) of the marker motion that no rigid motion explains.

    Under full stick the contact patch moves as one rigid body together with the object, so between a
    frame taken at the start of loading (``reference``, e.g. just after the preload) and a later one
    (``deformed``) the patch's markers are related by a rotation and a translation and the residual
    after :func:`remove_rigid_motion` is zero (up to noise).  When slip begins at the edge of the contact
    (incipient slip, Cattaneo-Mindlin), the edge markers lag behind the stuck centre: the field is no
    longer rigid and the residual grows.  Fit only the contact patch (``weights`` = contact mask); the
    free gel outside the contact deforms non-rigidly even under full stick.

    ``sqrt(sum_m w_m |r_m|^2 / sum_m w_m)`` over the weighted markers; a float for one pair of fields,
    an array of the batch shape otherwise.  Taught in notebook 01.

    Validity on the simulated sensor (:mod:`gentlegrasp_min.study.validity`, 3 µm marker noise): the
    cue measures the slip annulus's *displacement*, which grows with the contact, so at a fixed
    ``Q / (mu P)`` it grows with the grip: near stick (0.1) it is the noise of two frames, 7-9 µm, at
    2 N and 20-30 µm at the top of the valid grip range; at 0.9 it is at least 3.3 times its 0.1
    value at the same grip (25-360 µm).  A fixed threshold therefore fires at a smaller
    ``Q / (mu P)`` on a firmer grasp.
    """
    p, q, w, _ = _prepare(reference, deformed, weights)
    rot, t = _kabsch(p, q, w)
    res = q - (np.einsum("...ij,...mj->...mi", rot, p) + t[..., None, :])
    value = np.sqrt(np.einsum("...m,...m->...", w, np.einsum("...mi,...mi->...m", res, res)) / w.sum(axis=-1))
    return float(value) if value.ndim == 0 else value


# ----------------------------------------------------------------------------------------------------
# resultants
# ----------------------------------------------------------------------------------------------------

def resultant_force(forces: Any) -> np.ndarray:
    """Sum of the nodal forces over all markers: ``(..., rows, cols, 3) -> (..., 3)``, in N.

    The paper's integral over the contact surface S becomes a sum over markers.  Forces are exerted by
    the object on the gel, so pressing gives a negative z component.  Taught in notebook 01.
    """
    f = _checks.field("forces", forces)
    return f.sum(axis=(-3, -2))


def resultant_moment(forces: Any, positions: Any) -> np.ndarray:
    """Moment of the nodal forces about the sensor origin, ``sum_m p_m x f_m``: ``(..., 3)`` in N m.

    ``forces`` (N) and ``positions`` (m, the points where they act: the deformed marker positions) are
    marker fields ``(..., rows, cols, 3)`` with broadcastable batch shapes.  Taught in notebook 01.
    """
    f = _checks.field("forces", forces)
    p = _checks.field("positions", positions)
    if f.shape[-3:] != p.shape[-3:]:
        raise ValueError(f"forces and positions must be fields of the same grid, got {f.shape} and {p.shape}")
    try:
        np.broadcast_shapes(f.shape, p.shape)
    except ValueError:
        raise ValueError(f"forces {f.shape} and positions {p.shape} batch shapes do not broadcast") from None
    return _moment_sum(f, p)


def _moment_sum(f: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``sum_m p_m x f_m`` over the (rows, cols) axes, written out (faster than ``np.cross``)."""
    px, py, pz = p[..., 0], p[..., 1], p[..., 2]
    fx, fy, fz = f[..., 0], f[..., 1], f[..., 2]
    return np.stack([(py * fz - pz * fy).sum(axis=(-2, -1)), (pz * fx - px * fz).sum(axis=(-2, -1)),
                     (px * fy - py * fx).sum(axis=(-2, -1))], axis=-1)


# ----------------------------------------------------------------------------------------------------
# Frame: one camera frame, as the sensor (or our simulator) delivers it
# ----------------------------------------------------------------------------------------------------

# ----------------------------------------------------------------------------------------------------
# the Tac3D SDK's marker order
# ----------------------------------------------------------------------------------------------------

def sdk_to_grid(points: Any, rows: int = ROWS, cols: int = COLS) -> np.ndarray:
    """SDK-ordered marker data ``(..., rows*cols, C)`` -> the package's grid ``(..., rows, cols, C)``.

    The SDK's marker ``m`` sits at row ``m // cols`` and column ``m % cols`` of a grid whose rows run
    towards -y and columns towards -x (measured on the SDK's recordings, :mod:`gentlegrasp_min.study.tac3d`;
    ``PyTac3D.Analyzer.points2matrix`` reshapes to ``(ny, nx)``); the package's grid runs towards +y
    and +x, so both axes are reversed (a relabelling of markers, not a change of coordinates).
    """
    rows = _checks.integer("rows", rows, minimum=1)
    cols = _checks.integer("cols", cols, minimum=1)
    arr = np.asarray(points)
    if arr.ndim < 2 or arr.shape[-2] != rows * cols:
        raise ValueError(f"points must have shape (..., {rows * cols}, C) for a {rows} x {cols} sensor, "
                         f"got {arr.shape}")
    grid = arr.reshape(arr.shape[:-2] + (rows, cols, arr.shape[-1]))
    return np.ascontiguousarray(grid[..., ::-1, ::-1, :])


def grid_to_sdk(grid: Any) -> np.ndarray:
    """The inverse of :func:`sdk_to_grid`: ``(..., rows, cols, C)`` -> ``(..., rows*cols, C)`` in SDK order."""
    arr = np.asarray(grid)
    if arr.ndim < 3:
        raise ValueError(f"grid must have shape (..., rows, cols, C), got {arr.shape}")
    flipped = arr[..., ::-1, ::-1, :]
    return np.ascontiguousarray(flipped.reshape(arr.shape[:-3] + (arr.shape[-3] * arr.shape[-2], arr.shape[-1])))


_UNITS = ("SI", "sdk")


def _units(units: str) -> float:
    if units not in _UNITS:
        raise ValueError(f"units must be one of {_UNITS}, got {units!r}")
    return 1.0e3 if units == "sdk" else 1.0


def _frozen_copy(arr: np.ndarray) -> np.ndarray:
    out = np.array(arr, dtype=np.float64, copy=True)
    out.flags.writeable = False
    return out


@dataclass(frozen=True, eq=False)
class Frame:
    """One tactile frame: marker positions, displacements, nodal forces and their resultants (SI).

    Attributes
    ----------
    index : int
        Frame number (the camera runs at 30 Hz, so ``time ~ index / 30``).
    time : float
        Time in s.
    positions : (rows, cols, 3) array
        Deformed marker positions in m (reference + displacement).
    displacements : (rows, cols, 3) array
        Marker displacements from the unloaded gel, m.
    forces : (rows, cols, 3) array
        Nodal forces by the object on the gel, N (pressing: ``f_z < 0``).
    resultant_force : (3,) array
        Sum of ``forces``, N.
    resultant_moment : (3,) array
        Moment of ``forces`` about the sensor origin, N m.

    Arrays are copied and made read-only on construction.  Build frames with :meth:`from_fields`, which
    computes positions and resultants; :meth:`to_tac3d_dict` / :meth:`from_tac3d_dict` convert to and
    from the dictionary layout of the Tac3D SDK so course code transfers to the real sensor.
    Taught in notebook 01; produced by the simulator (notebook 04).
    """

    index: int
    time: float
    positions: np.ndarray
    displacements: np.ndarray
    forces: np.ndarray
    resultant_force: np.ndarray
    resultant_moment: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "index", _checks.integer("index", self.index, minimum=0))
        object.__setattr__(self, "time", _checks.non_negative("time", self.time))
        shape = None
        for name in ("positions", "displacements", "forces"):
            arr = _checks.field(name, getattr(self, name))
            if arr.ndim != 3:
                raise ValueError(f"{name} must be one frame's field (rows, cols, 3), got shape {arr.shape}")
            if shape is not None and arr.shape != shape:
                raise ValueError(f"{name} must have the shape of positions {shape}, got {arr.shape}")
            shape = arr.shape
            object.__setattr__(self, name, _frozen_copy(arr))
        for name in ("resultant_force", "resultant_moment"):
            arr = _checks.finite_array(name, getattr(self, name))
            if arr.shape != (3,):
                raise ValueError(f"{name} must have shape (3,), got {arr.shape}")
            object.__setattr__(self, name, _frozen_copy(arr))

    @property
    def rows(self) -> int:
        return self.positions.shape[0]

    @property
    def cols(self) -> int:
        return self.positions.shape[1]

    @property
    def reference(self) -> np.ndarray:
        """Undeformed marker positions ``positions - displacements``, (rows, cols, 3) in m."""
        return self.positions - self.displacements

    @classmethod
    def from_fields(cls, displacements: Any, forces: Any, *, reference: Any = None, time: float = 0.0,
                    index: int = 0) -> "Frame":
        """A frame from a displacement field and a force field, both ``(rows, cols, 3)`` (m, N).

        ``reference`` is the undeformed grid (default: :func:`marker_grid` of the same size at the
        default pitch); positions are ``reference + displacements`` and the resultants are computed
        with :func:`resultant_force` and :func:`resultant_moment` (about the origin, at the deformed
        positions).
        """
        u = _checks.field("displacements", displacements)
        if u.ndim != 3:
            raise ValueError(f"displacements must be one frame's field (rows, cols, 3), got shape {u.shape}")
        f = _checks.field("forces", forces)
        if f.shape != u.shape:
            raise ValueError(f"forces must have the shape of displacements {u.shape}, got {f.shape}")
        ref = _default_grid(u.shape[0], u.shape[1]) if reference is None else _checks.field("reference", reference)
        if ref.shape != u.shape:
            raise ValueError(f"reference must have the shape of displacements {u.shape}, got {ref.shape}")
        pos = ref + u
        return cls(index=index, time=time, positions=pos, displacements=u, forces=f,
                   resultant_force=f.sum(axis=(0, 1)), resultant_moment=_moment_sum(f, pos))

    def to_tac3d_dict(self, units: str = "SI") -> dict[str, Any]:
        """This frame in the layout of the Tac3D SDK's frame dictionary.

        Keys: ``"3D_Positions"``, ``"3D_Displacements"``, ``"3D_Forces"`` as ``(rows*cols, 3)`` arrays,
        ``"3D_ResultantForce"`` and ``"3D_ResultantMoment"`` as ``(1, 3)`` arrays, plus the SDK's
        metadata ``"index"``, ``"SN"`` (:data:`SIM_SERIAL`) and ``"sendTimestamp"`` (our ``time``, s).
        ``3D_Positions`` are the deformed positions.  All arrays are fresh copies.

        ``units="SI"`` (default): m, N and N m, markers flattened in the package's order
        (``m = row*cols + col``, rows along +y, columns along +x).

        ``units="sdk"``: exactly what the real SDK delivers (measured on its recordings,
        :mod:`gentlegrasp_min.study.tac3d`): lengths in mm, forces in N, the moment in N mm, and the markers
        in the SDK's order (:func:`grid_to_sdk`: rows towards -y, columns towards -x), so code written
        against a simulated dictionary runs unchanged on the sensor's.
        """
        k = _units(units)
        n = self.rows * self.cols
        flat = grid_to_sdk if units == "sdk" else (lambda a: np.array(a).reshape(n, 3))
        return {
            "SN": SIM_SERIAL,
            "index": self.index,
            "sendTimestamp": self.time,
            "3D_Positions": flat(self.positions * k),
            "3D_Displacements": flat(self.displacements * k),
            "3D_Forces": flat(self.forces),
            "3D_ResultantForce": np.array(self.resultant_force).reshape(1, 3),
            "3D_ResultantMoment": (self.resultant_moment * k).reshape(1, 3),
        }

    @classmethod
    def from_tac3d_dict(cls, d: dict[str, Any], *, rows: int = ROWS, cols: int = COLS,
                        units: str = "SI") -> "Frame":
        """The inverse of :meth:`to_tac3d_dict`: a frame from an SDK-style dictionary.

        Needs the five ``3D_*`` keys; ``"index"`` (default 0) and ``"sendTimestamp"`` (s, default 0.0)
        are used if present.  ``rows``/``cols`` give the grid (default 20 x 20); ``units`` says whether
        ``d`` is in the package's layout (``"SI"``: m, N m, package marker order) or the SDK's
        (``"sdk"``: mm, N mm, SDK marker order, as a real sensor's frame).  Resultants are taken from
        the dictionary as they are (the real sensor computes its own).
        """
        if not isinstance(d, dict):
            raise TypeError(f"d must be a dict with the Tac3D keys, got {type(d).__name__}")
        missing = [key for key in TAC3D_KEYS if key not in d]
        if missing:
            raise ValueError(f"d is missing the Tac3D keys {missing}")
        rows = _checks.integer("rows", rows, minimum=1)
        cols = _checks.integer("cols", cols, minimum=1)
        k = _units(units)
        n = rows * cols
        arrays = {}
        for key in TAC3D_KEYS[:3]:
            arr = _checks.finite_array(key, d[key])
            if arr.shape != (n, 3):
                raise ValueError(f"{key} must have shape ({n}, 3) for a {rows} x {cols} grid, got {arr.shape}")
            arrays[key] = sdk_to_grid(arr, rows, cols) if units == "sdk" else arr.reshape(rows, cols, 3)
        resultants = {}
        for key in TAC3D_KEYS[3:]:
            arr = _checks.finite_array(key, d[key])
            if arr.size != 3:
                raise ValueError(f"{key} must have 3 components (shape (1, 3)), got shape {arr.shape}")
            resultants[key] = arr.reshape(3)
        index = d.get("index", 0)
        index = int(index) if isinstance(index, np.integer) else index
        return cls(index=index, time=d.get("sendTimestamp", 0.0),
                   positions=arrays["3D_Positions"] / k, displacements=arrays["3D_Displacements"] / k,
                   forces=arrays["3D_Forces"], resultant_force=resultants["3D_ResultantForce"],
                   resultant_moment=resultants["3D_ResultantMoment"] / k)


def stack_frames(frames: Iterable[Frame]) -> dict[str, np.ndarray]:
    """Batch a sequence of frames: ``{"index": (T,), "time": (T,), "positions": (T, rows, cols, 3),
    "displacements", "forces", "resultant_force": (T, 3), "resultant_moment": (T, 3)}``.

    All frames must share one grid.  Taught in notebook 01; used by the simulator and the demos.
    """
    frames = list(frames)
    if not frames:
        raise ValueError("frames must contain at least one Frame")
    for i, fr in enumerate(frames):
        if not isinstance(fr, Frame):
            raise TypeError(f"frames[{i}] must be a Frame, got {type(fr).__name__}")
        if fr.positions.shape != frames[0].positions.shape:
            raise ValueError(f"frames[{i}] has grid {fr.positions.shape[:2]}, expected "
                             f"{frames[0].positions.shape[:2]}")
    out: dict[str, np.ndarray] = {
        "index": np.array([fr.index for fr in frames], dtype=np.int64),
        "time": np.array([fr.time for fr in frames], dtype=np.float64),
    }
    for name in ("positions", "displacements", "forces", "resultant_force", "resultant_moment"):
        out[name] = np.stack([getattr(fr, name) for fr in frames])
    return out


# ----------------------------------------------------------------------------------------------------
# pictures
# ----------------------------------------------------------------------------------------------------

def _one_field(name: str, value: Any) -> np.ndarray:
    arr = _checks.field(name, value)
    if arr.ndim != 3:
        raise ValueError(f"{name} must be one field (rows, cols, 3) to draw, got shape {arr.shape}")
    return arr


def plot_quiver(field: Any, reference: Any = None, ax: Any = None, scale: float | None = None,
                title: str | None = None, colorbar: bool = True):
    """Draw a displacement field: in-plane arrows at the reference markers, coloured by ``u_z``.

    ``field`` is ``(rows, cols, 3)`` in m, ``reference`` the undeformed grid (default
    :func:`marker_grid` of that size).  Axes are labelled in mm.  ``scale`` magnifies the arrows
    (default: the longest arrow is 1.5 marker pitches); the factor is shown in the title.
    Markers are coloured by ``u_z`` in mm (blue = pressed into the gel, red = raised).  Returns the axes.  Taught in notebook 01.
    """

    u = _one_field("field", field)
    ref = marker_grid(u.shape[0], u.shape[1]) if reference is None else _one_field("reference", reference)
    if ref.shape != u.shape:
        raise ValueError(f"reference must have the shape of field {u.shape}, got {ref.shape}")
    if ax is None:
        _, ax = plotstyle.subplots(figsize=(5, 4.5))
    x, y = ref[..., 0] * 1e3, ref[..., 1] * 1e3
    ux, uy, uz = u[..., 0] * 1e3, u[..., 1] * 1e3, u[..., 2] * 1e3
    longest = float(np.max(np.hypot(ux, uy)))
    if scale is None:
        span = max(np.ptp(x), np.ptp(y))
        pitch = span / max(max(u.shape[0], u.shape[1]) - 1, 1) if span > 0 else 1.0
        scale = 1.5 * pitch / longest if longest > 0 else 1.0
    scale = _checks.positive("scale", scale)
    cmap, norm = plotstyle.diverging(uz, vmax=float(np.max(np.abs(uz))) or 1e-9)   # u_z = 0 is white
    sc = ax.scatter(x, y, c=uz, cmap=cmap, norm=norm, s=14, zorder=2)
    ax.quiver(x, y, ux * scale, uy * scale, angles="xy", scale_units="xy", scale=1.0, width=0.004,
              color="k", zorder=3)
    if colorbar:
        ax.figure.colorbar(sc, ax=ax, label="$u_z$ (mm)", shrink=0.85)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    # broken at spaces to the panel's width (its colour bar has taken its share), not run under the bar
    ax.set_title(plotstyle.wrap(title if title is not None else f"in-plane displacement (arrows x{scale:.3g})",
                                ax))
    return ax


def plot_surface(positions: Any, ax: Any = None, title: str | None = None, z_exaggeration: float = 1.0):
    """3D surface of marker positions ``(rows, cols, 3)`` (m), drawn in mm and coloured by height.

    ``z_exaggeration`` stretches z for visibility (noted on the z label).  ``ax`` must be a 3D axes
    (``projection="3d"``); one is created if omitted.  Returns the axes.  Taught in notebook 01.
    """
    import matplotlib.pyplot as plt

    p = _one_field("positions", positions)
    k = _checks.positive("z_exaggeration", z_exaggeration)
    if ax is None:
        plotstyle.use()
        fig = plt.figure(figsize=(5.5, 4.5))
        ax = fig.add_subplot(projection="3d")
    elif not hasattr(ax, "plot_surface"):
        raise TypeError("ax must be a 3D axes (created with projection='3d')")
    x, y, z = p[..., 0] * 1e3, p[..., 1] * 1e3, p[..., 2] * 1e3 * k
    ax.plot_surface(x, y, z, cmap="viridis", linewidth=0.2, edgecolor="k", antialiased=True)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)" if k == 1.0 else f"z (mm, x{k:g})")
    if title is not None:
        ax.set_title(title)
    return ax


def plot_deformation(field: Any, reference: Any = None, *, scale: float | None = None,
                     z_exaggeration: float = 5.0, heat: str = "norm", title: str | None = None,
                     quiver_title: str | None = None):
    """Three views of one displacement field ``(rows, cols, 3)`` (m) in a figure the width of the
    notebook column: the in-plane arrows coloured by ``u_z`` (:func:`plot_quiver`, ``scale`` as
    there), the deformed surface in 3-D (:func:`plot_surface`, z stretched by ``z_exaggeration``) and
    a heat map (:func:`plot_heatmap`) of ``|u|`` (``heat="norm"``) or of ``u_z`` centred on zero
    (``heat="uz"``), in mm.  The layout does not depend on the field (fixed label pads, constrained
    layout), so a slider that redraws it never prints one panel's labels over another's.  ``title``
    goes over the 3-D panel, ``quiver_title`` over the arrows.  Returns the figure.  Used by
    notebook 01's cells and its slider."""
    import matplotlib.pyplot as plt

    u = _one_field("field", field)
    ref = marker_grid(u.shape[0], u.shape[1]) if reference is None else _one_field("reference", reference)
    if ref.shape != u.shape:
        raise ValueError(f"reference must have the shape of field {u.shape}, got {ref.shape}")
    if heat not in ("norm", "uz"):
        raise ValueError(f"heat must be 'norm' or 'uz', got {heat!r}")
    plotstyle.use()
    fig = plt.figure(figsize=(plotstyle.COLUMN_IN, 3.5), layout="constrained")
    fig.get_layout_engine().set(w_pad=0.1, wspace=0.12)
    gs = fig.add_gridspec(1, 3, width_ratios=(1.0, 1.25, 1.0))
    plot_quiver(u, ref, ax=fig.add_subplot(gs[0]), scale=scale, title=quiver_title)
    ax3 = fig.add_subplot(gs[1], projection="3d")
    plot_surface(ref + u, ax=ax3, title=title, z_exaggeration=z_exaggeration)
    # fixed pads, so the labels keep their place whatever the tick labels of this field are
    ax3.xaxis.labelpad = ax3.yaxis.labelpad = 2
    ax3.zaxis.labelpad = 6
    ax3.tick_params(pad=1)
    ax3.set_box_aspect(None, zoom=0.82)    # room for the z label inside the panel
    if heat == "norm":
        plot_heatmap(np.linalg.norm(u, axis=-1) * 1e3, reference=ref, ax=fig.add_subplot(gs[2]), title="|u|",
                     label="mm", vmin=0.0)
    else:
        plot_heatmap(u[..., 2] * 1e3, reference=ref, ax=fig.add_subplot(gs[2]), title="$u_z$", label="mm",
                     symmetric=True)
    return fig


def plot_heatmap(values: Any, ax: Any = None, title: str | None = None, reference: Any = None,
                 label: str | None = None, cmap: str | None = None, symmetric: bool | None = None,
                 vmin: float | None = None, vmax: float | None = None):
    """Heat map of one value per marker, ``values`` of shape ``(rows, cols)``, on the pad in mm.

    Row 0 is drawn at the bottom (smallest y), as in the sensor frame.  ``reference`` (default: the
    default-pitch :func:`marker_grid`) sets the extent; ``label`` names the colour bar;
    ``symmetric=True`` centres the colour scale on 0 (:func:`plotstyle.diverging`: 0 is white, the
    colour map defaults to ``"RdBu_r"``), the default ``None`` does so for a field of both signs unless
    ``vmin``/``vmax`` are given; ``vmin``/``vmax`` fix the scale (e.g. to share one between panels;
    with ``symmetric`` only ``vmax`` counts, the scale is ``-vmax .. vmax``).  ``cmap`` defaults to
    ``"viridis"`` for an unsigned field.  Returns the axes.  Taught in notebook 01.
    """

    v = _checks.finite_array("values", values, ndim=2)
    rows, cols = v.shape
    ref = marker_grid(rows, cols) if reference is None else _one_field("reference", reference)
    if ref.shape[:2] != v.shape:
        raise ValueError(f"reference must be a ({rows}, {cols}, 3) grid, got {ref.shape}")
    if ax is None:
        _, ax = plotstyle.subplots(figsize=(5, 4.5))
    x, y = ref[..., 0] * 1e3, ref[..., 1] * 1e3
    dx = (x[0, -1] - x[0, 0]) / max(cols - 1, 1) if cols > 1 else 1.0
    dy = (y[-1, 0] - y[0, 0]) / max(rows - 1, 1) if rows > 1 else 1.0
    extent = (x[0, 0] - dx / 2, x[0, -1] + dx / 2, y[0, 0] - dy / 2, y[-1, 0] + dy / 2)
    if symmetric is None:
        symmetric = vmin is None and vmax is None and float(v.min()) < 0.0 < float(v.max())
    kw = {}
    if symmetric:
        lim = _checks.positive("vmax", vmax) if vmax is not None else float(np.max(np.abs(v))) or 1e-12
        cmap, kw["norm"] = plotstyle.diverging(vmax=lim, cmap=cmap or "RdBu_r")
    else:
        cmap = cmap or "viridis"
        if vmin is not None:
            kw["vmin"] = _checks.real("vmin", vmin)
        if vmax is not None:
            kw["vmax"] = _checks.real("vmax", vmax)
    im = ax.imshow(v, origin="lower", extent=extent, cmap=cmap, interpolation="nearest", **kw)
    ax.figure.colorbar(im, ax=ax, label=label or "", shrink=0.85)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    if title is not None:
        ax.set_title(title)
    return ax


__all__ = [
    "ROWS", "COLS", "PITCH", "FRAME_RATE", "TAC3D_KEYS", "SIM_SERIAL",
    "marker_grid", "disc_mask", "hertz_contact_radius", "indentation_field", "shear_field",
    "twist_field", "combined_field", "add_noise", "best_fit_rigid_motion", "apply_rigid_motion",
    "remove_rigid_motion", "slip_cue", "resultant_force", "resultant_moment", "Frame", "stack_frames",
    "plot_quiver", "plot_surface", "plot_heatmap", "plot_deformation",
]
