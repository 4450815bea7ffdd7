"""``python -m gentlegrasp_min lab``: one command opens the course.

It prepares what is missing (the cached 3-D force map, the student notebooks, never overwriting one a
student changed), then starts JupyterLab **from the current Python environment**
(``sys.executable -m jupyter lab``, so the lab, its widget extension and the kernels all come from the
environment where the course is installed) on the student notebooks:

* on ``127.0.0.1`` only (``--ip`` to serve elsewhere, e.g. ``--ip 0.0.0.0`` inside a container whose
  port is forwarded), with a fresh random token that is passed in the environment (not on the
  command line, where other users could read it) and printed in the URL;
* full size by default; ``--fast`` sets ``GENTLEGRASP_FAST=1`` for every kernel of this lab;
* with ``--allow-root`` added automatically when running as root (containers, CI, many lab
  machines), which JupyterLab otherwise refuses;
* opening a browser unless ``--no-browser`` is given or there is no display (a headless Linux machine).

Ctrl-C (or SIGTERM) stops the server cleanly, kernels included.
"""

from __future__ import annotations

import argparse
import os
import secrets
import signal
import socket
import subprocess
import sys
from pathlib import Path

from .. import FAST_ENV

DEFAULT_PORT = 8888


def free_port(ip: str = "127.0.0.1", start: int = DEFAULT_PORT, tries: int = 50) -> int:
    """The first port from ``start`` on which nothing listens at ``ip``."""
    for port in range(start, start + tries):
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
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


def run_lab(args: argparse.Namespace) -> int:
    from .. import fem
    from . import notebooks

    if args.port is not None and not 0 < args.port < 65536:
        raise ValueError(f"--port must be in 1..65535, got {args.port}")
    from ..sim.profiles import TAC3D

    print("preparing the lab: the 3-D force maps of both sensor profiles (built once, then cached) ...", flush=True)
    for pad in (fem.GelPad(), TAC3D.nominal_pad):
        fem.build_force_map(pad, cache=True)
    copies = notebooks.update_student_notebooks(args.out)
    notebooks.print_student_copies(copies)
    root = (Path(args.out) if args.out is not None else notebooks.notebook_dir() / "student").resolve()

    ip = args.ip
    port = args.port if args.port is not None else free_port(ip)
    as_root = hasattr(os, "geteuid") and os.geteuid() == 0
    browser = not args.no_browser and has_display()
    token = secrets.token_hex(24)
    cmd = lab_command(root, ip=ip, port=port, browser=browser, as_root=as_root)
    if as_root:
        print("running as root: passing --allow-root to JupyterLab (it refuses to start as root otherwise)")
    if ip not in ("127.0.0.1", "localhost", "::1"):
        print(f"WARNING: serving on {ip}, not only this machine: anyone who can reach it and has the token "
              "can run code as you")
    print(f"fast mode {'ON (GENTLEGRASP_FAST=1: small sizes, smoke-test numbers)' if args.fast else 'off (full size)'}"
          f"; notebooks in {root}")
    host = "127.0.0.1" if ip in ("0.0.0.0", "", "*") else ip
    url = f"http://{host}:{port}/lab?token={token}"
    print(f"JupyterLab: {url}" + ("" if browser else "  (open it in a browser)"), flush=True)
    print("Ctrl-C stops the lab.", flush=True)

    proc = subprocess.Popen(cmd, env=lab_environment(fast=args.fast, token=token), start_new_session=True)

    def stop(signum, frame):  # SIGTERM: stop the server like Ctrl-C does
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        return proc.wait()
    except KeyboardInterrupt:
        print("\nstopping JupyterLab ...", flush=True)
        return 0
    finally:
        signal.signal(signal.SIGTERM, previous)
        if proc.poll() is None:
            proc.terminate()  # jupyter_server shuts its kernels down on SIGTERM
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
