"""A SIGTERM while ``generate`` saves its dataset exits 130 (as documented) and leaves the old file or
the new one."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

_CHILD = textwrap.dedent("""
    import os, signal, sys
    from gentlegrasp_min.cli import main
    from gentlegrasp_min.cli.args import exit_process
    from gentlegrasp_min import io
    real = io.write_group
    def write_group(files):   # SIGTERM arrives in the middle of the dataset's save (not a cache's)
        files = list(files)
        if files[-1][0].name == "d.json":
            os.kill(os.getpid(), signal.SIGTERM)
        return real(files)
    io.write_group = write_group
    exit_process(main(["generate", "--objects", "1", "--grasps", "1", "--workers", "1", "--fast", "--sensor", "ideal",
                       "--no-progress", "--out", sys.argv[1]]))
""")


@pytest.mark.slow
def test_sigterm_during_the_save_exits_130(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "TQDM_DISABLE": "1"}
    r = subprocess.run([sys.executable, "-c", _CHILD, str(tmp_path / "d.npz")], env=env, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 130, (r.returncode, r.stderr[-2000:])
    assert "interrupted" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "d.npz").exists() or (tmp_path / "d.json").exists()
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]
