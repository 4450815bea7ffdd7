"""Timings of one closed-loop grasp with the tactile sensor (prints figures; budgets in benchmarks/README.md).

    python benchmarks/bench_episode.py              # all catalog objects 1-7, best of 3
    python benchmarks/bench_episode.py --repeat 5 --objects 2 3

Budget: one ~150-frame episode (load 4 s + lift 1 s) in at most 0.2 s; the demonstrations need about
80,000 frames in 60 s on 2 cores (about 1.3 ms per frame all in, per worker process).

Printed:

* mechanics only: ``GraspWorld`` + ``simulate`` at a constant force, 151 rows (steadiness stop off);
* full episodes through ``run_episode``: a constant force, the ``DemoController`` (which recomputes
  F_MER from the fields itself), the same with ``observe_mer=False``, and without recording frames;
* the sensor alone per frame: ``TactileSensor.sense`` with the scalars (load-phase frames) and without
  them (lift-phase frames, whose eqs. 8-11 are computed batched);
* frames per second, ``os.cpu_count()`` and the load average.  Times are the best CPU time
  (``time.process_time``) of a few repetitions: on a shared machine wall time mostly measures the
  neighbours.  The sensor runs its float32 products on one BLAS thread itself, so
  ``OPENBLAS_NUM_THREADS`` does not change the figures.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np


def best(fn, repeat: int) -> float:
    """Best CPU time (s) of this process over ``repeat`` runs (wall time is printed once at the end:
    on a shared 2-core machine the CPU time is the figure that does not depend on the neighbours)."""
    t = np.inf
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        t = min(t, time.process_time() - t0)
    return t


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="repetitions (the best is printed)")
    parser.add_argument("--objects", type=int, nargs="*", default=list(range(1, 8)))
    args = parser.parse_args(argv)

    from gentlegrasp_min.control import ConstantForce, DemoController
    from gentlegrasp_min.objects import get_object
    from gentlegrasp_min.sim import GraspWorld, LoadLiftProtocol, TactileSensor, run_episode, simulate

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"cores available: {os.cpu_count()}, load average {load:.2f} "
          f"(OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}); CPU times of this process")
    wall0 = time.perf_counter()
    run_episode(1, ConstantForce(1.0))  # warm up: force map, caches
    rows = []
    for oid in args.objects:
        obj = get_object(oid)
        f = 1.5 * obj.minimum_grasp_force
        mech = best(lambda: simulate(GraspWorld(obj), lambda s: f, LoadLiftProtocol(steady_tol=0.0)), args.repeat)
        full = dict(
            constant=lambda: run_episode(obj, ConstantForce(f), steady_tol=0.0),
            demo=lambda: run_episode(obj, DemoController(), steady_tol=0.0),
            demo_no_mer=lambda: run_episode(obj, DemoController(), steady_tol=0.0, observe_mer=False),
            no_frames=lambda: run_episode(obj, ConstantForce(f), steady_tol=0.0, record_frames=False),
        )
        n = len(run_episode(obj, ConstantForce(f), steady_tol=0.0))
        times = {k: best(fn, args.repeat) for k, fn in full.items()}
        rows.append((oid, obj.shape, n, mech, times))
        print(f"object {oid:2d} ({obj.shape:8s}) {n} rows: mechanics {mech * 1e3:6.1f} ms | episode "
              + " | ".join(f"{k} {v * 1e3:6.1f} ms" for k, v in times.items()))
    mech = np.mean([r[3] for r in rows])
    n = np.mean([r[2] for r in rows])
    print(f"\nmean over objects: {n:.0f} rows, mechanics {mech * 1e3:.1f} ms per episode")
    for k in rows[0][4]:
        t = np.mean([r[4][k] for r in rows])
        print(f"  run_episode {k:12s} {t * 1e3:6.1f} ms per episode = {t / n * 1e3:.2f} ms per frame "
              f"({n / t:,.0f} frames/s); the sensor + controller add {(t - mech) / n * 1e3:.2f} ms per frame")

    # the sensor alone on recorded world states
    obj = get_object(2)
    world = GraspWorld(obj)
    world.set_arm_speed(1e-3)
    states = [world.step_frame(2.0) for _ in range(150)]
    sensor = TactileSensor()
    for scalars in (True, False):
        def loop():
            sensor.reset(0, frames=len(states))
            for k, s in enumerate(states):
                sensor.sense(s, obj, t=s.t, index=k, scalars=scalars)
        t = best(loop, args.repeat)
        what = "with eqs. 8-11 (load frames)" if scalars else "without eqs. 8-11 (lift frames)"
        print(f"sensor alone, {what}: {t / len(states) * 1e3:.3f} ms per frame "
              f"({len(states) / t:,.0f} frames/s)")
    print(f"(wall time of the whole benchmark {time.perf_counter() - wall0:.1f} s)")


if __name__ == "__main__":
    main()
