"""Determinism checks run in a fresh process (by tests/sim/test_blas_kernels.py, under a chosen OpenBLAS
kernel and thread count: ``OPENBLAS_CORETYPE``, ``OPENBLAS_NUM_THREADS`` set for this process only).

Usage: ``python tests/determinism_probe.py OUT.npz``.  Checks inside the process what
docs/determinism.md promises bit for bit (same seed, code path and machine): noise banks of any size, an
episode run twice.  Saves what another kernel may only match within the float32 bound: the noise
(m) and noise force (N) of the first frames, and an episode's measured forces.  Prints one JSON line.
"""

from __future__ import annotations

import json
import sys

import numpy as np


def main(out: str) -> None:
    from gentlegrasp_min.control import DemoController
    from gentlegrasp_min.sim import TactileSensor, run_episode
    from gentlegrasp_min.blas import ONE_BLAS_THREAD

    kernel = ONE_BLAS_THREAD.kernel()                             # loads numpy's OpenBLAS
    threads = None if ONE_BLAS_THREAD._get is None else int(ONE_BLAS_THREAD._get())
    frames = 70
    streams = []
    for block in (frames, 5, 40):                                  # one bank, small banks, odd banks
        s = TactileSensor(seed=0, block=block)
        s.reset(0, frames=frames)
        idle = [s.sense_contact(None) for _ in range(frames)]        # noise only: raw_forces = K n
        streams.append((np.stack([r.displacements for r in idle]), np.stack([r.raw_forces for r in idle])))
    banks_equal = all(np.array_equal(streams[0][i], other[i]) for other in streams[1:] for i in (0, 1))
    eps = [run_episode(2, DemoController(), seed=5, max_load_time=0.6, steady_tol=0.0) for _ in range(2)]
    names = ("command", "grasp_force", "f_mer_n", "f_mer_t", "coords", "forces")
    episode_equal = all(np.array_equal(getattr(eps[0], k), getattr(eps[1], k), equal_nan=True) for k in names)
    # the Dual-CNN as evaluate_controller runs it: one torch thread (reset), batch 1, whatever the
    # process's torch thread count was (OMP_NUM_THREADS)
    import torch

    from gentlegrasp_min.evaluate import DualCNNController

    torch_threads = torch.get_num_threads()
    ctl = DualCNNController()
    ctl.reset(mu=0.5, preload=0.4, mass=0.1, object_id=2, frame_rate=30.0)
    k = np.flatnonzero(eps[0].phase == "load")[:10]
    dual = np.array([ctl.predict(eps[0].coords[i], eps[0].forces[i]) for i in k])
    np.savez(out, dual=dual, noise=streams[0][0].reshape(frames, -1), noise_force=streams[0][1].reshape(frames, -1),
             f_mer_n=eps[0].f_mer_n, command=eps[0].command)
    print(json.dumps({"kernel": kernel, "blas_threads": threads,
                      "banks_bit_identical": banks_equal, "episode_bit_identical": episode_equal,
                      "torch_threads_at_start": torch_threads}))


if __name__ == "__main__":
    main(sys.argv[1])
