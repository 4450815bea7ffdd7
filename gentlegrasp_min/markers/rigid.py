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


def best_fit_rigid_motion(reference: Any, deformed: Any, weights: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """The rotation ``R`` (..., 3, 3) and translation ``t`` (..., 3) that best map reference onto deformed.

    Minimises ``sum_m w_m |R p_m + t - q_m|^2`` over rotations (``det R = +1``) and translations
    (Kabsch / Umeyama): subtract the weighted centroids ``p_c``, ``q_c``, form the 3 x 3 covariance
    ``H = sum_m w_m (p_m - p_c)(q_m - q_c)^T = U S V^T``, take ``R = V diag(1, 1, det(V U^T)) U^T``
    (the last factor is the reflection guard: without it a noisy or flat marker set can yield a mirror
    image) and ``t = q_c - R p_c``.

    ``reference`` and ``deformed`` are marker fields ``(..., rows, cols, 3)`` with broadcastable batch
    shapes, or two ``(N, 3)`` point sets; ``weights`` (``(..., rows, cols)`` or ``(N,)``, >= 0, e.g. a
    boolean contact mask from :func:`disc_mask`) selects the markers to fit.  The flat undeformed grid
    (all z = 0) is fine: three non-collinear markers determine a rigid motion.  Taught in notebook 01.
    """
    p, q, w, _ = _prepare(reference, deformed, weights)
    return _kabsch(p, q, w)


def apply_rigid_motion(rotation: Any, translation: Any, points: Any) -> np.ndarray:
    """``R p + t`` for every point of ``points`` (``(..., rows, cols, 3)`` or ``(N, 3)``), same shape.

    ``rotation`` is ``(3, 3)`` (or a batch ``(..., 3, 3)`` matching a batch of fields) and
    ``translation`` ``(3,)`` (or ``(..., 3)``).  Taught in notebook 01.
    """
    rot = _checks.finite_array("rotation", rotation, shape_tail=(3, 3))
    t = _checks.finite_array("translation", translation, shape_tail=(3,))
    pts = _checks.finite_array("points", points, shape_tail=(3,))
    if pts.ndim >= 3:  # a field: rotate over its (rows, cols)
        return np.einsum("...ij,...rcj->...rci", rot, pts) + t[..., None, None, :]
    return pts @ np.swapaxes(rot, -1, -2) + t


def remove_rigid_motion(reference: Any, deformed: Any, weights: Any = None) -> np.ndarray:
    """The residual ``deformed - (R reference + t)`` after removing the best-fit rigid motion.

    Same shape as the (broadcast) inputs: a field ``(..., rows, cols, 3)`` or ``(N, 3)`` in m.  The fit
    uses ``weights`` (see :func:`best_fit_rigid_motion`); the residual is returned for every marker.
    Taught in notebook 01.
    """
    p, q, w, field_shape = _prepare(reference, deformed, weights)
    rot, t = _kabsch(p, q, w)
    res = q - (np.einsum("...ij,...mj->...mi", rot, p) + t[..., None, :])
    if field_shape is not None:
        res = res.reshape(res.shape[:-2] + field_shape + (3,))
    return res


def slip_cue(reference: Any, deformed: Any, weights: Any = None) -> np.ndarray | float:
    """The simplest slip cue: weighted RMS (m) of the marker motion that no rigid motion explains.

    Under full stick the contact patch moves as one rigid body together with the object, so between a
    frame taken at the start of loading (``reference``, e.g. just after the preload) and a later one
    (``deformed``) the patch's markers are related by a rotation and a translation and the residual
    after :func:`remove_rigid_motion` is zero (up to noise).  When slip begins at the edge of the contact
    (incipient slip, Cattaneo-Mindlin), the edge markers lag behind the stuck centre: the field is no
    longer rigid and the residual grows.  Fit only the contact patch (``weights`` = contact mask); the
    free gel outside the contact deforms non-rigidly even under full stick.

    ``sqrt(sum_m w_m |r_m|^2 / sum_m w_m)`` over the weighted markers; a float for one pair of fields,
    an array of the batch shape otherwise.  Taught in notebook 01.

    Validity on the simulated sensor (:mod:`gentlegrasp_min.study.validity`, 3 µm marker noise): the
    cue measures the slip annulus's *displacement*, which grows with the contact, so at a fixed
    ``Q / (mu P)`` it grows with the grip: near stick (0.1) it is the noise of two frames, 7-9 µm, at
    2 N and 20-30 µm at the top of the valid grip range; at 0.9 it is at least 3.3 times its 0.1
    value at the same grip (25-360 µm).  A fixed threshold therefore fires at a smaller
    ``Q / (mu P)`` on a firmer grasp.
    """
    p, q, w, _ = _prepare(reference, deformed, weights)
    rot, t = _kabsch(p, q, w)
    res = q - (np.einsum("...ij,...mj->...mi", rot, p) + t[..., None, :])
    value = np.sqrt(np.einsum("...m,...m->...", w, np.einsum("...mi,...mi->...m", res, res)) / w.sum(axis=-1))
    return float(value) if value.ndim == 0 else value
