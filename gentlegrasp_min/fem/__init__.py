"""Stage 2, the FEM: the linear elastic finite-element force map of the gel pad (paper, Sec. II-A).

It takes a :class:`GelPad` and gives a :class:`ForceMap` ``f = K u`` between marker displacements (m)
and nodal forces (N), built from bar, quad4 and hex8 elements, assembly and static condensation, with
its noise and contact-mask tools and its validation.  ``python -m gentlegrasp_min forcemap`` prints it.
"""

from __future__ import annotations


from .assembly import assemble, condense, element_dofs, solve_linear
from .bar import bar_mesh, bar_stiffness, bar_tip_displacement
from .forcemap import (CACHE_KIND, ELEMENTS, FEM_MODEL_VERSION, ForceMap, GelPad, PadMesh, PadSolution,
                       build_force_map, cache_key, cache_path, clear_memo, element_matrix, pad_mesh,
                       pad_stiffness, plot_section, solve, surface_loads)
from .hex8 import (HEX8_GAUSS, HEX8_NODES, box_coords, elasticity_matrix, hex8_B, hex8_shape, hex8_stiffness,
                   hex8_stress, lame, rigid_body_modes, volumetric_split)
from .noise import (DEFAULT_FORCE_THRESHOLD, PAPER_THRESHOLD_DISPLACEMENT, PAPER_THRESHOLD_NEWTON,
                    NoiseAmplification, condition_number, contact_mask, mask_forces, noise_amplification,
                    normal_force_threshold, plot_force_field, stiffness_spectrum)
from .plane import (QUAD4_GAUSS, QUAD4_NODES, plane_strain_matrix, plot_quad_mesh, quad4_B, quad4_mesh,
                    quad4_shape, quad4_stiffness, quad4_stress)
from .validation import (bump_pressure, convergence_rate, load_weighted_deflection, oedometric_deflection,
                         patch_test_hex8, patch_test_quad4, shear_deflection)


def describe(force_map: ForceMap) -> str:
    """A short human-readable summary of a force map: mesh, build time, cache, conditioning, checks."""
    pad = force_map.pad
    mesh = pad_mesh(pad)
    patch = patch_test_hex8(bbar=pad.element == "hex8_bbar")
    lines = [
        f"FEM force map ({FEM_MODEL_VERSION}) of GelPad({pad.rows} x {pad.cols} markers, pitch "
        f"{pad.pitch * 1e3:g} mm, thickness {pad.thickness * 1e3:g} mm, E = {pad.E / 1e6:g} MPa, "
        f"nu = {pad.nu:g}, {pad.element}, layers = {pad.layers}, refine = {pad.refine})",
        f"  mesh: {len(mesh.elements)} elements, {mesh.n_nodes} nodes, {3 * mesh.n_nodes} DOFs "
        f"-> condensed onto {3 * pad.n_markers} marker DOFs",
        f"  obtained from: {force_map.source} in {force_map.build_time:.3f} s",
        f"  cache file: {force_map.cache_path if force_map.cache_path else '(not cached)'}",
        f"  condition number of K: {condition_number(force_map):.3g}",
        f"  hex8 patch test (distorted 3x3x3 patch): displacement error {patch['displacement_error']:.1e}, "
        f"stress error {patch['stress_error']:.1e}",
    ]
    return "\n".join(lines)


__all__ = [
    "GelPad", "PadMesh", "PadSolution", "ForceMap", "build_force_map", "cache_key", "cache_path", "clear_memo",
    "pad_mesh", "pad_stiffness", "element_matrix", "solve", "surface_loads", "plot_section",
    "FEM_MODEL_VERSION", "CACHE_KIND", "ELEMENTS",
    "bar_stiffness", "bar_mesh", "bar_tip_displacement",
    "plane_strain_matrix", "quad4_shape", "quad4_B", "quad4_stiffness", "quad4_stress", "quad4_mesh",
    "plot_quad_mesh", "QUAD4_NODES", "QUAD4_GAUSS",
    "elasticity_matrix", "lame", "volumetric_split", "hex8_shape", "hex8_B", "hex8_stiffness", "hex8_stress",
    "box_coords", "rigid_body_modes", "HEX8_NODES", "HEX8_GAUSS",
    "assemble", "condense", "solve_linear", "element_dofs",
    "noise_amplification", "NoiseAmplification", "contact_mask", "mask_forces", "normal_force_threshold",
    "DEFAULT_FORCE_THRESHOLD", "PAPER_THRESHOLD_DISPLACEMENT", "PAPER_THRESHOLD_NEWTON", "stiffness_spectrum", "condition_number",
    "plot_force_field",
    "patch_test_hex8", "patch_test_quad4", "oedometric_deflection", "shear_deflection", "bump_pressure",
    "load_weighted_deflection", "convergence_rate",
    "describe",
]
