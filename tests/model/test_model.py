"""Tests of gentlegrasp_min.model: architectures, normaliser, training, splits, confusion matrix,
save/load and bad input.  Trainings are tiny (a few hundred synthetic frames, 1-3 epochs)."""

from __future__ import annotations

import argparse
import json
import math
import types

import numpy as np
import pytest
import torch

from gentlegrasp_min import model as M
from gentlegrasp_min.cli import model as cli_model
from gentlegrasp_min.fem import DEFAULT_FORCE_THRESHOLD
from gentlegrasp_min.markers import marker_grid
from gentlegrasp_min.model import (ArchConfig, CoordCNN, DualCNN, Normaliser, TactileCNN, VARIANTS,
                                   build_model, confusion_matrix, evaluate, load_model, load_pretrained,
                                   plot_confusion, save_model, split_by_grasp, split_random, train,
                                   variant)

#: a small network so the trainings of the tests take a fraction of a second
TINY = ArchConfig(channels=(4, 8), hidden=16)


def synthetic(n=384, *, seed=0, frames_per_episode=16):
    """Hertz-like force blobs on the 20 x 20 grid whose total normal load P is random; the marker
    field is the grid plus a displacement proportional to the force; the target is a known function
    of the fields: 1.6 x the grasp force (sum of -f_z) + 0.3 N."""
    g = np.random.default_rng(seed)
    grid = marker_grid()
    x, y = grid[..., 0], grid[..., 1]
    load = g.uniform(0.2, 3.0, n)
    cx, cy = g.uniform(-4e-3, 4e-3, (2, n))
    a = g.uniform(2.5e-3, 4.5e-3, n)
    r2 = ((x[None] - cx[:, None, None]) ** 2 + (y[None] - cy[:, None, None]) ** 2) / a[:, None, None] ** 2
    blob = np.sqrt(np.clip(1.0 - r2, 0.0, None))  # Hertz pressure profile
    blob /= blob.sum(axis=(1, 2), keepdims=True)
    q = g.uniform(0.0, 0.5, n) * load
    forces = np.zeros((n, 20, 20, 3))
    forces[..., 2] = -load[:, None, None] * blob
    forces[..., 1] = -q[:, None, None] * blob
    forces[np.abs(forces[..., 2]) <= DEFAULT_FORCE_THRESHOLD] = 0.0
    coords = grid + 2e-4 * forces / 0.05 + g.normal(0, 3e-6, (n, 20, 20, 3))
    target = 1.6 * -forces[..., 2].sum(axis=(1, 2)) + 0.3
    episode = (np.arange(n) // frames_per_episode).astype(np.int32)
    return types.SimpleNamespace(coords=coords.astype(np.float32), forces=forces.astype(np.float32),
                                 target=target, episode=episode)


@pytest.fixture(scope="module")
def data():
    return synthetic()


@pytest.fixture(scope="module")
def trained(data):
    net = DualCNN(TINY)
    res = train(net, data, epochs=3, batch_size=32, progress=False, patience=None)
    return net, res


# ---------------------------------------------------------------------------------- architectures
def _branch_params(chans, kernels):
    total, c_in = 0, 3
    for c, k in zip(chans, kernels):
        total += c_in * c * k * k + 2 * c  # conv without bias + BatchNorm weight and bias
        c_in = c
    return total


@pytest.mark.parametrize("name", list(VARIANTS))
def test_variants_shapes_and_parameter_counts(name):
    cfg = variant(name)
    net = build_model(cfg)
    expect_cls = CoordCNN if name == "coord_cnn" else DualCNN
    assert type(net) is expect_cls
    n_br = len(cfg.branches)
    head = (cfg.n_features + len(cfg.scalars)) * cfg.hidden + cfg.hidden + cfg.hidden + 1
    assert net.n_parameters() == n_br * _branch_params(cfg.channels, cfg.kernel) + head
    assert cfg.n_features == n_br * cfg.channels[-1] * 5 * 5  # two 2x2 poolings: 20 -> 10 -> 5
    x = torch.zeros(4, 3, 20, 20)
    out = net(x, x, torch.zeros(4, len(cfg.scalars)) if cfg.scalars else None)
    assert out.shape == (4,)


def test_default_dual_cnn_is_the_papers_structure():
    net = DualCNN()
    assert net.n_parameters() == 2 * (3 * 16 * 9 + 32 + 16 * 32 * 9 + 64) + 1600 * 128 + 128 + 129 == 215329
    convs = [m for m in net.coord_branch if isinstance(m, torch.nn.Conv2d)]
    pools = [m for m in net.coord_branch if isinstance(m, torch.nn.MaxPool2d)]
    bns = [m for m in net.coord_branch if isinstance(m, torch.nn.BatchNorm2d)]
    assert len(convs) == len(bns) == 2 and len(pools) == 2
    drop = [m for m in net.head if isinstance(m, torch.nn.Dropout)]
    assert len(drop) == 1 and drop[0].p == 0.2
    assert variant("dual_more").channels[-1] == 64 and variant("dual_more").kernel[-1] == 5
    assert variant("dual_5x5").kernel == (5, 5) and variant("dual_fewer").n_layers == 1


def test_coord_cnn_ignores_forces_and_dual_needs_both():
    net = CoordCNN(TINY)
    assert net.force_branch is None and net.config.branches == ("coords",)
    x = torch.randn(2, 3, 20, 20)
    net.eval()
    assert torch.equal(net(x), net(x, torch.randn(2, 3, 20, 20)))
    with pytest.raises(ValueError, match="both branches"):
        DualCNN(branches=("coords",))
    with pytest.raises(ValueError, match="coordinate branch only"):
        CoordCNN(branches=("coords", "forces"))
    force_only = build_model(ArchConfig(branches=("forces",), channels=(4,), hidden=8))
    assert type(force_only) is TactileCNN and force_only(None, x).shape == (2,)


def test_weights_are_seeded_without_touching_the_global_rng():
    torch.manual_seed(123)
    before = torch.rand(1)
    torch.manual_seed(123)
    a, b, c = DualCNN(TINY, seed=1), DualCNN(TINY, seed=1), DualCNN(TINY, seed=2)
    assert torch.equal(torch.rand(1), before)
    sa, sb, sc = a.state_dict(), b.state_dict(), c.state_dict()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    assert not torch.equal(sa["head.0.weight"], sc["head.0.weight"])


def test_forward_rejects_bad_tensors():
    net = DualCNN(TINY)
    x = torch.zeros(2, 3, 20, 20)
    with pytest.raises(ValueError, match=r"\(B, 3, 20, 20\)"):
        net(torch.zeros(2, 20, 20, 3), x)
    with pytest.raises(TypeError, match="predict"):
        net(np.zeros((2, 3, 20, 20)), x)
    with pytest.raises(ValueError, match="batch size"):
        net(x, torch.zeros(3, 3, 20, 20))
    with pytest.raises(ValueError):
        net(x, None)


def test_arch_config_validation_and_round_trip():
    cfg = ArchConfig(channels=[8, 16, 32], kernel=[3, 5, 5], hidden=32, branches=["forces", "coords"])
    assert cfg.branches == ("coords", "forces") and cfg.kernel == (3, 5, 5) and cfg.n_layers == 3
    assert ArchConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    for bad in (dict(kernel=4), dict(kernel=(3,)), dict(channels=()), dict(branches=("pressure",)),
                dict(branches=()), dict(dropout=1.0), dict(hidden=0), dict(pool="median"),
                dict(rows=2)):
        with pytest.raises((ValueError, TypeError)):
            ArchConfig(**bad)
    with pytest.raises(ValueError, match="unknown architecture fields"):
        ArchConfig.from_dict({"channels": [4], "depth": 3})
    with pytest.raises(ValueError, match="unknown variant"):
        variant("resnet")


# ---------------------------------------------------------------------------------- normaliser
def test_a_network_masks_where_its_training_sensor_did(data):
    """train() fits the normaliser with the contact mask of the sensor profile that made the data
    (its metadata): 0.010 N for tac3d, the course pad's 5.7 mN for ideal or data naming no sensor."""
    from gentlegrasp_min.model.data import training_threshold
    from gentlegrasp_min.sim.profiles import TAC3D, TAC3D_2MM

    def made_by(profile):
        kwargs = {} if profile is None else {"profile": profile}
        return types.SimpleNamespace(metadata={"parameters": {"episode_kwargs": kwargs}})

    assert training_threshold(made_by("tac3d")) == TAC3D.contact_threshold == 0.010
    assert training_threshold(made_by("ideal")) == DEFAULT_FORCE_THRESHOLD
    assert training_threshold(made_by(None)) == DEFAULT_FORCE_THRESHOLD      # made before the profiles
    assert training_threshold(made_by("tac3d-2mm")) is None                 # not a built-in name: the default
    # a profile object (data generated in this process) gives its own threshold, whatever its name
    assert training_threshold(made_by(TAC3D.with_(contact_threshold=0.03))) == 0.03
    assert training_threshold(made_by(TAC3D_2MM)) == DEFAULT_FORCE_THRESHOLD
    assert training_threshold(data) is None and training_threshold((1, 2, 3)) is None
    # through train(): a dataset of the tac3d sensor gives a normaliser masking at 0.010 N
    tac3d_data = types.SimpleNamespace(coords=data.coords, forces=data.forces, target=data.target,
                                       episode=data.episode, metadata=made_by("tac3d").metadata)
    net = DualCNN(TINY)
    train(net, tac3d_data, epochs=1, batch_size=32, progress=False, patience=None)
    assert net.normaliser.force_threshold == 0.010


def test_normaliser_fit_round_trip_and_mask(data):
    idx = np.arange(0, 300)
    norm = Normaliser.fit(data.coords, data.forces, data.target, index=idx)
    c64 = data.coords[idx].astype(np.float64)
    np.testing.assert_allclose(norm.coord_offset, c64.mean(axis=0), rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(norm.coord_scale, (c64 - c64.mean(axis=0)).std(axis=(0, 1, 2)), rtol=1e-6)
    np.testing.assert_allclose(norm.target_mean, data.target[idx].mean())
    assert norm.force_threshold == DEFAULT_FORCE_THRESHOLD
    xc = norm.transform_coords(data.coords[idx])
    xf = norm.transform_forces(data.forces[idx])
    assert xc.shape == xf.shape == (300, 3, 20, 20) and xc.dtype == np.float32
    np.testing.assert_allclose(xc.mean(axis=(0, 2, 3)), 0.0, atol=1e-4)
    np.testing.assert_allclose(xc.std(axis=(0, 2, 3)), 1.0, rtol=1e-3)
    # unit RMS per axis; the synthetic f_x is identically zero, so its scale falls back to 1
    np.testing.assert_allclose(np.sqrt((xf.astype(np.float64) ** 2).mean(axis=(0, 2, 3))), [0, 1, 1], rtol=1e-4)
    assert norm.force_scale[0] == 1.0
    assert np.all(xf.transpose(0, 2, 3, 1)[data.forces[idx] == 0] == 0)  # zero stays zero
    t = norm.inverse_target(norm.transform_target(data.target))
    np.testing.assert_allclose(t, data.target, rtol=1e-6)
    back = Normaliser.from_dict(json.loads(json.dumps(norm.to_dict())))
    assert back.equals(norm)
    # the contact mask: noise below the threshold is removed before scaling
    noisy = data.forces[:4].astype(np.float64).copy()
    noisy[:, 0, 0, :] = [1e-3, 1e-3, -0.5 * DEFAULT_FORCE_THRESHOLD]
    np.testing.assert_array_equal(norm.transform_forces(noisy), norm.transform_forces(data.forces[:4]))
    with pytest.raises(ValueError, match="empty"):
        Normaliser.fit(data.coords, data.forces, data.target, index=[])
    with pytest.raises(ValueError, match="normaliser needs"):
        Normaliser.from_dict({"coord_offset": [0]})


def test_model_stores_the_normaliser(trained):
    net, res = trained
    assert net.normaliser.equals(res.normaliser)
    sd = net.state_dict()
    fresh = DualCNN(TINY)
    assert fresh.normaliser is None
    fresh.load_state_dict(sd)
    assert fresh.normaliser.equals(res.normaliser)


# ---------------------------------------------------------------------------------- predict
def test_predict_shapes_units_and_eval_mode(trained, data):
    net, res = trained
    net.train()
    p = net.predict(data.coords[:10], data.forces[:10])
    assert p.shape == (10,) and p.dtype == np.float64 and net.training  # mode restored
    p1 = net.predict(data.coords[3], data.forces[3])
    assert p1.shape == (1,)
    np.testing.assert_allclose(p1[0], p[3], rtol=1e-5)
    # in N: predictions on the target's scale, not the standardised one
    assert abs(np.mean(p) - np.mean(data.target[:10])) < 2.0 * np.std(data.target)
    # batching does not change the result
    np.testing.assert_allclose(net.predict(data.coords[:10], data.forces[:10], batch_size=3), p, rtol=1e-5)
    with pytest.raises(ValueError, match="force field"):
        net.predict(data.coords[:2])
    with pytest.raises(ValueError, match="marker field"):
        net.predict(data.coords[:2, :10], data.forces[:2, :10])
    with pytest.raises(ValueError, match="same shape"):
        net.predict(data.coords[:2], data.forces[:3])
    bad = data.forces[:2].copy()
    bad[0, 0, 0, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        net.predict(data.coords[:2], bad)
    with pytest.raises(RuntimeError, match="normaliser"):
        DualCNN(TINY).predict(data.coords[:2], data.forces[:2])


# ---------------------------------------------------------------------------------- training
def test_training_learns_the_synthetic_task(trained, data):
    net, res = trained
    h = res.history
    assert len(h["train_mse"]) == len(h["val_mse"]) == 3 == res.epochs_run
    assert h["train_mse"][-1] < h["train_mse"][0]
    var = np.var(data.target[res.test_index])
    assert res.test_mse < 0.5 * var, f"test MSE {res.test_mse:.3g} vs target variance {var:.3g}"
    ev = evaluate(net, data, res.test_index)
    assert ev.mse == pytest.approx(res.test_mse, rel=1e-4)
    assert res.best_val_mse == pytest.approx(min(h["val_mse"]))
    assert h["val_mse"][res.best_epoch - 1] == res.best_val_mse
    assert res.stopped == "epochs" and res.samples_per_s > 0 and len(res.data_checksum) == 64
    n = len(data.target)
    idx = np.concatenate([res.train_index, res.val_index, res.test_index])
    assert np.array_equal(np.sort(idx), np.arange(n))
    assert res.test_index.size == round(0.2 * n)
    json.dumps(res.summary())  # JSON-ready


def test_training_is_deterministic_for_a_seed(data):
    def run(seed):
        net = DualCNN(TINY)
        res = train(net, data, epochs=1, batch_size=64, progress=False, seed=seed)
        return res, net.predict(data.coords[:8], data.forces[:8])

    (r1, p1), (r2, p2), (r3, _) = run(0), run(0), run(1)
    assert r1.history["train_mse"] == r2.history["train_mse"]
    np.testing.assert_array_equal(p1, p2)
    np.testing.assert_array_equal(r1.test_index, r2.test_index)
    assert not np.array_equal(r1.test_index, r3.test_index)
    assert r1.history["train_mse"] != r3.history["train_mse"]
    assert torch.get_num_threads() >= 1


def test_early_stopping_stops(data):
    net = DualCNN(TINY)
    # a learning rate too small to improve by min_delta: epoch 1 is the best, then `patience` more
    res = train(net, data, epochs=20, optimizer="sgd", lr=1e-9, min_delta=10.0, patience=2,
                batch_size=128, progress=False)
    assert res.stopped == "early stopping" and res.epochs_run == 3 and res.best_epoch == 1
    res = train(DualCNN(TINY), data, epochs=20, max_time=1e-6, batch_size=128, progress=False)
    assert res.stopped == "max_time" and res.epochs_run == 1


def test_learning_rate_schedules(data):
    kw = dict(epochs=4, batch_size=64, progress=False, patience=None, lr=2e-3)
    one = train(DualCNN(TINY), data, **kw)  # default: one cycle, peak lr at 30 % of the steps
    lr = one.history["lr"]
    assert one.params["schedule"] == "onecycle"
    assert 1e-3 < max(lr) <= 2e-3 * (1 + 1e-9) and lr[-1] < 1e-2 * max(lr)  # lr of each epoch's last batch
    assert lr[1] > lr[2] > lr[3]  # decaying after the warm-up
    const = train(DualCNN(TINY), data, schedule="constant", **kw)
    assert const.history["lr"] == [2e-3] * 4
    plateau = train(DualCNN(TINY), data, schedule="plateau", lr_patience=1, lr_factor=0.5, **kw)
    assert plateau.history["lr"][0] == 2e-3 and all(v in (2e-3, 1e-3, 5e-4, 2.5e-4) for v in plateau.history["lr"])
    # patience "auto": the one cycle runs its whole length; the other schedules stop after 5 epochs
    assert train(DualCNN(TINY), data, epochs=1, progress=False).params["patience"] is None
    assert train(DualCNN(TINY), data, epochs=1, schedule="constant", progress=False).params["patience"] == 5
    with pytest.raises(ValueError, match="schedule"):
        train(DualCNN(TINY), data, schedule="cosine", **kw)
    with pytest.raises(ValueError, match="warmup"):
        train(DualCNN(TINY), data, warmup=1.0, **kw)


def test_training_leaves_the_default_memory_layout(trained):
    """train() runs channels-last internally; the trained (and saved) weights are contiguous again."""
    net, _ = trained
    assert all(p.is_contiguous() for p in net.parameters())
    assert all(v.is_contiguous() for v in net.state_dict().values())


def test_sgd_at_the_papers_rate_barely_moves_adam_learns(data):
    kw = dict(epochs=2, batch_size=32, progress=False, patience=None, schedule="constant")
    sgd = train(DualCNN(TINY), data, optimizer="sgd", lr=1e-6, **kw)
    adam = train(DualCNN(TINY), data, optimizer="adam", lr=1e-3, **kw)
    assert adam.history["val_mse"][-1] < 0.5 * sgd.history["val_mse"][-1]
    rel = abs(sgd.history["val_mse"][1] - sgd.history["val_mse"][0]) / sgd.history["val_mse"][0]
    assert rel < 0.05


def test_coord_cnn_trains_without_forces(data):
    net = CoordCNN(TINY)
    d = {"coords": data.coords, "target": data.target}
    res = train(net, d, epochs=1, batch_size=64, progress=False)
    assert math.isfinite(res.test_mse) and net.predict(data.coords[:3]).shape == (3,)


def test_grasp_split_keeps_episodes_whole(data):
    res = train(DualCNN(TINY), data, epochs=1, batch_size=128, split="grasp", progress=False)
    ep = data.episode
    sets = [set(ep[i]) for i in (res.train_index, res.val_index, res.test_index)]
    assert all(s for s in sets)
    assert not (sets[0] & sets[1]) and not (sets[0] & sets[2]) and not (sets[1] & sets[2])
    no_ep = {"coords": data.coords, "forces": data.forces, "target": data.target}
    with pytest.raises(ValueError, match="episode"):
        train(DualCNN(TINY), no_ep, epochs=1, split="grasp", progress=False)


def test_explicit_indices_and_empty_splits(data):
    n = len(data.target)
    tr, va, te = np.arange(0, 200), np.arange(200, 250), np.arange(250, n)
    res = train(DualCNN(TINY), data, epochs=1, train_index=tr, val_index=va, test_index=te, progress=False)
    assert np.array_equal(res.test_index, te) and np.array_equal(res.train_index, tr)
    with pytest.raises(ValueError, match="overlap"):
        train(DualCNN(TINY), data, epochs=1, train_index=tr, val_index=tr[:5], test_index=te, progress=False)
    with pytest.raises(ValueError, match="empty"):
        train(DualCNN(TINY), data, epochs=1, train_index=tr, val_index=[], test_index=te, progress=False)
    with pytest.raises(ValueError, match="both"):
        train(DualCNN(TINY), data, epochs=1, train_index=tr, progress=False)
    with pytest.raises(ValueError, match="index frames"):
        train(DualCNN(TINY), data, epochs=1, train_index=tr, val_index=[n + 5], test_index=te, progress=False)
    one_grasp = {"coords": data.coords[:16], "forces": data.forces[:16], "target": data.target[:16],
                 "episode": data.episode[:16]}
    with pytest.raises(ValueError, match="empty side"):
        train(DualCNN(TINY), one_grasp, epochs=1, split="grasp", progress=False)


# ---------------------------------------------------------------------------------- splits
def test_split_random():
    tr, te = split_random(100, 0.2, seed=3)
    assert te.size == 20 and tr.size == 80 and not np.intersect1d(tr, te).size
    assert np.array_equal(np.sort(np.concatenate([tr, te])), np.arange(100))
    assert np.array_equal(split_random(100, 0.2, seed=3)[1], te)
    assert not np.array_equal(split_random(100, 0.2, seed=4)[1], te)
    for bad in ((1, 0.2), (3, 0.1), (10, 0.0), (10, 1.0)):
        with pytest.raises(ValueError):
            split_random(*bad)


def test_split_by_grasp():
    ep = np.repeat(np.arange(10), [3, 5, 4, 6, 2, 7, 3, 5, 4, 1])
    tr, te = split_by_grasp(ep, 0.2, seed=0)
    assert not set(ep[tr]) & set(ep[te]) and len(set(ep[te])) == 2
    assert np.array_equal(np.sort(np.concatenate([tr, te])), np.arange(ep.size))
    with pytest.raises(ValueError, match="empty side"):
        split_by_grasp(np.zeros(10, dtype=int), 0.2)
    with pytest.raises(ValueError, match="integer"):
        split_by_grasp(np.zeros(10), 0.2)
    with pytest.raises(ValueError):
        split_by_grasp(np.array([], dtype=int), 0.2)


# ---------------------------------------------------------------------------------- confusion
def test_confusion_matrix_by_hand():
    true = np.array([0.0, 0.5, 1.0, 2.4, 3.0, 3.9, 4.0])
    pred = np.array([0.2, 1.1, 0.9, 2.0, 3.5, 5.0, -1.0])
    cm = confusion_matrix(true, pred, n_bins=4)  # intervals of 1 N on [0, 4]
    np.testing.assert_allclose(cm.edges, [0, 1, 2, 3, 4])
    want = np.zeros((4, 4), dtype=int)
    # true bins: 0,0,1,2,3,3,3 (4.0 = the max goes to the last); pred bins: 0,1,0,2,3,3(clipped),0(clipped)
    for i, j in [(0, 0), (0, 1), (1, 0), (2, 2), (3, 3), (3, 3), (3, 0)]:
        want[i, j] += 1
    np.testing.assert_array_equal(cm.counts, want)
    assert cm.accuracy == pytest.approx(4 / 7)
    assert cm.within_one == pytest.approx(6 / 7)
    np.testing.assert_allclose(cm.normalized().sum(axis=1), 1.0)
    assert confusion_matrix(true, pred).counts.shape == (10, 10)
    assert confusion_matrix(true, pred, max_value=8.0).edges[-1] == 8.0
    with pytest.raises(ValueError, match="same length"):
        confusion_matrix(true, pred[:3])
    with pytest.raises(ValueError):
        confusion_matrix(-true - 1, pred)
    with pytest.raises(ValueError, match="finite"):
        confusion_matrix(true, np.full(7, np.nan))


def test_plots(trained, data):
    net, res = trained
    ax = res.plot()
    assert ax.get_yscale() == "log"
    cm = evaluate(net, data, res.test_index).confusion
    ax = plot_confusion(cm, title="Dual-CNN")
    assert ax.get_title() == "Dual-CNN"
    plot_confusion(cm, normalize=False)


def test_train_config_names_a_schedule(data, tmp_path):
    """train(config) and train(**keywords) run the same schedule; the resolved config is the result's
    params, is stored in the saved model's sidecar and reads back equal; bad settings are refused."""
    cfg = M.TrainConfig(epochs=1, batch_size=64, schedule="constant", lr=1e-3)
    by_config = train(DualCNN(TINY), data, cfg, progress=False)
    by_keywords = train(DualCNN(TINY), data, epochs=1, batch_size=64, schedule="constant", lr=1e-3, progress=False)
    assert by_config.history["train_mse"] == by_keywords.history["train_mse"]
    assert by_config.config == by_keywords.config == M.TrainConfig(epochs=1, batch_size=64, schedule="constant",
                                                                   lr=1e-3, patience=5, threads=by_config.params["threads"])
    assert {k: v for k, v in by_config.params.items() if k != "n_frames"} == by_config.config.to_dict()
    assert train(DualCNN(TINY), data, cfg, epochs=2, progress=False).config.epochs == 2   # keywords override
    net = DualCNN(TINY)
    res = train(net, data, cfg, progress=False)
    save_model(net, tmp_path / "m", result=res)
    side = json.loads((tmp_path / "m.json").read_text())
    assert M.TrainConfig.from_dict(side["train_config"]) == res.config
    with pytest.raises(TypeError, match="epoch"):
        train(DualCNN(TINY), data, epoch=3)
    with pytest.raises(ValueError, match="batch_size"):
        M.TrainConfig(batch_size=0)
    with pytest.raises(ValueError, match="unknown TrainConfig"):
        M.TrainConfig.from_dict({"epochs": 1, "speed": 2})


# ---------------------------------------------------------------------------------- save / load
def test_save_load_round_trip(trained, data, tmp_path):
    net, res = trained
    pt = save_model(net, tmp_path / "m", result=res, metadata={"note": "test"})
    assert pt.name == "m.pt" and (tmp_path / "m.json").exists()
    side = json.loads((tmp_path / "m.json").read_text())
    assert side["architecture"] == TINY.to_dict() and side["class"] == "DualCNN"
    assert side["data_checksum"] == res.data_checksum == M.data_checksum(data)
    assert side["torch_version"] == torch.__version__ and side["metadata"]["note"] == "test"
    back = load_model(tmp_path / "m.pt")
    assert type(back) is DualCNN and not back.training
    np.testing.assert_array_equal(back.predict(data.coords[:16], data.forces[:16]),
                                  net.predict(data.coords[:16], data.forces[:16]))
    assert load_model(tmp_path / "m", config=TINY).config == TINY
    with pytest.raises(ValueError, match="expected a"):
        load_model(tmp_path / "m", config=variant("dual_3x3"))
    with pytest.raises(ValueError, match="untrained"):
        save_model(DualCNN(TINY), tmp_path / "u")
    assert not list(tmp_path.glob("*.tmp"))


def test_load_refuses_bad_files(trained, tmp_path):
    net, res = trained
    with pytest.raises(FileNotFoundError):
        load_model(tmp_path / "missing")
    pt = save_model(net, tmp_path / "m", result=res)
    js = tmp_path / "m.json"
    good = js.read_text()
    js.write_text(good[: len(good) // 2])
    with pytest.raises(ValueError, match="not valid JSON"):
        load_model(pt)
    js.write_text(json.dumps({**json.loads(good), "kind": "something else"}))
    with pytest.raises(ValueError, match="not a"):
        load_model(pt)
    js.unlink()
    with pytest.raises(ValueError, match="sidecar"):
        load_model(pt)
    js.write_text(good)
    # modified weights fail the checksum
    blob = pt.read_bytes()
    pt.write_bytes(blob[:-10])
    with pytest.raises(ValueError, match="checksum"):
        load_model(pt)
    pt.write_bytes(blob)
    # the sidecar edited to another architecture: the state dict does not fit
    side = json.loads(good)
    side["architecture"] = ArchConfig(channels=(4, 8), hidden=32).to_dict()
    js.write_text(json.dumps(side))
    with pytest.raises(ValueError, match="was edited after the model was saved"):
        load_model(pt)
    del side["config_sha256"]   # as a sidecar written before it had one: nothing verifies it
    js.write_text(json.dumps(side))
    with pytest.raises(ValueError, match="lacks 'config_sha256'"):
        load_model(pt)
    from gentlegrasp_min.model.storage import _config_sha256

    side["config_sha256"] = _config_sha256(side)   # the hash recomputed by hand: the weights do not fit
    js.write_text(json.dumps(side))
    with pytest.raises(ValueError, match="does not match the architecture"):
        load_model(pt)
    # weights of another architecture with a matching checksum
    other = CoordCNN(TINY)
    other.set_normaliser(res.normaliser)
    opt = save_model(other, tmp_path / "other")
    side = json.loads(good)
    side["weights_sha256"] = json.loads((tmp_path / "other.json").read_text())["weights_sha256"]
    pt.write_bytes(opt.read_bytes())
    js.write_text(json.dumps(side))
    with pytest.raises(ValueError, match="does not match the architecture"):
        load_model(pt)


def test_load_uses_weights_only(trained, tmp_path):
    import hashlib

    net, res = trained
    pt = save_model(net, tmp_path / "m", result=res)
    side = json.loads((tmp_path / "m.json").read_text())
    torch.save({"x": types.SimpleNamespace(a=1)}, pt)  # an arbitrary pickled object
    side["weights_sha256"] = hashlib.sha256(pt.read_bytes()).hexdigest()
    (tmp_path / "m.json").write_text(json.dumps(side))
    with pytest.raises(ValueError, match="not a readable weights file"):
        load_model(pt)


def test_load_pretrained_missing_says_how_to_create(tmp_path):
    with pytest.raises(FileNotFoundError, match="gentlegrasp_min train"):
        load_pretrained(tmp_path / "dual_cnn")


# ---------------------------------------------------------------------------------- bad input
def test_bad_datasets_raise(data):
    net = DualCNN(TINY)
    kw = dict(epochs=1, progress=False)
    n = len(data.target)
    with pytest.raises(ValueError, match=r"\(N, 20, 20, 3\)"):
        train(net, (data.coords[:, :10], data.forces[:, :10], data.target), **kw)
    with pytest.raises(ValueError, match=r"\(N, 20, 20, 3\)"):
        train(net, (data.coords.transpose(0, 3, 1, 2), data.forces, data.target), **kw)
    bad = data.coords.copy()
    bad[7, 1, 2, 0] = np.nan
    with pytest.raises(ValueError, match="NaN.*frame 7"):
        train(net, (bad, data.forces, data.target), **kw)
    t = data.target.copy()
    t[3] = np.inf
    with pytest.raises(ValueError, match="finite"):
        train(net, (data.coords, data.forces, t), **kw)
    with pytest.raises(ValueError, match="frames"):
        train(net, (data.coords, data.forces[: n - 1], data.target), **kw)
    with pytest.raises(ValueError, match="target must have shape"):
        train(net, (data.coords, data.forces, data.target[:-1]), **kw)
    with pytest.raises(ValueError, match="no forces"):
        train(net, {"coords": data.coords, "target": data.target}, **kw)
    with pytest.raises(TypeError, match="float"):
        train(net, (data.coords.astype(int), data.forces, data.target), **kw)
    with pytest.raises(TypeError):
        train(net, 42, **kw)
    with pytest.raises(ValueError, match="episode"):
        train(net, (data.coords, data.forces, data.target, data.episode[:-2]), **kw)
    with pytest.raises(ValueError, match="at least 2"):
        train(net, (data.coords[:1], data.forces[:1], data.target[:1]), **kw)
    for bad_kw in (dict(optimizer="rmsprop"), dict(split="object"), dict(epochs=0), dict(lr=-1.0),
                   dict(batch_size=0), dict(test_fraction=0.0), dict(val_fraction=1.0)):
        with pytest.raises((ValueError, TypeError)):
            train(net, data, **{**kw, **bad_kw})
    with pytest.raises(TypeError, match="TactileCNN"):
        train(torch.nn.Linear(2, 1), data, **kw)


# ---------------------------------------------------------------------------------- real dataset + CLI
@pytest.fixture(scope="module")
def demo_file(tmp_path_factory):
    from gentlegrasp_min.demos import generate_demos

    ds = generate_demos([1], 3, seed=0, mu={1: 0.55}, progress=False)
    path = tmp_path_factory.mktemp("demos") / "demos.npz"
    ds.save(path)
    return ds, path


def test_train_on_a_demo_dataset_and_cli(demo_file, tmp_path):
    ds, path = demo_file
    net = DualCNN(TINY)
    res = train(net, ds, epochs=1, batch_size=64, split="grasp", val_fraction=0.34, test_fraction=0.34,
                progress=False)
    assert len({*ds.episode[res.test_index]}) == 1
    assert net.predict(ds.coords[:4], ds.forces[:4]).shape == (4,)

    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="command")
    cli_model.add_cli(sub)
    out = tmp_path / "cli_model"
    args = parser.parse_args(["train", "--data", str(path), "--out", str(out), "--epochs", "1",
                              "--arch", "coord_cnn", "--no-progress"])
    assert args.func(args) == 0
    back = load_model(out)
    assert type(back) is CoordCNN and back.sidecar["metadata"]["data"]["file"] == path.name
    made_by = back.sidecar["metadata"]["made_by"]
    assert made_by.startswith(f"python -m gentlegrasp_min train --data {path.name} ") and str(tmp_path) not in made_by
    assert M.verify_check_batch(back, tmp_path / "cli_model_check.npz") == 0.0


@pytest.mark.skipif(not M.PRETRAINED_PATH.with_suffix(".pt").exists(), reason="no data/dual_cnn.pt shipped yet")
def test_pretrained_model_reproduces_its_stored_predictions():
    net = load_pretrained()
    assert type(net) is DualCNN and net.config == variant("dual_3x3")
    size = M.PRETRAINED_PATH.with_suffix(".pt").stat().st_size
    assert size < 5e6, f"the shipped weights are {size / 1e6:.1f} MB"
    check = M.PRETRAINED_PATH.with_name("dual_cnn_check.npz")
    # float32 convolutions round differently on other CPUs (docs/determinism.md; torch's DEFAULT and
    # AVX2/AVX512 capabilities differ by ~2e-6 N here): 1e-4 N is far below the model's error
    assert M.verify_check_batch(net, check) < 1e-4
    # trained: its test MSE explains at least 90 % of the targets' variance (measured for the tac3d model,
    # 0.227 N^2 against a variance of 37 N^2; the ideal-sensor model had 0.0057 N^2 against 4.2 N^2)
    assert net.sidecar["training"]["test_mse"] < 0.1 * net.normaliser.target_std ** 2


# ---------------------------------------------------------------------------------- Table I
def test_table1_on_the_same_frames(data, tmp_path):
    from gentlegrasp_min.study.ablation import run_table1

    tiny = {"coord_cnn": ArchConfig(branches=("coords",), channels=(4, 8), hidden=16), "dual_3x3": TINY}
    table = run_table1(data, variants=tiny, epochs=2, batch_size=64, progress=False, out=tmp_path / "partial")
    assert len(table.rows) == 4 and table.splits == ["random", "grasp"]
    saved = json.loads((tmp_path / "partial.json").read_text())  # written after every network
    assert len(saved["rows"]) == 4 and saved["params"]["wall_s"] > 0 and saved["params"]["schedule"] == "onecycle"
    for s in table.splits:
        rows = [table.row(s, v) for v in tiny]
        assert rows[0]["n_test"] == rows[1]["n_test"] and rows[0]["n_train"] == rows[1]["n_train"]
        assert table.ratio(s) == pytest.approx(rows[0]["test_mse"] / rows[1]["test_mse"])
        assert np.asarray(table.confusion[s]["dual_3x3"]).sum() == rows[1]["n_test"]
    md, js = table.save(tmp_path / "table1")
    text = md.read_text()
    assert "Dual-CNN (3x3 kernels)" in text and "0.0037" in text and "ratio" in text
    d = json.loads(js.read_text())
    assert d["paper"]["ratio"] == pytest.approx(0.0236 / 0.0037) and set(d["ratio"]) == {"random", "grasp"}
    axes = table.plot_confusions("grasp")
    assert len(axes) == 2
    with pytest.raises(ValueError, match="unknown variant"):
        run_table1(data, variants=["vgg"], progress=False)
    with pytest.raises(ValueError, match="split"):
        run_table1(data, splits=["object"], progress=False)


# ---------------------------------------------------------------------------------- exercises
def test_exercises_pass_on_the_reference_and_fail_on_wrong_answers():
    from gentlegrasp_min.course.exercises import get_exercise, run_checks

    cm = get_exercise("06.confusion_matrix")
    assert run_checks(cm, confusion_matrix).passed

    def transposed(t, p, n_bins=10):
        return confusion_matrix(t, p, n_bins).counts.T

    def max_of_pred(t, p, n_bins=10):  # intervals from the predictions' maximum
        return confusion_matrix(t, p, n_bins, max_value=float(np.max(p))).counts

    def unclipped(t, p, n_bins=10):  # drops frames outside [0, max)
        top = float(np.max(t))
        i, j = np.floor(t / top * n_bins).astype(int), np.floor(p / top * n_bins).astype(int)
        out = np.zeros((n_bins, n_bins), dtype=int)
        for a, b in zip(i, j):
            if 0 <= a < n_bins and 0 <= b < n_bins:
                out[a, b] += 1
        return out

    for wrong in (transposed, max_of_pred, unclipped):
        assert not run_checks(cm, wrong).passed, wrong.__name__

    sp = get_exercise("06.split_by_grasp")
    assert run_checks(sp, split_by_grasp).passed

    def by_frame(ep, frac, seed=0):
        return split_random(len(ep), frac, seed=seed)

    def first_grasps(ep, frac, seed=0):
        ids = np.unique(ep)
        test = np.isin(ep, ids[: round(frac * ids.size)])
        return np.flatnonzero(~test), np.flatnonzero(test)

    for wrong in (by_frame, first_grasps):
        assert not run_checks(sp, wrong).passed, wrong.__name__
