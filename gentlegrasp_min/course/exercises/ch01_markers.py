"""Checks for notebook 01 (marker deformation): the marker grid, Kabsch's best-fit rigid motion and the
resultant moment of a force field."""

from __future__ import annotations

import numpy as np

from . import as_floats, assert_close, exercise, precision


def _rotation(axis, angle) -> np.ndarray:
    """Rodrigues: the rotation by ``angle`` (rad) about the unit vector along ``axis``."""
    k = np.asarray(axis, dtype=float)
    k = k / np.linalg.norm(k)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx


def _as_array(value, what: str) -> np.ndarray:
    try:
        return as_floats(value)
    except (TypeError, ValueError):
        raise AssertionError(f"{what} must be an array of numbers, got {type(value).__name__}") from None


# ----------------------------------------------------------------------------------------------------
ex_grid = exercise("01.marker_grid", "The 20 x 20 reference marker grid",
                   "gentlegrasp_min.markers:marker_grid")


@ex_grid.check("the default grid is 20 x 20 markers with 3 coordinates each")
def _(f):
    g = _as_array(f(), "marker_grid()")
    if g.shape != (20, 20, 3):
        raise AssertionError(f"marker_grid() should have shape (20, 20, 3), got {g.shape}")


@ex_grid.check("neighbours are one pitch apart: x grows along columns, y along rows, z = 0")
def _(f):
    g = _as_array(f(4, 6, 2e-3), "marker_grid(4, 6, 2e-3)")
    if g.shape != (4, 6, 3):
        raise AssertionError(f"marker_grid(rows=4, cols=6) should have shape (4, 6, 3), got {g.shape}")
    dx = g[:, 1:] - g[:, :-1]
    dy = g[1:, :] - g[:-1, :]
    if np.allclose(dx[..., 1], 2e-3) and np.allclose(dy[..., 0], 2e-3):
        raise AssertionError("x and y are swapped: x must grow along the columns (second index), "
                             "y along the rows (first index)")
    assert_close(dx, np.broadcast_to([2e-3, 0, 0], dx.shape), "step from one column to the next", atol=1e-12)
    assert_close(dy, np.broadcast_to([0, 2e-3, 0], dy.shape), "step from one row to the next", atol=1e-12)
    assert_close(g[..., 2], np.zeros((4, 6)), "z of the undeformed surface", atol=0)


@ex_grid.check("the grid is centred on the sensor origin")
def _(f):
    for args in ((), (4, 6, 2e-3), (5, 3, 1e-3)):
        g = _as_array(f(*args), f"marker_grid{args}")
        centre = g.reshape(-1, 3).mean(axis=0)
        if not np.allclose(centre, 0, atol=max(1e-12, precision(g) * np.abs(g).max())):
            raise AssertionError(f"marker_grid{args}: the mean marker position is {centre} m, expected the "
                                 "origin; shift by (n - 1) / 2 pitches")
    g = _as_array(f(), "marker_grid()")
    assert_close(g[0, 0], [-9.5e-3, -9.5e-3, 0], "marker [0, 0] of the default grid", atol=1e-12)


# ----------------------------------------------------------------------------------------------------
ex_kabsch = exercise("01.best_fit_rigid_motion", "Best-fit rigid motion of a marker set (Kabsch)",
                     "gentlegrasp_min.markers:best_fit_rigid_motion")


def _fit(f, p, q):
    out = f(p, q)
    if not isinstance(out, (tuple, list)) or len(out) != 2:
        raise AssertionError("best_fit_rigid_motion must return the pair (R, t), e.g. return R, t")
    rot, t = _as_array(out[0], "R"), _as_array(out[1], "t")
    if rot.shape != (3, 3) or t.shape != (3,):
        raise AssertionError(f"R must have shape (3, 3) and t shape (3,), got {rot.shape} and {t.shape}")
    return rot, t


def _cloud(seed: int, n: int = 30) -> np.ndarray:
    gen = np.random.default_rng(seed)
    return gen.normal(size=(n, 3)) * [4e-3, 3e-3, 1e-3] + [20e-3, -10e-3, 5e-3]  # off-centre on purpose


@ex_kabsch.check("returns (R, t) and recovers a known rotation and translation exactly")
def _(f):
    p = _cloud(1)
    rot_true = _rotation([1, 2, 3], 0.4)
    t_true = np.array([1e-3, -2e-3, 0.5e-3])
    q = p @ rot_true.T + t_true
    rot, t = _fit(f, p, q)
    if np.allclose(rot, rot_true.T, atol=1e-9):
        raise AssertionError("got the transpose of R: with H = sum (p - pc)(q - qc)^T = U S V^T, R = V U^T")
    assert_close(rot, rot_true, "R", atol=1e-9)
    assert_close(t, t_true, "t", atol=1e-12)


@ex_kabsch.check("works far from the origin (centre both point sets first)")
def _(f):
    p = _cloud(2) + [0.1, 0.05, 0.0]
    rot_true = _rotation([0, 0, 1], -0.3)
    t_true = np.array([-3e-3, 1e-3, 2e-3])
    rot, t = _fit(f, p, p @ rot_true.T + t_true)
    assert_close(rot, rot_true, "R for a point set centred at (120, 40, 5) mm", atol=1e-9)
    assert_close(t, t_true, "t for a point set centred at (120, 40, 5) mm", atol=1e-12)


@ex_kabsch.check("R is a proper rotation (det R = +1), even when the data look like a mirror image")
def _(f):
    p = _cloud(3)
    mirror = np.diag([1.0, 1.0, -1.0])
    q = p @ (_rotation([1, -1, 0.5], 0.2) @ mirror).T
    rot, _t = _fit(f, p, q)
    if not np.allclose(rot @ rot.T, np.eye(3), atol=max(1e-9, precision(rot))):
        raise AssertionError("R is not orthogonal (R R^T != I)")
    det = np.linalg.det(rot)
    if det < 0:
        raise AssertionError(f"det R = {det:.3f}: a reflection, not a rotation. Flip the sign of the last "
                             "column of V when det(V U^T) < 0")
    from ...markers import best_fit_rigid_motion

    rot_ref, t_ref = best_fit_rigid_motion(p, q)

    def rms(r, t):
        return float(np.sqrt(np.mean(np.sum((p @ r.T + t - q) ** 2, axis=1))))

    best, yours = rms(rot_ref, t_ref), rms(rot, _t)
    if yours > 1.01 * best + 1e-12:
        raise AssertionError(f"R is a rotation but not the best one: residual {yours * 1e3:.3g} mm against "
                             f"{best * 1e3:.3g} mm. Flip the column of V that belongs to the SMALLEST "
                             "singular value (the last one, numpy sorts them in decreasing order), i.e. "
                             "V @ diag(1, 1, sign(det(V U^T))) @ U^T")


@ex_kabsch.check("the flat undeformed marker grid (all z = 0) is rotated and moved correctly")
def _(f):
    g = np.stack(np.meshgrid((np.arange(20) - 9.5) * 1e-3, (np.arange(20) - 9.5) * 1e-3), axis=-1)
    p = np.concatenate([g.reshape(-1, 2), np.zeros((400, 1))], axis=1)
    rot_true = _rotation([0.2, 0.1, 1.0], 0.1)
    t_true = np.array([0.2e-3, -0.1e-3, -0.3e-3])
    rot, t = _fit(f, p, p @ rot_true.T + t_true)
    assert_close(rot, rot_true, "R for the flat 20 x 20 grid", atol=1e-9)
    assert_close(t, t_true, "t for the flat 20 x 20 grid", atol=1e-12)


# ----------------------------------------------------------------------------------------------------
ex_moment = exercise("01.resultant_moment", "The resultant moment of the nodal forces",
                     "gentlegrasp_min.markers:resultant_moment")


def _moment(f, forces, positions):
    m = _as_array(f(forces, positions), "resultant_moment(forces, positions)")
    if m.shape != (3,):
        raise AssertionError(f"the moment of one field must have shape (3,), got {m.shape}: "
                             "sum over all markers")
    return m


@ex_moment.check("one force at one marker: M = p x f")
def _(f):
    forces = np.zeros((3, 3, 3))
    positions = np.zeros((3, 3, 3))
    positions[0, 2] = [2e-3, 0, 0]
    forces[0, 2] = [0, 0, -1.0]  # pressing down at x = 2 mm
    m = _moment(f, forces, positions)
    if np.allclose(m, [0, -2e-3, 0]):
        raise AssertionError("the sign is flipped: the moment is p x f, not f x p")
    assert_close(m, [0, 2e-3, 0], "moment of -1 N along z at x = 2 mm", atol=1e-15)


@ex_moment.check("a couple (equal and opposite forces) has the same moment about any origin")
def _(f):
    forces = np.zeros((2, 2, 3))
    positions = np.zeros((2, 2, 3))
    positions[0, 0] = [-1e-3, 0, 0]
    positions[0, 1] = [1e-3, 0, 0]
    forces[0, 0] = [0, -0.5, 0]
    forces[0, 1] = [0, 0.5, 0]
    m = _moment(f, forces, positions)
    assert_close(m, [0, 0, 1e-3], "moment of the couple", atol=1e-15)
    m_shifted = _moment(f, forces, positions + [3e-3, -4e-3, 1e-3])
    assert_close(m_shifted, [0, 0, 1e-3], "moment of the couple with every position shifted", atol=1e-15)


@ex_moment.check("a random 20 x 20 field matches the sum over markers")
def _(f):
    gen = np.random.default_rng(7)
    forces = gen.normal(size=(20, 20, 3)) * 0.01
    positions = gen.normal(size=(20, 20, 3)) * 5e-3
    expected = np.zeros(3)
    for p, fo in zip(positions.reshape(-1, 3), forces.reshape(-1, 3)):
        expected += [p[1] * fo[2] - p[2] * fo[1], p[2] * fo[0] - p[0] * fo[2], p[0] * fo[1] - p[1] * fo[0]]
    assert_close(_moment(f, forces, positions), expected, "moment of a random field", rtol=1e-10, atol=1e-15)
