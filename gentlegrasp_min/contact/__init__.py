"""Contact stage: the paper's contact measures (eqs. 1-11) and analytic Hertz/Cattaneo-Mindlin contact.

Taught in ``notebooks/03_contact_factor.ipynb``.

* :mod:`.measures` — ``surface_normals`` (eq. 1), ``decompose`` (eqs. 2-3), ``average_normal`` and
  ``resultant_forces`` (eqs. 5-7), ``mer_forces`` (eqs. 9-10), ``contact_factor`` (eq. 8) and
  ``grasp_force`` (eq. 11), for one frame ``(rows, cols, 3)`` or batches ``(..., rows, cols, 3)``.
  The module docstring explains how the paper's inconsistent signs (eqs. 2, 3, 6, 7, 11) are handled:
  the package works with magnitudes.
* :mod:`.analytic` — ``analytic_contact(shape, P, Q, mu, ...)`` for a sphere, a cylinder and a block:
  nodal forces on the marker grid, stick/slip map, stick ratio, macro slip.
* :mod:`.path` — ``tactile_path(contact, force_map, noise_sigma=..., seed=...)``: tractions → FEM
  compliance → noisy markers → FEM reconstruction → contact factor.

Conventions: SI units; forces are exerted by the object on the gel (pressing: ``f_z < 0``).
"""

from .analytic import (E_GEL, E_OBJECT, NU_GEL, NU_OBJECT, SHAPES, ContactResult, analytic_contact,
                       default_grid, effective_modulus, hertz_cylinder, hertz_sphere,
                       hertz_sphere_deflection, mindlin_stick_ratio, plot_contact)
from .measures import (average_normal, contact_factor, decompose, grasp_force, local_friction_ratio,
                       mer_forces, resultant_forces, surface_normals)
from .path import TactileSample, tactile_path

__all__ = ["surface_normals", "decompose", "mer_forces", "contact_factor", "grasp_force",
           "average_normal", "resultant_forces", "local_friction_ratio",
           "ContactResult", "analytic_contact", "effective_modulus", "hertz_sphere", "hertz_cylinder",
           "mindlin_stick_ratio", "hertz_sphere_deflection", "default_grid", "plot_contact", "SHAPES",
           "E_GEL", "NU_GEL", "E_OBJECT", "NU_OBJECT", "TactileSample", "tactile_path"]
