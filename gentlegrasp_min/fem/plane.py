"""2D plane-strain quad4 elements, notebook 02's second step (Pa, m, N/m per thickness).

``D = E / ((1 + nu)(1 - 2 nu)) [[1 - nu, nu, 0], [nu, 1 - nu, 0], [0, 0, (1 - 2 nu) / 2]]`` in Voigt
order ``[xx, yy, xy]``; nodes (-1,-1), (1,-1), (1,1), (-1,1); ``N_a = (1 + xi xi_a)(1 + eta eta_a) / 4``;
``K_e = t sum_g B_g^T D B_g det J_g`` over 2 x 2 Gauss points; DOFs node-major.
"""

from __future__ import annotations

import numpy as np

from .._checks import finite_array, in_range, integer, memory, positive
from .. import plotstyle

#: Natural coordinates of the four nodes, counter-clockwise.
QUAD4_NODES = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
_G = 1.0 / np.sqrt(3.0)
#: 2 x 2 Gauss points (natural coordinates) and weights.
QUAD4_GAUSS = np.array([[-_G, -_G], [_G, -_G], [_G, _G], [-_G, _G]])
QUAD4_WEIGHTS = np.ones(4)


def plane_strain_matrix(E: float, nu: float) -> np.ndarray:
    """Plane-strain elasticity matrix (3, 3) in Pa, Voigt order ``[xx, yy, xy]``."""
    E = positive("E", E)
    nu = in_range("nu", nu, -1.0, 0.5, lo_open=True, hi_open=True)
    c = E / ((1.0 + nu) * (1.0 - 2.0 * nu))
    return c * np.array([[1.0 - nu, nu, 0.0], [nu, 1.0 - nu, 0.0], [0.0, 0.0, 0.5 - nu]])


def quad4_shape(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shape functions (g, 4) and their natural derivatives (g, 4, 2) at natural ``points`` (g, 2)."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    xi, eta = p[:, :1], p[:, 1:]
    a, b = QUAD4_NODES[:, 0], QUAD4_NODES[:, 1]
    N = 0.25 * (1 + xi * a) * (1 + eta * b)
    dN = np.stack([0.25 * a * (1 + eta * b), 0.25 * b * (1 + xi * a)], axis=-1)
    return N, dN


def quad4_B(coords: np.ndarray, points: np.ndarray = QUAD4_GAUSS) -> tuple[np.ndarray, np.ndarray]:
    """Strain-displacement matrices B (..., g, 3, 8) and det J (..., g) of quad4 elements.

    ``coords`` (..., 4, 2) in m; ``points`` (g, 2) natural coordinates.  Raises ValueError for an
    inverted or degenerate element (det J <= 0).
    """
    X = finite_array("coords", coords, shape_tail=(4, 2))
    _, dN = quad4_shape(points)
    J = np.einsum("gai,...aj->...gij", dN, X)          # dx_j / dxi_i
    detJ = np.linalg.det(J)
    if np.any(detJ <= 0):
        raise ValueError("coords: element is inverted or degenerate (det J <= 0); "
                         "nodes must be counter-clockwise")
    dNdx = np.einsum("...gij,gaj->...gai", np.linalg.inv(J), dN)
    B = np.zeros(X.shape[:-2] + (len(dN), 3, 8))
    B[..., 0, 0::2] = dNdx[..., 0]
    B[..., 1, 1::2] = dNdx[..., 1]
    B[..., 2, 0::2] = dNdx[..., 1]
    B[..., 2, 1::2] = dNdx[..., 0]
    return B, detJ


def quad4_stiffness(coords: np.ndarray, E: float, nu: float, thickness: float = 1.0) -> np.ndarray:
    """Plane-strain stiffness (8, 8) in N/m of a quad4 element, 2 x 2 Gauss quadrature.

    ``coords`` (4, 2) (or a batch (..., 4, 2)) node positions in m, counter-clockwise; ``E`` in Pa,
    ``nu`` in (-1, 0.5); ``thickness`` (m) out of plane.  Notebook 02, exercise ``02.quad4_stiffness``.
    """
    D = plane_strain_matrix(E, nu)
    t = positive("thickness", thickness)
    B, detJ = quad4_B(coords)
    return t * np.einsum("...gai,ab,...gbj,...g->...ij", B, D, B, detJ * QUAD4_WEIGHTS)


def quad4_stress(coords: np.ndarray, u_e: np.ndarray, E: float, nu: float,
                 points: np.ndarray = QUAD4_GAUSS) -> np.ndarray:
    """In-plane stress (..., g, 3) in Pa, ``[s_xx, s_yy, s_xy]``, at natural ``points`` of quad4 elements
    with nodal displacements ``u_e`` (..., 8) in m."""
    B, _ = quad4_B(coords, points)
    u = finite_array("u_e", u_e, shape_tail=(8,))
    return np.einsum("ab,...gbj,...j->...ga", plane_strain_matrix(E, nu), B, u)


def quad4_mesh(nx: int, ny: int, width: float, height: float) -> tuple[np.ndarray, np.ndarray]:
    """A structured strip: nodes (ny+1)*(nx+1) x 2 and elements (nx*ny, 4).

    x runs over ``[-width/2, width/2]``, y over ``[-height, 0]`` (the top surface is y = 0, like the
    3D pad's z = 0).  Node ``n = j * (nx + 1) + i``.
    """
    nx, ny = integer("nx", nx, minimum=1), integer("ny", ny, minimum=1)
    width, height = positive("width", width), positive("height", height)
    per_node = 136   # bytes per node of the node and element arrays and their temporaries (upper bound)
    memory(f"quad4_mesh({nx}, {ny})", (nx + 1) * (ny + 1) * per_node,
           lambda limit: f"(nx + 1) * (ny + 1) may be at most {limit // per_node:,}")
    x = np.linspace(-width / 2, width / 2, nx + 1)
    y = np.linspace(-height, 0.0, ny + 1)
    X, Y = np.meshgrid(x, y)
    nodes = np.stack([X.ravel(), Y.ravel()], axis=1)
    i, j = np.meshgrid(np.arange(nx), np.arange(ny))
    n0 = (j * (nx + 1) + i).ravel()
    elements = np.stack([n0, n0 + 1, n0 + nx + 2, n0 + nx + 1], axis=1)
    return nodes, elements


def plot_quad_mesh(nodes: np.ndarray, elements: np.ndarray, displacements: np.ndarray | None = None,
                   *, scale: float = 1.0, ax=None, color: str = "C0", **kwargs):
    """Draw a quad mesh (optionally deformed by ``scale * displacements`` (n, 2)); returns the axes."""
    from matplotlib.collections import PolyCollection

    if ax is None:
        _, ax = plotstyle.subplots()
    xy = np.asarray(nodes, dtype=float)
    if displacements is not None:
        xy = xy + scale * np.asarray(displacements, dtype=float).reshape(xy.shape)
    polys = xy[np.asarray(elements)]
    kwargs.setdefault("linewidths", 0.5)
    ax.add_collection(PolyCollection(polys, facecolors="none", edgecolors=color, **kwargs))
    ax.set_xlim(xy[:, 0].min(), xy[:, 0].max())
    pad = 0.05 * (xy[:, 1].max() - xy[:, 1].min())
    ax.set_ylim(xy[:, 1].min() - pad, xy[:, 1].max() + pad)
    ax.set_aspect("equal")
    return ax
