"""Stage 3, the contact: the paper's contact measures on a marker field (eqs. 1-11: normals, MER
forces, contact factor, grasp force), analytic Hertz / Cattaneo-Mindlin contact giving nodal forces,
the frictionless FEM contact, and the tactile path through the FEM; it takes marker fields and force
maps and gives forces (N) and measures to the controllers and the simulator."""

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
