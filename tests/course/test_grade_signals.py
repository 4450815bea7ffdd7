"""Whatever ends ``grade`` (Ctrl-C, SIGTERM, SIGKILL), no worker or student kernel outlives it; an
interrupt exits 130."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from gentlegrasp_min.course import notebooks as nbt

ROOT = Path(__file__).resolve().parents[2]
SOURCE = nbt.notebook_dir() / "00_overview.ipynb"
STUB = "    # YOUR CODE HERE\n    raise NotImplementedError()"


def _endless_submission(folder: Path) -> None:
    nb = nbt.make_student_version(nbt.read(SOURCE), name=SOURCE.name)
    for cell in nb.cells:
        if STUB in cell.source:
            cell.source = cell.source.replace(STUB, "    while True:\n        pass")
    nbt.write(nb, folder / "spinner.ipynb")


def _kernels(proc: psutil.Process) -> list[psutil.Process]:
    try:
        return [p for p in proc.children(recursive=True) if "ipykernel" in " ".join(p.cmdline())]
    except psutil.Error:
        return []


@pytest.mark.slow
@pytest.mark.parametrize("sig, status", [(signal.SIGKILL, -9), (signal.SIGTERM, 130), (signal.SIGINT, 130)])
def test_no_kernel_outlives_the_grader(tmp_path, sig, status):
    folder = tmp_path / "class"
    folder.mkdir()
    _endless_submission(folder)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "TQDM_DISABLE": "1"}
    grader = subprocess.Popen([sys.executable, "-m", "gentlegrasp_min", "grade", str(folder), "--out",
                               str(tmp_path / "g.csv"), "--timeout", "300", "--jobs", "1"], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    family = []
    try:
        me = psutil.Process(grader.pid)
        deadline = time.monotonic() + 120
        while not _kernels(me) and time.monotonic() < deadline and grader.poll() is None:
            time.sleep(0.2)
        assert _kernels(me), "the student's kernel never started"
        time.sleep(1.0)   # into the endless cell
        family = me.children(recursive=True)
        os.kill(grader.pid, sig)
        assert grader.wait(timeout=60) == status, grader.stderr.read().decode()[-2000:]
        gone, alive = psutil.wait_procs(family, timeout=15)
        assert not alive, f"left running: {[(p.pid, p.cmdline()[:3]) for p in alive]}"
    finally:
        for p in family:
            try:
                p.kill()
            except psutil.Error:
                pass
        if grader.poll() is None:
            grader.kill()
            grader.wait()
