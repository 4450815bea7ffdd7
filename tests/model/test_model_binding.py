"""A saved model loads only when the checks cover everything that changes its predictions or its use:
the architecture (pooling included), the normaliser, the sensor profile and its check batch."""

from __future__ import annotations

import json
import os
import shutil

import numpy as np
import pytest

from gentlegrasp_min.model import PRETRAINED_PATH, is_saved_model, load_model, load_pretrained, save_model
from gentlegrasp_min.model import storage


def _copy(tmp_path):
    for suffix in (".pt", ".json"):
        shutil.copy(PRETRAINED_PATH.with_suffix(suffix), tmp_path / f"dual_cnn{suffix}")
    for suffix in (".npz", ".json"):
        shutil.copy(PRETRAINED_PATH.with_name("dual_cnn_check" + suffix), tmp_path / f"dual_cnn_check{suffix}")
    return tmp_path / "dual_cnn.pt"


def _edit(pt, edit):
    js = pt.with_suffix(".json")
    side = json.loads(js.read_text())
    edit(side)
    js.write_text(json.dumps(side))
    return side


def test_no_hash_no_check_batch_and_another_pooling_is_refused(tmp_path):
    pt = _copy(tmp_path)
    load_model(pt)

    def edit(side):
        side.pop("config_sha256")
        side.pop("check_batch")
        side["architecture"]["pool"] = "avg"
    _edit(pt, edit)
    for p in tmp_path.glob("dual_cnn_check.*"):
        p.unlink()
    with pytest.raises(ValueError, match="lacks 'config_sha256'"):
        load_model(pt)


def test_a_recomputed_hash_does_not_pass_without_or_against_the_check_batch(tmp_path):
    pt = _copy(tmp_path)

    def pool(side):
        side["architecture"]["pool"] = "avg"
        side["config_sha256"] = storage._config_sha256(side)
    _edit(pt, pool)
    with pytest.raises(ValueError, match=r"predicts its check batch dual_cnn_check\.npz .* N away"):
        load_model(pt)

    def no_batch(side):
        side["architecture"]["pool"] = "max"
        side.pop("check_batch")
        side["config_sha256"] = storage._config_sha256(side)
    _edit(pt, no_batch)
    with pytest.raises(ValueError, match="names no check batch"):
        load_model(pt)


@pytest.mark.parametrize("rehash", [None, "earlier", "current"])
def test_an_edited_sensor_profile_is_refused(tmp_path, rehash):
    pt = _copy(tmp_path)

    def profile(side):
        side["metadata"]["profile"] = "ideal"
        if rehash:
            side["config_sha256"] = storage._config_sha256(side, covers_use=rehash == "current")
    _edit(pt, profile)
    if rehash == "current":   # a hash recomputed by hand passes its own check: the profile is then the edit's
        assert storage.trained_profile(load_model(pt)) == "ideal"
        return
    with pytest.raises(ValueError, match="sensor profile"):
        load_model(pt)


def test_descriptive_metadata_may_change(tmp_path):
    pt = _copy(tmp_path)
    _edit(pt, lambda side: side["metadata"].__setitem__("note", "read in class"))
    assert storage.trained_profile(load_model(pt)) == "tac3d"


def test_a_model_saved_without_check_frames_gets_a_check_batch(tmp_path):
    net = load_pretrained()
    pt = save_model(net, tmp_path / "m")
    side = json.loads(pt.with_suffix(".json").read_text())
    assert side["check_batch"]["file"] == "m_check.npz" and (tmp_path / "m_check.npz").exists()
    back = load_model(pt)
    assert storage.verify_check_batch(back, tmp_path / "m_check.npz") == 0.0
    (tmp_path / "m_check.npz").unlink()
    with pytest.raises(ValueError, match="names the check batch m_check.npz, which is missing"):
        load_model(pt)


def test_is_saved_model_completes_a_save_killed_while_moving_its_files(tmp_path, monkeypatch):
    """``train``'s "written by us" check in the rename window: the rerun is not refused."""
    net = load_pretrained()
    pt = save_model(net, tmp_path / "m", metadata={"v": "old"})
    real, calls = os.replace, [0]

    def replace(*a, **k):
        calls[0] += 1
        if calls[0] == 3:   # the commit point, the first file moved, then killed
            raise KeyboardInterrupt("killed")
        return real(*a, **k)

    monkeypatch.setattr(os, "replace", replace)
    with pytest.raises(KeyboardInterrupt):
        save_model(net, tmp_path / "m", metadata={"v": "new"})
    monkeypatch.setattr(os, "replace", real)
    assert is_saved_model(pt)
    assert load_model(pt).sidecar["metadata"]["v"] == "new"
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]
    assert np.isfinite(load_model(pt).predict(*storage._synthetic_frames(net, 2))).all()
