"""``python -m gentlegrasp_min lab`` without a browser (issue 12 §2): it prepares the student notebooks,
starts JupyterLab from this environment on 127.0.0.1 with a token, passes fast mode to the kernels
only when asked, and stops cleanly (no orphan server or kernel)."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from gentlegrasp_min.course import lab
from gentlegrasp_min.course import notebooks as nbt

pytestmark = pytest.mark.notebook


def _children(pid: int) -> set[int]:
    """Every descendant of ``pid`` (from /proc)."""
    out, todo = set(), [pid]
    while todo:
        p = todo.pop()
        for task in Path(f"/proc/{p}/task").glob("*/children"):
            kids = {int(x) for x in task.read_text().split()}
            todo += list(kids - out)
            out |= kids
    return out


def _listening(port: int) -> set[str]:
    """Local addresses (hex, as in /proc/net/tcp) listening on ``port``."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if os.path.exists(table):
            for line in Path(table).read_text().splitlines()[1:]:
                local, state = line.split()[1], line.split()[3]
                addr, p = local.rsplit(":", 1)
                if state == "0A" and int(p, 16) == port:
                    found.add(addr)
    return found


def _get(url: str, token: str | None = None, data: bytes | None = None):
    req = urllib.request.Request(url, data=data, method="POST" if data is not None else "GET")
    if token:
        req.add_header("Authorization", f"token {token}")
    with urllib.request.urlopen(req, timeout=5) as resp:
        return resp.status, json.loads(resp.read() or b"null")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("fast", [False, True])
def test_lab_serves_the_student_notebooks_on_localhost_with_a_token(tmp_path, fast):
    port = lab.free_port(start=18800 + 10 * fast)
    cmd = [sys.executable, "-m", "gentlegrasp_min", "lab", "--out", str(tmp_path / "student"),
           "--port", str(port), "--no-browser"] + (["--fast"] if fast else [])
    env = dict(os.environ)
    env["GENTLEGRASP_FAST"] = "1"  # the shell's setting must not leak into a full-size lab
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env)
    try:
        lines = []
        for line in proc.stdout:
            lines.append(line)
            if line.startswith("JupyterLab: "):
                break
        text = "".join(lines)
        url = re.search(r"JupyterLab: (http://127\.0\.0\.1:(\d+)/lab\?token=(\w+))", text)
        assert url, text
        assert int(url.group(2)) == port and len(url.group(3)) >= 32
        token = url.group(3)
        assert ("fast mode ON" if fast else "fast mode off") in text
        if os.geteuid() == 0:
            assert "--allow-root" in text
        assert sorted(p.name for p in (tmp_path / "student").glob("*.ipynb")) == \
            sorted(p.name for p in nbt.course_notebooks())

        base = f"http://127.0.0.1:{port}"
        for _ in range(120):
            try:
                status, body = _get(f"{base}/api/status", token)
                break
            except (urllib.error.URLError, ConnectionError):
                assert proc.poll() is None, "the lab exited"
                time.sleep(0.5)
        else:
            pytest.fail("JupyterLab did not answer /api/status")
        assert status == 200 and "started" in body
        with pytest.raises(urllib.error.HTTPError) as denied:
            _get(f"{base}/api/contents")
        assert denied.value.code == 403
        assert _listening(port) == {"0100007F"}, "serves on 127.0.0.1 only"
        status, listing = _get(f"{base}/api/contents", token)
        assert {"00_overview.ipynb", "06_dual_cnn.ipynb"} <= {c["name"] for c in listing["content"]}

        status, kernel = _get(f"{base}/api/kernels", token, data=b'{"name": "python3"}')
        deadline = time.time() + 60
        environ = b""
        while time.time() < deadline and b"JPY_PARENT_PID" not in environ and b"JPY_SESSION" not in environ:
            for pid in _children(proc.pid):
                cmdline = Path(f"/proc/{pid}/cmdline").read_bytes()
                if b"ipykernel" in cmdline:
                    environ = Path(f"/proc/{pid}/environ").read_bytes()
            time.sleep(0.2)
        assert environ, "the kernel did not start"
        assert (b"GENTLEGRASP_FAST=1\0" in environ) is fast

        family = _children(proc.pid)
        assert family
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=60)
    time.sleep(0.5)
    alive = [p for p in family if Path(f"/proc/{p}").exists()
             and "Z" not in Path(f"/proc/{p}/stat").read_text().split()[2]]
    assert not alive, f"orphans left: {alive}"
    assert not _listening(port)


def test_the_command_line_is_local_with_the_token_kept_out_of_it(tmp_path):
    cmd = lab.lab_command(tmp_path, ip="127.0.0.1", port=8888, browser=False, as_root=True)
    assert cmd[:4] == [sys.executable, "-m", "jupyter", "lab"]
    assert "--ServerApp.ip=127.0.0.1" in cmd and "--allow-root" in cmd and "--no-browser" in cmd
    assert not any("token" in part for part in cmd)
    env = lab.lab_environment(fast=False, token="abc")
    assert env["JUPYTER_TOKEN"] == "abc" and "GENTLEGRASP_FAST" not in env
    assert lab.lab_environment(fast=True, token="abc")["GENTLEGRASP_FAST"] == "1"
    assert "--allow-root" not in lab.lab_command(tmp_path, ip="127.0.0.1", port=1, browser=True, as_root=False)
