"""Timings of the mechanical grasp world (prints figures; the budget is in benchmarks/README.md, not asserted).

    python benchmarks/bench_world.py            # timings
    python benchmarks/bench_world.py --episodes 1000   # plus the 1,000 randomised episodes check

* one grasp of **150 frames** (load phase 4 s at 1 mm/s, steadiness stop disabled, + lift 1 s at
  10 mm/s) with a constant force, for every catalog object: wall time per episode of the mechanics
  alone (world construction + physics + measurements + trajectory), physics steps per episode, and the
  split between pymunk sub-steps and the per-frame measurement;
* a default-protocol episode (the load phase ends 0.2 s after lift-off, so fewer frames);
* optionally the randomised robustness sweep of ``tests/sim/test_world.py`` (no NaN, no explosion, overlap
  bounds) over N episodes, with its wall time.

The budget is 0.2 s per simulated grasp including the tactile model; the mechanics aim at < 0.05 s.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=0,
                        help="also run this many randomised robustness episodes (e.g. 1000)")
    parser.add_argument("--repeat", type=int, default=3, help="timing repetitions per object")
    args = parser.parse_args(argv)

    from gentlegrasp_min.objects import catalog
    from gentlegrasp_min.sim import GraspWorld, LoadLiftProtocol, run_constant_force, simulate

    print(f"cores available: {os.cpu_count()}")
    protocol = LoadLiftProtocol(steady_tol=0.0)  # never steady: always 120 load + 30 lift frames
    times, frames, split_adv, split_meas = [], None, [], []
    for obj in catalog():
        f = 1.5 * obj.minimum_grasp_force
        best = np.inf
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            world = GraspWorld(obj, preload=0.4)
            tr = simulate(world, lambda state: f, protocol)
            best = min(best, time.perf_counter() - t0)
        times.append(best)
        frames = tr.frames
        steps = world.substeps * (frames + round(world.settle_time * 30))
        # split: sub-steps vs per-frame measurement, on a fresh world
        world = GraspWorld(obj, preload=f)
        world.set_arm_speed(1e-3)
        t_adv = t_meas = 0.0
        for _ in range(frames):
            t0 = time.perf_counter()
            world._advance(world.frame_dt)
            t1 = time.perf_counter()
            world._measure((0.0, 0.0))
            t_meas += time.perf_counter() - t1
            t_adv += t1 - t0
        split_adv.append(t_adv)
        split_meas.append(t_meas)
        print(f"  object {obj.id:2d} {obj.name:36s} {best * 1e3:6.1f} ms  ({frames} frames, "
              f"{steps} physics steps, success={tr.success})")
    print(f"150-frame episode, mechanics only: mean {np.mean(times) * 1e3:.1f} ms, "
          f"max {np.max(times) * 1e3:.1f} ms per episode over {len(times)} objects "
          f"(sub-steps {np.mean(split_adv) * 1e3:.1f} ms + measurements {np.mean(split_meas) * 1e3:.1f} ms; "
          f"{world.substeps} sub-steps x {world.iterations} iterations per frame)")

    obj = catalog()[1]
    t0 = time.perf_counter()
    tr = run_constant_force(obj, 1.2 * obj.minimum_grasp_force)
    print(f"default protocol, {obj.name}: {tr.frames} frames (load ended: {tr.load_end_reason} at "
          f"frame {tr.load_end_frame}) in {(time.perf_counter() - t0) * 1e3:.1f} ms")

    if args.episodes:
        sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
        from test_world import _check_random_episodes

        t0 = time.perf_counter()
        _check_random_episodes(args.episodes)
        dt = time.perf_counter() - t0
        print(f"{args.episodes} randomised episodes (35 frames each): all finite, bounded, overlap < 1 mm; "
              f"{dt:.1f} s ({dt / args.episodes * 1e3:.1f} ms per episode)")


if __name__ == "__main__":
    main()
