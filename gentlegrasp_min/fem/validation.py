"""Validation of the FEM: patch tests (a distorted patch reproduces a linear field exactly), the bonded
thin layer under uniform pressure (oedometric deflection) and shear (``tau h / G``), and convergence of
the load-weighted deflection under mesh refinement."""

from __future__ import annotations

import numpy as np

from .._checks import rng as _rng
from .._checks import positive, real
from .assembly import assemble, solve_linear
from .hex8 import elasticity_matrix, hex8_stiffness, hex8_stress
from .plane import plane_strain_matrix, quad4_mesh, quad4_stiffness, quad4_stress


def _patch_solve(nodes, elements, Ke, dim, A, b, interior):
    n = len(nodes)
    K = assemble(Ke, elements, n, dim)
    u_exact = nodes @ A.T + b
    boundary = np.setdiff1d(np.arange(n), interior)
    fixed = (boundary[:, None] * dim + np.arange(dim)).ravel()
    # prescribed displacements: move them to the right-hand side
    ub = np.zeros(n * dim)
    ub[fixed] = u_exact.ravel()[fixed]
    f = -(K @ ub)
    u, _ = solve_linear(K, f, fixed)
    return u + ub, u_exact.ravel()


def patch_test_hex8(*, distortion: float = 0.2, bbar: bool = False, E: float = 1.0e6,
                    nu: float = 0.3, seed=0) -> dict[str, float]:
    """Patch test of hex8 on a 3 x 3 x 3 patch of a unit cube with randomly moved interior nodes.

    Returns ``{"displacement_error", "stress_error"}``: the largest error relative to the size of the
    exact linear field and of its constant stress (round-off, ~1e-12, for a correct element).
    """
    g = _rng(seed)
    d = real("distortion", distortion)
    m = 3
    s = np.linspace(0.0, 1.0, m + 1)
    Z, Y, X = np.meshgrid(s, s, s, indexing="ij")
    nodes = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    idx = lambda k, j, i: (k * (m + 1) + j) * (m + 1) + i  # noqa: E731
    k, j, i = [a.ravel() for a in np.meshgrid(np.arange(m), np.arange(m), np.arange(m), indexing="ij")]
    elements = np.stack([idx(k, j, i), idx(k, j, i + 1), idx(k, j + 1, i + 1), idx(k, j + 1, i),
                         idx(k + 1, j, i), idx(k + 1, j, i + 1), idx(k + 1, j + 1, i + 1), idx(k + 1, j + 1, i)],
                        axis=1)
    inner = (nodes > 0).all(axis=1) & (nodes < 1).all(axis=1)
    interior = np.flatnonzero(inner)
    nodes[interior] += d / m * g.uniform(-1, 1, (interior.size, 3))
    A = g.normal(size=(3, 3)) * 1e-3
    b = g.normal(size=3) * 1e-3
    Ke = hex8_stiffness(nodes[elements], E, nu, bbar=bbar)
    u, u_exact = _patch_solve(nodes, elements, Ke, 3, A, b, interior)
    eps = np.array([A[0, 0], A[1, 1], A[2, 2], A[1, 2] + A[2, 1], A[0, 2] + A[2, 0], A[0, 1] + A[1, 0]])
    sigma = elasticity_matrix(E, nu) @ eps
    stress = hex8_stress(nodes[elements], u.reshape(-1, 3)[elements].reshape(len(elements), 24), E, nu)
    return {"displacement_error": float(np.max(np.abs(u - u_exact)) / np.max(np.abs(u_exact))),
            "stress_error": float(np.max(np.abs(stress - sigma)) / np.max(np.abs(sigma)))}


def patch_test_quad4(*, distortion: float = 0.2, E: float = 1.0e6, nu: float = 0.3, seed=0) -> dict[str, float]:
    """Patch test of the plane-strain quad4 on a 3 x 3 patch with randomly moved interior nodes."""
    g = _rng(seed)
    d = real("distortion", distortion)
    nodes, elements = quad4_mesh(3, 3, 1.0, 1.0)
    inner = (np.abs(nodes[:, 0]) < 0.5 - 1e-12) & (nodes[:, 1] > -1 + 1e-12) & (nodes[:, 1] < -1e-12)
    interior = np.flatnonzero(inner)
    nodes = nodes.copy()
    nodes[interior] += d / 3 * g.uniform(-1, 1, (interior.size, 2))
    A = g.normal(size=(2, 2)) * 1e-3
    b = g.normal(size=2) * 1e-3
    Ke = quad4_stiffness(nodes[elements], E, nu)
    u, u_exact = _patch_solve(nodes, elements, Ke, 2, A, b, interior)
    sigma = plane_strain_matrix(E, nu) @ np.array([A[0, 0], A[1, 1], A[0, 1] + A[1, 0]])
    stress = quad4_stress(nodes[elements], u.reshape(-1, 2)[elements].reshape(len(elements), 8), E, nu)
    return {"displacement_error": float(np.max(np.abs(u - u_exact)) / np.max(np.abs(u_exact))),
            "stress_error": float(np.max(np.abs(stress - sigma)) / np.max(np.abs(sigma)))}


def oedometric_deflection(pad, pressure: float) -> float:
    """``p h (1 + nu)(1 - 2 nu) / (E (1 - nu))`` (m): deflection of a bonded, laterally confined layer."""
    return real("pressure", pressure) * pad.thickness / pad.oedometric_modulus


def shear_deflection(pad, shear: float) -> float:
    """``tau h / G`` (m): tangential surface displacement of a bonded layer in simple shear."""
    return real("shear", shear) * pad.thickness / pad.shear_modulus


def bump_pressure(p0: float, radius: float):
    """A smooth axisymmetric pressure ``p0 cos^2(pi r / (2 radius))`` for r < radius (Pa), as a
    traction function ``t(x, y) -> (..., 3)`` for :func:`~.forcemap.surface_loads` (pressing: t_z < 0)."""
    p0, radius = positive("p0", p0), positive("radius", radius)

    def traction(x, y):
        r = np.hypot(x, y)
        p = np.where(r < radius, p0 * np.cos(0.5 * np.pi * np.minimum(r / radius, 1.0)) ** 2, 0.0)
        return np.stack([np.zeros_like(p), np.zeros_like(p), -p], axis=-1)

    return traction


def load_weighted_deflection(pad, p0: float = 1.0e3, radius: float | None = None) -> float:
    """``delta = -f . u / P`` (m) under :func:`bump_pressure` (default radius: a third of the smaller
    pad half-width), the load-weighted mean indentation; converges from below as the mesh refines."""
    from .forcemap import solve, surface_loads

    if radius is None:
        radius = min(pad.rows - 1, pad.cols - 1) * pad.pitch / 3.0
    f = surface_loads(pad, bump_pressure(p0, radius))
    sol = solve(pad, f)
    return float((f * sol.displacements).sum() / -f[:, 2].sum())


def convergence_rate(values, h) -> float:
    """Observed order ``p`` of convergence from three values at mesh sizes ``h`` halving (or any ratio):
    ``p = log((v1 - v0) / (v2 - v1)) / log(h0 / h1)`` assuming a constant ratio ``h0/h1 = h1/h2``."""
    v = np.asarray(values, dtype=float)
    h = np.asarray(h, dtype=float)
    if v.shape != (3,) or h.shape != (3,):
        raise ValueError("values and h must each hold three numbers")
    return float(np.log(abs((v[1] - v[0]) / (v[2] - v[1]))) / np.log(h[0] / h[1]))
