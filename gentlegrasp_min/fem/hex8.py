"""3D trilinear hex8 elements, 2 x 2 x 2 Gauss quadrature, isotropic linear elasticity (Pa, m, N/m).

Voigt order ``[xx, yy, zz, yz, xz, xy]`` (engineering shear); ``D = lambda m m^T + mu diag(2, 2, 2, 1, 1,
1)``.  Nodes at (+-1, +-1, +-1): face zeta = -1 counter-clockwise, then zeta = +1; ``N_a = (1 + xi xi_a)
(1 + eta eta_a)(1 + zeta zeta_a) / 8``; ``K_e = sum_g B_g^T D B_g det J_g``.  ``bbar=True``: the
mean-dilatation B-bar element (Hughes 1980) against locking near nu = 0.5.  DOFs node-major.
"""

from __future__ import annotations

import numpy as np

from .._checks import finite_array, in_range, positive

#: Natural coordinates of the eight nodes.
HEX8_NODES = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                       [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], dtype=float)
_G = 1.0 / np.sqrt(3.0)
#: 2 x 2 x 2 Gauss points (natural coordinates) and their weights.
HEX8_GAUSS = HEX8_NODES * _G
HEX8_WEIGHTS = np.ones(8)
#: One-point (centre) rule.
HEX8_CENTRE = np.zeros((1, 3))
HEX8_CENTRE_WEIGHT = np.array([8.0])
_M = np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])


def lame(E: float, nu: float) -> tuple[float, float]:
    """Lame parameters ``(lambda, mu)`` in Pa for Young's modulus ``E`` (Pa) and Poisson's ratio ``nu``."""
    E = positive("E", E)
    nu = in_range("nu", nu, -1.0, 0.5, lo_open=True, hi_open=True)
    return E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))


def elasticity_matrix(E: float, nu: float) -> np.ndarray:
    """Isotropic 3D elasticity matrix (6, 6) in Pa, Voigt order ``[xx, yy, zz, yz, xz, xy]``."""
    lam, mu = lame(E, nu)
    return lam * np.outer(_M, _M) + mu * np.diag([2.0, 2.0, 2.0, 1.0, 1.0, 1.0])


def volumetric_split(E: float, nu: float) -> tuple[np.ndarray, np.ndarray]:
    """``(D_dev, D_vol)`` with ``D = D_dev + D_vol`` and ``D_vol = kappa m m^T`` (bulk modulus kappa)."""
    lam, mu = lame(E, nu)
    D_vol = (lam + 2.0 * mu / 3.0) * np.outer(_M, _M)
    return elasticity_matrix(E, nu) - D_vol, D_vol


def hex8_shape(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shape functions (g, 8) and natural derivatives (g, 8, 3) at natural ``points`` (g, 3)."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    f = 1.0 + p[:, None, :] * HEX8_NODES[None, :, :]             # (g, 8, 3): 1 + xi_i xi_a,i
    N = f.prod(axis=-1) / 8.0
    dN = np.empty(f.shape)
    dN[..., 0] = HEX8_NODES[:, 0] * f[..., 1] * f[..., 2] / 8.0
    dN[..., 1] = HEX8_NODES[:, 1] * f[..., 0] * f[..., 2] / 8.0
    dN[..., 2] = HEX8_NODES[:, 2] * f[..., 0] * f[..., 1] / 8.0
    return N, dN


def hex8_B(coords: np.ndarray, points: np.ndarray = HEX8_GAUSS) -> tuple[np.ndarray, np.ndarray]:
    """Strain-displacement matrices B (..., g, 6, 24) and det J (..., g) of hex8 elements.

    ``coords`` (..., 8, 3) in m.  Raises ValueError for an inverted or degenerate element.
    """
    X = finite_array("coords", coords, shape_tail=(8, 3))
    _, dN = hex8_shape(points)
    J = np.einsum("gai,...aj->...gij", dN, X)
    detJ = np.linalg.det(J)
    if np.any(detJ <= 0):
        raise ValueError("coords: element is inverted or degenerate (det J <= 0); use the node order "
                         "of HEX8_NODES (bottom face counter-clockwise, then top face)")
    dNdx = np.einsum("...gij,gaj->...gai", np.linalg.inv(J), dN)
    B = np.zeros(X.shape[:-2] + (len(dN), 6, 24))
    for i in range(3):
        B[..., i, i::3] = dNdx[..., i]
    B[..., 3, 1::3] = dNdx[..., 2]
    B[..., 3, 2::3] = dNdx[..., 1]
    B[..., 4, 0::3] = dNdx[..., 2]
    B[..., 4, 2::3] = dNdx[..., 0]
    B[..., 5, 0::3] = dNdx[..., 1]
    B[..., 5, 1::3] = dNdx[..., 0]
    return B, detJ


def hex8_stiffness(coords: np.ndarray, E: float, nu: float, *, bbar: bool = False) -> np.ndarray:
    """Stiffness (24, 24) in N/m of a trilinear hex8 element (or a batch (..., 24, 24)).

    ``coords`` (8, 3) or (..., 8, 3) node positions in m in the order of ``HEX8_NODES``; ``E`` (Pa) > 0;
    ``nu`` in (-1, 0.5).  Full 2 x 2 x 2 Gauss quadrature (the default); ``bbar=True`` replaces the
    volumetric strain by its element mean (mean-dilatation B-bar: locking-free, passes the patch test).
    Taught in notebook 02.
    """
    if bbar:
        D_dev, D_vol = volumetric_split(E, nu)
        kappa = D_vol[0, 0]
        B, detJ = hex8_B(coords)
        w = detJ * HEX8_WEIGHTS
        K = np.einsum("...gai,ab,...gbj,...g->...ij", B, D_dev, B, w)
        V = w.sum(axis=-1)
        b = np.einsum("...gj,...g->...j", B[..., :3, :].sum(axis=-2), w) / V[..., None]  # mean dilatation
        return K + (kappa * V)[..., None, None] * b[..., :, None] * b[..., None, :]
    D = elasticity_matrix(E, nu)
    B, detJ = hex8_B(coords)
    return np.einsum("...gai,ab,...gbj,...g->...ij", B, D, B, detJ * HEX8_WEIGHTS)


def hex8_stress(coords: np.ndarray, u_e: np.ndarray, E: float, nu: float,
                points: np.ndarray = HEX8_GAUSS) -> np.ndarray:
    """Stress (..., g, 6) in Pa at natural ``points`` of hex8 elements with nodal displacements
    ``u_e`` (..., 24) in m (Voigt order ``[xx, yy, zz, yz, xz, xy]``)."""
    B, _ = hex8_B(coords, points)
    u = finite_array("u_e", u_e, shape_tail=(24,))
    return np.einsum("ab,...gbj,...j->...ga", elasticity_matrix(E, nu), B, u)


def box_coords(dx: float, dy: float, dz: float, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Node coordinates (8, 3) of an axis-aligned box element ``dx x dy x dz`` (m) at ``origin``."""
    size = np.array([positive("dx", dx), positive("dy", dy), positive("dz", dz)])
    return np.asarray(origin, dtype=float) + (HEX8_NODES + 1.0) / 2.0 * size


def rigid_body_modes(coords: np.ndarray) -> np.ndarray:
    """The 3 (2D) or 6 (3D) rigid-body displacement modes, shape (n_modes, n_nodes * dim).

    Translations along each axis and small rotations about the centroid.
    """
    X = np.asarray(coords, dtype=float)
    n, dim = X.shape
    X = X - X.mean(axis=0)
    modes = []
    for i in range(dim):
        t = np.zeros((n, dim))
        t[:, i] = 1.0
        modes.append(t.ravel())
    if dim == 2:
        modes.append(np.stack([-X[:, 1], X[:, 0]], axis=1).ravel())
    else:
        for axis in range(3):
            w = np.zeros(3)
            w[axis] = 1.0
            modes.append(np.cross(w, X).ravel())
    return np.array(modes)
