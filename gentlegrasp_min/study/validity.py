"""Validity range of the measured quantities a controller may use, measured on the sensor model.

``F_MER,n`` and ``F_MER,t`` (eqs. 9-10), the ring friction estimate and the slip cue, each against the
truth the simulator knows (``P``, ``Q``, ``mu``, slip), over grips and load ratios ``Q / (mu P)``; why
the range ends: docs/design/evaluation-and-studies.md.  Taught in notebook 08.
"""

from __future__ import annotations

import math

import numpy as np

from .. import _checks
from ..fem import GelPad
from ..objects import GraspObject, get_object
from ..sim.sensor import DEFAULT_PATCH, TactileSensor, contact_geometry_unchecked

__all__ = ["max_valid_grip", "contact_on_pad", "valid_grip_range", "measure_validity", "validity_summary",
           "MIN_VALID_GRIP", "FLAT_MAX_GRIP"]


def _obj(obj) -> GraspObject:
    if isinstance(obj, GraspObject):
        return obj
    return get_object(obj)


def contact_on_pad(obj, P: float, *, pad: GelPad | None = None, patch: float = DEFAULT_PATCH) -> bool:
    """True when ``obj``'s contact at normal force ``P`` (N) lies within the outermost markers of the
    pad (half-extent at most ``(cols - 1) pitch / 2`` across and ``(rows - 1) pitch / 2`` along)."""
    obj = _obj(obj)
    P = _checks.positive("P", P)
    pad = GelPad() if pad is None else pad
    half_w, half_h = pad.cols * pad.pitch / 2.0, pad.rows * pad.pitch / 2.0
    _, _, _, _, hx, hy, _ = contact_geometry_unchecked(obj, P, 0.0, 0.0, half_w, half_h, _checks.positive("patch", patch))
    return hx <= half_w - pad.pitch / 2.0 and hy <= half_h - pad.pitch / 2.0


def max_valid_grip(obj, *, pad: GelPad | None = None, patch: float = DEFAULT_PATCH) -> float:
    """The largest normal force (N) at which ``obj``'s contact stays on the pad (:func:`contact_on_pad`):
    the upper end of the validity range of ``F_MER,t`` and of the ring friction estimate.

    ``inf`` for a flat face (its contact is the gel's crown, ``patch``, whatever the force); found by
    bisection on the package's own Hertz laws (to 1e-6 relative)."""
    obj = _obj(obj)
    if obj.shape == "block":
        return math.inf
    lo, hi = 1e-3, 1e4
    if not contact_on_pad(obj, lo, pad=pad, patch=patch):
        return 0.0
    if contact_on_pad(obj, hi, pad=pad, patch=patch):
        return math.inf
    while hi / lo > 1.0 + 1e-6:
        mid = math.sqrt(lo * hi)
        if contact_on_pad(obj, mid, pad=pad, patch=patch):
            lo = mid
        else:
            hi = mid
    return lo


def measure_validity(obj, grips, ratios=(0.3, 0.6, 0.9), *, frames: int = 4, seed: int = 0,
                     sensor: TactileSensor | None = None) -> list[dict]:
    """Measure the four quantities against the truth for ``obj`` at every grip ``P`` (N) of ``grips``
    and load ratio ``r = Q / (mu P)`` of ``ratios``: per (P, r) the means over ``frames`` noisy frames
    of ``fmn_err = F_MER,n / P - 1``, ``fmt_err = F_MER,t / Q - 1``, ``ring_err = rho / mu - 1`` (NaN
    when always NaN; ``ring_nan`` the fraction of NaN frames) and the slip cue ``cue`` (m, against a
    frame at ``Q = 0``), with ``on_pad``, ``grip_over_valid`` and ``valid_range``.
    """
    from ..controllers.baselines import ring_friction_estimate
    from ..markers import slip_cue

    obj = _obj(obj)
    grips = [_checks.positive("grips", g) for g in np.atleast_1d(np.asarray(grips, dtype=float))]
    ratios = [_checks.in_range("ratios", r, 0.0, 1.0, lo_open=True) for r in np.atleast_1d(ratios)]
    frames = _checks.integer("frames", frames, 1)
    s = TactileSensor(seed=seed) if sensor is None else sensor
    s.reset(seed)
    pmax = max_valid_grip(obj, pad=s.pad, patch=s.patch)
    rng = valid_grip_range(obj, pad=s.pad, patch=s.patch)
    rows = []
    for P in grips:
        c0 = s.contact(obj, P, 0.0)
        for r in ratios:
            Q = r * obj.mu * P
            c = s.contact(obj, P, Q)
            fmn, fmt, ring, cue, nan = [], [], [], [], 0
            for _ in range(frames):
                ref = s.sense_contact(c0)
                rd = s.sense_contact(c)
                fmn.append(rd.f_mer_n / P - 1.0)
                fmt.append(rd.f_mer_t / Q - 1.0)
                rho, _, _ = ring_friction_estimate(rd.forces)
                if math.isfinite(rho):
                    ring.append(rho / obj.mu - 1.0)
                else:
                    nan += 1
                m = rd.mask | ref.mask
                cue.append(float(slip_cue(ref.positions, rd.positions, m)) if m.sum() >= 3 else math.nan)
            rows.append(dict(object_id=obj.id, shape=obj.shape, radius=obj.curvature_radius, P=P, ratio=r,
                             Q=Q, on_pad=contact_on_pad(obj, P, pad=s.pad, patch=s.patch),
                             grip_over_valid=P / pmax if pmax > 0 else math.inf, valid_range=rng,
                             fmn_err=float(np.mean(fmn)), fmt_err=float(np.mean(fmt)),
                             ring_err=float(np.mean(ring)) if ring else math.nan, ring_nan=nan / frames,
                             cue=float(np.mean(cue))))
    return rows


def valid_grip_range(obj, *, pad: GelPad | None = None, patch: float = DEFAULT_PATCH) -> tuple[float, float]:
    """``(lo, hi)`` (N): the grips over which the measured quantities hold what their docstrings
    state (:func:`validity_summary`): from :data:`MIN_VALID_GRIP` up to :func:`max_valid_grip` for a
    curved object, up to :data:`FLAT_MAX_GRIP` for a flat face (empty, ``lo > hi``, for an object
    whose contact leaves the pad below ``lo``, such as the soft plush toy)."""
    obj = _obj(obj)
    hi = FLAT_MAX_GRIP if obj.shape == "block" else max_valid_grip(obj, pad=pad, patch=patch)
    return MIN_VALID_GRIP, hi


#: N: below it the contact mask cuts a large part of a small contact's low-pressure edge
MIN_VALID_GRIP = 2.0

#: N: a flat face stays on the pad, but the linear FEM's surface tilts at its rim grow with the grip
FLAT_MAX_GRIP = 4.0


def validity_summary(rows: list[dict]) -> dict:
    """The worst errors of :func:`measure_validity` rows per object, below, inside and above
    :func:`valid_grip_range`: ``{object_id: {"range", "below", "in", "above"}}`` with ``fmn_err``
    (largest ``|F_MER,n / P - 1|``), ``fmt_bias`` (largest ``|F_MER,t - Q| / P``), ``ring_err``
    (largest ``|rho / mu - 1|`` at ``Q / (mu P) >= 0.6``), ``ring_nan`` and the slip cue's ranges
    ``cue_low`` / ``cue_high`` (m) at ``Q / (mu P) <= 0.1`` and ``>= 0.9``.
    """
    out: dict = {}
    for oid in sorted({r["object_id"] for r in rows}):
        rs = [r for r in rows if r["object_id"] == oid]
        lo, hi = rs[0]["valid_range"]
        entry = {"range": (lo, hi)}
        for key, sel in (("below", lambda P: P < lo), ("in", lambda P: lo <= P <= hi),
                         ("above", lambda P: P > hi and P >= lo)):
            part = [r for r in rs if sel(r["P"])]
            if not part:
                continue

            def worst(vals):
                v = [abs(x) for x in vals if math.isfinite(x)]
                return max(v) if v else math.nan

            def span(vals):
                v = [x for x in vals if math.isfinite(x)]
                return (min(v), max(v)) if v else (math.nan, math.nan)

            entry[key] = dict(
                n=len(part), fmn_err=worst(r["fmn_err"] for r in part),
                fmt_bias=worst(r["fmt_err"] * r["Q"] / r["P"] for r in part),
                ring_err=worst(r["ring_err"] for r in part if r["ratio"] >= 0.6),
                ring_nan=float(np.mean([r["ring_nan"] for r in part])),
                cue_low=span(r["cue"] for r in part if r["ratio"] <= 0.1),
                cue_high=span(r["cue"] for r in part if r["ratio"] >= 0.9))
        out[oid] = entry
    return out
