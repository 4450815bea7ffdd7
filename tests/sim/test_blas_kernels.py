"""The determinism checks under several OpenBLAS kernels and thread counts (docs/determinism.md).

Each case runs ``tests/determinism_probe.py`` in a fresh process with ``OPENBLAS_CORETYPE`` and
``OPENBLAS_NUM_THREADS`` set in that process's environment only (the test run's own environment,
which may set them, is left alone).  Inside each process the promises of bit-identity must hold;
between kernels the float32 products may only differ within the derived bound
(:func:`gentlegrasp_min.sim.sensor.product_rounding_bound`, twice: each side is within it of the
exact product).  A kernel the machine's OpenBLAS does not offer is skipped with the reason.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

PROBE = Path(__file__).parents[1] / "determinism_probe.py"
ROOT = PROBE.parent.parent

#: (OPENBLAS_CORETYPE or None for the environment's own, OPENBLAS_NUM_THREADS)
CASES = [(None, 1), (None, 2), ("Haswell", 2), ("Nehalem", 1)]


def _run(tmp_path_factory, coretype, threads):
    env = dict(os.environ)
    env["OPENBLAS_NUM_THREADS"] = str(threads)
    env["OMP_NUM_THREADS"] = str(threads)                 # torch's default thread count
    if coretype is not None:
        env["OPENBLAS_CORETYPE"] = coretype
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    out = tmp_path_factory.mktemp("probe") / "probe.npz"
    proc = subprocess.run([sys.executable, str(PROBE), str(out)], env=env, capture_output=True, text=True,
                          timeout=300, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    info = json.loads(proc.stdout.strip().splitlines()[-1])
    with np.load(out) as z:
        return info, {k: z[k] for k in z.files}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    return _run(tmp_path_factory, None, 1)


@pytest.mark.parametrize("coretype,threads", CASES)
def test_determinism_under_blas_kernel_and_thread_count(tmp_path_factory, reference, coretype, threads):
    info, got = reference if (coretype, threads) == CASES[0] else _run(tmp_path_factory, coretype, threads)
    if info["kernel"] is None:
        pytest.skip("numpy's OpenBLAS not found: no kernel to choose")
    if coretype is not None and info["kernel"].lower() != coretype.lower():
        pytest.skip(f"this OpenBLAS does not offer the {coretype} kernel here (it ran {info['kernel']})")
    # the sensor sets one BLAS thread for its products; the environment's count is restored after
    assert info["blas_threads"] == threads
    assert info["banks_bit_identical"] and info["episode_bit_identical"], info
    from gentlegrasp_min.sim import TactileSensor
    from gentlegrasp_min.sim.sensor import product_rounding_bound

    ref = reference[1]
    np.testing.assert_array_equal(got["noise"], ref["noise"])          # the generator: no BLAS
    K = TactileSensor(noise_sigma=0.0).force_map.stiffness
    bound = product_rounding_bound(got["noise"], K)
    assert np.all(np.abs(got["noise_force"] - ref["noise_force"]) <= 2 * bound)
    assert info["torch_threads_at_start"] == threads
    # the Dual-CNN's per-frame inference (one torch thread, batch 1) does not use numpy's OpenBLAS
    # and does not depend on the process's thread count; its inputs here are the kernel's frames,
    # so it is bit-equal only where the frames are
    if info["kernel"] == reference[0]["kernel"]:                          # same kernel, any thread count
        for k in ("noise_force", "f_mer_n", "command", "dual"):
            np.testing.assert_array_equal(got[k], ref[k], err_msg=k)
