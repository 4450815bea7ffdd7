"""1D bar elements, the warm-up of notebook 02: ``k_e = (E A / L) [[1, -1], [-1, 1]]`` (N/m) for
Young's modulus ``E`` (Pa), section ``A`` (m^2), length ``L`` (m); a bar fixed at one end with tip load
``P`` has the exact tip displacement ``u = P L / (E A)``, which linear elements reproduce."""

from __future__ import annotations

import numpy as np

from .._checks import integer, positive, real


def bar_stiffness(E: float, A: float, L: float) -> np.ndarray:
    """Stiffness matrix (2, 2) in N/m of a two-node axial bar element."""
    E, A, L = positive("E", E), positive("A", A), positive("L", L)
    k = E * A / L
    return k * np.array([[1.0, -1.0], [-1.0, 1.0]])


def bar_mesh(n_elements: int, L: float) -> tuple[np.ndarray, np.ndarray]:
    """Nodes ``x`` (n+1,) in m and connectivity (n, 2) of a bar of length ``L`` cut into ``n`` elements."""
    n = integer("n_elements", n_elements, minimum=1)
    L = positive("L", L)
    x = np.linspace(0.0, L, n + 1)
    conn = np.stack([np.arange(n), np.arange(1, n + 1)], axis=1)
    return x, conn


def bar_tip_displacement(P: float, E: float, A: float, L: float) -> float:
    """The exact tip displacement ``P L / (E A)`` (m) of a bar fixed at x = 0 with tip load ``P`` (N)."""
    return real("P", P) * positive("L", L) / (positive("E", E) * positive("A", A))
