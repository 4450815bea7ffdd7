"""Timing and kernel robustness of ``study.fingerprint.simulator_fingerprint`` (prints figures only).

    python benchmarks/bench_fingerprint.py            # the time of one fingerprint in a fresh process
    python benchmarks/bench_fingerprint.py --kernels  # the same under other OpenBLAS kernels

``--kernels`` runs it in fresh processes with ``OPENBLAS_CORETYPE`` set and prints, per pair of kernels,
whether the fingerprints agree and ``sum |delta| / quantum`` over every hashed statistic: about the
expected number of rounding flips, i.e. the chance another machine of that spread gets another value.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

KERNELS = (None, "Haswell", "SkylakeX", "Sandybridge", "Nehalem", "Prescott")

_CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
from gentlegrasp_min.blas import ONE_BLAS_THREAD
from gentlegrasp_min.study import fingerprint as F
t1 = time.perf_counter()
fp = F.simulator_fingerprint()
t2 = time.perf_counter()
stats = [[label, kind, [v.item() if hasattr(v, "item") else v for v in values]]
         for label, kind, values in F.canonical_statistics()]
json.dump({"kernel": ONE_BLAS_THREAD.kernel(), "fingerprint": fp, "import_s": t1 - t0,
           "fingerprint_s": t2 - t1, "stats": stats, "quantum": F.QUANTUM}, open(sys.argv[1], "w"))
"""


def _run(kernel: str | None, out: Path) -> dict:
    env = dict(os.environ)
    env.pop("OPENBLAS_CORETYPE", None)
    if kernel is not None:
        env["OPENBLAS_CORETYPE"] = kernel
    subprocess.run([sys.executable, "-c", _CHILD, str(out)], env=env, check=True)
    return json.loads(out.read_text())


def _spread(a: dict, b: dict) -> float:
    """``sum |a - b| / quantum`` over the statistics of two runs (NaN pairs count 0)."""
    import numpy as np

    total = 0.0
    for (_, kind, va), (_, _, vb) in zip(a["stats"], b["stats"]):
        if kind != "exact":
            d = np.abs(np.asarray(va, float) - np.asarray(vb, float))
            total += float(np.nansum(d)) / a["quantum"][kind]
    return total


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kernels", action="store_true", help="also run under other OpenBLAS kernels")
    args = ap.parse_args()
    runs = {}
    with tempfile.TemporaryDirectory() as tmp:
        for kernel in KERNELS if args.kernels else (None,):
            t = time.perf_counter()
            r = runs[kernel or "default"] = _run(kernel, Path(tmp) / f"{kernel}.json")
            print(f"OPENBLAS_CORETYPE={kernel or '(unset)'} -> kernel {r['kernel']}: {r['fingerprint']}, "
                  f"import {r['import_s']:.2f} s, fingerprint {r['fingerprint_s']:.2f} s "
                  f"(process {time.perf_counter() - t:.1f} s)", flush=True)
    for (ka, a), (kb, b) in itertools.combinations(runs.items(), 2):
        same = "same" if a["fingerprint"] == b["fingerprint"] else "DIFFERENT"
        print(f"{ka:>12s} vs {kb:<12s} {same:9s} sum |delta| / quantum = {_spread(a, b):.4f}")


if __name__ == "__main__":
    main()
