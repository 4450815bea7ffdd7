"""study.measure_history and `study history`: the one-frame Dual-CNN against the one with time and
history inputs, on the same frames, offline and in the closed loop (tiny sizes: the numbers are the
study's to report, the tests check that they are made and reported as stated)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from gentlegrasp_min.demos import generate_demos
from gentlegrasp_min.study import measure_history
from gentlegrasp_min.study.history import HISTORY_KIND, HISTORY_MODELS


@pytest.fixture(scope="module")
def tiny():
    data = generate_demos([1, 2], 5, seed=0, progress=False, friction_hold_time=1.0,
                          episode_kwargs={"profile": "tac3d"})
    return measure_history(data, seeds=(0, 1), epochs=1, splits=("random", "grasp"), online_objects=(8,),
                           trials=1, profile="tac3d", progress=False)


def test_both_networks_are_trained_on_the_same_frames_and_run_in_the_loop(tiny):
    off = tiny.offline
    assert {(r["model"], r["split"], r["seed"]) for r in off} == {
        (m, s, seed) for m in HISTORY_MODELS for s in ("random", "grasp") for seed in (0, 1)}
    for s in ("random", "grasp"):
        for seed in (0, 1):
            n = {r["n_test"] for r in off if r["split"] == s and r["seed"] == seed}
            assert len(n) == 1                                   # the same test frames for both
    assert all(math.isfinite(r["test_mse"]) and r["test_mse"] >= 0 for r in off)
    assert {(r["model"], r["seed"]) for r in tiny.online} == {(m, s) for m in HISTORY_MODELS for s in (0, 1)}
    assert all(0.0 <= r["success_rate"] <= 1.0 and r["trials"] == 1 for r in tiny.online)
    assert tiny.params["profile"] == "tac3d"


def test_summary_markdown_and_dict(tiny):
    s = {(d["kind"], d["model"], d["split"]): d for d in tiny.summary()}
    got = [r["test_mse"] for r in tiny.offline if r["model"] == "dual_3x3" and r["split"] == "random"]
    d = s[("offline", "dual_3x3", "random")]
    assert d["seeds"] == 2 and d["test_mse_mean"] == pytest.approx(np.mean(got))
    assert d["test_mse_std"] == pytest.approx(np.std(got, ddof=1))
    md = tiny.to_markdown()
    assert "dual_history" in md and "±" in md and "'tac3d'" in md
    out = tiny.to_dict()
    assert out["kind"] == HISTORY_KIND and json.loads(json.dumps(out, allow_nan=False))["params"]["epochs"] == 1


def test_bad_arguments():
    with pytest.raises(ValueError, match="seeds"):
        measure_history(object(), seeds=())
    with pytest.raises(ValueError, match="splits"):
        measure_history(object(), splits=("object",))


def test_cli_refuses_a_file_it_did_not_write_and_bad_sizes(tmp_path, capsys):
    from gentlegrasp_min import cli

    mine = tmp_path / "h"
    (tmp_path / "h.md").write_text("my notes")
    assert cli.main(["study", "history", "--out", str(mine), "--sensor", "ideal"]) == 2
    assert (tmp_path / "h.md").read_text() == "my notes"
    assert cli.main(["study", "history", "--out", str(tmp_path / "g"), "--epochs", "0"]) == 2
    assert "--epochs" in capsys.readouterr().err
