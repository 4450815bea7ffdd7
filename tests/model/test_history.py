"""Tests of the history inputs (issue 16 §3): the ``dual_history`` row, :func:`history_inputs` (causal,
per episode), the normaliser and the save/load round trip of a network with scalar inputs, and
:class:`HistoryDualCNNController`.  Trainings are tiny (synthetic frames, 1-2 epochs)."""

from __future__ import annotations

import json
import math
import types

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from gentlegrasp_min.evaluate import DualCNNController, HistoryDualCNNController, make_controller
from gentlegrasp_min.controllers import Observation, safety_margin
from gentlegrasp_min.markers import marker_grid
from gentlegrasp_min.model import (HISTORY_INPUTS, TABLE1_LABELS, TABLE1_PAPER, VARIANTS, ArchConfig, Normaliser,
                                   as_data, build_model, check_frames, frame_metrics, history_inputs, load_model,
                                   load_pretrained, save_model, train, variant)

TINY_HISTORY = ArchConfig(channels=(4, 8), hidden=16, scalars=HISTORY_INPUTS)


def episodes(n_episodes=12, frames=20, *, seed=0):
    """Synthetic grasps whose label needs the time and the history, like eq. 12's: the load F_t rises
    and falls within a grasp, the target is beta(t) / mu * running max(F_t) with the printed margin;
    the frame shows only the current load (a blob whose size follows F_t)."""
    g = np.random.default_rng(seed)
    grid = marker_grid()
    x, y = grid[..., 0], grid[..., 1]
    n = n_episodes * frames
    k = np.tile(np.arange(frames), n_episodes)
    ep = np.repeat(np.arange(n_episodes), frames).astype(np.int32)
    peak = np.repeat(g.uniform(0.5, 2.0, n_episodes), frames)
    fmt = peak * np.sin(np.pi * (k + 1) / (frames + 1)) + g.normal(0, 0.01, n).clip(-0.005, 0.005)
    fmt = np.abs(fmt)
    fmax = np.concatenate([np.maximum.accumulate(fmt[e * frames:(e + 1) * frames]) for e in range(n_episodes)])
    target = safety_margin(k * 3.0) / 0.8 * fmax
    preload = np.repeat(g.uniform(0.3, 0.5, n_episodes), frames)
    blob = np.exp(-(x[None] ** 2 + y[None] ** 2) / (3e-3) ** 2)
    forces = np.zeros((n, 20, 20, 3))
    forces[..., 2] = -(fmt[:, None, None] + 0.2) * blob / blob.sum()
    forces[..., 1] = -fmt[:, None, None] * blob / blob.sum()
    coords = grid + 2e-4 * forces / 0.05 + g.normal(0, 3e-6, (n, 20, 20, 3))
    return types.SimpleNamespace(coords=coords.astype(np.float32), forces=forces.astype(np.float32), target=target,
                                 episode=ep, frame_index=k.astype(np.int32), f_mer_t=fmt, command=target,
                                 preload=preload)


@pytest.fixture(scope="module")
def data():
    return episodes()


@pytest.fixture(scope="module")
def trained(data):
    net = build_model(TINY_HISTORY, seed=0)
    res = train(net, data, epochs=2, batch_size=32, progress=False, patience=None)
    return net, res


def brute_force(frame_index, f_mer_t, command, preload, episode):
    """The history inputs of every row from its definition, row by row."""
    out = []
    for i in range(len(episode)):
        same = [j for j in range(len(episode)) if episode[j] == episode[i] and frame_index[j] <= frame_index[i]]
        earlier = [j for j in same if frame_index[j] < frame_index[i]]
        prev = command[max(earlier, key=lambda j: frame_index[j])] if earlier else preload[i]
        out.append([frame_index[i], max(f_mer_t[j] for j in same), prev])
    return np.array(out, dtype=float)


# ---------------------------------------------------------------------------------- causality
@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 3), st.floats(0, 5), st.floats(0, 30)), min_size=1, max_size=25),
       st.randoms(use_true_random=False))
def test_history_inputs_follow_their_definition_in_any_row_order(rows, rnd):
    ep = np.array([r[0] for r in rows], dtype=np.int64)
    k = np.zeros(len(rows))
    for e in np.unique(ep):   # distinct, increasing frame indices within an episode, gaps allowed
        idx = np.flatnonzero(ep == e)
        k[idx] = np.cumsum([1 + rnd.randint(0, 2) for _ in idx]) - 1
    fmt = np.array([r[1] for r in rows])
    cmd = np.array([r[2] for r in rows])
    pre = 0.3 + 0.01 * ep
    order = list(range(len(rows)))
    rnd.shuffle(order)
    got = history_inputs(k[order], fmt[order], cmd[order], pre[order], ep[order])
    want = brute_force(k, fmt, cmd, pre, ep)[order]
    np.testing.assert_array_equal(got, want)


def test_history_of_frame_k_uses_only_frames_up_to_k_of_its_own_episode(data):
    base = history_inputs(data.frame_index, data.f_mer_t, data.command, data.preload, data.episode)
    ep, k = data.episode, data.frame_index
    for e, kk in ((0, 0), (0, 7), (3, 19), (5, 11)):
        row = int(np.flatnonzero((ep == e) & (k == kk))[0])
        # change every later frame of the episode and every frame of the next (and previous) episode
        later = ((ep == e) & (k > kk)) | (ep == e + 1) | (ep == e - 1)
        fmt, cmd, pre = data.f_mer_t.copy(), data.command.copy(), data.preload.copy()
        fmt[later] += 100.0
        cmd[later] -= 7.0
        pre[ep == e + 1] = 9.0
        moved = history_inputs(k, fmt, cmd, pre, ep)
        np.testing.assert_array_equal(moved[row], base[row])
        assert np.any(moved[later] != base[later])   # the change was seen where it may be
    first = np.flatnonzero(k == 0)
    np.testing.assert_array_equal(base[first, 2], data.preload[first])   # no command before the first frame
    np.testing.assert_array_equal(base[first, 1], data.f_mer_t[first])   # the next episode's max is not carried


def test_history_inputs_bad_input():
    k, f, c, p = np.array([0, 1]), np.array([0.1, 0.2]), np.array([1.0, 1.1]), np.array([0.4, 0.4])
    with pytest.raises(ValueError, match="share an"):
        history_inputs(np.array([1, 1]), f, c, p, np.array([0, 0]))
    with pytest.raises(ValueError, match="frame_index must be >= 0"):
        history_inputs(np.array([-1, 0]), f, c, p, np.array([0, 0]))
    with pytest.raises(ValueError, match="f_mer_t"):
        history_inputs(k, np.array([0.1, np.nan]), c, p, np.array([0, 0]))
    with pytest.raises(ValueError, match="command has 3 rows"):
        history_inputs(k, f, np.ones(3), p, np.array([0, 0]))
    with pytest.raises(ValueError, match="integer ids"):
        history_inputs(k, f, c, p, np.array([0.0, 0.0]))


# ---------------------------------------------------------------------------------- architecture
def test_history_row_and_one_frame_networks_unchanged():
    cfg = variant("dual_history")
    assert cfg.scalars == HISTORY_INPUTS and VARIANTS["dual_history"] is cfg
    assert "dual_history" in TABLE1_LABELS and math.isnan(TABLE1_PAPER["dual_history"])
    net = build_model(cfg)
    assert net.head[0].in_features == cfg.n_features + 3
    assert "norm_scalars" in net.state_dict()
    one = build_model(variant("dual_3x3"))
    assert "scalars" not in variant("dual_3x3").to_dict() and "norm_scalars" not in one.state_dict()
    assert ArchConfig.from_dict(cfg.to_dict()) == cfg
    assert ArchConfig(scalars=("previous_command", "frame_index")).scalars == ("frame_index", "previous_command")
    x = torch.zeros(5, 3, 20, 20)
    assert net(x, x, torch.zeros(5, 3)).shape == (5,)
    load_pretrained()   # the shipped one-frame model still loads and verifies its check batch


def test_bad_scalar_input():
    with pytest.raises(ValueError, match="scalars must be a subset"):
        ArchConfig(scalars=("speed",))
    with pytest.raises(ValueError, match="without repeats"):
        ArchConfig(scalars=("frame_index", "frame_index"))
    net = build_model(TINY_HISTORY)
    x = torch.zeros(2, 3, 20, 20)
    with pytest.raises(ValueError, match=r"needs the scalars tensor \(B, 3\)"):
        net(x, x)
    with pytest.raises(ValueError, match=r"needs the scalars tensor"):
        net(x, x, torch.zeros(3, 3))
    with pytest.raises(ValueError, match="takes no scalar inputs"):
        build_model(ArchConfig(channels=(4,), hidden=8))(x, x, torch.zeros(2, 3))
    with pytest.raises(ValueError, match="needs the dataset's columns"):
        as_data({"coords": np.zeros((4, 20, 20, 3)), "forces": np.zeros((4, 20, 20, 3)), "target": np.zeros(4)},
                TINY_HISTORY)
    with pytest.raises(ValueError, match="scalar_mean and scalar_scale"):
        Normaliser(np.zeros((20, 20, 3)), np.ones(3), np.ones(3), 0.0, 1.0, 0.0, np.zeros(2), np.array([1.0, 0.0]))


# ---------------------------------------------------------------------------------- training, save, load
def test_training_smoke_and_predict_needs_the_scalars(data, trained):
    net, res = trained
    assert math.isfinite(res.test_mse) and res.epochs_run == 2
    norm = net.normaliser
    s = as_data(data).scalars
    np.testing.assert_allclose(norm.scalar_mean, s[res.train_index].mean(axis=0))
    ev = frame_metrics(net, data, res.test_index)
    assert ev.mse == pytest.approx(res.test_mse, rel=1e-4)
    with pytest.raises(ValueError, match="needs its scalar inputs"):
        net.predict(data.coords[:2], data.forces[:2])
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        net.predict(data.coords[:2], data.forces[:2], np.zeros((2, 2)))
    one = net.predict(data.coords[0], data.forces[0], s[0])
    assert one.shape == (1,) and one[0] == pytest.approx(net.predict(data.coords[:1], data.forces[:1], s[:1])[0])


def test_save_load_round_trip_keeps_the_scalar_normalisation(data, trained, tmp_path):
    net, res = trained
    with pytest.raises(ValueError, match="check must be"):
        save_model(net, tmp_path / "bad", result=res, check=(data.coords[:4], data.forces[:4]))
    pt = save_model(net, tmp_path / "hist", result=res, check=check_frames(net, data, res.test_index[:6]))
    back = load_model(pt)
    assert back.config == net.config and back.normaliser.equals(net.normaliser)
    s = as_data(data).scalars
    np.testing.assert_allclose(back.predict(data.coords[:16], data.forces[:16], s[:16]),
                               net.predict(data.coords[:16], data.forces[:16], s[:16]), atol=1e-6)
    side = json.loads(pt.with_suffix(".json").read_text())
    assert side["architecture"]["scalars"] == list(HISTORY_INPUTS) and len(side["normaliser"]["scalar_mean"]) == 3
    side["normaliser"]["scalar_mean"][0] += 5.0          # an edited normalisation is refused
    pt.with_suffix(".json").write_text(json.dumps(side))
    with pytest.raises(ValueError, match="config_sha256"):
        load_model(pt)


# ---------------------------------------------------------------------------------- controller
def test_history_controller_builds_the_inputs_from_the_episode(data, trained):
    net, _ = trained
    ctrl = make_controller("dual_history", model=net)
    assert isinstance(ctrl, HistoryDualCNNController) and ctrl.name == "dual_history"
    s = as_data(data).scalars
    for trial in range(2):   # a second episode starts from a clean history
        ctrl.reset(preload=float(data.preload[0]))
        for i in range(6):
            obs = Observation(frame_index=int(data.frame_index[i]), forces=data.forces[i], positions=data.coords[i],
                              f_mer_n=0.5, f_mer_t=float(data.f_mer_t[i]),
                              command=None if i == 0 else float(data.command[i - 1]))
            u = ctrl(obs)
            np.testing.assert_allclose(ctrl.last_scalars, s[i])
            assert ctrl.last_target == pytest.approx(net.predict(data.coords[i], data.forces[i], s[i])[0], abs=1e-5)
            assert u == max(ctrl.last_target, 0.0)


def test_history_controller_refusals(trained):
    net, _ = trained
    with pytest.raises(ValueError, match="no such model is shipped"):
        make_controller("dual_history")
    with pytest.raises(ValueError, match="use HistoryDualCNNController"):
        DualCNNController(net)
    with pytest.raises(ValueError, match="use DualCNNController"):
        HistoryDualCNNController(load_pretrained())


def test_history_controller_runs_a_closed_loop_grasp(trained):
    from gentlegrasp_min.evaluate import evaluate_controller

    net, _ = trained
    res = evaluate_controller(HistoryDualCNNController(net), [8], 1, seed=0, progress=False, keep_traces=False)
    rec = res.records[0]
    assert not rec.get("controller_error") and math.isfinite(rec["final_command"])


def test_evaluate_cli_runs_a_saved_history_model(trained, data, tmp_path, capsys):
    from gentlegrasp_min.cli import evaluate as cli_evaluate

    net, res = trained
    pt = save_model(net, tmp_path / "hist", result=res, check=check_frames(net, data, res.test_index[:4]))
    assert cli_evaluate.main(["--controller", "dual_history", "--objects", "8", "--trials", "1"]) == 2
    assert "needs --model" in capsys.readouterr().err
    assert cli_evaluate.main(["--controller", "oracle", "--model", str(pt), "--objects", "8", "--trials", "1"]) == 2
    assert cli_evaluate.main(["--controller", "dual_history", "--model", str(pt), "--objects", "8", "--trials", "1",
                              "--workers", "1", "--no-progress"]) == 0
    assert "dual_history" in capsys.readouterr().out


def test_table1_trains_the_history_row_next_to_the_one_frame_dual_cnn(data, tmp_path):
    from gentlegrasp_min.study.ablation import Table1, run_table1
    from gentlegrasp_min.model import PAPER_VARIANTS

    assert set(PAPER_VARIANTS) == set(VARIANTS) - {"dual_history"}
    tiny = {"dual_3x3": ArchConfig(channels=(4, 8), hidden=16), "dual_history": TINY_HISTORY}
    table = run_table1(data, variants=tiny, epochs=1, batch_size=32, progress=False, out=tmp_path / "t1")
    for split in ("random", "grasp"):
        a, b = table.row(split, "dual_3x3"), table.row(split, "dual_history")
        assert a["n_test"] == b["n_test"] and math.isfinite(b["test_mse"]) and math.isnan(b["paper_mse"])
    assert TABLE1_LABELS["dual_history"] in table.to_markdown()
    assert Table1.load(tmp_path / "t1").row("grasp", "dual_history")["paper_mse"] is None   # strict JSON
