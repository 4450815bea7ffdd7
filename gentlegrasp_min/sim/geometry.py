"""Where and how large the contact is on the pad (SI units): the analytic contact's geometry per shape
(Hertz sphere, line contact, flat face on the gel's crown) and eqs. 9-10 on the contact's box."""

from __future__ import annotations

import functools

import numpy as np

from .. import _checks
from ..contact.analytic import effective_modulus
from ..contact.kernels import hertz_cylinder_unchecked, hertz_sphere_unchecked, mer_forces_unchecked
from ..fem import GelPad
from ..objects import GraspObject
from .physics import dome_contact_length, relative_radius

__all__ = ["DEFAULT_PATCH", "contact_geometry", "contact_geometry_unchecked", "mer_on_contact"]

@functools.lru_cache(maxsize=64)
def _E_star(E_object: float, nu_object: float) -> float:
    """Hertz effective modulus of the default gel against an object (cached per object)."""
    return effective_modulus(E_object=E_object, nu_object=nu_object)


#: Largest extent (m) of a flat or line contact on the crowned gel (``docs/design/simulator.md``).
DEFAULT_PATCH = 8.0e-3


def contact_geometry(obj: GraspObject, P: float, *, offset: float = 0.0, grasp_offset: float = 0.0,
                     pad: GelPad | None = None, patch: float = DEFAULT_PATCH,
                     E_star: float | None = None, dome_radius: float | None = None) -> dict:
    """Keyword arguments of :func:`~gentlegrasp_min.contact.analytic_contact` for ``obj`` on the pad.

    ``P`` (N, > 0) sets the Hertz contact size; ``offset`` (m) is the contact position along sensor y
    (the world's ``contact_offset``), ``grasp_offset`` (m) along sensor x.  Returns ``shape``,
    ``center`` (clipped so the contact zone stays on the pad), the shape's size parameters and the
    object's ``E_object``/``nu_object`` (or ``E_star``, when given: the Hertz modulus that sets the
    contact size, as a thin-layer law gives it).  ``dome_radius`` (m): the pad's dome, whose
    curvature adds to the object's (:func:`relative_radius`; a cylinder's contact length along its
    axis is then at most :func:`dome_contact_length`).  See ``docs/design/simulator.md`` for the laws per
    shape.
    """
    if not isinstance(obj, GraspObject):
        raise TypeError(f"obj must be a GraspObject, got {type(obj).__name__}")
    P = _checks.positive("P", P)
    offset = _checks.real("offset", offset)
    grasp_offset = _checks.real("grasp_offset", grasp_offset)
    pad = GelPad() if pad is None else pad
    patch = _checks.positive("patch", patch)
    half_w, half_h = pad.cols * pad.pitch / 2.0, pad.rows * pad.pitch / 2.0
    if dome_radius is not None:
        dome_radius = _checks.positive("dome_radius", dome_radius)
    shape, center, R, L, hx, hy, w = contact_geometry_unchecked(obj, P, offset, grasp_offset, half_w, half_h, patch,
                                                                E_star, dome_radius)
    kw = dict(E_object=obj.E, nu_object=obj.nu, shape=shape)
    if E_star is not None:
        kw["E_star"] = E_star
    if shape == "sphere":
        kw.update(radius=R)
    elif shape == "cylinder":
        kw.update(radius=R, length=L)
    else:
        kw.update(size=(2.0 * hx, 2.0 * hy), edge=w)
    kw["center"] = center
    return kw


def contact_geometry_unchecked(obj: GraspObject, P: float, offset: float, grasp_offset: float, half_w: float,
                               half_h: float, patch: float, E_star: float | None = None,
                               dome_radius: float | None = None):
    """:func:`contact_geometry` on validated inputs, unchecked (the per-frame path and the validity study):
    ``(shape, (cx, cy), radius, length, hx, hy, edge)`` (unused entries None).  ``E_star``: the Hertz
    modulus that sets the contact size (default the gel's against the object); ``dome_radius``: the
    pad's dome (m, None: flat); ``radius`` is then the relative one."""
    E_star = _E_star(obj.E, obj.nu) if E_star is None else E_star
    R = L = w = None
    if obj.shape == "sphere":
        R = relative_radius(obj.curvature_radius, dome_radius)
        a, _ = hertz_sphere_unchecked(P, R, E_star)
        hx = hy = a
    elif obj.shape == "cylinder":
        R = relative_radius(obj.curvature_radius, dome_radius)
        L = _cylinder_length(obj, P, patch, half_h, dome_radius)
        b, _ = hertz_cylinder_unchecked(P, L, R, E_star)
        hx, hy = b, L / 2.0
    else:
        sx, sy = min(obj.depth, patch, 2.0 * half_w), min(obj.height, patch, 2.0 * half_h)
        hx, hy = sx / 2.0, sy / 2.0
        w = min(1.5e-3, hx, hy)
    mx, my = max(0.0, half_w - hx), max(0.0, half_h - hy)
    cx = min(max(grasp_offset, -mx), mx)
    cy = min(max(offset, -my), my)
    return obj.shape, (cx, cy), R, L, hx, hy, w


def _cylinder_length(obj: GraspObject, P: float, patch: float, half_h: float, dome_radius: float | None) -> float:
    """A cylinder's contact length (m): its own length, the crown ``patch`` and the pad, and on a
    domed pad at most :func:`dome_contact_length` (with the half-space modulus: the dome's own
    geometry, whatever law then sets the contact's width)."""
    L = min(obj.size[1], patch, 2.0 * half_h)
    if dome_radius is not None:
        R = relative_radius(obj.curvature_radius, dome_radius)
        L = min(L, dome_contact_length(P, R, dome_radius, _E_star(obj.E, obj.nu)))
    return L


def mer_on_contact(forces: np.ndarray, positions: np.ndarray, mask: np.ndarray) -> tuple[float, float]:
    """``contact.mer_forces`` (eqs. 9-10) on the contact region's bounding box plus one marker.

    The forces are zero outside the mask, and the normals of eq. 1 at a masked marker only use its
    neighbours (central differences; one-sided on the pad's border, which the box keeps), so the sums
    equal the full field's (to rounding).
    """
    r = np.flatnonzero(mask.any(axis=1))
    if len(r) == 0:
        return 0.0, 0.0
    c = np.flatnonzero(mask.any(axis=0))
    rows, cols = mask.shape
    i0, i1 = max(int(r[0]) - 1, 0), min(int(r[-1]) + 2, rows)
    j0, j1 = max(int(c[0]) - 1, 0), min(int(c[-1]) + 2, cols)
    return mer_forces_unchecked(forces[i0:i1, j0:j1], positions[i0:i1, j0:j1])
