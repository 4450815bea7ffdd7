"""Timing of the virtual-object study (``gentlegrasp_min.study.virtual``): one small point measured,
the full study extrapolated from it.

    python benchmarks/bench_virtual.py                   # 6 sampled objects x 8 grasps, tac3d, 2 workers
    python benchmarks/bench_virtual.py --n 10 --grasps 6 --profile ideal

The full study (``run_virtual_study()``: the catalog's 7-object row and N = 7, 30, 100 sampled
objects, 3 seeds, 700 demonstration grasps per point, 12 epochs, 30 trials on each of the 9
evaluation objects) is too big to run on the shared course machine as a benchmark.  This script runs
the stages of one point with the calls of :func:`~gentlegrasp_min.study.virtual.run_point`, on one
process as in the study, at full per-unit settings (5 s friction holds, the full episode lengths,
the study's profile) on a small sample, and scales each stage by its unit:

* the friction pre-measurement, per training object (measured separately in process);
* the demonstrations, per grasp (with the friction given, so that the two are timed apart);
* the training, per frame and epoch (on the small set: per-epoch overheads weigh more there, so the
  figure is an upper bound for the large sets);
* the closed loop, per trial.

Printed: the measured units, the estimated time of each row's point on one process and the total on
``--workers`` processes.  The study runs ``workers`` points at once, one process each (a training
is single-threaded), so the total is the sum of the points' times over the workers.

Measured on the shared 2-core course machine (December 2026, load average 7-8, tac3d, defaults):
per unit on one process 1.3 s CPU per friction measurement, 0.12 s per demonstration grasp (91
frames), 0.41 ms per frame-epoch of training, 0.07 s per closed-loop trial; estimated full study
(one profile) 92 min of CPU, so about 46 min on 2 idle cores, and 93 min of wall at that load; a
point takes 7-11 min of CPU, its training (65,000 frames x 12 epochs, ~5 min) the largest share,
the friction measurement of 100 objects the next.  Both profiles: twice that.

Measured on the full study itself (``python -m gentlegrasp_min study virtual --sensor tac3d ideal
--workers 2``, December 2026, 2 cores, a test run beside it for its first 15 minutes): 60 min 19 s
of wall for both profiles (24 points), the points' own time 119 min (demonstrations 40, training
72, closed loop 7; ``VirtualStudy.seconds``), so about 30 min per profile: the estimate above is an
upper bound by about half.  Made again on December 23 with the measured gel as ``tac3d`` (2 cores,
an AMD EPYC; two sittings, the first shared with a test run for part of it): 97 min of wall, the
points' own time 191 min (demonstrations 67, training 112, closed loop 11): 533 s a tac3d point and
419 s an ideal one, whose code and numbers had not changed (269 s in the earlier run): on 2
workers about 53 min for the tac3d half and 42 for the ideal one.  This script, run the same day on
the quiet machine (load average 0.1-0.4, tac3d, defaults): 0.25 s per demonstration grasp, 0.685 ms
per frame-epoch, 0.08 s per trial, 1.45 s per friction measurement; estimated 78 min for the tac3d
half on 2 workers, so it is again an upper bound, by about 1.5 x.
"""

from __future__ import annotations

import argparse
import os
import time


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=6, help="sampled objects of the measured point (default 6)")
    parser.add_argument("--grasps", type=int, default=8, help="grasps per object of the measured point (default 8)")
    parser.add_argument("--epochs", type=int, default=2, help="epochs of the measured training (default 2)")
    parser.add_argument("--trials", type=int, default=2, help="trials per evaluation object (default 2)")
    parser.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    parser.add_argument("--friction-probes", type=int, default=4,
                        help="objects whose friction measurement is timed (default 4)")
    parser.add_argument("--profile", default="tac3d", choices=("ideal", "tac3d"))
    args = parser.parse_args(argv)

    from gentlegrasp_min.evaluate.learned import DualCNNController
    from gentlegrasp_min.demos import generate_demos, measure_friction
    from gentlegrasp_min.evaluate import evaluate_controller
    from gentlegrasp_min.model import build_model, train, variant
    from gentlegrasp_min.objects import sample_objects
    from gentlegrasp_min.study import virtual as V

    full = V.FULL
    print(f"cores available: {os.cpu_count()}, workers: {args.workers}, load average {os.getloadavg()[0]:.1f}")
    clocks = {"wall": time.perf_counter, "CPU": time.process_time}   # everything below runs in process

    def timed(fn):
        t0 = {k: c() for k, c in clocks.items()}
        out = fn()
        return out, {k: c() - t0[k] for k, c in clocks.items()}

    probe = sample_objects(args.friction_probes, seed=99)   # the bisection's holds vary by object
    _, t_friction = timed(lambda: [measure_friction(o, profile=args.profile, hold_time=full.friction_hold_time)
                                   for o in probe])
    objs = sample_objects(args.n, seed=0)
    mu = {o.id: o.mu for o in objs}   # the friction is timed apart; here the grasps alone
    ds, t_demos = timed(lambda: generate_demos(list(objs), args.grasps, seed=0, workers=1, progress=False,
                                               mu=mu, episode_kwargs={"profile": args.profile}))
    model = build_model(variant("dual_3x3"), seed=0)
    res, t_train = timed(lambda: train(model, ds, epochs=args.epochs, split="random", seed=0, threads=1,
                                       progress=False))
    n_trials = sum(len(ids) for ids in V.EVAL_GROUPS.values()) * args.trials
    _, t_eval = timed(lambda: [evaluate_controller(DualCNNController(model), list(ids), args.trials, workers=1,
                                                   progress=False, keep_traces=False, profile=args.profile)
                               for ids in V.EVAL_GROUPS.values()])
    grasps = args.n * args.grasps
    frames_per_grasp = len(ds) / grasps
    print(f"measured on one process: friction of {len(probe)} objects, {args.n} sampled objects x {args.grasps} "
          f"grasps ({len(ds)} frames), training {res.epochs_run} epochs, {n_trials} trials")
    rows = [("catalog", 7)] + [("sampled", n) for n in (7, 30, 100)]
    seeds = 3
    full_trials = sum(len(ids) for ids in V.EVAL_GROUPS.values()) * full.trials
    for clock in clocks:
        unit = {"friction": t_friction[clock] / len(probe), "grasp": t_demos[clock] / grasps,
                "frame_epoch": t_train[clock] / (len(ds) * res.epochs_run), "trial": t_eval[clock] / n_trials}
        print(f"\n[{clock}] units: {unit['friction']:.2f} s per friction measurement, {unit['grasp']:.3f} s per "
              f"demonstration grasp ({frames_per_grasp:.0f} frames), {unit['frame_epoch'] * 1e3:.3f} ms per "
              f"frame-epoch of training, {unit['trial']:.3f} s per closed-loop trial")
        print(f"[{clock}] estimated full study ({args.profile}, {full.total_grasps} grasps per point, "
              f"{full.epochs} epochs, {full.trials} trials per evaluation object, {seeds} seeds):")
        total = 0.0
        for training, n in rows:
            g = full.grasps_for(n) * n
            t_demo = n * unit["friction"] + g * unit["grasp"]
            t_tr = g * frames_per_grasp * full.epochs * unit["frame_epoch"]
            t_ev = full_trials * unit["trial"]
            point_s = t_demo + t_tr + t_ev
            total += seeds * point_s
            print(f"  {training:8s} N={n:3d}: demonstrations {t_demo:5.0f} s, training {t_tr:5.0f} s, "
                  f"closed loop {t_ev:4.0f} s -> {point_s / 60:4.1f} min per point on one process")
        print(f"[{clock}] total: {total / 60:.0f} min of one process, {total / 60 / args.workers:.0f} min on "
              f"{args.workers} workers running {args.workers} points at once (one profile)")
    print(f"\nload average at the end {os.getloadavg()[0]:.1f}: the wall estimate holds for a machine this busy, "
          f"the CPU one for idle cores")


if __name__ == "__main__":
    main()
