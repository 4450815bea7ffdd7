"""The course in a real browser: JupyterLab renders notebook 05's sliders as widgets, and moving one redraws.

Starts JupyterLab on loopback (a free port, a random token, a temporary root folder holding a copy of
``notebooks/05_demonstrations.ipynb``, fast mode), opens the notebook in headless Chromium driven by
Playwright, runs all cells from the Run menu, and checks that

* the ``ipywidgets.interact`` sliders are drawn as ipywidgets sliders (noUiSlider DOM elements), not as
  their text repr (``interactive(children=(FloatSlider(...``) nor as "Error displaying widget";
* pressing an arrow key on a slider's handle changes its value and redraws the plot under it
  (the ``<img>`` of the interact output changes).

Screenshots before and after the slider move are saved in the test's ``tmp_path``; their paths are
printed (pytest shows them when the test fails).

Needs Debian's ``chromium`` (``/usr/bin/chromium``, or the path in ``GENTLEGRASP_CHROMIUM``) and the
``playwright`` Python package (its driver only; never ``playwright install``). Without either the test is
skipped, except under ``CI`` (set and not ``0``/``false``), where a missing browser is a failure.
"""

from __future__ import annotations

import json
import os
import re
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from gentlegrasp_min.course import notebooks as nbt

pytestmark = [pytest.mark.notebook, pytest.mark.slow]

NOTEBOOK = "05_demonstrations.ipynb"
CHROMIUM = Path(os.environ.get("GENTLEGRASP_CHROMIUM", "/usr/bin/chromium"))
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]
SERVER_START_S = 60       # JupyterLab answering its REST API
KERNEL_START_S = 60       # the notebook's kernel started and idle
RUN_ALL_S = 150           # every cell of notebook 05 executed (about 30-40 s on 2 idle cores)
REDRAW_S = 60             # the plot under the slider redrawn after one key press
# What a widget looks like when the front end cannot render it: its repr as plain text (no widget
# extension in the lab, or an untrusted saved output), or the widget manager's error messages (a kernel
# whose ipywidgets does not match the lab's extension; a restarted kernel).
NOT_A_WIDGET = re.compile(r"interactive\(children=\(|FloatSlider\(value=|IntSlider\(value=|"
                          r"Error displaying widget|Click to show javascript error|"
                          r"Failed to load model class")


def _in_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def _require_browser():
    """Skip (or, under CI, fail) when the browser or Playwright is missing; return sync_playwright."""
    missing = []
    if not CHROMIUM.is_file():
        missing.append(f"{CHROMIUM} (Debian/Ubuntu: apt-get install -y chromium)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        sync_playwright = None
        missing.append("the playwright Python package (python -m pip install -r environment.txt)")
    if missing:
        reason = "browser test needs " + " and ".join(missing)
        if _in_ci():
            pytest.fail(reason + "; CI must not skip this test", pytrace=False)
        pytest.skip(reason)
    return sync_playwright


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _api(base: str, token: str, path: str, method: str = "GET", timeout: float = 5.0):
    req = urllib.request.Request(f"{base}{path}", method=method,
                                 headers={"Authorization": f"token {token}"})
    with urllib.request.urlopen(req, timeout=timeout) as resp:
        body = resp.read()
    return json.loads(body) if body else None


def _descendants(pid: int) -> list[int]:
    """All live descendants of ``pid`` (Linux /proc), e.g. kernels in their own session."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    out, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            out.append(child)
            todo.append(child)
    return out


def _stop_server(proc: subprocess.Popen, base: str, token: str) -> None:
    """Shut JupyterLab down (and with it the kernel); kill whatever is left, by process group and pid."""
    if proc.poll() is None:
        offspring = _descendants(proc.pid)
        try:
            _api(base, token, "/api/shutdown", method="POST")
            proc.wait(timeout=20)
        except (OSError, urllib.error.URLError, subprocess.TimeoutExpired):
            pass
        for sig in (signal.SIGTERM, signal.SIGKILL):
            if proc.poll() is not None:
                break
            try:
                os.killpg(proc.pid, sig)
            except ProcessLookupError:
                break
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                pass
        for pid in offspring:         # a kernel started in its own session survives killpg
            try:
                os.kill(pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
    proc.wait(timeout=10)


def _lab_env(tmp: Path) -> dict[str, str]:
    """The server's (and so the kernel's) environment: fast mode, a private cache, inline plots, and
    Jupyter folders of its own (no user settings, kernels or workspaces leak in)."""
    env = dict(os.environ)
    dirs = {name: tmp / name for name in ("config", "data", "runtime", "settings", "workspaces", "cache")}
    for d in dirs.values():
        d.mkdir(parents=True, exist_ok=True)
    settings = dirs["settings"] / "@jupyterlab"
    (settings / "notebook-extension").mkdir(parents=True)
    # every cell in the DOM, so the test sees all prompts and outputs without scrolling
    (settings / "notebook-extension" / "tracker.jupyterlab-settings").write_text(
        json.dumps({"windowingMode": "none"}))
    (settings / "apputils-extension").mkdir(parents=True)
    # no "fetch Jupyter news?" pop-up and no request to the internet
    (settings / "apputils-extension" / "notification.jupyterlab-settings").write_text(
        json.dumps({"fetchNews": "false", "checkForUpdates": False}))
    env.update({
        "GENTLEGRASP_FAST": "1",
        "GENTLEGRASP_CACHE": str(dirs["cache"]),
        # The test suite forces Agg (tests/conftest.py, .ci/run); a kernel on Agg draws nothing in the
        # browser. ipykernel picks the inline backend only when MPLBACKEND is unset, so set it outright.
        "MPLBACKEND": "module://matplotlib_inline.backend_inline",
        "JUPYTER_CONFIG_DIR": str(dirs["config"]),
        "JUPYTER_DATA_DIR": str(dirs["data"]),
        "JUPYTER_RUNTIME_DIR": str(dirs["runtime"]),
        "JUPYTERLAB_SETTINGS_DIR": str(dirs["settings"]),
        "JUPYTERLAB_WORKSPACES_DIR": str(dirs["workspaces"]),
        "TQDM_DISABLE": "1",
        "PYTHONUNBUFFERED": "1",
    })
    env.pop("GENTLEGRASP_TEST_CACHE", None)
    env.pop("JUPYTER_TOKEN", None)
    return env


@pytest.fixture
def lab(tmp_path):
    """A JupyterLab server on 127.0.0.1 serving a copy of notebook 05; stopped at teardown."""
    sync_playwright = _require_browser()      # skip (or fail under CI) before starting anything
    root = tmp_path / "root"
    root.mkdir()
    shutil.copy2(nbt.notebook_dir() / NOTEBOOK, root / NOTEBOOK)
    token = secrets.token_hex(24)
    port = _free_port()
    base = f"http://127.0.0.1:{port}"
    log = (tmp_path / "jupyterlab.log").open("wb")
    cmd = [sys.executable, "-m", "jupyter", "lab", "--no-browser", "--ServerApp.ip=127.0.0.1",
           f"--ServerApp.port={port}", "--ServerApp.port_retries=0", f"--IdentityProvider.token={token}",
           f"--ServerApp.root_dir={root}", "--LabApp.news_url=None",
           "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate"]
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        cmd.append("--allow-root")            # CI runs as root
    proc = subprocess.Popen(cmd, env=_lab_env(tmp_path / "jupyter"), cwd=root, stdin=subprocess.DEVNULL,
                            stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + SERVER_START_S
        while True:
            if proc.poll() is not None:
                pytest.fail(f"JupyterLab exited with code {proc.returncode}:\n{_tail(tmp_path)}")
            try:
                _api(base, token, "/api/status")
                break
            except (OSError, urllib.error.URLError):
                if time.monotonic() > deadline:
                    pytest.fail(f"JupyterLab did not answer within {SERVER_START_S} s:\n{_tail(tmp_path)}")
                time.sleep(0.5)
        yield {"base": base, "token": token, "proc": proc, "log": tmp_path / "jupyterlab.log",
               "sync_playwright": sync_playwright}
    finally:
        _stop_server(proc, base, token)
        log.close()


def _tail(tmp_path: Path, n: int = 40) -> str:
    lines = (tmp_path / "jupyterlab.log").read_text(errors="replace").splitlines()
    return "\n".join(lines[-n:])


def _kernel_state(lab) -> str | None:
    """Execution state of the notebook's kernel, or None while it has no session."""
    for s in _api(lab["base"], lab["token"], "/api/sessions"):
        if s.get("path", "").endswith(NOTEBOOK) and s.get("kernel"):
            return s["kernel"].get("execution_state")
    return None


def _wait(what: str, predicate, timeout: float, interval: float = 0.5):
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(interval)


# Counts the code cells and the ones whose prompt shows an execution count ("[12]:"); "[*]:" is queued
# or running, "[ ]:" not run.
_PROMPTS_JS = """() => {
  const prompts = [...document.querySelectorAll('.jp-Notebook .jp-CodeCell .jp-InputArea-prompt')];
  return {cells: prompts.length,
          done: prompts.filter(p => /\\[\\d+\\]/.test(p.textContent)).length,
          busy: prompts.filter(p => p.textContent.includes('*')).length};
}"""


def _plot_sources(interact) -> list[str]:
    """The ``src`` of every image in the interact's output, read in one step (the output clears and
    refills while it redraws)."""
    return interact.evaluate(
        "el => [...el.querySelectorAll('.widget-output img')].map(i => i.getAttribute('src'))")


def test_notebook_05_sliders_render_as_widgets_and_redraw(lab, tmp_path):
    sync_playwright = lab["sync_playwright"]
    from playwright.sync_api import TimeoutError as PlaywrightTimeout
    shots = {"before": tmp_path / "before_slider.png", "after": tmp_path / "after_slider.png"}
    print(f"screenshots: {shots['before']} and {shots['after']}; JupyterLab log: {lab['log']}")
    url = f"{lab['base']}/lab/tree/{NOTEBOOK}?token={lab['token']}"
    with sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(
            str(tmp_path / "chromium-profile"), executable_path=str(CHROMIUM), args=CHROMIUM_ARGS,
            headless=True, viewport={"width": 1400, "height": 1000})
        page = context.pages[0] if context.pages else context.new_page()
        try:
            page.set_default_timeout(30_000)
            page.goto(url, wait_until="domcontentloaded", timeout=60_000)
            page.wait_for_selector(".jp-Notebook .jp-CodeCell", timeout=60_000)
            _wait("the notebook's kernel to start", lambda: _kernel_state(lab) == "idle", KERNEL_START_S)

            # Run > Run All Cells, the way a student does it
            page.locator(".lm-MenuBar-item", has_text=re.compile(r"^Run$")).click()
            page.locator('.lm-Menu-item[data-command="runmenu:run-all"]').click()

            def all_ran():
                p = page.evaluate(_PROMPTS_JS)
                return p["cells"] > 0 and p["done"] == p["cells"] and p["busy"] == 0 and p
            prompts = _wait("every cell to run", all_ran, RUN_ALL_S, interval=1.0)
            _wait("the kernel to be idle", lambda: _kernel_state(lab) == "idle", 30)

            errors = page.locator('.jp-OutputArea-output[data-mime-type="application/vnd.jupyter.stderr"]'
                                  ', .jp-RenderedText[data-mime-type="application/vnd.jupyter.error"]')
            error_texts = [t for t in errors.all_inner_texts() if "Error" in t or "Traceback" in t]
            assert not error_texts, "a cell failed in the browser:\n" + "\n---\n".join(error_texts)

            # the sliders are widgets, not text
            outputs = "\n".join(page.locator(".jp-OutputArea-output").all_inner_texts())
            broken = NOT_A_WIDGET.search(outputs)
            assert broken is None, (
                f"a widget does not render as a widget ({broken.group(0)!r}): the lab's widget extension "
                "and the kernel's ipywidgets do not match (see README)")
            interact = page.locator(".jupyter-widgets.widget-interact").first
            interact.wait_for(state="visible", timeout=30_000)
            sliders = interact.locator(".jupyter-widgets.widget-slider.widget-hslider")
            assert sliders.count() == 6, f"expected the 6 sliders of draw_demo, found {sliders.count()}"
            assert interact.locator(".noUi-target .noUi-handle").count() == 6
            assert "β_max" in sliders.first.inner_text()

            plot = interact.locator(".widget-output img")
            try:   # the kernel is idle, so the first draw is done; give the browser a moment to show it
                plot.first.wait_for(state="visible", timeout=15_000)
            except PlaywrightTimeout:
                raise AssertionError("no plot under the sliders: is the kernel's matplotlib on a non-inline "
                                     "backend (e.g. MPLBACKEND=Agg in the server's environment)?") from None
            assert plot.count() == 1, f"expected one plot under the sliders, found {plot.count()}"
            [src_before] = _plot_sources(interact)
            assert src_before.startswith("data:image/png")
            readout = sliders.first.locator(".widget-readout")
            value_before = readout.inner_text()
            interact.scroll_into_view_if_needed()
            page.screenshot(path=str(shots["before"]))

            # move beta_max one step to the right with the keyboard on its focused handle
            handle = sliders.first.locator(".noUi-handle")
            handle.focus()
            handle.press("ArrowRight")
            _wait("the slider's value to change", lambda: readout.inner_text() != value_before, 10, 0.2)

            def redrawn():
                srcs = _plot_sources(interact)
                return len(srcs) == 1 and srcs[0] != src_before
            _wait("the plot to redraw after moving the slider", redrawn, REDRAW_S)
            _wait("the kernel to be idle", lambda: _kernel_state(lab) == "idle", 30)
            interact.scroll_into_view_if_needed()
            page.screenshot(path=str(shots["after"]))
            assert readout.inner_text() != value_before
            print(f"{prompts['cells']} code cells ran; beta_max {value_before} -> {readout.inner_text()}, "
                  "plot redrawn")
        except BaseException:
            try:
                page.locator(".jp-CodeCell", has_text="widgets.interact(").first.scroll_into_view_if_needed(
                    timeout=5_000)
                page.screenshot(path=str(tmp_path / "failure.png"))
                print(f"screenshot at failure: {tmp_path / 'failure.png'}")
            except Exception:  # noqa: BLE001 - the original error matters more
                pass
            print(f"JupyterLab log tail:\n{_tail(tmp_path)}")
            raise
        finally:
            context.close()
