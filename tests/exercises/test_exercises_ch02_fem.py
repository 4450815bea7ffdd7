"""The exercise checks of notebook 02 pass on the reference and fail on plausible wrong answers."""

import numpy as np
import pytest
import scipy.sparse as sp

from gentlegrasp_min.course.exercises import get_exercise, run_checks
from gentlegrasp_min.fem import quad4_B, quad4_stiffness, condense
from gentlegrasp_min.fem.plane import QUAD4_WEIGHTS


@pytest.mark.parametrize("ex_id", ["02.quad4_stiffness", "02.assemble", "02.condense"])
def test_reference_passes(ex_id):
    ex = get_exercise(ex_id)
    assert run_checks(ex, ex.reference_object()).passed


def _plane_stress(coords, E, nu):
    B, detJ = quad4_B(coords)
    D = E / (1 - nu ** 2) * np.array([[1, nu, 0], [nu, 1, 0], [0, 0, (1 - nu) / 2]])
    return np.einsum("gai,ab,gbj,g->ij", B, D, B, detJ * QUAD4_WEIGHTS)


def _one_point(coords, E, nu):
    from gentlegrasp_min.fem import plane_strain_matrix
    B, detJ = quad4_B(coords, np.zeros((1, 2)))
    return np.einsum("gai,ab,gbj,g->ij", B, plane_strain_matrix(E, nu), B, detJ * 4.0)


def _no_detj(coords, E, nu):
    from gentlegrasp_min.fem import plane_strain_matrix
    B, _ = quad4_B(coords)
    return np.einsum("gai,ab,gbj->ij", B, plane_strain_matrix(E, nu), B)


def _rectangle_jacobian(coords, E, nu):
    """Uses the bounding box as if the element were a rectangle."""
    c = np.asarray(coords, float)
    lo, hi = c.min(axis=0), c.max(axis=0)
    box = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    return quad4_stiffness(box, E, nu)


@pytest.mark.parametrize("wrong", [_plane_stress, _one_point, _no_detj, _rectangle_jacobian,
                                   lambda c, E, nu: quad4_stiffness(c, E, nu)[:6, :6]])
def test_quad4_check_catches_wrong(wrong):
    rep = run_checks(get_exercise("02.quad4_stiffness"), wrong)
    assert not rep.passed


def _overwrite(element_matrices, connectivity, n_nodes, dofs_per_node):
    conn = np.asarray(connectivity)
    nd = conn.shape[1] * dofs_per_node
    Ke = np.broadcast_to(element_matrices, (len(conn), nd, nd))
    K = np.zeros((n_nodes * dofs_per_node,) * 2)
    for e, ke in zip(conn, Ke):
        d = (e[:, None] * dofs_per_node + np.arange(dofs_per_node)).ravel()
        K[np.ix_(d, d)] = ke  # overwrites instead of adding
    return K


def _axis_major(element_matrices, connectivity, n_nodes, dofs_per_node):
    conn = np.asarray(connectivity)
    nd = conn.shape[1] * dofs_per_node
    Ke = np.broadcast_to(element_matrices, (len(conn), nd, nd))
    K = np.zeros((n_nodes * dofs_per_node,) * 2)
    for e, ke in zip(conn, Ke):
        d = (e[:, None] + n_nodes * np.arange(dofs_per_node)).ravel()  # wrong numbering
        K[np.ix_(d, d)] += ke
    return sp.csr_matrix(K)


def _first_only(element_matrices, connectivity, n_nodes, dofs_per_node):
    from gentlegrasp_min.fem import assemble
    Ke = np.asarray(element_matrices)
    if Ke.ndim == 3:
        Ke = Ke[0]
    return assemble(Ke, connectivity, n_nodes, dofs_per_node)


@pytest.mark.parametrize("wrong", [_overwrite, _axis_major, _first_only])
def test_assemble_check_catches_wrong(wrong):
    assert not run_checks(get_exercise("02.assemble"), wrong).passed


def _submatrix(K, keep, fixed):
    K = K.toarray() if hasattr(K, "toarray") else np.asarray(K)
    keep = np.asarray(keep)
    return K[np.ix_(keep, keep)]


def _condense_fixed_too(K, keep, fixed):
    return condense(K, keep, [])


def _sign_error(K, keep, fixed):
    Kc = condense(K, keep, fixed)
    sub = _submatrix(K, keep, fixed)
    return 2 * sub - Kc  # K_kk + K_ki K_ii^-1 K_ik


def _sorted_keep(K, keep, fixed):
    return condense(K, np.sort(np.asarray(keep)), fixed)


@pytest.mark.parametrize("wrong", [_submatrix, _condense_fixed_too, _sign_error, _sorted_keep])
def test_condense_check_catches_wrong(wrong):
    assert not run_checks(get_exercise("02.condense"), wrong).passed


def test_failure_messages_help():
    rep = run_checks(get_exercise("02.assemble"), _overwrite)
    assert any("ADDED" in r.message for r in rep.results)
    rep = run_checks(get_exercise("02.condense"), _submatrix)
    assert any("K_kk" in r.message for r in rep.results)
    rep = run_checks(get_exercise("02.quad4_stiffness"), _plane_stress)
    assert any("PLANE-STRESS" in r.message for r in rep.results)
    rep = run_checks(get_exercise("02.quad4_stiffness"), _one_point)
    assert any("hourglass" in r.message for r in rep.results)
