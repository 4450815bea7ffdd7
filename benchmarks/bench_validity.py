"""The validity range of the measured quantities a controller may use, measured on the sensor model.

    python benchmarks/bench_validity.py [--frames 4] [--seed 0]

For every catalog object, over grips 0.5-20 N and load ratios ``Q / (mu P)`` 0.1-0.9
(:func:`gentlegrasp_min.study.validity.measure_validity`), prints below, inside and above the object's
valid grip range (:func:`~gentlegrasp_min.study.validity.valid_grip_range`): the worst ``|F_MER,n / P - 1|``,
``|F_MER,t - Q| / P``, ``|rho / mu - 1|`` of the ring estimate at ``Q / (mu P) >= 0.6``, the fraction
of frames where it is NaN, and the slip cue near stick (0.1) and near slip (0.9).  Then the grip at
which a sphere's and a cylinder's contact leaves the pad, against their radius (3 µm marker noise,
seed 0); :mod:`gentlegrasp_min.study.validity`, :func:`gentlegrasp_min.controllers.ring_friction_estimate`
and notebook 08 discuss them.
"""

from __future__ import annotations

import argparse
import math

GRIPS = (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0, 14.0, 20.0)
RATIOS = (0.1, 0.3, 0.6, 0.9)


def _f(x, fmt="{:.3f}"):
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else fmt.format(x)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    from gentlegrasp_min.objects import catalog
    from gentlegrasp_min.study.validity import max_valid_grip, measure_validity, validity_summary

    rows = []
    for obj in catalog():
        rows += measure_validity(obj, GRIPS, RATIOS, frames=args.frames, seed=args.seed)
    summary = validity_summary(rows)
    print("| id | shape | R (mm) | valid grip (N) | part | F_MER,n err | (F_MER,t - Q)/P | ring err (r>=0.6) "
          "| ring NaN | cue r=0.1 (µm) | cue r=0.9 (µm) |")
    print("| --- " * 11 + "|")
    for obj in catalog():
        e = summary[obj.id]
        lo, hi = e["range"]
        for part in ("below", "in", "above"):
            if part not in e:
                continue
            d = e[part]
            cl, ch = d["cue_low"], d["cue_high"]
            print(f"| {obj.id} | {obj.shape} | {obj.curvature_radius * 1e3:.0f} | {lo:g}-{hi:.3g} | {part} "
                  f"| {_f(d['fmn_err'])} | {_f(d['fmt_bias'])} | {_f(d['ring_err'])} | {d['ring_nan']:.2f} "
                  f"| {_f(cl[0] * 1e6, '{:.0f}')}-{_f(cl[1] * 1e6, '{:.0f}')} "
                  f"| {_f(ch[0] * 1e6, '{:.0f}')}-{_f(ch[1] * 1e6, '{:.0f}')} |")
    ins = [e["in"] for e in summary.values() if "in" in e]
    below = [e["below"] for e in summary.values() if "below" in e and e["range"][0] <= e["range"][1]]
    print()
    print("over every object with a valid range, below it (0.5-1.5 N): "
          f"|F_MER,n/P - 1| <= {max(d['fmn_err'] for d in below):.3f}, "
          f"|F_MER,t - Q|/P <= {max(d['fmt_bias'] for d in below):.3f}, "
          f"ring |rho/mu - 1| <= {max(d['ring_err'] for d in below if not math.isnan(d['ring_err'])):.3f}")
    print("over every object, inside its valid range: "
          f"|F_MER,n/P - 1| <= {max(d['fmn_err'] for d in ins):.3f}, "
          f"|F_MER,t - Q|/P <= {max(d['fmt_bias'] for d in ins):.3f}, "
          f"ring |rho/mu - 1| <= {max(d['ring_err'] for d in ins if not math.isnan(d['ring_err'])):.3f} "
          f"at Q/(mu P) >= 0.6, ring NaN fraction {max(d['ring_nan'] for d in ins):.2f}")
    base = next(o for o in catalog() if o.shape == "sphere")
    cyl = next(o for o in catalog() if o.shape == "cylinder")
    print()
    print("grip (N) at which the contact leaves the pad, by curvature radius (the catalog's E and nu):")
    for R in (0.02, 0.03, 0.04, 0.05, 0.08):
        s = max_valid_grip(base.replace(curvature_radius=R, size=(R,)))
        c = max_valid_grip(cyl.replace(curvature_radius=R, size=(R, cyl.size[1])))
        print(f"  R = {R * 1e3:.0f} mm: sphere ({base.name}'s material) {s:.2f} N, "
              f"cylinder ({cyl.name}'s) {c:.2f} N")


if __name__ == "__main__":
    main()
