"""Open the course: prepare what is missing, then serve JupyterLab on the student notebooks.

The server runs from this Python environment on 127.0.0.1 with a random token (passed in the
environment, printed in the URL once it answers); ``--allow-root`` is added as root; Ctrl-C, SIGTERM
or SIGHUP (the terminal closed) stops it, kernels included.  The command is ``python -m gentlegrasp_min lab`` (:mod:`gentlegrasp_min.cli.course`).
"""

from __future__ import annotations

import contextlib
import os
import secrets
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

from .. import FAST_ENV, fem
from ..sim.profiles import TAC3D
from . import notebooks

DEFAULT_PORT = 8888


def free_port(ip: str = "127.0.0.1", start: int = DEFAULT_PORT, tries: int = 50) -> int:
    """The first port from ``start`` on which nothing listens at ``ip``.  The probe binds with address
    reuse, as the server does, so a port whose last server has just stopped counts as free."""
    for port in range(start, start + tries):
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                s.bind((ip if ip not in ("", "*") else "0.0.0.0", port))
            except OSError:
                continue
            return port
    raise RuntimeError(f"no free port in {start}-{start + tries - 1} on {ip}; pass --port")


def has_display() -> bool:
    """False on a Linux machine without X11/Wayland (no browser can open there)."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def lab_command(root: Path, *, ip: str, port: int, browser: bool, as_root: bool) -> list[str]:
    """The ``jupyter lab`` command line (the token travels in ``JUPYTER_TOKEN``, not here)."""
    cmd = [sys.executable, "-m", "jupyter", "lab", f"--ServerApp.root_dir={root}", f"--ServerApp.ip={ip}",
           f"--ServerApp.port={port}", "--ServerApp.port_retries=0"]
    if not browser:
        cmd.append("--no-browser")
    if as_root:
        cmd.append("--allow-root")
    return cmd


def lab_environment(*, fast: bool, token: str) -> dict[str, str]:
    """The server's environment (kernels inherit it): the token, fast mode on or off, figures inline."""
    env = dict(os.environ)
    env["JUPYTER_TOKEN"] = token
    if fast:
        env[FAST_ENV] = "1"
    else:
        env.pop(FAST_ENV, None)
    if env.get("MPLBACKEND", "").lower() == "agg":  # would hide every figure in the notebooks
        env.pop("MPLBACKEND")
    env.pop("GENTLEGRASP_CHECK_REPORT", None)
    return env


def run_lab(out: str | os.PathLike | None = None, *, fast: bool = False, ip: str = "127.0.0.1",
            port: int | None = None, no_browser: bool = False) -> int:
    """Build the cached force maps and the missing student notebooks in ``out`` (default
    ``notebooks/student``; a changed one is never replaced), then run JupyterLab there until it stops.
    ``fast`` sets ``GENTLEGRASP_FAST=1`` for every kernel; ``port`` defaults to the first free one from
    :data:`DEFAULT_PORT`; no browser opens with ``no_browser`` or without a display.  Returns the
    server's exit status (0 after Ctrl-C)."""
    if port is not None and not 0 < port < 65536:
        raise ValueError(f"--port must be in 1..65535, got {port}")

    print("preparing the lab: the 3-D force maps of both sensor profiles (built once, then cached) ...", flush=True)
    for pad in (fem.GelPad(), TAC3D.nominal_pad):
        fem.build_force_map(pad, cache=True)
    copies = notebooks.update_student_notebooks(out)
    notebooks.print_student_copies(copies)
    root = (Path(out) if out is not None else notebooks.notebook_dir() / "student").resolve()

    port = port if port is not None else free_port(ip)
    as_root = hasattr(os, "geteuid") and os.geteuid() == 0
    browser = not no_browser and has_display()
    token = secrets.token_hex(24)
    cmd = lab_command(root, ip=ip, port=port, browser=browser, as_root=as_root)
    if as_root:
        print("running as root: passing --allow-root to JupyterLab (it refuses to start as root otherwise)")
    if ip not in ("127.0.0.1", "localhost", "::1"):
        print(f"WARNING: serving on {ip}, not only this machine: anyone who can reach it and has the token "
              "can run code as you")
    print(f"fast mode {'ON (GENTLEGRASP_FAST=1: small sizes, smoke-test numbers)' if fast else 'off (full size)'}"
          f"; notebooks in {root}")
    host = "127.0.0.1" if ip in ("0.0.0.0", "", "*") else ip
    url = f"http://{host}:{port}/lab?token={token}"
    return serve(cmd, lab_environment(fast=fast, token=token), url, probe=f"http://{host}:{port}/api",
                 note="" if browser else "  (open it in a browser)")


#: the signals that stop the lab as Ctrl-C does (SIGHUP: the terminal was closed)
STOP_SIGNALS = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGHUP") if hasattr(signal, name))


def wait_until_answering(probe: str, proc: subprocess.Popen, timeout: float = 300.0) -> bool:
    """Poll ``probe`` (an HTTP address of the server) until it answers (any HTTP status) or ``proc``
    exits; True when it answered."""
    deadline = time.monotonic() + timeout
    while proc.poll() is None and time.monotonic() < deadline:
        try:
            with urllib.request.urlopen(probe, timeout=2):
                return True
        except urllib.error.HTTPError:
            return True
        except (urllib.error.URLError, OSError):
            time.sleep(0.2)
    return False


def _say(text: str) -> None:
    with contextlib.suppress(OSError, ValueError):  # the terminal may be gone (SIGHUP)
        print(text, flush=True)


def serve(cmd: list[str], env: dict[str, str], url: str, *, probe: str, note: str = "") -> int:
    """Run the server ``cmd`` in a session of its own; print ``url`` once ``probe`` answers; stop it
    (and its kernels) on Ctrl-C, SIGTERM or SIGHUP.  Returns its exit status (0 when stopped)."""

    def stop(signum, frame):  # stop the server like Ctrl-C does
        raise KeyboardInterrupt

    previous = {sig: signal.signal(sig, stop) for sig in STOP_SIGNALS}
    proc = None
    try:
        _say("starting JupyterLab ...")
        proc = subprocess.Popen(cmd, env=env, start_new_session=True)
        answered = wait_until_answering(probe, proc)
        if answered or proc.poll() is None:   # answering, or still starting after the wait
            _say(f"JupyterLab: {url}{note}" + ("" if answered else "  (not answering yet)"))
            _say("Ctrl-C stops the lab.")
        return proc.wait()
    except KeyboardInterrupt:
        _say("\nstopping JupyterLab ...")
        return 0
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if proc is not None and proc.poll() is None:
            proc.terminate()  # jupyter_server shuts its kernels down on SIGTERM
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
