"""The files the lab writes: student copies and backups follow the umask, and every notebook names its
kernel as ipykernel does, so JupyterLab does not open it as modified."""

from __future__ import annotations

import os
import stat

import pytest

from gentlegrasp_min.course import notebooks as nbt

SOURCE = nbt.notebook_dir() / "00_overview.ipynb"


@pytest.fixture
def umask():
    old = os.umask(0o022)
    yield lambda mask: os.umask(mask)
    os.umask(old)


@pytest.mark.slow
@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o002, 0o664), (0o077, 0o600)])
def test_student_copies_and_backups_follow_the_umask(tmp_path, umask, mask, mode):
    umask(mask)
    (copy,) = nbt.update_student_notebooks(tmp_path, [SOURCE])
    assert stat.S_IMODE(copy.path.stat().st_mode) == mode
    copy.path.write_text(copy.path.read_text().replace("Gentle grasping", "My grasping", 1))
    (forced,) = nbt.update_student_notebooks(tmp_path, [SOURCE], force=True)
    assert forced.backup is not None
    assert stat.S_IMODE(forced.backup.stat().st_mode) == mode
    assert stat.S_IMODE(forced.path.stat().st_mode) == mode
    text = nbt.write_text_atomic(tmp_path / "t.txt", "x")
    assert stat.S_IMODE(text.stat().st_mode) == mode


def test_every_notebook_names_its_kernel_as_ipykernel_writes_it(tmp_path):
    from ipykernel.kernelspec import get_kernel_dict

    want = {"name": "python3", "display_name": get_kernel_dict()["display_name"], "language": "python"}
    for path in nbt.course_notebooks():
        assert nbt.read(path).metadata["kernelspec"] == want, path.name
    assert nbt.from_percent("# %%\nx = 1\n").metadata["kernelspec"] == want
    (copy,) = nbt.update_student_notebooks(tmp_path, [SOURCE])
    assert nbt.read(copy.path).metadata["kernelspec"] == want
