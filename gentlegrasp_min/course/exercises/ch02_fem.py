"""Checks for notebook 02 (FEM force map): element stiffness, assembly, condensation; a failing check
names the physical property violated and the usual cause."""

from __future__ import annotations

import numpy as np

from . import as_floats, assert_close, exercise, precision


def _dense(K) -> np.ndarray:
    if hasattr(K, "toarray"):
        K = K.toarray()
    return as_floats(K)


_UNIT = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
_SKEW = np.array([[0.0, 0.0], [2.0, 0.3], [2.4, 1.6], [0.2, 1.1]]) * 1e-3

# ---------------------------------------------------------------- 02.quad4_stiffness
def _natural_derivatives_stiffness(coords, E, nu, *, det: bool) -> np.ndarray:
    """K built with dN/dxi in place of dN/dx (no J^-1), with or without det J: a common mistake."""
    from ...fem import plane_strain_matrix, quad4_B
    from ...fem.plane import QUAD4_GAUSS, QUAD4_WEIGHTS, quad4_shape

    _, dN = quad4_shape(QUAD4_GAUSS)
    _, detJ = quad4_B(coords)
    B = np.zeros((len(dN), 3, 8))
    B[:, 0, 0::2], B[:, 1, 1::2] = dN[..., 0], dN[..., 1]
    B[:, 2, 0::2], B[:, 2, 1::2] = dN[..., 1], dN[..., 0]
    w = QUAD4_WEIGHTS * (detJ if det else 1.0)
    return np.einsum("gai,ab,gbj,g->ij", B, plane_strain_matrix(E, nu), B, w)


def _named_quad4_mistake(K, coords, E, nu) -> str:
    """The hint for a K that is one of the named mistakes on this element (and wrong), or ''."""
    from ...fem import quad4_stiffness

    ref = quad4_stiffness(coords, E, nu)
    if K.shape != ref.shape or np.allclose(K, ref, rtol=1e-6, atol=1e-9 * np.abs(ref).max()):
        return ""
    for det, also in ((True, ""), (False, " (and include det(J) w_g at each Gauss point)")):
        if np.allclose(K, _natural_derivatives_stiffness(coords, E, nu, det=det), rtol=1e-6):
            return ("B holds dN/dxi, the derivatives in the natural coordinates: map them to the element, "
                    f"dN/dx = J^-1 dN/dxi at each Gauss point{also}")
    return ""


quad4 = exercise("02.quad4_stiffness", "Plane-strain quad4 element stiffness (2 x 2 Gauss points)",
                 "gentlegrasp_min.fem:quad4_stiffness")


@quad4.check("returns a symmetric 8 x 8 matrix")
def _q_shape(fn):
    K = _dense(fn(_UNIT, 1.0e6, 0.3))
    if K.shape != (8, 8):
        raise AssertionError(f"expected shape (8, 8) (4 nodes x 2 DOFs), got {K.shape}")
    tol = max(1e-10, precision(K))
    if not np.allclose(K, K.T, rtol=tol, atol=tol * np.abs(K).max()):
        raise AssertionError("K is not symmetric: use K = sum_g B^T D B det(J) w_g (B^T on the left)")


@quad4.check("unit square, E = 1 MPa, nu = 0.3: matches the reference entries")
def _q_unit(fn):
    from ...fem import quad4_B, quad4_stiffness

    K = _dense(fn(_UNIT, 1.0e6, 0.3))
    ref = quad4_stiffness(_UNIT, 1.0e6, 0.3)
    if K.shape == ref.shape and not np.allclose(K, ref, rtol=1e-8, atol=1e-6):
        B, detJ = quad4_B(_UNIT)
        E, nu = 1.0e6, 0.3
        D_stress = E / (1 - nu ** 2) * np.array([[1, nu, 0], [nu, 1, 0], [0, 0, (1 - nu) / 2]])
        K_stress = np.einsum("gai,ab,gbj,g->ij", B, D_stress, B, detJ)
        if np.allclose(K, K_stress, rtol=1e-6):
            raise AssertionError("your K is the PLANE-STRESS stiffness; the gel strip is in plane STRAIN: "
                                 "D = E/((1+nu)(1-2nu)) [[1-nu, nu, 0], [nu, 1-nu, 0], [0, 0, (1-2nu)/2]]")
        hint = _named_quad4_mistake(K, _UNIT, 1.0e6, 0.3)
        if hint:
            raise AssertionError(hint)
        if np.allclose(K * 4, ref, rtol=1e-6) or np.allclose(K / 4, ref, rtol=1e-6):
            raise AssertionError("K is off by a factor 4: include det(J) (= area/4 for a rectangle) and the "
                                 "Gauss weights (1 each for the 2 x 2 rule)")
    assert_close(K, ref, "K for the unit square (plane-strain D, 2 x 2 Gauss points with weight 1, "
                 "det(J) at each point)", rtol=1e-8, atol=1e-6)


@quad4.check("exactly 3 zero-energy modes (2 translations + 1 rotation), and they are rigid motions")
def _q_modes(fn):
    from ...fem import rigid_body_modes

    K = _dense(fn(_SKEW, 1.0e6, 0.3))
    hint = _named_quad4_mistake(K, _SKEW, 1.0e6, 0.3)
    if hint:
        raise AssertionError(f"a distorted element: {hint}")
    w = np.linalg.eigvalsh(0.5 * (K + K.T).astype(float))
    tol = max(1e-9, precision(K)) * np.abs(w).max()
    n_zero = int(np.sum(np.abs(w) < tol))
    if np.any(w < -tol):
        raise AssertionError(f"K has a negative eigenvalue {w.min():.3g}: an element must store energy >= 0")
    if n_zero != 3:
        raise AssertionError(f"K has {n_zero} zero eigenvalues, expected 3. More than 3 means spurious "
                             "'hourglass' modes (too few Gauss points: use 2 x 2); fewer means the rigid "
                             "motions cost energy (check the B matrix rows)")
    R = rigid_body_modes(_SKEW)
    if np.abs(K @ R.T).max() > max(1e-8, precision(K)) * np.abs(K).max() * np.abs(R).max():
        raise AssertionError("K u != 0 for a rigid translation or rotation: check B (eps_xy = du_x/dy + du_y/dx)")


@quad4.check("a distorted element (general Jacobian) and scale invariance")
def _q_skew(fn):
    from ...fem import quad4_stiffness

    K = _dense(fn(_SKEW, 2.0e5, 0.45))
    hint = _named_quad4_mistake(K, _SKEW, 2.0e5, 0.45)
    if hint:
        raise AssertionError(f"a distorted element: {hint}")
    assert_close(K, quad4_stiffness(_SKEW, 2.0e5, 0.45),
                 "K for a distorted quadrilateral (use dN/dx = J^-1 dN/dxi and det(J) at each Gauss "
                 "point, not the values of a rectangle)", rtol=1e-8, atol=1e-9)
    K2 = _dense(fn(_SKEW * 10.0, 2.0e5, 0.45))
    assert_close(K2, K, "K of the same element 10 x larger (a plane-strain element's stiffness per unit "
                 "thickness does not depend on its size: B ~ 1/L and the area ~ L^2)", rtol=1e-8, atol=1e-9)


# ---------------------------------------------------------------- 02.assemble
assemble_ex = exercise("02.assemble", "Assembly of element matrices into the global stiffness",
                       "gentlegrasp_min.fem:assemble")


@assemble_ex.check("returns a scipy.sparse CSR matrix (the full pad has ~10^4 DOFs: dense would not fit)")
def _a_format(fn):
    import scipy.sparse as sp

    k = np.array([[1.0, -1.0], [-1.0, 1.0]])
    K = fn(np.stack([k, k]), np.array([[0, 1], [1, 2]]), 3, 1)
    if not sp.issparse(K):
        raise AssertionError(f"got a {type(K).__name__}: return a scipy.sparse CSR matrix, "
                             "sp.coo_matrix((values, (rows, cols)), shape=(n, n)).tocsr()")
    if K.format != "csr":
        raise AssertionError(f"got a sparse matrix in {K.format.upper()} format: convert it with .tocsr() "
                             "(CSR sums the duplicate entries and is what the solvers and slicing expect)")


@assemble_ex.check("1D bar of 3 different elements (1 DOF per node) equals the hand-built matrix")
def _a_bar(fn):
    k = np.array([5.0, 7.0, 11.0])
    ke = k[:, None, None] * np.array([[1.0, -1.0], [-1.0, 1.0]])
    conn = np.array([[0, 1], [1, 2], [2, 3]])
    K = _dense(fn(ke, conn, 4, 1))
    hand = np.array([[5, -5, 0, 0], [-5, 12, -7, 0], [0, -7, 18, -11], [0, 0, -11, 11]], dtype=float)
    if K.shape != (4, 4):
        raise AssertionError(f"expected a (4, 4) matrix for 4 nodes x 1 DOF, got {K.shape}")
    if np.isclose(K[1, 1], 7.0) or np.isclose(K[2, 2], 11.0):
        raise AssertionError("K[1, 1] should be k1 + k2 = 12 (got the last element's value alone): the "
                             "contributions of elements sharing a node must be ADDED, not overwritten "
                             "(COO->CSR sums duplicates)")
    assert_close(K, hand, "assembled stiffness of springs 5, 7, 11 N/m in a chain (element e must use "
                 "element_matrices[e])", rtol=1e-12)


@assemble_ex.check("two different quad4 elements (2 DOFs per node): DOF numbering 2*node + axis")
def _a_quad(fn):
    from ...fem import quad4_mesh, quad4_stiffness

    nodes, elems = quad4_mesh(2, 1, 2.0e-3, 1.0e-3)
    nodes = nodes.copy()
    nodes[5] += [0.4e-3, 0.2e-3]  # distort the second element so the two matrices differ
    Ke = quad4_stiffness(nodes[elems], 1.0e6, 0.3)
    K = _dense(fn(Ke, elems, len(nodes), 2))
    ref = np.zeros((12, 12))
    for e, ke in zip(elems, Ke):
        d = (e[:, None] * 2 + np.arange(2)).ravel()
        ref[np.ix_(d, d)] += ke
    if K.shape != (12, 12):
        raise AssertionError(f"expected (12, 12) for 6 nodes x 2 DOFs, got {K.shape}")
    assert_close(K, ref, "assembled stiffness of two quads (element DOF j = node-major "
                 "[ux0, uy0, ux1, ...] goes to global DOF 2*node + axis)", rtol=1e-10, atol=1e-9)


@assemble_ex.check("one shared (nd, nd) matrix is used for every element")
def _a_shared(fn):
    from ...fem import quad4_mesh, quad4_stiffness

    nodes, elems = quad4_mesh(3, 2, 3.0e-3, 2.0e-3)
    ke = quad4_stiffness(nodes[elems[0]], 1.0e6, 0.3)
    K1 = _dense(fn(ke, elems, len(nodes), 2))
    K2 = _dense(fn(np.broadcast_to(ke, (len(elems), 8, 8)).copy(), elems, len(nodes), 2))
    assert_close(K1, K2, "assembly with one (8, 8) matrix for identical elements versus a stack of copies "
                 "(broadcast the single matrix to every element)", rtol=1e-12, atol=1e-9)
    w = np.linalg.eigvalsh(K1)
    if np.sum(np.abs(w) < 1e-9 * w.max()) != 3:
        raise AssertionError("the assembled (unconstrained) strip should have exactly 3 rigid-body modes")


# ---------------------------------------------------------------- 02.condense
condense_ex = exercise("02.condense", "Static condensation (Schur complement) onto the kept DOFs",
                       "gentlegrasp_min.fem:condense")


def _spring_chain(n: int, k: float) -> np.ndarray:
    K = np.zeros((n + 1, n + 1))
    for i in range(n):
        K[i:i + 2, i:i + 2] += k * np.array([[1, -1], [-1, 1]])
    return K


@condense_ex.check("returns a dense numpy array (the condensed matrix is full)")
def _c_format(fn):
    Kc = fn(_spring_chain(3, 10.0), [3], [0])
    if not isinstance(Kc, np.ndarray):
        raise AssertionError(f"got a {type(Kc).__name__}: return a dense numpy.ndarray (the Schur "
                             "complement couples every marker with every other, so it is full; call "
                             ".toarray() on sparse blocks)")


@condense_ex.check("springs in series: 4 springs k fixed at one end, kept tip -> k/4")
def _c_series(fn):
    K = _spring_chain(4, 100.0)
    Kc = _dense(fn(K, [4], [0]))
    if Kc.shape != (1, 1):
        raise AssertionError(f"condensing onto one DOF must give a (1, 1) matrix, got {Kc.shape}")
    if np.isclose(Kc[0, 0], 100.0):
        raise AssertionError("got k = 100, the tip spring alone: you took K_kk without subtracting "
                             "K_ki K_ii^-1 K_ik (the interior nodes must be eliminated, not ignored)")
    assert_close(Kc, [[25.0]], "stiffness of 4 springs of 100 N/m in series", rtol=1e-9)


@condense_ex.check("random SPD matrix: equals K_kk - K_ki K_ii^-1 K_ik, fixed DOFs removed")
def _c_random(fn):
    g = np.random.default_rng(2)
    A = g.normal(size=(9, 9))
    K = A @ A.T + 9 * np.eye(9)
    keep, fixed = np.array([7, 1, 4]), np.array([0, 8])
    inner = np.array([2, 3, 5, 6])
    ref = K[np.ix_(keep, keep)] - K[np.ix_(keep, inner)] @ np.linalg.solve(K[np.ix_(inner, inner)],
                                                                           K[np.ix_(inner, keep)])
    Kc = _dense(fn(K, keep, fixed))
    if Kc.shape != (3, 3):
        raise AssertionError(f"expected (3, 3), got {Kc.shape}")
    assert_close(Kc, ref, "Schur complement in the order of keep_dofs (fixed DOFs are held at zero, so "
                 "they are dropped, not condensed)", rtol=1e-9, atol=1e-9)


@condense_ex.check("reproduces the full solve: loads on the kept DOFs give the same displacements")
def _c_solve(fn):
    from ...fem import quad4_mesh, quad4_stiffness, assemble, solve_linear

    nodes, elems = quad4_mesh(4, 2, 4.0e-3, 2.0e-3)
    K = assemble(quad4_stiffness(nodes[elems], 1.0e6, 0.4), elems, len(nodes), 2)
    bottom = np.flatnonzero(np.isclose(nodes[:, 1], -2.0e-3))
    top = np.flatnonzero(np.isclose(nodes[:, 1], 0.0))
    fixed = (bottom[:, None] * 2 + np.arange(2)).ravel()
    keep = (top[:, None] * 2 + np.arange(2)).ravel()
    f = np.zeros(2 * len(nodes))
    f[keep] = np.random.default_rng(0).normal(size=keep.size)
    u, _ = solve_linear(K, f, fixed)
    Kc = _dense(fn(K, keep, fixed))
    # a single-precision Kc is judged at its precision, amplified by the solve (its condition number)
    low = precision(Kc) * np.linalg.cond(np.asarray(Kc, dtype=float)) if precision(Kc) else 0.0
    assert_close(np.linalg.solve(np.asarray(Kc, dtype=float), f[keep]), u[keep], "top displacements from "
                 "the condensed stiffness versus the full solve", rtol=max(1e-8, low),
                 atol=max(1e-12, low * np.abs(u[keep]).max()))
