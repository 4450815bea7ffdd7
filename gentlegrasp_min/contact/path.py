"""The tactile path: tractions -> FEM compliance -> markers (+ noise) -> FEM reconstruction -> contact
factor, for any force map with ``.displacements(forces)`` and ``.forces(displacements)``."""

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

    ``contact`` a :class:`ContactResult` or a force field ``(rows, cols, 3)`` N (then ``mu`` and
    ``reference`` are needed); ``force_map`` has ``.displacements`` and ``.forces``; ``mu`` defaults to
    ``contact.mu``, ``reference`` (m) to ``contact.grid``; ``noise_sigma`` m per displacement component,
    ``seed`` an int or Generator.  ``contact_threshold`` (N or None): markers with ``|f_z|`` at most it are
    left out of eqs. 8-11, so the noise's small forces do not add to ``F_MER,t`` (the paper sums over S).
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
