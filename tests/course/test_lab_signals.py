"""The lab's server handling with a stand-in server (a real JupyterLab takes too long): the address is
printed once the server answers, closing the terminal (SIGHUP) stops the server and its "kernel" as
Ctrl-C does, and the freed port is found free again."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import textwrap
import time
import urllib.request
from pathlib import Path

import pytest

from gentlegrasp_min.course import lab

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")

# a server that answers only after a delay, with a child standing in for a kernel; SIGTERM ends both
FAKE_SERVER = textwrap.dedent("""
    import http.server, signal, subprocess, sys, time
    kernel = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
    open(sys.argv[2], "w").write(str(kernel.pid))
    def bye(*_):
        kernel.terminate(); kernel.wait(); sys.exit(0)
    signal.signal(signal.SIGTERM, bye)
    time.sleep(float(sys.argv[3]))
    class H(http.server.BaseHTTPRequestHandler):
        def do_GET(self):
            self.send_response(200); self.end_headers(); self.wfile.write(b"{}")
        def log_message(self, *a):
            pass
    http.server.HTTPServer.allow_reuse_address = True
    http.server.HTTPServer(("127.0.0.1", int(sys.argv[1])), H).serve_forever()
""")

DRIVER = textwrap.dedent("""
    import sys
    from gentlegrasp_min.course import lab
    port = int(sys.argv[1])
    cmd = [sys.executable, "-c", sys.argv[2], str(port), sys.argv[3], sys.argv[4]]
    sys.exit(lab.serve(cmd, dict(), f"http://127.0.0.1:{port}/lab?token=x",
                       probe=f"http://127.0.0.1:{port}/api"))
""")


def _alive(pid: int) -> bool:
    stat = Path(f"/proc/{pid}/stat")
    return stat.exists() and stat.read_text().split()[2] != "Z"


def _answers(port: int) -> bool:
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/api", timeout=1):
            return True
    except OSError:
        return False


@pytest.mark.slow
@pytest.mark.parametrize("sig", ["SIGHUP", "SIGINT"])
def test_the_address_waits_for_the_server_and_a_closed_terminal_stops_it(tmp_path, sig):
    port = lab.free_port(start=18900 + 10 * (sig == "SIGINT"))
    kernel_file = tmp_path / "kernel.pid"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    drv = subprocess.Popen([sys.executable, "-c", DRIVER, str(port), FAKE_SERVER, str(kernel_file), "1.0"],
                           stdout=subprocess.PIPE, text=True, env=env)
    try:
        assert drv.stdout.readline().startswith("starting JupyterLab")
        line = drv.stdout.readline()
        assert line.startswith(f"JupyterLab: http://127.0.0.1:{port}/lab"), line
        assert _answers(port), "the address was printed before the server answered"
        kernel = int(kernel_file.read_text())
        assert _alive(kernel)
        drv.send_signal(getattr(signal, sig))
        assert drv.wait(timeout=30) == 0
    finally:
        if drv.poll() is None:
            drv.kill()
            drv.wait()
    deadline = time.time() + 10
    while _alive(kernel) and time.time() < deadline:
        time.sleep(0.1)
    assert not _alive(kernel), "the kernel outlived the lab"
    assert not _answers(port)
    assert lab.free_port(start=port) == port, "the freed port is not reused"


def test_the_port_probe_reuses_a_port_in_time_wait_and_skips_a_listening_one():
    port = lab.free_port(start=18950)
    srv = socket.socket()
    srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    srv.bind(("127.0.0.1", port))
    srv.listen()
    cli = socket.create_connection(("127.0.0.1", port))
    conn, _ = srv.accept()
    assert lab.free_port(start=port) != port            # something listens
    conn.close()                                        # the server closes first: TIME_WAIT on its side
    cli.close()
    srv.close()
    assert lab.free_port(start=port) == port
