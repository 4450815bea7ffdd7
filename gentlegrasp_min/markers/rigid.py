"""Best-fit rigid motion of marker sets (Kabsch) and the slip cue built on it; notebook 01."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _checks


def _points(name: str, value: Any) -> tuple[np.ndarray, bool]:
    """A point set ``(N, 3)`` or a marker field ``(..., rows, cols, 3)`` flattened to ``(..., M, 3)``."""
    arr = _checks.finite_array(name, value)
    if arr.ndim == 2 and arr.shape[-1] == 3:
        return arr, False
    arr = _checks.field(name, arr)
    return arr.reshape(arr.shape[:-3] + (arr.shape[-3] * arr.shape[-2], 3)), True


def _weights(weights: Any, m: int, field_shape: tuple[int, int] | None) -> np.ndarray:
    """Validated weights ``(..., M)`` (all ones when ``weights`` is None)."""
    if weights is None:
        return np.ones((m,))
    w = _checks.finite_array("weights", np.asarray(weights, dtype=float))
    if field_shape is not None:
        if w.ndim < 2 or w.shape[-2:] != field_shape:
            raise ValueError(f"weights must have shape (..., {field_shape[0]}, {field_shape[1]}), got {w.shape}")
        w = w.reshape(w.shape[:-2] + (m,))
    elif w.shape != (m,):
        raise ValueError(f"weights must have shape ({m},), got {w.shape}")
    if np.any(w < 0):
        raise ValueError("weights must be >= 0")
    if np.any(w.sum(axis=-1) <= 0):
        raise ValueError("weights must have a positive sum (at least one marker with weight > 0)")
    return w


def _prepare(reference: Any, deformed: Any, weights: Any):
    """Flattened, broadcast ``p, q (..., M, 3)``, weights ``(..., M)`` and the field shape (or None)."""
    p, is_field = _points("reference", reference)
    q, is_field_q = _points("deformed", deformed)
    shape_p, shape_q = np.shape(reference), np.shape(deformed)
    same = is_field == is_field_q and (shape_p[-3:] == shape_q[-3:] if is_field else shape_p == shape_q)
    if not same:
        raise ValueError(f"reference and deformed must hold the same markers, got shapes {shape_p} and {shape_q}")
    field_shape = tuple(shape_p[-3:-1]) if is_field else None
    m = p.shape[-2]
    w = _weights(weights, m, field_shape)
    try:
        batch = np.broadcast_shapes(p.shape[:-2], q.shape[:-2], w.shape[:-1])
    except ValueError:
        raise ValueError(f"the batch shapes of reference {shape_p}, deformed {shape_q} and weights "
                         f"{np.shape(weights)} do not broadcast") from None
    p = np.broadcast_to(p, batch + (m, 3))
    q = np.broadcast_to(q, batch + (m, 3))
    w = np.broadcast_to(w, batch + (m,))
    return p, q, w, field_shape


def _kabsch(p: np.ndarray, q: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    wn = w / w.sum(axis=-1, keepdims=True)
    pc = np.einsum("...m,...mi->...i", wn, p)
    qc = np.einsum("...m,...mi->...i", wn, q)
    h = np.einsum("...m,...mi,...mj->...ij", wn, p - pc[..., None, :], q - qc[..., None, :])
    u, s, vt = np.linalg.svd(h)
    scale = np.maximum(s[..., 0], np.finfo(float).tiny)
    if np.any(s[..., 1] <= 1e-12 * scale):
        raise ValueError("the rigid motion is not determined: the weighted markers must include at "
                         "least 3 points that are not on one line")
    v = np.swapaxes(vt, -1, -2)
    ut = np.swapaxes(u, -1, -2)
    det = np.linalg.det(v @ ut)
    d = np.ones(s.shape)
    d[..., 2] = np.where(det < 0, -1.0, 1.0)  # the reflection guard: det(R) = +1
    rot = (v * d[..., None, :]) @ ut
    t = qc - np.einsum("...ij,...j->...i", rot, pc)
    return rot, t


def _residual(p: np.ndarray, q: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``q - (R p + t)`` for the best-fit rigid motion of prepared ``(..., M, 3)`` point sets."""
    rot, t = _kabsch(p, q, w)
    return q - (np.einsum("...ij,...mj->...mi", rot, p) + t[..., None, :])


def best_fit_rigid_motion(reference: Any, deformed: Any, weights: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """Rotation ``R`` (..., 3, 3) and translation ``t`` (..., 3) minimising ``sum_m w_m |R p_m + t - q_m|^2``.

    Kabsch: with weighted centroids ``p_c``, ``q_c`` and ``H = sum_m w_m (p_m - p_c)(q_m - q_c)^T = U S V^T``,
    ``R = V diag(1, 1, det(V U^T)) U^T`` (the reflection guard) and ``t = q_c - R p_c``.  ``reference`` and
    ``deformed`` are fields ``(..., rows, cols, 3)`` with broadcastable batches or ``(N, 3)`` point sets;
    ``weights`` (``(..., rows, cols)`` or ``(N,)``, >= 0) selects the markers.  ``ValueError`` when fewer
    than 3 non-collinear markers are weighted.
    """
    p, q, w, _ = _prepare(reference, deformed, weights)
    return _kabsch(p, q, w)


def apply_rigid_motion(rotation: Any, translation: Any, points: Any) -> np.ndarray:
    """``R p + t`` for every point of ``points`` (``(..., rows, cols, 3)`` or ``(N, 3)``), same shape;
    ``rotation`` (..., 3, 3), ``translation`` (..., 3)."""
    rot = _checks.finite_array("rotation", rotation, shape_tail=(3, 3))
    t = _checks.finite_array("translation", translation, shape_tail=(3,))
    pts = _checks.finite_array("points", points, shape_tail=(3,))
    if pts.ndim >= 3:  # a field: rotate over its (rows, cols)
        return np.einsum("...ij,...rcj->...rci", rot, pts) + t[..., None, None, :]
    return pts @ np.swapaxes(rot, -1, -2) + t


def remove_rigid_motion(reference: Any, deformed: Any, weights: Any = None) -> np.ndarray:
    """The residual ``deformed - (R reference + t)`` (m) after the best-fit rigid motion (fitted with
    ``weights``, returned for every marker), in the shape of the broadcast inputs."""
    p, q, w, field_shape = _prepare(reference, deformed, weights)
    res = _residual(p, q, w)
    if field_shape is not None:
        res = res.reshape(res.shape[:-2] + field_shape + (3,))
    return res


def slip_cue(reference: Any, deformed: Any, weights: Any = None) -> np.ndarray | float:
    """Slip cue (m): weighted RMS ``sqrt(sum_m w_m |r_m|^2 / sum_m w_m)`` of the residual of
    :func:`remove_rigid_motion` between a reference frame and a later one.

    Under full stick the contact patch moves rigidly and the cue is noise; incipient slip at the edge
    (Cattaneo-Mindlin) makes the field non-rigid.  Weight only the contact patch.  A float for one pair,
    an array of the batch shape otherwise.
    """
    p, q, w, _ = _prepare(reference, deformed, weights)
    res = _residual(p, q, w)
    value = np.sqrt(np.einsum("...m,...m->...", w, np.einsum("...mi,...mi->...m", res, res)) / w.sum(axis=-1))
    return float(value) if value.ndim == 0 else value
