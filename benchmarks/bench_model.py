"""Benchmark of the Dual-CNN (budgets in benchmarks/README.md; printed, never asserted).

    python benchmarks/bench_model.py                     # inference and training throughput
    python benchmarks/bench_model.py --data demos.npz    # + a full training run on a dataset (<= 5 min)

Prints os.cpu_count() and the load average (the figures mean little on a busy machine), then for 1
and 2 torch threads:

* inference at batch size 1, wall and CPU time (on a shared machine the 1-thread CPU time is the
  better estimate for an idle laptop): ``forward`` alone (eval mode, ``torch.inference_mode``) and the whole
  :meth:`~gentlegrasp_min.model.TactileCNN.predict` (validation, contact mask, normalisation,
  transposition) in ms per frame — budget <= 1 ms (the camera gives 33 ms);
* batched ``predict`` in frames/s;
* training throughput (the defaults of :func:`~gentlegrasp_min.model.train`: Adam, batch 256,
  channels-last) in samples/s for every Table I variant, and the implied time per epoch and for the
  default 12-epoch one-cycle schedule on the paper-scale set (65,685 frames from ``generate
  --objects train --grasps 100``, 80 % train, 10 % of that for validation).

With ``--data`` it trains the Dual-CNN on the dataset exactly as ``python -m gentlegrasp_min train``
does (random split, seed 0, the default one-cycle schedule, early stopping, no time cap) and prints
the training time to that result (the Table I row "Dual-CNN (3x3 kernels)", random split) in s of
wall and CPU time, the epochs, the test MSE, and then batch-1 inference of the trained model in
ms per frame — budgets <= 5 min on 2 cores and <= 1 ms per frame.  On a shared machine every wall
time is an upper bound; the CPU time of a 1-thread run bounds what one idle core needs.
"""

from __future__ import annotations

import argparse
import inspect
import os
import sys
import time

import numpy as np
import torch


def _synthetic(n: int, seed: int = 0):
    from gentlegrasp_min.markers import marker_grid

    g = np.random.default_rng(seed)
    forces = np.zeros((n, 20, 20, 3), np.float32)
    forces[:, 5:15, 5:15, 2] = -g.uniform(0.01, 0.05, (n, 1, 1))
    coords = (marker_grid() + g.normal(0, 1e-5, (n, 20, 20, 3))).astype(np.float32)
    target = -forces[..., 2].sum(axis=(1, 2)) * 1.5
    return coords, forces, target.astype(np.float64)


def _per_call(fn, repeats: int) -> tuple[float, float]:
    """(wall, CPU) seconds per call; on a shared machine the CPU time of a 1-thread run is the
    better estimate of what an idle laptop would take."""
    for _ in range(50):
        fn()
    w, c = time.perf_counter(), time.process_time()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - w) / repeats, (time.process_time() - c) / repeats


def bench_inference(model, coords, forces, repeats: int = 2000) -> dict:
    model.eval()
    xc, xf = model.prepare(coords[:1], forces[:1])
    with torch.inference_mode():
        fwd = _per_call(lambda: model(xc, xf), repeats)
    pred = _per_call(lambda: model.predict(coords[0], forces[0]), repeats)
    model.predict(coords[:256], forces[:256])
    t = time.perf_counter()
    model.predict(coords, forces)
    batched = len(coords) / (time.perf_counter() - t)
    return {"forward_ms": 1e3 * fwd[0], "forward_cpu_ms": 1e3 * fwd[1], "predict_ms": 1e3 * pred[0],
            "predict_cpu_ms": 1e3 * pred[1], "batched_fps": batched}


def bench_training(cfg, data, threads: int) -> float:
    from gentlegrasp_min.model import build_model, train

    model = build_model(cfg)
    res = train(model, data, epochs=2, patience=None, progress=False, threads=threads)
    return res.samples_per_s


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=None, help="a DemoDataset .npz: also train on it")
    ap.add_argument("--frames", type=int, default=3000, help="synthetic frames for the throughput runs")
    ap.add_argument("--threads", type=int, default=2, help="threads for the --data training (default 2)")
    ap.add_argument("--no-synthetic", action="store_true",
                    help="skip the synthetic inference/throughput runs (only the --data training)")
    args = ap.parse_args(argv)
    from gentlegrasp_min.model import VARIANTS, DualCNN, Normaliser, train

    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    print(f"os.cpu_count() = {os.cpu_count()}   torch {torch.__version__}   python {sys.version.split()[0]}   "
          f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    coords, forces, target = _synthetic(args.frames)
    model = DualCNN()
    model.set_normaliser(Normaliser.fit(coords, forces, target))
    print(f"Dual-CNN: {model.config.describe()}, {model.n_parameters()} parameters")
    prev = torch.get_num_threads()
    n_train = int(65_685 * 0.8 * 0.9)
    epochs = inspect.signature(train).parameters["epochs"].default
    for threads in () if args.no_synthetic else (1, 2):
        torch.set_num_threads(threads)
        r = bench_inference(model, coords, forces)
        print(f"\n[{threads} thread(s)] inference batch 1 (budget 1 ms/frame): forward {r['forward_ms']:.3f} ms "
              f"wall ({r['forward_cpu_ms']:.3f} ms CPU), predict {r['predict_ms']:.3f} ms wall "
              f"({r['predict_cpu_ms']:.3f} ms CPU); batched predict {r['batched_fps']:.0f} frames/s")
        for name, cfg in VARIANTS.items():
            sps = bench_training(cfg, (coords, forces, target), threads)
            print(f"  train {name:<11} {sps:8.0f} samples/s -> {n_train / sps:6.1f} s/epoch on the paper-scale "
                  f"set, {epochs * n_train / sps / 60:5.1f} min for the default {epochs} epochs")
    torch.set_num_threads(prev)

    if args.data:
        from gentlegrasp_min.demos import DemoDataset
        from gentlegrasp_min.model import evaluate

        t = time.perf_counter()
        ds = DemoDataset.load(args.data)
        print(f"\nloaded {len(ds)} frames in {time.perf_counter() - t:.1f} s")
        model = DualCNN()
        cpu = time.process_time()
        res = train(model, ds, threads=args.threads, progress=True)
        cpu = time.process_time() - cpu
        ev = evaluate(model, ds, res.test_index)
        print(f"Dual-CNN on {args.data} ({args.threads} thread(s)): training time to the Table I result "
              f"{res.elapsed:.0f} s wall, {cpu:.0f} s CPU (budget 300 s); {res.epochs_run} epochs (best "
              f"{res.best_epoch}, stopped: {res.stopped}), {res.samples_per_s:.0f} samples/s; test MSE "
              f"{res.test_mse:.4g} N^2 on the random split; confusion accuracy {ev.confusion.accuracy:.3f}")
        torch.set_num_threads(1)
        r = bench_inference(model, ds.coords[:4096], ds.forces[:4096])
        torch.set_num_threads(prev)
        print(f"trained Dual-CNN, 1 thread, batch 1 (budget 1 ms/frame): predict {r['predict_ms']:.3f} ms wall "
              f"({r['predict_cpu_ms']:.3f} ms CPU), forward {r['forward_ms']:.3f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
