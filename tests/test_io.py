"""Atomic, validated array storage: round trip, and a clear error for every kind of bad file."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gentlegrasp_min import io


def _save(tmp_path, **kw):
    arrays = {"a": np.arange(12.0).reshape(3, 4), "b": np.array([1, 2, 3], dtype=np.int32)}
    return io.save_arrays(tmp_path / "thing.npz", "test-kind", arrays, {"seed": 3, **kw}), arrays


def test_round_trip(tmp_path):
    path, arrays = _save(tmp_path)
    loaded, meta = io.load_arrays(path, "test-kind")
    for k in arrays:
        assert np.array_equal(loaded[k], arrays[k]) and loaded[k].dtype == arrays[k].dtype
    assert meta["metadata"]["seed"] == 3 and meta["kind"] == "test-kind"
    assert meta["package_version"]
    assert not list(tmp_path.glob("*.tmp")), "temporary files left behind"


def test_suffix_is_added(tmp_path):
    path = io.save_arrays(tmp_path / "noext", "k", {"x": np.zeros(2)})
    assert path.suffix == ".npz" and path.with_suffix(".json").exists()


def test_wrong_kind_is_refused(tmp_path):
    path, _ = _save(tmp_path)
    with pytest.raises(ValueError, match="holds a 'test-kind', expected a 'force-map'"):
        io.load_arrays(path, "force-map")


def test_truncated_file_is_refused(tmp_path):
    path, _ = _save(tmp_path)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="truncated or corrupt"):
        io.load_arrays(path, "test-kind")


def test_modified_array_fails_its_checksum(tmp_path):
    path, arrays = _save(tmp_path)
    meta = path.with_suffix(".json").read_text()
    np.savez_compressed(path, a=arrays["a"] + 1, b=arrays["b"])
    path.with_suffix(".json").write_text(meta)
    with pytest.raises(ValueError, match="checksum"):
        io.load_arrays(path, "test-kind")


def test_shape_mismatch_and_missing_arrays(tmp_path):
    path, arrays = _save(tmp_path)
    side = path.with_suffix(".json")
    meta = json.loads(side.read_text())
    meta["arrays"]["a"]["shape"] = [4, 3]
    side.write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="has shape"):
        io.load_arrays(path, "test-kind")
    meta["arrays"]["c"] = meta["arrays"]["b"]
    side.write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="sidecar lists"):
        io.load_arrays(path, "test-kind")


def test_missing_or_foreign_files(tmp_path):
    with pytest.raises(FileNotFoundError):
        io.load_arrays(tmp_path / "nothing.npz", "k")
    np.savez_compressed(tmp_path / "foreign.npz", x=np.zeros(3))
    with pytest.raises(ValueError, match="no metadata sidecar"):
        io.load_arrays(tmp_path / "foreign.npz", "k")
    (tmp_path / "foreign.json").write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        io.load_arrays(tmp_path / "foreign.npz", "k")


def test_metadata_must_be_json_and_nothing_is_written_otherwise(tmp_path):
    with pytest.raises(TypeError):
        io.save_arrays(tmp_path / "x.npz", "k", {"x": np.zeros(2)}, {"bad": object()})
    assert not list(tmp_path.iterdir())


def test_cache_dir_follows_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("GENTLEGRASP_CACHE", str(tmp_path / "c"))
    assert io.cache_dir() == tmp_path / "c"


def test_jsonable_makes_strict_json():
    import json
    import math

    import numpy as np

    from gentlegrasp_min.io import jsonable

    obj = {1: np.float32(0.5), "a": (np.int64(3), np.array([1.0, np.nan])), "b": math.inf, "c": np.bool_(True)}
    out = jsonable(obj)
    assert out == {"1": 0.5, "a": [3, [1.0, None]], "b": None, "c": True}
    json.dumps(out, allow_nan=False)
