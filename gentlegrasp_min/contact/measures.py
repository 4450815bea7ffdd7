"""Contact measures of the paper's section II-B, eqs. 1-11, on a marker field.

Taught in ``notebooks/03_contact_factor.ipynb``.

The paper writes integrals over the contact surface S; here the forces are *nodal* forces (N) at the
markers, each already the integral of the traction over the marker's cell, so every ``∫_S … dA``
becomes a sum over markers.

Sign conventions
----------------
The package's forces are exerted **by the object on the gel** (a pressing contact has ``f_z < 0``) and
the unit normals point out of the gel (``+z`` on the flat pad).  The paper's signs are not mutually
consistent:

* eqs. 2-3 put a minus sign on both components, ``f_n = -(f·n)n`` and ``f_t = -f + (f·n)n``, so that
  ``f_n + f_t = -f`` (the reaction on the object), while eqs. 9-10 use the same components without it;
* eqs. 6-7 carry the same minus sign, so ``F_n + F_t = -∫ f dA``, but eq. 11 states
  ``∫ (f·z) dA = (F_n + F_t)·z`` — with eqs. 6-7 as printed the two sides of eq. 11 have opposite
  signs;
* with the forces on the gel, ``∫ (f·z) dA`` of eq. 11 is negative for a pressing grasp, whereas a
  grasp force is a positive number.

Everything the method uses — eq. 4, eqs. 8-10, eq. 12 and eq. 15 — depends only on **magnitudes**, so
the package drops the minus signs and works with magnitudes:

* :func:`decompose` returns the orthogonal split ``f = f_n + f_t`` of the given force;
* :func:`resultant_forces` (eqs. 6-7) returns ``F_n + F_t = Σ f``;
* :func:`grasp_force` (eq. 11) returns ``-Σ f_z``, positive when the object presses on the gel.

Shapes: a field is ``(..., rows, cols, 3)``; batch dimensions in front broadcast between ``forces`` and
``points``; per-frame results have the batch shape (a Python float for a single frame).
"""

from __future__ import annotations

import numpy as np

from .._checks import field, positive
from .kernels import mer_sums, normals_and_norm, scalar_or_array

__all__ = ["surface_normals", "decompose", "mer_forces", "contact_factor", "grasp_force",
           "average_normal", "resultant_forces", "local_friction_ratio"]


def _broadcast_fields(forces: np.ndarray, points: np.ndarray) -> None:
    if forces.shape[-3:] != points.shape[-3:]:
        raise ValueError(f"forces and points must be fields on the same grid, got shapes "
                         f"{forces.shape} and {points.shape}")
    try:
        np.broadcast_shapes(forces.shape, points.shape)
    except ValueError:
        raise ValueError(f"the batch shapes of forces {forces.shape} and points {points.shape} do "
                         "not broadcast") from None


def surface_normals(points) -> np.ndarray:
    """Unit outward normals of a (deformed) marker surface, eq. 1.

    Parameters
    ----------
    points : array ``(..., rows, cols, 3)``, m
        Marker positions (reference grid plus displacement), rows along y, cols along x;
        ``rows, cols >= 2``.

    Returns
    -------
    array ``(..., rows, cols, 3)``
        Unit normals ``n = t_x × t_y / |t_x × t_y|`` where ``t_x = ∂p/∂col`` and ``t_y = ∂p/∂row`` are
        the tangents along the grid (central differences inside, one-sided at the borders).  For a
        surface ``z = h(x, y)`` this is eq. 1's ``∇S/|∇S|`` with ``S = z - h``, i.e. ``(-h_x, -h_y, 1)``
        normalised; on the flat undeformed pad it is ``+z``.

    Raises ValueError for a field of the wrong shape, non-finite values, or a degenerate surface
    (coincident neighbouring markers).
    """
    p = field("points", points)
    if p.shape[-3] < 2 or p.shape[-2] < 2:
        raise ValueError(f"points needs at least 2 rows and 2 cols, got shape {p.shape}")
    n, norm = normals_and_norm(p)
    if np.any(norm <= 1e-12 * np.max(np.abs(p)) ** 2) or np.any(norm == 0):
        raise ValueError("points describe a degenerate surface (zero-area cell: coincident or "
                         "collinear neighbouring markers)")
    return n / norm


def decompose(forces, normals) -> tuple[np.ndarray, np.ndarray]:
    """Split each marker's force into its normal and tangential vectors, eqs. 2-3.

    ``f_n = (f·n) n`` and ``f_t = f - (f·n) n``, so ``f_n + f_t = f``.  The paper's eqs. 2-3 carry an
    extra minus sign on both (the reaction on the object); the norms, which are all that eqs. 4 and
    9-10 use, are the same (see the module docstring).

    Parameters
    ----------
    forces : array ``(..., rows, cols, 3)``, N — nodal forces by the object on the gel.
    normals : array ``(..., rows, cols, 3)`` — unit normals (e.g. :func:`surface_normals`); batch
        dimensions broadcast against ``forces``.

    Returns
    -------
    (f_n, f_t) : two arrays of the broadcast shape, N.
    """
    f = field("forces", forces)
    n = field("normals", normals)
    _broadcast_fields(f, n)
    norm = np.linalg.norm(n, axis=-1)
    if np.any(np.abs(norm - 1.0) > 1e-6):
        raise ValueError("normals must be unit vectors (|n| = 1 at every marker)")
    fn = np.sum(f * n, axis=-1, keepdims=True) * n
    return fn, f - fn


def mer_forces(forces, points):
    """Micro-element resultant forces ``(F_MER,n, F_MER,t)``, eqs. 9-10.

    ``F_MER,n = Σ_i |f_n^i|`` and ``F_MER,t = Σ_i |f_t^i|``: sums of per-marker *norms*, with the
    per-marker normals of the deformed surface (eq. 1).  Unlike the vector resultants of eqs. 6-7
    (:func:`resultant_forces`) they are not physical forces: tangential forces pointing in different
    directions, or normal forces on a curved surface, add up instead of cancelling.

    Parameters
    ----------
    forces : array ``(..., rows, cols, 3)``, N.
    points : array ``(..., rows, cols, 3)``, m — marker positions of the deformed surface.

    Returns
    -------
    (F_mer_n, F_mer_t) : floats for one frame, arrays of the batch shape otherwise, N.

    Validity on the simulated sensor (:mod:`gentlegrasp_min.study.validity`, measured by
    ``benchmarks/bench_validity.py``): within the grip range where the contact stays on the pad
    (:func:`~gentlegrasp_min.study.validity.valid_grip_range`: from 2 N up to 5-13 N for the catalog's
    curved objects, 4 N for a flat face), ``F_MER,n`` is within 4.2 % of the pad's normal force ``P``
    and ``F_MER,t`` within 0.055 P of its tangential load ``Q``.  Beyond it, the per-marker norms
    against the strongly tilted normals of the deformed surface count part of the normal pressure as
    tangential: ``F_MER,t`` reads above ``Q`` (3.8 N for 2.9 N at a 20 N grip of a 33 mm bottle; up to
    0.3 P on a flat face at 20 N); below 2 N the contact mask cuts the low-pressure edge (``F_MER,n``
    5-18 % low at 0.5 N).
    """
    f = field("forces", forces)
    n = surface_normals(points)
    _broadcast_fields(f, n)
    return mer_sums(f, n)


def contact_factor(forces, points, mu, *, empty=None):
    """Contact factor ``cf = 1 - F_MER,t / (mu F_MER,n)``, eq. 8.

    1 for a contact without tangential load, 0 at the onset of macro slip (every element at its
    friction limit).  Below macro slip, for a contact where each marker obeys Coulomb's law (eq. 4),
    ``0 <= cf <= 1``; measured (noisy) fields can give values slightly outside, which are returned
    unclipped.

    Parameters
    ----------
    forces, points : arrays ``(..., rows, cols, 3)`` — nodal forces (N) and marker positions (m).
    mu : float > 0 — friction coefficient between object and gel.
    empty : float or None
        Value returned for frames without normal force (``F_MER,n == 0``, no contact), where eq. 8 is
        undefined.  ``None`` (default) raises a ValueError instead.

    Returns
    -------
    cf : float for one frame, array of the batch shape otherwise.
    """
    mu = positive("mu", mu)
    fmn, fmt = mer_forces(forces, points)
    fmn = np.asarray(fmn)
    fmt = np.asarray(fmt)
    none = fmn <= 0.0
    if np.any(none):
        if empty is None:
            raise ValueError("forces: a frame has no normal force (F_MER,n = 0), so the contact "
                             "factor is undefined; pass empty=<value> to accept such frames")
        empty = float(empty)
    with np.errstate(divide="ignore", invalid="ignore"):
        cf = np.where(none, empty if empty is not None else 0.0, 1.0 - fmt / (mu * np.where(none, 1.0, fmn)))
    return scalar_or_array(cf)


def grasp_force(forces):
    """Grasp force, eq. 11, as a magnitude: ``F_g = -Σ_i f_z^i`` (N), positive when pressing.

    Eq. 11 integrates ``f·z`` over S; with the package's forces on the gel that integral is negative
    for a pressing grasp, hence the sign (see the module docstring).

    Parameters
    ----------
    forces : array ``(..., rows, cols, 3)``, N.

    Returns
    -------
    float for one frame, array of the batch shape otherwise.
    """
    f = field("forces", forces)
    return scalar_or_array(-f[..., 2].sum(axis=(-2, -1)))


def _mask(mask, shape: tuple[int, ...]) -> np.ndarray:
    if mask is None:
        return np.ones(shape[-3:-1], dtype=bool)
    m = np.asarray(mask)
    if m.dtype != bool:
        raise TypeError(f"mask must be a boolean array, got dtype {m.dtype}")
    if m.shape[-2:] != shape[-3:-1]:
        raise ValueError(f"mask must have the grid shape (..., {shape[-3]}, {shape[-2]}), got {m.shape}")
    return m


def average_normal(points, mask=None) -> np.ndarray:
    """Normalised average normal ``n_avg`` of the contact surface, eq. 5.

    ``n_avg = Σ_{i∈S} n^i / |Σ_{i∈S} n^i|`` (each marker stands for one cell of equal reference area).

    Parameters
    ----------
    points : array ``(..., rows, cols, 3)``, m.
    mask : bool array ``(..., rows, cols)`` or None — the markers that form S (e.g. those in contact);
        None takes every marker.

    Returns
    -------
    array ``(..., 3)``, a unit vector per frame.
    """
    n = surface_normals(points)
    m = _mask(mask, n.shape)
    s = np.sum(n * m[..., None], axis=(-3, -2))
    norm = np.linalg.norm(s, axis=-1, keepdims=True)
    if np.any(norm == 0):
        raise ValueError("mask selects no marker, so the average normal is undefined")
    return s / norm


def resultant_forces(forces, points, mask=None) -> tuple[np.ndarray, np.ndarray]:
    """Vector resultants ``(F_n, F_t)`` on the equivalent contact plane, eqs. 5-7.

    ``F_n = (Σ f · n_avg) n_avg`` and ``F_t = Σ f - F_n`` with ``n_avg`` from :func:`average_normal`
    over ``mask``; the forces are summed over every marker.  Without the paper's minus signs
    (module docstring) ``F_n + F_t`` is the resultant ``Σ f`` of the forces on the gel.

    Returns
    -------
    (F_n, F_t) : arrays ``(..., 3)``, N.
    """
    f = field("forces", forces)
    n_avg = average_normal(points, mask)
    total = f.sum(axis=(-3, -2))
    fn = np.sum(total * n_avg, axis=-1, keepdims=True) * n_avg
    return fn, total - fn


def local_friction_ratio(forces, points) -> np.ndarray:
    """Per-marker ratio ``|f_t| / |f_n|`` of eq. 4 (``inf`` where ``f_n = 0`` and ``f_t != 0``, 0 where
    both vanish); a marker sticks while the ratio is below mu.

    Returns an array ``(..., rows, cols)``.
    """
    f = field("forces", forces)
    fn, ft = decompose(f, surface_normals(points))
    a = np.linalg.norm(fn, axis=-1)
    b = np.linalg.norm(ft, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(a > 0, b / np.where(a > 0, a, 1.0), np.where(b > 0, np.inf, 0.0))
