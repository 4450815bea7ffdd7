"""Global assembly (``scipy.sparse``), constrained solves and static condensation
``K_c = K_kk - K_ki K_ii^{-1} K_ik`` onto kept DOFs (sparse LU, or plane by plane with dense Cholesky
blocks for a layered mesh); global DOF ``dofs_per_node * node + axis``."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.linalg
from scipy.sparse.linalg import splu

from .._checks import finite_array, integer


def _dof_index(name: str, dofs, n_dofs: int) -> np.ndarray:
    idx = np.asarray(dofs if dofs is not None else [], dtype=np.int64).ravel()
    if idx.size and (idx.min() < 0 or idx.max() >= n_dofs):
        raise ValueError(f"{name} must be DOF indices in [0, {n_dofs - 1}], got range "
                         f"[{idx.min()}, {idx.max()}]")
    if np.unique(idx).size != idx.size:
        raise ValueError(f"{name} must not repeat a DOF")
    return idx


def element_dofs(connectivity: np.ndarray, dofs_per_node: int) -> np.ndarray:
    """Global DOF numbers (n_el, nodes_per_element * dofs_per_node), node-major within an element."""
    conn = np.asarray(connectivity, dtype=np.int64)
    d = np.arange(dofs_per_node)
    return (conn[..., None] * dofs_per_node + d).reshape(conn.shape[0], -1)


def assemble(element_matrices: np.ndarray, connectivity: np.ndarray, n_nodes: int,
             dofs_per_node: int) -> sp.csr_matrix:
    """Assemble the global stiffness (n_nodes*dofs_per_node square, CSR) from element matrices.

    ``element_matrices`` (n_el, nd, nd), or one (nd, nd) shared by every element (identical elements);
    ``connectivity`` (n_el, nodes_per_element) node numbers; ``nd = nodes_per_element * dofs_per_node``.
    Notebook 02, exercise ``02.assemble``.
    """
    n_nodes = integer("n_nodes", n_nodes, minimum=1)
    dpn = integer("dofs_per_node", dofs_per_node, minimum=1)
    conn = np.asarray(connectivity)
    if conn.ndim != 2 or not np.issubdtype(conn.dtype, np.integer):
        raise ValueError(f"connectivity must be an integer array (n_elements, nodes_per_element), "
                         f"got {conn.dtype} {conn.shape}")
    if conn.size and (conn.min() < 0 or conn.max() >= n_nodes):
        raise ValueError(f"connectivity must hold node numbers in [0, {n_nodes - 1}]")
    nd = conn.shape[1] * dpn
    Ke = finite_array("element_matrices", element_matrices, shape_tail=(nd, nd))
    if Ke.ndim == 2:
        Ke = np.broadcast_to(Ke, (conn.shape[0], nd, nd))
    elif Ke.shape[0] != conn.shape[0] or Ke.ndim != 3:
        raise ValueError(f"element_matrices must have shape ({conn.shape[0]}, {nd}, {nd}) or ({nd}, {nd}), "
                         f"got {Ke.shape}")
    dofs = element_dofs(conn, dpn).astype(np.int32 if n_nodes * dpn < 2**31 else np.int64)
    rows = np.broadcast_to(dofs[:, :, None], Ke.shape).ravel()
    cols = np.broadcast_to(dofs[:, None, :], Ke.shape).ravel()
    n = n_nodes * dpn
    return sp.coo_matrix((Ke.ravel(), (rows, cols)), shape=(n, n)).tocsr()


def _csr(K) -> sp.csr_matrix:
    if sp.issparse(K):
        return sp.csr_matrix(K, dtype=np.float64)
    K = finite_array("K", K, ndim=2)
    return sp.csr_matrix(K)


def _square(K) -> tuple[sp.csr_matrix, int]:
    """``K`` as CSR and its size; ``ValueError`` unless square."""
    K = _csr(K)
    n = K.shape[0]
    if K.shape != (n, n):
        raise ValueError(f"K must be square, got {K.shape}")
    return K, n


def solve_linear(K, f: np.ndarray, fixed_dofs=()) -> tuple[np.ndarray, np.ndarray]:
    """Solve ``K u = f`` with ``u = 0`` on ``fixed_dofs``; returns ``(u, reactions)`` (n,), (n,).

    ``reactions = K u - f`` are the forces the supports exert (zero on free DOFs up to round-off).
    """
    K, n = _square(K)
    f = finite_array("f", f).ravel()
    if f.size != n:
        raise ValueError(f"f must have {n} entries (one per DOF), got {f.size}")
    fixed = _dof_index("fixed_dofs", fixed_dofs, n)
    free = np.setdiff1d(np.arange(n), fixed)
    u = np.zeros(n)
    if free.size:
        lu = splu(K[free][:, free].tocsc(), permc_spec="MMD_AT_PLUS_A")
        u[free] = lu.solve(f[free])
    return u, K @ u - f


def condense(K, keep_dofs, fixed_dofs=(), *, block: int = 256) -> np.ndarray:
    """Static condensation of ``K`` onto ``keep_dofs``: the dense Schur complement (k, k).

    ``K`` (n, n) sparse or dense, symmetric positive (semi)definite; ``keep_dofs`` the DOFs to keep, in
    the order wanted; ``fixed_dofs`` DOFs held at zero (removed); every other DOF is condensed out
    (unloaded).  Uses one sparse LU of ``K_ii``, never a dense inverse.  The result is symmetrised.
    Notebook 02, exercise ``02.condense``.
    """
    K, n = _square(K)
    keep = _dof_index("keep_dofs", keep_dofs, n)
    fixed = _dof_index("fixed_dofs", fixed_dofs, n)
    if keep.size == 0:
        raise ValueError("keep_dofs must name at least one DOF")
    if np.intersect1d(keep, fixed).size:
        raise ValueError("keep_dofs and fixed_dofs must not overlap")
    mask = np.ones(n, dtype=bool)
    mask[keep] = False
    mask[fixed] = False
    inner = np.flatnonzero(mask)
    Kc = K[keep][:, keep].toarray()
    if inner.size:
        Kik = K[inner][:, keep].tocsc()
        lu = splu(K[inner][:, inner].tocsc(), permc_spec="MMD_AT_PLUS_A")
        KkiT = Kik.T.tocsr()
        for s in range(0, keep.size, block):
            X = lu.solve(Kik[:, s:s + block].toarray())
            Kc[:, s:s + block] -= KkiT @ X
    return 0.5 * (Kc + Kc.T)


def condense_planes(K, planes) -> np.ndarray:
    """Condense ``K`` onto ``planes[0]`` by eliminating ``planes[-1]``, ..., ``planes[1]`` in turn.

    ``planes``: a list of DOF index arrays (free DOFs only; fixed DOFs are simply left out) such that
    plane i couples only to planes i - 1 and i + 1 (block-tridiagonal K).  Every DOF not in a plane is
    treated as fixed.  Returns the dense (n0, n0) Schur complement, symmetrised; equal to
    ``condense(K, planes[0], fixed_dofs=<all others not in planes>)``.
    """
    K = _csr(K)
    n = K.shape[0]
    planes = [_dof_index(f"planes[{i}]", p, n) for i, p in enumerate(planes)]
    if not planes:
        raise ValueError("planes must hold at least one DOF array")
    D = K[planes[-1]][:, planes[-1]].toarray()
    for k in range(len(planes) - 2, -1, -1):
        C = K[planes[k]][:, planes[k + 1]]
        try:
            L = np.linalg.cholesky(D)
        except np.linalg.LinAlgError:
            raise ValueError(f"K is not positive definite on planes {k + 1}.. (is the mesh constrained?)") from None
        Y = scipy.linalg.solve_triangular(L, C.T.toarray(), lower=True, check_finite=False)
        D = K[planes[k]][:, planes[k]].toarray() - Y.T @ Y
    return 0.5 * (D + D.T)
