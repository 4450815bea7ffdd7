"""``DemoDataset.load`` refuses a file that declares more than the memory limit before inflating it."""

from __future__ import annotations

import numpy as np
import pytest

from gentlegrasp_min.demos import DemoDataset
from gentlegrasp_min.demos.dataset import FRAME_COLUMNS


def _zeros(n: int) -> DemoDataset:
    field = np.zeros((n, 20, 20, 3), dtype=np.float32)
    return DemoDataset(coords=field, forces=field.copy(),
                       **{k: np.zeros(n, dtype=dt) for k, dt in FRAME_COLUMNS.items()})


def test_a_dataset_over_the_memory_limit_is_refused_before_it_is_inflated(tmp_path, monkeypatch):
    path = _zeros(400).save(tmp_path / "d.npz")   # 3.9 MB of zeros in memory, a few kB on disk
    assert len(DemoDataset.load(path)) == 400
    monkeypatch.setenv("GENTLEGRASP_MEMORY_LIMIT", str(2 / 1024))   # 2 MiB
    allocated = []
    real_empty = np.empty
    monkeypatch.setattr(np, "empty", lambda *a, **k: allocated.append(a) or real_empty(*a, **k))
    with pytest.raises(ValueError, match=r"d\.npz .* would need 3\.\d MiB of memory; refused before decompressing"):
        DemoDataset.load(path)
    assert not allocated
