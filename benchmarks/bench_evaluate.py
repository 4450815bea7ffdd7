"""Timings of the closed-loop evaluation (budget: 150 Dual-CNN trials in at most 60 s on 2 cores).

    python benchmarks/bench_evaluate.py                  # objects 8-12 x 30 trials, workers 1 and 2
    python benchmarks/bench_evaluate.py --trials 6 --workers 2

Printed per ``workers``: wall time of ``evaluate_controller(DualCNNController(), "online", trials)``,
trials per second, wall ms per camera frame (load-phase frames run the sensor, the network and the
world; lift frames only the world), and this process's CPU time (with ``workers=2`` the work runs in
the children, whose CPU time is printed too).  Also the per-frame CPU cost of the pieces in this
process: one episode with the network against the same episode's frames at a constant force, and the
network's batch-1 prediction alone.  The load average is printed: other engineers share the 2 cores,
and wall times on a loaded machine measure the neighbours too.

Measured on the shared 2-core course machine (December 2026, other engineers' jobs running: load
average 9, so every wall time below includes waiting for the cores):

* pieces (object 10, 135 rows): 1.5-2.3 ms CPU per frame with the network against 0.9-1.3 ms at a
  constant force; the network alone 0.6-1.0 ms per frame (batch 1, one thread);
* objects 8-12 x 30 = 150 trials, 11,270 frames: workers=1 58.4 s wall (20.2 s CPU), workers=2
  41.4 s wall (19.4 s CPU in the workers): 3.6 trials/s, within the 60 s budget even on the loaded
  machine; 1.7-1.8 ms CPU per frame, so about 10 s on two idle cores.
* an earlier run at load average 4: workers=1 39.7 s wall (15.5 s CPU).
* quiet machine (load average 0.8, after the sensor was built once before forking): workers=1
  18.2 s wall, workers=2 9.1 s wall (16.5 trials/s, 1.57 ms CPU per frame); network alone 0.97 ms.

Numbers are printed, never asserted.
"""

from __future__ import annotations

import argparse
import copy
import os
import resource
import time



def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=30, help="trials per online object (default 30)")
    parser.add_argument("--workers", type=int, nargs="*", default=[1, 2])
    args = parser.parse_args(argv)

    import torch

    from gentlegrasp_min.control import ConstantForce
    from gentlegrasp_min.evaluate import DualCNNController, evaluate_controller
    from gentlegrasp_min.sim import run_episode

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"cores available: {os.cpu_count()}, load average {load:.2f}")
    ctrl = DualCNNController()
    run_episode(10, ConstantForce(3.0), record_frames=False)  # warm up: force map, sensor, caches
    torch.set_num_threads(1)

    # pieces, CPU time of this process
    ep = None
    t0 = time.process_time()
    for _ in range(3):
        ep = run_episode(10, copy.deepcopy(ctrl), seed=1, record_frames=False, sense_lift=False)
    t_dual = (time.process_time() - t0) / 3
    t0 = time.process_time()
    for _ in range(3):
        run_episode(10, ConstantForce(ep.final_force), seed=1, record_frames=False, sense_lift=False,
                    max_load_time=float(ep.t[ep.load_end_frame]) + 1e-9, steady_tol=0.0)
    t_const = (time.process_time() - t0) / 3
    ep_frames = run_episode(10, ConstantForce(3.0), seed=1, steady_tol=0.0, max_load_time=1.0, lift_time=0.1)
    n = len(ep_frames)
    t0 = time.process_time()
    for k in range(n):
        ctrl.predict(ep_frames.coords[k], ep_frames.forces[k])
    t_pred = (time.process_time() - t0) / n
    print(f"object 10, {len(ep)} rows: episode with the network {t_dual * 1e3 / len(ep):.2f} ms CPU per frame, "
          f"same protocol at a constant force {t_const * 1e3 / len(ep):.2f} ms; network alone "
          f"{t_pred * 1e3:.2f} ms per frame (batch 1, 1 thread)")

    for w in args.workers:
        ch0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        c0, t0 = time.process_time(), time.perf_counter()
        res = evaluate_controller(ctrl, "online", args.trials, seed=0, workers=w, progress=False)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        ch1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu_children = (ch1.ru_utime + ch1.ru_stime) - (ch0.ru_utime + ch0.ru_stime)
        frames = sum(r["frames"] for r in res.records)
        o = res.overall()
        print(f"workers={w}: {len(res)} trials, {frames} frames in {wall:.1f} s wall ({cpu:.1f} s CPU in this "
              f"process, {cpu_children:.1f} s in workers): {len(res) / wall:.2f} trials/s, "
              f"{wall * 1e3 / frames:.2f} ms wall per frame, {(cpu + cpu_children) * 1e3 / frames:.2f} ms CPU; "
              f"success {o['success_rate']:.0%}, median F/F_min {o['final_force_ratio_median']:.2f}")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"load average at the end {load:.2f}; budget: 150 trials in <= 60 s on 2 cores")


if __name__ == "__main__":
    main()
