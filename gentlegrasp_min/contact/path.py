"""The tactile path the simulator uses: tractions → FEM compliance → markers (+ noise) → FEM → cf.

Taught in ``notebooks/03_contact_factor.ipynb`` (and used by the tactile sensor model of notebook 04).
Works with any force map that has ``.displacements(forces)`` and ``.forces(displacements)`` for marker
fields (``gentlegrasp_min.fem.build_force_map``); this module does not import the FEM itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._checks import field, non_negative, positive, rng
from .analytic import ContactResult
from .measures import contact_factor, grasp_force, mer_forces

__all__ = ["TactileSample", "tactile_path"]


@dataclass(frozen=True)
class TactileSample:
    """One simulated tactile measurement (fields ``(rows, cols, 3)``, SI units).

    ``true_forces`` are the nodal forces applied by the contact; ``displacements`` the marker
    displacements the camera measures (FEM compliance plus noise); ``positions = reference +
    displacements``; ``forces`` the forces the FEM reconstructs from the measured displacements;
    ``f_mer_n``, ``f_mer_t`` (eqs. 9-10), ``contact_factor`` (eq. 8) and ``grasp_force`` (eq. 11) are
    computed from the reconstructed forces on the measured surface, over ``mask`` (all markers when
    no contact threshold was given).
    """

    true_forces: np.ndarray
    displacements: np.ndarray
    positions: np.ndarray
    forces: np.ndarray
    f_mer_n: float
    f_mer_t: float
    contact_factor: float
    grasp_force: float
    mask: np.ndarray


def tactile_path(contact, force_map, *, mu: float | None = None, reference=None,
                 noise_sigma: float = 0.0, seed=0, contact_threshold: float | None = None) -> TactileSample:
    """Run nodal forces through the sensor: ``u = C f``, ``u + noise``, ``f_rec = K (u + noise)``.

    Parameters
    ----------
    contact : :class:`~gentlegrasp_min.contact.analytic.ContactResult`, or a force field
        ``(rows, cols, 3)`` (N) — then ``mu`` and ``reference`` must be given.
    force_map : object with ``.displacements(forces)`` and ``.forces(displacements)`` (the FEM).
    mu : friction for the contact factor; defaults to ``contact.mu``.
    reference : ``(rows, cols, 3)`` reference marker positions (m); defaults to ``contact.grid``.
    noise_sigma : standard deviation (m) of Gaussian noise on every displacement component.
    seed : int or numpy Generator for the noise.
    contact_threshold : N or None.  With noise every marker carries a small reconstructed force whose
        norm adds to ``F_MER,t``; the paper sums over the contact surface S only.  Given a threshold,
        markers with ``|f_z| <= contact_threshold`` are left out of eqs. 8-11 (as
        ``fem.contact_mask``, whose default threshold ``fem.noise.DEFAULT_FORCE_THRESHOLD`` ≈ 5.7e-3 N
        suits the default pad).
    """
    if isinstance(contact, ContactResult):
        f = contact.forces
        mu = contact.mu if mu is None else mu
        reference = contact.grid if reference is None else reference
    else:
        f = field("contact", contact)
        if mu is None or reference is None:
            raise ValueError("contact: a bare force field needs mu and reference as well")
    mu = positive("mu", mu)
    ref = field("reference", reference, f.shape[-3], f.shape[-2])
    sigma = non_negative("noise_sigma", noise_sigma)
    gen = rng(seed)
    u = np.asarray(force_map.displacements(f), dtype=np.float64)
    if u.shape != f.shape:
        raise ValueError(f"force_map returned displacements of shape {u.shape}, expected {f.shape}")
    if sigma > 0:
        u = u + gen.normal(0.0, sigma, size=u.shape)
    pos = ref + u
    f_rec = np.asarray(force_map.forces(u), dtype=np.float64)
    if contact_threshold is None:
        mask = np.ones(f_rec.shape[:-1], dtype=bool)
    else:
        mask = np.abs(f_rec[..., 2]) > non_negative("contact_threshold", contact_threshold)
    f_s = np.where(mask[..., None], f_rec, 0.0)
    fmn, fmt = mer_forces(f_s, pos)
    cf = contact_factor(f_s, pos, mu)
    return TactileSample(true_forces=f, displacements=u, positions=pos, forces=f_rec, f_mer_n=fmn,
                         f_mer_t=fmt, contact_factor=cf, grasp_force=grasp_force(f_s), mask=mask)
