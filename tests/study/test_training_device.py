"""Training's ``device`` argument (CPU tested; "cuda" without a GPU is a clear error) and Table I's
parallel trainings (``run_table1(workers=2)`` gives the rows of ``workers=1``, bit for bit)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from gentlegrasp_min.study.table1 import run_table1
from gentlegrasp_min.model import DualCNN, TrainConfig, train
from gentlegrasp_min.model.training import resolve_device

from table1_data import TINY, synthetic


@pytest.fixture(scope="module")
def data():
    return synthetic(objects=(1, 2, 3, 4), grasps=4, frames=8)


def _weights(net):
    return {k: v.detach().clone() for k, v in net.state_dict().items()}


def test_cpu_device_is_the_default_and_bit_identical(data):
    a, b = DualCNN(TINY["dual_3x3"], seed=3), DualCNN(TINY["dual_3x3"], seed=3)
    ra = train(a, data, epochs=2, batch_size=16, threads=1, progress=False)
    rb = train(b, data, epochs=2, batch_size=16, threads=1, device="cpu", progress=False)
    assert ra.config.device == rb.config.device == "cpu" and ra.params["device"] == "cpu"
    for k in ("train_mse", "val_mse", "lr"):
        assert ra.history[k] == rb.history[k]
    assert ra.test_mse == rb.test_mse
    wa, wb = _weights(a), _weights(b)
    assert all(torch.equal(wa[k], wb[k]) for k in wa)
    assert all(p.device.type == "cpu" and p.is_contiguous() for p in b.parameters())


def test_auto_device(data):
    net = DualCNN(TINY["dual_3x3"], seed=0)
    res = train(net, data, epochs=1, batch_size=16, threads=1, device="auto", progress=False)
    assert res.config.device == ("cuda" if torch.cuda.is_available() else "cpu")
    assert all(p.device.type == "cpu" for p in net.parameters())   # back on the CPU either way
    assert np.isfinite(net.predict(data.coords[:2], data.forces[:2])).all()


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has a CUDA GPU")
def test_cuda_without_gpu_is_a_clear_error(data):
    net = DualCNN(TINY["dual_3x3"], seed=0)
    before = _weights(net)
    with pytest.raises(ValueError, match="device='cuda'.*no CUDA GPU"):
        train(net, data, epochs=1, device="cuda", progress=False)
    assert all(torch.equal(before[k], v) for k, v in _weights(net).items())   # nothing happened
    with pytest.raises(ValueError, match="no CUDA GPU"):
        resolve_device("cuda:1")


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA GPU")
def test_cuda_trains_and_returns_to_the_cpu(data):   # pragma: no cover - no GPU in CI
    net = DualCNN(TINY["dual_3x3"], seed=0)
    res = train(net, data, epochs=1, batch_size=16, device="cuda", progress=False)
    assert res.config.device == "cuda" and np.isfinite(res.test_mse)
    assert all(p.device.type == "cpu" for p in net.parameters())


@pytest.mark.parametrize("bad", ["gpu", "cuda:x", "CPU", 0, None])
def test_bad_device(bad):
    with pytest.raises(ValueError, match="device must be"):
        TrainConfig(device=bad)


def test_saved_config_without_device_still_loads():
    d = TrainConfig().to_dict()
    d.pop("device")
    assert TrainConfig.from_dict(d).device == "cpu"


def test_table1_workers_bit_identical(data, tmp_path):
    tiny = {"coord_cnn": TINY["coord_cnn"], "dual_3x3": TINY["dual_3x3"], "dual_5x5": TINY["dual_5x5"]}
    kw = dict(variants=tiny, splits=("random", "grasp"), epochs=2, batch_size=16, threads=1, progress=False)
    serial = run_table1(data, **kw)
    par = run_table1(data, workers=2, out=tmp_path / "t1", **kw)
    assert [(r["split"], r["variant"]) for r in par.rows] == [(r["split"], r["variant"]) for r in serial.rows]
    for a, b in zip(serial.rows, par.rows):
        for k in ("test_mse", "rmse", "mae", "accuracy", "best_epoch", "history"):
            if k == "history":
                assert {x: a[k][x] for x in ("train_mse", "val_mse", "lr")} == \
                    {x: b[k][x] for x in ("train_mse", "val_mse", "lr")}
            else:
                assert a[k] == b[k], k
    assert par.confusion == serial.confusion and par.edges == serial.edges
    assert par.ratio("random") == serial.ratio("random")
    with pytest.raises(ValueError, match="workers"):
        run_table1(data, workers=0, **kw)
