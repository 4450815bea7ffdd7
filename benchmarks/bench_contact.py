"""Timings of the contact and control stages (printed; budgets in benchmarks/README.md, not asserted).

    python benchmarks/bench_contact.py

* ``analytic_contact`` per call for each shape and sub-sampling (the simulator calls it once per finger
  and camera frame: a 150-frame grasp with two fingers is 300 calls);
* ``tactile_path`` (FEM compliance + reconstruction + contact factor) per frame;
* ``contact_factor`` batched, frames per second;
* ``DemoController`` per call and one 150-frame ``simulate_toy_loop``.
"""

from __future__ import annotations

import os
import time

import numpy as np


def _per_call(fn, n: int) -> float:
    fn()
    t = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t) / n


def main() -> None:
    from gentlegrasp_min.contact import analytic_contact, contact_factor, tactile_path
    from gentlegrasp_min.control import DemoController, Observation
    from gentlegrasp_min.controllers.plant import simulate_toy_loop
    from gentlegrasp_min.fem import GelPad, build_force_map

    print(f"cores available: {os.cpu_count()}")
    for shape in ("sphere", "cylinder", "block"):
        for n_sub in (4, 8):
            dt = _per_call(lambda: analytic_contact(shape, 2.0, 0.5, 0.5, center=(1e-3, 0.0), n_sub=n_sub), 300)
            print(f"analytic_contact {shape:8s} n_sub={n_sub}: {dt * 1e3:6.3f} ms/call "
                  f"-> {300 * dt:5.3f} s per 300 calls")
    fm = build_force_map(GelPad())
    fm.compliance  # noqa: B018 - build the compliance once
    r = analytic_contact("sphere", 2.0, 0.5, 0.5)
    dt = _per_call(lambda: tactile_path(r, fm, noise_sigma=1e-6, seed=0, contact_threshold=5.7e-3), 300)
    print(f"tactile_path (FEM + noise + cf): {dt * 1e3:6.3f} ms/frame")
    batch = np.broadcast_to(r.forces, (2000,) + r.forces.shape).copy()
    pts = np.broadcast_to(r.grid, batch.shape).copy()
    dt = _per_call(lambda: contact_factor(batch, pts, 0.5), 5)
    print(f"contact_factor batched: {2000 / dt:,.0f} frames/s")
    c = DemoController(0.5)
    obs = Observation(frame_index=10, f_mer_n=1.0, f_mer_t=0.3)
    dt = _per_call(lambda: c(obs), 5000)
    print(f"DemoController call (scalar obs): {dt * 1e6:6.1f} us")
    obs_f = Observation(frame_index=10, forces=r.forces, positions=r.grid)
    dt = _per_call(lambda: c(obs_f), 1000)
    print(f"DemoController call (fields, computes F_MER): {dt * 1e6:6.1f} us")
    dt = _per_call(lambda: simulate_toy_loop(DemoController(), noise=0.01), 20)
    print(f"simulate_toy_loop, 150 frames: {dt * 1e3:6.1f} ms")


if __name__ == "__main__":
    main()
