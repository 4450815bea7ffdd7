"""Timing of the paper-scale demonstration set (prints figures; the budget is in benchmarks/README.md).

    python benchmarks/bench_demos.py                 # objects 1-7 x 100 grasps, 2 workers
    python benchmarks/bench_demos.py --grasps 10     # a tenth of it
    python benchmarks/bench_demos.py --save /tmp/demos.npz

The paper's set: 81,371 frames from 100 grasps of each *training* object (objects 1-7).  Budget:
<= 60 s on 2 cores, including the friction measurement of the 7 objects (5 s holds, as in the paper).
Also prints one episode's time in process, the friction measurement's share, and a projection of the
paper-scale set from a reduced run (CPU per kept frame without the friction measurement, which does
not grow with the number of grasps).
"""

from __future__ import annotations

import argparse
import os
import resource
import time


def _cpu() -> float:
    """CPU seconds of this process and its finished children (the worker processes)."""
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grasps", type=int, default=100, help="grasps per object (default 100)")
    parser.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    parser.add_argument("--objects", default="train", help="split name (default train = objects 1-7)")
    parser.add_argument("--save", default=None, help="also save the dataset here and time it")
    args = parser.parse_args(argv)

    from gentlegrasp_min.demos import generate_demos, measure_friction
    from gentlegrasp_min.objects import objects_in

    print(f"cores available: {os.cpu_count()}, workers: {args.workers}")
    objs = objects_in(args.objects)
    t0, c0 = time.perf_counter(), _cpu()
    mu = {o.id: measure_friction(o) for o in objs}
    t_mu, c_mu = time.perf_counter() - t0, _cpu() - c0
    print(f"friction measurement, {len(objs)} objects, 5 s holds, in process: {t_mu:.1f} s "
          f"({t_mu / len(objs):.2f} s per object)")
    generate_demos([objs[0].id], 1, mu={objs[0].id: mu[objs[0].id]}, progress=False)  # warm-up
    t0 = time.perf_counter()
    one = generate_demos([objs[0].id], 4, mu={objs[0].id: mu[objs[0].id]}, progress=False)
    t_one = (time.perf_counter() - t0) / 4
    print(f"one demonstration episode in process: {t_one * 1e3:.0f} ms, "
          f"{len(one) / 4:.0f} kept frames per episode ({t_one / (len(one) / 4) * 1e3:.2f} ms per kept frame)")

    load0 = os.getloadavg()[0]
    t0, c0 = time.perf_counter(), _cpu()
    ds = generate_demos(args.objects, args.grasps, seed=0, workers=args.workers, progress=True)
    elapsed, cpu = time.perf_counter() - t0, _cpu() - c0
    print(ds.summary_text())
    paper = args.objects == "train" and args.grasps == 100
    verdict = ("; " + ("within" if elapsed <= 60 else "OVER") + " the 60 s budget") if paper else ""
    print(f"\n{'PAPER-SCALE SET' if paper else 'SET'} ({args.objects} x {args.grasps} grasps): {len(ds)} "
          f"frames from {ds.n_episodes} episodes ({len(ds.metadata['skipped'])} skipped) in {elapsed:.1f} s "
          f"with {args.workers} workers (incl. friction measurement) -> {len(ds) / elapsed:.0f} frames/s"
          f"{verdict}")
    print(f"at this rate the paper's 81,371 frames would take {81371 / (len(ds) / elapsed):.0f} s")
    per_frame = max(cpu - c_mu, 0.0) / len(ds)   # the set's CPU without its friction measurement
    proj = (c_mu + 81371 * per_frame) / args.workers
    print(f"CPU per kept frame without the friction measurement ({c_mu:.1f} s CPU): {per_frame * 1e3:.2f} ms; "
          f"projected paper-scale set (81,371 frames + friction) on {args.workers} otherwise idle cores: "
          f"{proj:.0f} s")
    print(f"CPU time {cpu:.1f} s ({cpu / ds.n_episodes * 1e3:.0f} ms per episode, "
          f"{cpu / len(ds) * 1e3:.2f} ms per kept frame): on {args.workers} otherwise idle cores about "
          f"{cpu / args.workers:.0f} s; load average before the run {load0:.1f} (other processes share "
          f"the cores when it exceeds the core count)")
    if ds.metadata["skipped"]:
        reasons = {}
        for s in ds.metadata["skipped"]:
            reasons[s["reason"]] = reasons.get(s["reason"], 0) + 1
        print("skipped:", reasons)
    if args.save:
        t0 = time.perf_counter()
        path = ds.save(args.save)
        print(f"saved {path} ({path.stat().st_size / 1e6:.0f} MB) in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
