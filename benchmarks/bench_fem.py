"""Benchmark of the FEM force map (budgets in benchmarks/README.md; printed, never asserted).

    python benchmarks/bench_fem.py            # default pad + a refined smaller pad
    python benchmarks/bench_fem.py --full     # also the default pad at refine = 2 (slow: minutes)

Prints: cold build time (cache=False), cached load time (disk, then memory), reconstruction rate for
a batch of 10,000 frames, and os.cpu_count().  Budgets: default map <= 5 s to build, >= 10,000 frames/s.
Uses a temporary cache folder, so it never touches the user's cache.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

import numpy as np


def bench(pad, n_frames: int = 10_000, repeats: int = 3) -> dict:
    from gentlegrasp_min.fem import build_force_map, clear_memo, pad_mesh

    t = time.perf_counter()
    fm = build_force_map(pad, cache=False)
    cold = time.perf_counter() - t
    build_force_map(pad)            # writes the disk cache
    clear_memo()
    t = time.perf_counter()
    disk = build_force_map(pad)
    t_disk = time.perf_counter() - t
    assert disk.source == "disk"
    t = time.perf_counter()
    build_force_map(pad)
    t_mem = time.perf_counter() - t
    u = np.random.default_rng(0).normal(0, 1e-5, (n_frames, pad.rows, pad.cols, 3))
    fm.forces(u[:100])  # warm up
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        fm.forces(u)
        best = min(best, time.perf_counter() - t)
    mesh = pad_mesh(pad)
    return {"dofs": 3 * mesh.n_nodes, "markers": pad.n_markers, "cold_s": cold, "disk_s": t_disk,
            "memory_s": t_mem, "frames_per_s": n_frames / best}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true", help="also build the default pad at refine=2 (minutes)")
    args = ap.parse_args(argv)
    from gentlegrasp_min.fem import GelPad

    os.environ["GENTLEGRASP_CACHE"] = tempfile.mkdtemp(prefix="gentlegrasp-bench-")
    print(f"os.cpu_count() = {os.cpu_count()}   python {sys.version.split()[0]}")
    cases = [("default GelPad()", GelPad()),
             ("refined: 10 x 10 markers, refine=2", GelPad(rows=10, cols=10, refine=2)),
             ("refined: 10 x 10 markers, refine=3", GelPad(rows=10, cols=10, refine=3))]
    if args.full:
        cases.append(("default pad, refine=2", GelPad(refine=2)))
    print(f"{'case':38s} {'mesh DOFs':>9s} {'cold build':>11s} {'disk load':>10s} {'memo':>8s} {'frames/s':>10s}")
    for name, pad in cases:
        r = bench(pad)
        print(f"{name:38s} {r['dofs']:9d} {r['cold_s']:10.2f}s {r['disk_s']:9.3f}s {r['memory_s'] * 1e3:6.2f}ms "
              f"{r['frames_per_s']:10.0f}")
    print("budgets: default map build <= 5 s, reconstruction >= 10,000 frames/s (batch of 10,000)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
