"""The tactile sensor model: a world contact state → one Tac3D-like :class:`~gentlegrasp_min.markers.Frame`.

Taught in notebook 04 (``notebooks/04_tactile_simulator.ipynb``).  The chain is the paper's measuring
principle run forward, with the pieces of the earlier stages:

1. **contact** (:func:`gentlegrasp_min.contact.analytic_contact`): the pad's normal force ``P`` and
   tangential force ``Q`` from the pymunk world, the object's shape, curvature radius, ``E``, ``nu`` and
   the true friction ``mu`` give Hertz pressure and Cattaneo-Mindlin traction as nodal forces ``f`` on
   the marker grid (eqs. of notebook 03);
2. **FEM compliance** (:class:`gentlegrasp_min.fem.ForceMap`): marker displacements ``u = C f``;
3. **camera noise**: ``u_meas = u + n``, ``n`` Gaussian, std ``noise_sigma`` (m) per component;
4. **FEM reconstruction**: ``f_rec = K u_meas``, then the paper's **contact-region mask**: markers with
   ``|f_rec,z| <= contact_threshold`` (the profile's: for ``ideal`` :data:`gentlegrasp_min.fem.DEFAULT_FORCE_THRESHOLD`,
   the paper's "0.01 mm" read as a normal displacement; for ``tac3d`` 0.010 N, read in newtons) are set to zero;
5. a :class:`~gentlegrasp_min.markers.Frame` with ``positions = reference + u_meas`` and ``forces`` =
   the **masked** reconstructed field (what the Dual-CNN is trained on), plus the scalars
   ``F_MER,n``, ``F_MER,t`` (eqs. 9-10, :func:`gentlegrasp_min.contact.mer_forces` on the masked
   field and the measured surface, evaluated on the contact's bounding box: the same sums, cheaper), the grasp force (eq. 11), the measured load force (magnitude of
   the in-plane resultant) and the contact factor (eq. 8, with the true ``mu``: for plots only).
   The unmasked field is kept as ``raw_forces``.

This is the same chain as :func:`gentlegrasp_min.contact.tactile_path`, computed faster (tested equal
to it on the same noise, to rounding): by linearity ``K (C f + n) = f + K n`` (``K C = I``) the
reconstructed force is the analytic traction plus ``K n``, the noise of a block of frames drawn from
one seeded generator and multiplied by ``K`` in float32 products of a fixed shape
(:data:`NOISE_PRODUCT_ROWS` rows, so frame ``k`` always gets row ``k`` of the stream, computed in the
same product whatever the block sizes) on one BLAS thread (:mod:`gentlegrasp_min.blas`); ``u = C f``
is summed from the compliance rows of the contact markers only; the per-frame contact calls the fast
path of the contact stage, :mod:`gentlegrasp_min.contact.kernels`, without re-validating what was
validated once, and ``analytic_contact(..., n_sub=4)`` with the nodal forces rescaled to sum to
``-P`` and ``Q`` exactly.  Determinism: the same seed and the same sequence of calls give
bit-identical frames on the same machine and BLAS kernel; on another CPU or kernel the float32
products round differently, within :func:`product_rounding_bound` (README, "Determinism").  The
measurements behind these choices are in ``benchmarks/README.md``.

Sensor frame of the read pad (the LEFT one, as the paper reads one Tac3D only): z = the pad normal
(world +x, toward the object), **y = world up**, x = the depth axis of the 2D world.  The world's
``contact_offset`` (m, along the pad, up) is the contact centre's y; ``grasp_offset`` (m) is its x
(where along the depth the object was grasped — the 2D world cannot see it, the sensor can).

Sign of the tangential load: the world's ``Q > 0`` means the pad pushes the object *up*; the force
*on the gel* is the reaction, so the object drags the gel's surface **down**: the traction and the
nodal forces point along **-y** of the sensor (``direction = (0, -1)``; ``Q < 0`` gives ``+y``).
Macro slip: pymunk caps ``|Q|`` at ``mu P``; when the world reports that the pad slips in this frame
(``WorldState.slipping``), the contact is put in gross slip (``Q = mu P``, stick ratio 0).

Contact geometry per shape (the pad is a flat ``cols x rows`` cells area, 20 mm x 20 mm by default):

* ``"sphere"``: Hertz sphere of the object's curvature radius;
* ``"cylinder"`` (standing upright, grasped on its side): line contact, axis along sensor y, contact
  length ``min(length, patch)``;
* ``"block"``: the course's flat-face law over the face ``(depth, height)`` clipped to
  ``patch x patch``.

``patch`` (default 8 mm) is our assumption for the *crown* of the gel: Tac3D's elastomer is slightly
domed (as the world's pads are), so a flat face or a long cylinder touches a central patch, not the
whole 20 mm pad.  Without it a 2 N flat contact spread over 400 markers is ~5 mN per marker, under
the paper's contact threshold, and the mask would erase the contact.

The contact centre is clipped so that the contact zone stays on the pad (a grasp in which the object
does not cover the sensor is not a valid grasp): then the nodal forces sum to ``-P`` and ``Q`` exactly
as the world's forces (up to quadrature, tested).  Without contact (``P`` below
``min_contact_force``) the frame is **idle**: noise only.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field as dc_field
from functools import cached_property

import numpy as np

from .. import _checks
from ..contact import analytic_contact
from ..blas import ONE_BLAS_THREAD
from ..contact.analytic import ContactResult, effective_modulus
from ..contact.kernels import (contact_fields, contact_model, default_geometry, grid_geometry,
                               hertz_cylinder_unchecked, hertz_sphere_unchecked, mer_forces_unchecked)
from ..fem import ForceMap, GelPad, build_force_map
from ..markers import Frame, marker_grid
from ..objects import GraspObject
from .world import LEFT, RIGHT, WorldState

__all__ = ["TactileSensor", "TactileReading", "DEFAULT_NOISE_SIGMA", "DEFAULT_PATCH", "MIN_CONTACT_FORCE",
           "NOISE_PRODUCT_ROWS", "contact_geometry", "contact_geometry_unchecked", "product_rounding_bound"]

#: Default marker noise (m, std per displacement component).  Stereo marker tracking of vision-based
#: tactile sensors reaches a few micrometres; 3 µm on every axis is our documented assumption (the
#: paper gives no number).  With the default pad it gives about 1e-3 N of force noise per marker
#: component, a sixth of the contact-mask threshold, so the mask stays clean outside the contact.
DEFAULT_NOISE_SIGMA = 3.0e-6

#: Normal loads (N) below this are treated as no contact (an idle frame).
MIN_CONTACT_FORCE = 1.0e-3

#: Rows of every float32 noise product ``n @ K`` (module docstring): a fixed shape, so that frame
#: ``k``'s noise force does not depend on how many frames were drawn at once.
NOISE_PRODUCT_ROWS = 32


def product_rounding_bound(a, b, dtype=np.float32) -> np.ndarray:
    """Worst-case rounding error (units of ``a @ b``) of ``a @ b`` computed in ``dtype`` (float32 or
    float64) from float64 inputs, by any BLAS kernel, thread split or summation order.

    Each entry ``s = sum_i a_i b_i`` (``n`` terms) is rounded in three ways: ``a_i`` and ``b_i`` to
    ``dtype`` (relative ``u`` each: ``u = 2**-24`` for float32, 0 for float64 inputs) and the ``n``
    products and ``n - 1`` additions (or ``n`` fused multiply-adds) in ``dtype``, in whatever order the
    kernel takes.  The classical bound (Higham, *Accuracy and Stability of Numerical Algorithms*,
    eq. 3.5) over every order is ``|fl(s) - s| <= gamma_(n+2) sum_i |a_i| |b_i|`` with
    ``gamma_m = m u / (1 - m u)``, ``u`` the unit roundoff of ``dtype`` (barring underflow).  It
    holds for any blocking, thread split or SIMD width, so it is the tolerance between two machines,
    kernels or thread counts (each side is within it of the exact product; the differences seen
    are ~100x smaller)."""
    a, b = np.abs(np.asarray(a, dtype=np.float64)), np.abs(np.asarray(b, dtype=np.float64))
    n = a.shape[-1]
    u = float(np.finfo(dtype).eps) / 2.0
    gamma = (n + 2) * u / (1.0 - (n + 2) * u)
    return gamma * (a @ b)


@dataclass(frozen=True)
class TactileReading:
    """One simulated tactile frame and its scalars (SI units; fields ``(rows, cols, 3)``).

    ``positions`` (m, reference + measured displacement), ``displacements`` (m, with noise),
    ``forces`` (N, reconstructed and masked: the Dual-CNN's force input), ``raw_forces`` (N,
    reconstructed, unmasked), ``true_forces`` (N, the analytic nodal forces), ``mask`` (bool
    ``(rows, cols)``, the contact region).  Scalars: ``f_mer_n``, ``f_mer_t`` (eqs. 9-10, N; their
    validity range over grip, load and object: :mod:`gentlegrasp_min.study.validity`),
    ``grasp_force`` (eq. 11, N), ``load_force`` (N, ``|Σ f_xy|`` of the masked field),
    ``contact_factor`` (eq. 8 with the true ``mu``; NaN without normal force), ``stick_ratio``,
    ``macro_slip``, ``in_contact``, ``P``/``Q`` (N, the world's normal and signed tangential force of
    this pad), ``center`` ((2,) m, contact centre on the pad), ``index``, ``time``.
    :attr:`frame` builds the :class:`~gentlegrasp_min.markers.Frame` (cached); the reading itself has
    a Frame's attributes (``positions``, ``displacements``, ``forces``, ``index``, ``time``,
    ``resultant_force``, ``resultant_moment``, ``to_tac3d_dict``), so it can stand in for one.
    """

    index: int
    time: float
    positions: np.ndarray
    displacements: np.ndarray
    forces: np.ndarray
    raw_forces: np.ndarray
    true_forces: np.ndarray
    mask: np.ndarray
    f_mer_n: float
    f_mer_t: float
    grasp_force: float
    load_force: float
    contact_factor: float
    stick_ratio: float
    macro_slip: bool
    in_contact: bool
    P: float
    Q: float
    center: np.ndarray
    reference: np.ndarray = dc_field(repr=False, default=None)

    @cached_property
    def frame(self) -> Frame:
        """The :class:`~gentlegrasp_min.markers.Frame` (positions, displacements, masked forces)."""
        return Frame.from_fields(self.displacements, self.forces, reference=self.reference,
                                 time=max(0.0, self.time), index=self.index)

    # A reading reads like a Frame (building the Frame costs ~0.2 ms, so it is done on demand):
    @property
    def rows(self) -> int:
        return self.positions.shape[0]

    @property
    def cols(self) -> int:
        return self.positions.shape[1]

    @property
    def resultant_force(self) -> np.ndarray:
        """(3,) N, the sum of the masked forces (as ``Frame.resultant_force``)."""
        return self.frame.resultant_force

    @property
    def resultant_moment(self) -> np.ndarray:
        """(3,) N m about the sensor origin (as ``Frame.resultant_moment``)."""
        return self.frame.resultant_moment

    def to_tac3d_dict(self, units: str = "SI") -> dict:
        """``self.frame.to_tac3d_dict(units)``: the Tac3D SDK layout."""
        return self.frame.to_tac3d_dict(units)


@functools.lru_cache(maxsize=64)
def _E_star(E_object: float, nu_object: float) -> float:
    """Hertz effective modulus of the default gel against an object (cached per object)."""
    return effective_modulus(E_object=E_object, nu_object=nu_object)


#: Largest extent (m) of a flat or line contact on the crowned gel (module docstring).
DEFAULT_PATCH = 8.0e-3


def relative_radius(R_obj: float, dome_radius: float | None) -> float:
    """Hertz's relative radius of an object of curvature radius ``R_obj`` (m) on a pad domed with
    ``dome_radius`` (m; None: flat): ``1 / (1 / R_obj + 1 / dome_radius)``."""
    return R_obj if dome_radius is None else 1.0 / (1.0 / R_obj + 1.0 / dome_radius)


def dome_contact_length(P: float, R_across: float, dome_radius: float, E_star: float) -> float:
    """Length (m) along its axis of a cylinder's contact on a domed pad: ``2 a_y`` of the Hertz ellipse
    of principal radii ``R_across`` (the relative radius across the axis) and ``dome_radius`` (along
    it, where the cylinder is straight), by the classical approximation of the elliptical contact
    (K. L. Johnson, *Contact Mechanics*, 1985, Sec. 4.2): mean semi-axis ``c = (3 P R_e / 4 E*)^(1/3)``
    with ``R_e = sqrt(R_across dome_radius)`` and aspect ``a_y / a_x = (dome_radius / R_across)^(2/3)``,
    so ``a_y = c (dome_radius / R_across)^(1/3)``."""
    Re = math.sqrt(R_across * dome_radius)
    c = (3.0 * P * Re / (4.0 * E_star)) ** (1.0 / 3.0)
    return 2.0 * c * (dome_radius / R_across) ** (1.0 / 3.0)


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
    axis is then at most :func:`dome_contact_length`).  See the module docstring for the laws per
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


def dome_frames(reference: np.ndarray, dome_radius: float) -> np.ndarray:
    """``(rows, cols, 3, 3)`` rotations taking the flat pad's axes to the domed surface's at each marker
    of ``reference`` (m): the columns are the surface's two tangents and its outward normal
    ``(x / R, y / R, 1) / |.|`` of ``z = -(x^2 + y^2) / (2 R)``, the rotation about ``e_z x n``
    (Rodrigues).  A nodal force ``f`` of the flat contact (pressure along -z) becomes ``frame @ f``:
    the same magnitude, its pressure along the dome's normal."""
    x, y = reference[..., 0] / dome_radius, reference[..., 1] / dome_radius
    n = np.stack([x, y, np.ones_like(x)], axis=-1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    c = n[..., 2]                                   # cos of the tilt
    kx, ky = -n[..., 1], n[..., 0]                  # e_z x n (unnormalised, |.| = sin)
    s2 = kx * kx + ky * ky
    f = np.where(s2 > 0, (1.0 - c) / np.where(s2 > 0, s2, 1.0), 0.5)
    R = np.empty(reference.shape[:2] + (3, 3))
    R[..., 0, 0] = c + f * kx * kx
    R[..., 0, 1] = f * kx * ky
    R[..., 0, 2] = ky
    R[..., 1, 0] = f * kx * ky
    R[..., 1, 1] = c + f * ky * ky
    R[..., 1, 2] = -kx
    R[..., 2, 0] = -ky
    R[..., 2, 1] = kx
    R[..., 2, 2] = c
    return R


def _mer_on_contact(forces: np.ndarray, positions: np.ndarray, mask: np.ndarray) -> tuple[float, float]:
    """``contact.mer_forces`` (eqs. 9-10) on the contact region's bounding box plus one marker.

    The forces are zero outside the mask, and the normals of eq. 1 at a masked marker only use its
    neighbours (central differences; one-sided on the pad's border, which the box keeps), so the sums
    equal the full field's (to rounding) at about 80 % of the cost.
    """
    r = np.flatnonzero(mask.any(axis=1))
    if len(r) == 0:
        return 0.0, 0.0
    c = np.flatnonzero(mask.any(axis=0))
    rows, cols = mask.shape
    i0, i1 = max(int(r[0]) - 1, 0), min(int(r[-1]) + 2, rows)
    j0, j1 = max(int(c[0]) - 1, 0), min(int(c[-1]) + 2, cols)
    return mer_forces_unchecked(forces[i0:i1, j0:j1], positions[i0:i1, j0:j1])


def _rescale(f: np.ndarray, P: float, q: float, mu: float, dir_y: float) -> bool:
    """Rescale the quadrature's nodal forces ``f`` in place so that they sum to ``-P`` and ``q``
    (along the load direction, whose y component is ``dir_y``) exactly: the contact lies on the
    pad.  False (``f`` untouched) without normal force."""
    sz = -f[..., 2].sum()
    st = f[..., 1].sum() * dir_y          # = Σ f·direction
    if sz > 0:
        f[..., 2] *= P / sz
        if q > 0 and st > 0:
            f[..., :2] *= min(q, mu * P) / st
        return True
    return False


class TactileSensor:
    """The simulated Tac3D: contact state → noisy markers → FEM forces (module docstring).

    Parameters
    ----------
    pad : :class:`~gentlegrasp_min.fem.GelPad` (default the profile's nominal pad: ``GelPad()`` for
        ``"ideal"``, the measured 6 mm gel ``profiles.TAC3D_PAD`` for ``"tac3d"``); its cached force map is used unless
        ``force_map`` is given.
    noise_sigma : m, std of the marker noise per component (scalar or per-axis ``(sx, sy, sz)``),
        default :data:`DEFAULT_NOISE_SIGMA` (3 µm).  0 gives noise-free frames.
    n_sub : sub-samples per cell and axis of the nodal-force quadrature (default 4).
    contact_threshold : N, the contact-mask threshold on ``|f_z|`` (default the profile's
        :meth:`~gentlegrasp_min.sim.profiles.SensorProfile.mask_threshold` on this pad: ``tac3d``'s 0.010 N,
        else the paper's 0.01 mm read as a normal displacement of the pad, :func:`gentlegrasp_min.fem.normal_force_threshold`);
        ``0`` keeps every marker with a non-zero normal force.
    seed : int or Generator for the noise (see :meth:`reset`).
    block : frames of noise drawn at once (rounded up so that a block ends on a whole
        :data:`NOISE_PRODUCT_ROWS`-row product; the frames do not depend on it).
    min_contact_force : N; a smaller normal load is no contact (idle frame).
    patch : m, largest extent of a flat or line contact (module docstring).
    profile : ``"ideal"`` (default: the frames are the exact inverse of the reconstruction, white
        ``noise_sigma`` noise), ``"tac3d"`` or a :class:`~gentlegrasp_min.sim.profiles.SensorProfile`
        (:mod:`gentlegrasp_min.sim.profiles`: a forward gel that is not the reconstruction's, a
        reference captured per episode, the measured tracking noise, thin-layer contact).  A
        non-ideal profile brings its own noise: ``noise_sigma`` must then be left out.
    sensor_seed : int; draws this sensor's forward gel (modulus and thickness) for a non-ideal
        profile: one physical sensor, the same for every episode it senses.

    Use :meth:`sense` for a world state, :meth:`sense_contact` for a contact computed elsewhere.
    """

    def __init__(self, pad: GelPad | None = None, *, force_map: ForceMap | None = None,
                 noise_sigma=None, n_sub: int = 4, contact_threshold: float | None = None,
                 seed=0, block: int = 32, min_contact_force: float = MIN_CONTACT_FORCE,
                 patch: float = DEFAULT_PATCH, profile="ideal", sensor_seed: int = 0):
        from .profiles import get_profile

        self.profile = get_profile(profile)
        self._real = not self.profile.ideal
        if noise_sigma is None:
            noise_sigma = DEFAULT_NOISE_SIGMA
        elif self._real:
            raise ValueError(f"noise_sigma: the {self.profile.name!r} profile brings its own tracking noise "
                             f"(profile.noise); leave noise_sigma out or use profile='ideal'")
        if pad is not None and not isinstance(pad, GelPad):
            raise TypeError(f"pad must be a GelPad, got {type(pad).__name__}")
        if force_map is None:
            force_map = build_force_map(self.profile.nominal_pad if pad is None else pad)
        elif not isinstance(force_map, ForceMap):
            raise TypeError(f"force_map must be a fem.ForceMap, got {type(force_map).__name__}")
        self.force_map = force_map
        self.pad = pad = force_map.pad
        if self._real:   # the per-axis std of one frame's tracking noise, frame to frame (noise.frame_std)
            noise_sigma = self.profile.noise.frame_std
        if np.ndim(noise_sigma) == 0:
            s = _checks.non_negative("noise_sigma", noise_sigma)
            self.noise_sigma = s
            sig = np.full(3, s)
        else:
            sig = _checks.finite_array("noise_sigma", noise_sigma)
            if sig.shape != (3,) or np.any(sig < 0):
                raise ValueError(f"noise_sigma must be a scalar or three per-axis values >= 0 (m), got "
                                 f"{noise_sigma!r}")
            self.noise_sigma = tuple(float(v) for v in sig)
        self._sigma = np.tile(sig, pad.n_markers)            # per flat DOF
        self.n_sub = _checks.integer("n_sub", n_sub, 1, 64)
        if contact_threshold is None:
            self.contact_threshold = self.profile.mask_threshold(pad)
        else:
            self.contact_threshold = _checks.non_negative("contact_threshold", contact_threshold)
        self.block = _checks.integer("block", block, 1, 100_000)
        self.min_contact_force = _checks.non_negative("min_contact_force", min_contact_force)
        self.patch = _checks.positive("patch", patch)
        self._default_pad = pad == GelPad()
        flat = marker_grid(pad.rows, pad.cols, pad.pitch)
        flat.flags.writeable = False
        # the undeformed surface: the flat grid, or the profile's dome (profiles.dome_height)
        self.dome_radius = self.profile.dome_radius
        self.reference = flat
        self._tilt = None
        if self.dome_radius is not None:
            from .profiles import dome_height

            self.reference = flat.copy()
            self.reference[..., 2] = dome_height(flat[..., 0], flat[..., 1], self.dome_radius)
            self.reference.flags.writeable = False
            self._tilt = dome_frames(flat, self.dome_radius)
        # the contact grid (in-plane) and its pitch, validated once (the per-frame path skips the checks)
        self._flat = flat
        self._geom = default_geometry() if self._default_pad else grid_geometry(flat)
        self._half = (pad.cols * pad.pitch / 2.0, pad.rows * pad.pitch / 2.0)
        self._K = np.ascontiguousarray(force_map.stiffness)
        self._K32 = self._K.astype(np.float32)
        self._C32 = np.ascontiguousarray(force_map.compliance, dtype=np.float32)
        self.sensor_seed = _checks.integer("sensor_seed", sensor_seed, minimum=0)
        self.forward_pad = pad
        if self._real:
            self._setup_real(pad)

        self.reset(seed)

    def _setup_real(self, pad: GelPad) -> None:
        """The parts of a non-ideal profile fixed for the sensor's life: the forward gel and its map
        ``M = K_nominal C_forward`` (the reconstruction of a loaded forward gel), the thin-layer laws."""
        from .profiles import THIN_LAYER_LAWS

        prof = self.profile
        self.forward_pad = fwd = prof.forward_pad(pad, seed=self.sensor_seed)
        C_fwd = build_force_map(fwd).compliance if fwd != pad else self.force_map.compliance
        self._Cf32 = np.ascontiguousarray(C_fwd, dtype=np.float32)
        # rows of M^T: (M f)_i = sum_j f_j M^T[j, i], from the loaded DOFs only
        self._MT32 = np.ascontiguousarray((self._K @ C_fwd).T, dtype=np.float32)
        self._laws = ({k: dataclasses.replace(v, thickness=pad.thickness) for k, v in THIN_LAYER_LAWS.items()}
                      if prof.thin_layer else {})

    # ------------------------------------------------------------------ noise
    @cached_property
    def noise_force_std(self) -> np.ndarray:
        """std (N) of the noise force ``K n`` on every marker's z (the mask threshold is ~6 of them);
        computed on first use (a 400 x 1200 product, not needed per sensor)."""
        return np.sqrt((self._K[2::3] ** 2) @ self._sigma ** 2)

    def reset(self, seed=0, *, frames: int | None = None) -> None:
        """Restart the noise stream from ``seed`` (int or Generator).  ``frames``: size of the first
        noise block (e.g. the episode's maximum length), default ``block``.  The same seed and the same
        sequence of calls give bit-identical frames on the same machine and BLAS kernel, whatever
        ``block`` and ``frames`` are (module docstring, "Determinism")."""
        self._gen = _checks.rng(seed)
        self._first = self.block if frames is None else _checks.integer("frames", frames, 1)
        self._bank_n = self._bank_kn = None
        self._pos = 0
        self._drawn = 0
        self.measured_reference = self.reference
        self._clock = None
        if self._real:
            # the episode's own noise stream, and its reference captured from one noisy frame: the
            # displacements are taken against that measured reference
            self._stream = self.profile.noise.stream(self.pad.rows, self.pad.cols, self._gen)
            ref_err = self._stream.capture() if self.profile.reference_capture else np.zeros(len(self._sigma))
            self._ref_err = ref_err
            self.measured_reference = self.reference + ref_err.reshape(self.reference.shape)
            self.measured_reference.flags.writeable = False
            # the grasped surface's texture under the pad, for this episode (profile.texture), and
            # which frames reach the controller (profile.frame_rate, drop_fraction)
            tex_gen, clock_gen = self._gen.spawn(2)
            self._texture = tex_gen.standard_normal((self.pad.rows, self.pad.cols))
            if not self.profile.ideal_timing:
                from .profiles import FrameClock

                self._clock = FrameClock(self.profile.frame_rate, self.profile.drop_fraction, clock_gen)
        self._delivered = None
        self._angle0 = None           # the object's angle when this episode's contact began

    @property
    def latency(self) -> float:
        """s, from a frame's exposure to the controller (the profile's)."""
        return self.profile.latency

    def deliver(self, reading: TactileReading) -> TactileReading:
        """The frame the controller receives at this tick of the loop, given this tick's ``reading``:
        the reading itself, or the last delivered one again when no exposure of the tick arrived
        (:class:`~gentlegrasp_min.sim.profiles.FrameClock`; always the reading with ideal timing).
        Call once per loop tick after :meth:`reset`."""
        if self._clock is None:
            return reading
        if self._clock.next() or self._delivered is None:
            self._delivered = reading
        return self._delivered

    def _next_noise(self) -> tuple[np.ndarray, np.ndarray]:
        """``(n, K n)`` of the next frame, flat (3M,), from the pre-drawn bank (m, N).

        Frame ``k`` after :meth:`reset` always gets row ``k`` of the generator's normal stream,
        whatever the bank sizes: the first ``frames`` rows are drawn in growing banks (``block``,
        then doubling), so an episode that stops early does not pay for the noise of the frames it
        never reaches.  Every bank is rounded up to end on a multiple of :data:`NOISE_PRODUCT_ROWS`
        and multiplied by ``K`` in products of exactly that many rows, so row ``k`` always meets the
        same float32 product (the same rows, the same shape): bit-identical whatever the banks."""
        if self._bank_n is None or self._pos >= len(self._bank_n):
            if self._drawn < self._first:
                left = self._first - self._drawn
                size = min(left, self.block if self._bank_n is None else max(self.block, 2 * len(self._bank_n)))
            else:
                size = self.block
            R = NOISE_PRODUCT_ROWS
            size = -(-(self._drawn + size) // R) * R - self._drawn       # end on a whole product
            self._drawn += size
            if self._real:   # tracking noise against the measured reference: n_k - n_ref
                n = self._stream.draw(size) - self._ref_err
            else:
                n = self._gen.standard_normal((size, len(self._sigma))) * self._sigma
            n32 = n.astype(np.float32)
            kn = np.empty(n.shape)
            # K symmetric: (K n_k)^T = n_k^T K, R frames per float32 product, always R rows
            for r in range(0, size, R):
                kn[r:r + R] = n32[r:r + R] @ self._K32
            self._bank_kn = kn
            self._bank_n = n
            self._pos = 0
        k = self._pos
        self._pos += 1
        return self._bank_n[k], self._bank_kn[k]

    # ------------------------------------------------------------------ sensing
    def contact(self, obj: GraspObject, P: float, Q: float, *, offset: float = 0.0,
                grasp_offset: float = 0.0, slipping: bool = False, twist: float = 0.0) -> ContactResult | None:
        """The analytic contact of ``obj`` pressed with ``P`` (N) and loaded with the world's signed
        ``Q`` (N, > 0: the pad pushes the object up, so the gel is dragged along -y); None below
        ``min_contact_force``.  ``slipping``: gross slip (``Q = mu P``).  ``twist`` (rad): the object's
        rotation about the pad normal since the contact began (used by a profile with ``torsion``)."""
        P = _checks.real("P", P)
        Q = _checks.real("Q", Q)
        if P <= self.min_contact_force:
            return None
        geo = contact_geometry(obj, P, offset=offset, grasp_offset=grasp_offset, pad=self.pad,
                               patch=self.patch, E_star=self._contact_modulus(obj, P), dome_radius=self.dome_radius)
        q = obj.mu * P if slipping else min(abs(Q), obj.mu * P)
        direction = (0.0, -1.0) if Q >= 0 else (0.0, 1.0)
        grid = None if self._default_pad else self._flat
        res = analytic_contact(geo.pop("shape"), P, q, obj.mu, grid=grid, direction=direction,
                               n_sub=self.n_sub, **geo)
        f = res.forces.copy()
        if _rescale(f, P, q, obj.mu, direction[1]):
            if self._real:
                self._surface(f, obj, P, res.center, res.params["E_star"], float(twist))
            res = dataclasses.replace(res, forces=f)
        return res

    def _surface(self, f: np.ndarray, obj: GraspObject, P: float, center, E_star: float, twist: float) -> None:
        """The profile's surface effects on the nodal forces ``f`` (in place): the rough object's
        texture, then the twist's torsional traction (:mod:`gentlegrasp_min.sim.profiles`).  The mean
        pressure is ``P`` over the cells of the markers that carry normal force."""
        from .profiles import apply_texture, texture_strength, torsion_forces

        prof = self.profile
        if prof.texture and obj.roughness > 0:
            area = np.count_nonzero(f[..., 2]) * self._geom[1] * self._geom[2]
            apply_texture(f, self._texture, texture_strength(obj.roughness, E_star, P / max(area, 1e-12)))
        if prof.torsion and twist != 0.0:
            pad = self.pad
            torsion_forces(f, self._geom[0], center, twist, obj.mu, pad.E / (2.0 * (1.0 + pad.nu)),
                           pad.thickness, self._geom[1] * self._geom[2])
        if self._tilt is not None:
            # on the dome the pressure acts along the surface's normal: each marker's force turned
            # from the flat pad's axes to the dome's (dome_frames), then the field scaled so that its
            # resultant along the grasp axis is still the world's P (by 1 / <cos tilt>, < 1 %)
            on = np.flatnonzero(np.any(f != 0.0, axis=-1).ravel())
            ff = f.reshape(-1, 3)
            ff[on] = np.einsum("mij,mj->mi", self._tilt.reshape(-1, 3, 3)[on], ff[on])
            sz = -ff[on, 2].sum()
            if sz > 0:
                ff[on] *= P / sz

    def _contact_forces(self, obj: GraspObject, P: float, Q: float, offset: float, grasp_offset: float,
                        slipping: bool, twist: float = 0.0):
        """The per-frame path of :meth:`contact` on validated inputs: ``(forces, stick_ratio,
        macro_slip, center)`` of the same contact (the same numbers, without the marker maps of a
        :class:`ContactResult`), or None below ``min_contact_force``."""
        if P <= self.min_contact_force:
            return None
        mu = obj.mu
        E_star = self._contact_modulus(obj, P)
        shape, center, R, L, hx, hy, w = contact_geometry_unchecked(obj, P, offset, grasp_offset, *self._half,
                                                                    self.patch, E_star, self.dome_radius)
        q = mu * P if slipping else min(abs(Q), mu * P)
        direction = (0.0, -1.0) if Q >= 0 else (0.0, 1.0)
        model, macro, scal, _ = contact_model(shape, P, q, mu, E_star if E_star is not None else _E_star(obj.E, obj.nu),
                                               R, L, hx, hy, w)
        g, dx, dy = self._geom
        f = contact_fields(model, g, dx, dy, center, direction, mu, macro, 0.0, self.n_sub, maps=False)[0]
        if _rescale(f, P, q, mu, direction[1]) and self._real:
            self._surface(f, obj, P, center, E_star if E_star is not None else _E_star(obj.E, obj.nu), twist)
        return f, float(scal[0]), bool(macro), np.array(center, dtype=float)

    def _contact_modulus(self, obj: GraspObject, P: float) -> float | None:
        """The Hertz modulus that sets the contact size: the thin-layer law's for a curved object
        under a non-ideal profile, else None (half-space Hertz)."""
        law = self._laws.get(obj.shape) if self._real else None
        if law is None:
            return None
        length = (_cylinder_length(obj, P, self.patch, self._half[1], self.dome_radius)
                  if obj.shape == "cylinder" else None)
        return law.modulus_for(P, relative_radius(obj.curvature_radius, self.dome_radius), _E_star(obj.E, obj.nu),
                               length)

    def sense(self, state: WorldState, obj: GraspObject, pad: int = LEFT, *, t: float | None = None,
              index: int | None = None, grasp_offset: float = 0.0, noise=None,
              scalars: bool = True) -> TactileReading:
        """One frame of the sensor on pad ``pad`` (``LEFT``/``RIGHT``) for the world ``state``.

        ``t`` (s) and ``index`` default to the state's time and frame counter.  ``noise``: an explicit
        ``(rows, cols, 3)`` displacement noise (m) instead of the sensor's own stream (for tests).
        ``scalars=False`` skips eqs. 8-11 (see :meth:`sense_contact`).
        """
        if not isinstance(state, WorldState):
            raise TypeError(f"state must be a sim.WorldState, got {type(state).__name__}")
        if pad not in (LEFT, RIGHT):
            raise ValueError(f"pad must be LEFT (0) or RIGHT (1), got {pad!r}")
        if not isinstance(obj, GraspObject):
            raise TypeError(f"obj must be a GraspObject, got {type(obj).__name__}")
        touching = bool(state.contact[pad])
        P = _checks.real("P", state.normal_force[pad]) if touching else 0.0
        Q = _checks.real("Q", state.tangential_force[pad]) if touching else 0.0
        twist = 0.0
        if self._real and self.profile.torsion and touching:
            # the 2D world's pivot of the object between the pads stands for the 3D pivot about the
            # grasp axis, i.e. about this pad's normal: the object's rotation since contact began
            if self._angle0 is None:
                self._angle0 = float(state.angle)
            twist = float(state.angle) - self._angle0
        c = self._contact_forces(obj, P, Q, _checks.real("offset", state.contact_offset[pad]),
                                 _checks.real("grasp_offset", grasp_offset), bool(state.slipping[pad]), twist)
        return self._read(c, obj.mu, state.t if t is None else t, state.frame if index is None else index,
                          noise, P, Q, scalars)

    def sense_contact(self, contact: ContactResult | None, *, mu: float | None = None, t: float = 0.0,
                      index: int = 0, noise=None, P: float | None = None, Q: float | None = None,
                      scalars: bool = True) -> TactileReading:
        """Run a contact (or None: idle) through compliance, noise, reconstruction and the mask.

        ``mu`` (default ``contact.mu``) is only used for the reading's contact factor.  ``scalars=False``
        skips eqs. 8-11 (NaN; compute them batched later, as :func:`~gentlegrasp_min.sim.run_episode`
        does for frames no controller sees).
        """
        if contact is None:
            c = None
        else:
            c = (contact.forces, contact.stick_ratio, contact.macro_slip, contact.center)
            mu = contact.mu if mu is None else mu
        return self._read(c, mu, t, index, noise, P, Q, scalars)

    def _read(self, c, mu, t, index, noise, P, Q, scalars: bool) -> TactileReading:
        """Compliance, noise, reconstruction, mask and scalars of ``c = (forces, stick_ratio,
        macro_slip, center)`` or None (idle)."""
        M3 = len(self._sigma)
        rows, cols = self.pad.rows, self.pad.cols
        with ONE_BLAS_THREAD:
            if noise is None:
                n, kn = self._next_noise()
            else:
                n = _checks.field("noise", noise, rows, cols).reshape(M3)
                kn = self._K @ n
            u = n.copy()
            f_rec = kn.copy()
            if c is None:
                f_true = np.zeros((rows, cols, 3))
                stick_ratio, macro, center = 0.0, False, np.full(2, np.nan)
                mu = math.nan if mu is None else mu
            else:
                f_true, stick_ratio, macro, center = c
                ff = f_true.reshape(M3)
                nz = np.flatnonzero(ff)
                if self._real:
                    # the forward gel deforms (C_fwd f), the nominal map reconstructs: K C_fwd f
                    if len(nz):
                        f32 = ff[nz].astype(np.float32)
                        u += f32 @ self._Cf32[nz]
                        f_rec += f32 @ self._MT32[nz]
                else:
                    if len(nz):
                        u += ff[nz].astype(np.float32) @ self._C32[nz]      # C f from the loaded DOFs (C = C^T)
                    f_rec += ff
        u = u.reshape(rows, cols, 3)
        f_rec = f_rec.reshape(rows, cols, 3)
        pos = self.measured_reference + u
        mask = np.abs(f_rec[..., 2]) > self.contact_threshold
        f_s = f_rec * mask[..., None]
        if scalars:
            fmn, fmt = _mer_on_contact(f_s, pos, mask)
            cf = 1.0 - fmt / (mu * fmn) if fmn > 0 and mu > 0 else math.nan
            gf = -float(f_s[..., 2].sum())
            lf = float(math.hypot(f_s[..., 0].sum(), f_s[..., 1].sum()))
        else:
            fmn = fmt = cf = gf = lf = math.nan
        return TactileReading(
            index=int(index), time=float(t), positions=pos, displacements=u, forces=f_s,
            raw_forces=f_rec, true_forces=f_true, mask=mask, f_mer_n=float(fmn), f_mer_t=float(fmt), grasp_force=gf,
            load_force=lf, contact_factor=float(cf), stick_ratio=float(stick_ratio), macro_slip=bool(macro),
            in_contact=c is not None, P=math.nan if P is None else float(P),
            Q=math.nan if Q is None else float(Q), center=np.asarray(center, dtype=float),
            reference=self.measured_reference)

    def __repr__(self) -> str:
        if self._real:
            return (f"TactileSensor(profile={self.profile.name!r}, sensor_seed={self.sensor_seed}, "
                    f"n_sub={self.n_sub}, contact_threshold={self.contact_threshold:.3g} N)")
        return (f"TactileSensor(noise_sigma={self.noise_sigma}, n_sub={self.n_sub}, "
                f"contact_threshold={self.contact_threshold:.3g} N)")
