"""Contact measures of the paper's Sec. II-B, eqs. 1-11, on nodal-force fields ``(..., rows, cols, 3)``.

Integrals over S are sums over markers; forces are by the object on the gel (pressing: ``f_z < 0``),
normals point out of the gel.  The paper's signs (eqs. 2, 3, 6, 7, 11) are inconsistent, so the
package works with magnitudes (docs/design/sensor-and-fem.md).  One frame gives floats.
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
    """Unit outward normals ``(..., rows, cols, 3)`` of a marker surface ``points`` (m), eq. 1.

    ``n = t_x × t_y / |t_x × t_y|`` with the grid tangents ``t_x = ∂p/∂col``, ``t_y = ∂p/∂row`` (central
    differences inside, one-sided at the borders): eq. 1's ``∇S/|∇S|`` for ``S = z - h(x, y)``; ``+z`` on
    the flat pad.  ``rows, cols >= 2``.  ``ValueError`` for a wrong shape, non-finite values or a
    degenerate surface (coincident neighbouring markers).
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
    """Each marker's force split into normal and tangential vectors, eqs. 2-3: ``f_n = (f·n) n``,
    ``f_t = f - (f·n) n`` (N), without the paper's minus signs (the norms are the same).

    ``forces`` ``(..., rows, cols, 3)`` N; ``normals`` unit vectors of the same grid, batch dimensions
    broadcasting.  Returns ``(f_n, f_t)`` of the broadcast shape.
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
    """Micro-element resultant forces ``(F_MER,n, F_MER,t)`` (N), eqs. 9-10.

    ``F_MER,n = Σ_i |f_n^i|``, ``F_MER,t = Σ_i |f_t^i|`` with the normals of the deformed surface
    ``points`` (m, eq. 1); ``forces`` ``(..., rows, cols, 3)`` N.  Sums of norms, not physical forces.
    Floats for one frame, arrays of the batch shape otherwise.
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

    ``forces`` ``(..., rows, cols, 3)`` N; a float for one frame, an array of the batch shape otherwise.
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
    """Normalised average normal ``n_avg = Σ_{i∈S} n^i / |Σ_{i∈S} n^i|`` of the contact surface, eq. 5.

    ``points`` ``(..., rows, cols, 3)`` m; ``mask`` bool ``(..., rows, cols)`` selects S (None: every
    marker).  Returns a unit vector ``(..., 3)`` per frame; ``ValueError`` when ``mask`` selects nothing.
    """
    n = surface_normals(points)
    m = _mask(mask, n.shape)
    s = np.sum(n * m[..., None], axis=(-3, -2))
    norm = np.linalg.norm(s, axis=-1, keepdims=True)
    if np.any(norm == 0):
        raise ValueError("mask selects no marker, so the average normal is undefined")
    return s / norm


def resultant_forces(forces, points, mask=None) -> tuple[np.ndarray, np.ndarray]:
    """Vector resultants ``(F_n, F_t)`` (N, ``(..., 3)``) on the equivalent contact plane, eqs. 5-7:
    ``F_n = (Σ f · n_avg) n_avg``, ``F_t = Σ f - F_n`` with ``n_avg`` over ``mask``; ``F_n + F_t = Σ f``."""
    f = field("forces", forces)
    n_avg = average_normal(points, mask)
    total = f.sum(axis=(-3, -2))
    fn = np.sum(total * n_avg, axis=-1, keepdims=True) * n_avg
    return fn, total - fn


def local_friction_ratio(forces, points) -> np.ndarray:
    """Per-marker ratio ``|f_t| / |f_n|`` of eq. 4, ``(..., rows, cols)`` (``inf`` where only ``f_n``
    vanishes, 0 where both do); a marker sticks while it is below mu."""
    f = field("forces", forces)
    fn, ft = decompose(f, surface_normals(points))
    a = np.linalg.norm(fn, axis=-1)
    b = np.linalg.norm(ft, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(a > 0, b / np.where(a > 0, a, 1.0), np.where(b > 0, np.inf, 0.0))
