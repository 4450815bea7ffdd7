"""Faults: a writer killed at every step of a save leaves the old result or the new one, never a
mixture and never a temporary file for good; interrupted runs end their workers (issue 11)."""

from __future__ import annotations

import json
import re
import os
import select
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from gentlegrasp_min import io

ROOT = Path(__file__).resolve().parents[2]

#: a child that runs SETUP once, then for each step number read from stdin forks a writer that counts
#: every os.open / os.fsync / os.replace of SAVE and dies (os._exit, as a kill -9 would) at call
#: number STEP, or exits 0 when the save finished first; the child answers "rc=<exit code>" per step.
#: One import of the package and one SETUP for all the steps (a fresh interpreter per step spent a
#: second and a half importing torch each time); SETUP limits torch to one thread, so that a forked
#: writer never waits for a thread pool it did not inherit.
_CRASHER = textwrap.dedent("""
    import os, sys
    import numpy as np
    import torch
    torch.set_num_threads(1)
    from gentlegrasp_min import io
    SETUP
    for line in sys.stdin:
        step = int(line)
        pid = os.fork()
        if pid == 0:
            calls = [0]
            def wrap(fn):
                def inner(*a, **k):
                    calls[0] += 1
                    if calls[0] == step:
                        os._exit(9)
                    return fn(*a, **k)
                return inner
            try:
                os.open, os.fsync, os.replace = wrap(os.open), wrap(os.fsync), wrap(os.replace)
                SAVE
            except BaseException:
                import traceback
                traceback.print_exc()
                os._exit(1)
            os._exit(0)
        _, status = os.waitpid(pid, 0)
        print(f"rc={os.waitstatus_to_exitcode(status)}", flush=True)
""")


def _crash_at_each_step(tmp_path, setup: str, save: str, check, max_steps: int = 60):
    """Run ``save`` in a writer killed at step 1, 2, ... until it completes; after each kill ``check()``
    (in this process) must see the old result or the new one.  Returns the number of steps."""
    script = _CRASHER.replace("SETUP", setup.strip() or "pass").replace("SAVE", save)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    with open(tmp_path.parent / f"{tmp_path.name}-crasher.err", "w+") as err, subprocess.Popen(
            [sys.executable, "-c", script], cwd=tmp_path, env=env, stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, stderr=err, text=True) as child:
        try:
            for step in range(1, max_steps):
                child.stdin.write(f"{step}\n")
                child.stdin.flush()
                line = child.stdout.readline()
                while line and not line.startswith("rc="):   # anything the save printed
                    line = child.stdout.readline()
                err.seek(0)
                assert line, f"the crasher ended: {err.read()}"
                rc = int(line[3:])
                finished = rc == 0
                assert finished or rc == 9, err.read()
                check(step, finished)
                if finished:
                    return step
            raise AssertionError("the save never finished")
        finally:
            child.stdin.close()
            child.wait(timeout=60)


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def test_save_arrays_killed_at_every_step_keeps_old_or_new(tmp_path):
    old = {"a": np.arange(6.0), "b": np.ones(3, dtype=np.int32)}
    new = {"a": np.arange(1724.0), "b": np.zeros(5, dtype=np.int32)}
    io.save_arrays(tmp_path / "d.npz", "k", old, {"v": "old"})
    seen = set()

    def check(step, finished):
        arrays, meta = io.load_arrays(tmp_path / "d.npz", "k")   # never refused
        which = meta["metadata"]["v"]
        want = old if which == "old" else new
        assert all(np.array_equal(arrays[k], want[k]) for k in want)
        seen.add(which)
        assert not _leftovers(tmp_path), f"step {step}: left {_leftovers(tmp_path)}"
        if which == "new":   # put the old pair back for the next step
            io.save_arrays(tmp_path / "d.npz", "k", old, {"v": "old"})

    steps = _crash_at_each_step(tmp_path, "", 'io.save_arrays("d.npz", "k", {"a": np.arange(1724.0), '
                                "\"b\": np.zeros(5, dtype=np.int32)}, {\"v\": \"new\"})", check)
    assert steps > 5 and seen == {"old", "new"}   # some kills kept the old pair, later ones the new


def test_a_first_save_killed_leaves_nothing_or_the_complete_file(tmp_path):
    outcomes = []

    def check(step, finished):
        try:
            arrays, _ = io.load_arrays(tmp_path / "d.npz", "k")
        except FileNotFoundError:   # killed before the commit point: nothing claims the name
            outcomes.append("none")
        else:   # killed after it: the load completed the save
            assert np.array_equal(arrays["a"], np.arange(5.0))
            outcomes.append("new")
        assert not _leftovers(tmp_path), f"step {step}: left {_leftovers(tmp_path)}"
        for p in tmp_path.iterdir():
            p.unlink()

    _crash_at_each_step(tmp_path, "", 'io.save_arrays("d.npz", "k", {"a": np.arange(5.0)})', check)
    assert outcomes[0] == "none" and outcomes[-1] == "new" and "none" in outcomes[1:-1] and "new" in outcomes[:-1]


# ---------------------------------------------------------------- models

def _shipped_model_copy(tmp_path):
    import shutil

    from gentlegrasp_min import model as M

    for suffix in (".pt", ".json"):
        shutil.copy(M.PRETRAINED_PATH.with_suffix(suffix), tmp_path / f"dual_cnn{suffix}")
    for suffix in (".npz", ".json"):
        shutil.copy(M.PRETRAINED_PATH.with_name("dual_cnn_check" + suffix), tmp_path / f"dual_cnn_check{suffix}")
    return tmp_path / "dual_cnn.pt"


def test_an_edited_model_sidecar_is_refused_by_its_check_batch(tmp_path):
    """``pool: "avg"`` in the shipped sidecar fits the same weights but changes the predictions."""
    from gentlegrasp_min.model import load_model

    pt = _shipped_model_copy(tmp_path)
    load_model(pt)   # the copy as shipped loads
    js = pt.with_suffix(".json")
    side = json.loads(js.read_text())
    shipped_hash = side["config_sha256"]
    side["architecture"]["pool"] = "avg"
    from gentlegrasp_min.model.storage import _config_sha256

    side["config_sha256"] = _config_sha256(side)   # the hash recomputed: the check batch still refuses it
    js.write_text(json.dumps(side))
    with pytest.raises(ValueError, match=r"predicts its check batch dual_cnn_check\.npz .* N away"):
        load_model(pt)
    side["architecture"]["pool"] = "max"
    side["config_sha256"] = shipped_hash
    side["metadata"]["data_file"] = "recorded by checksum"   # descriptive metadata may change
    js.write_text(json.dumps(side))
    load_model(pt)


def test_nan_weights_are_refused(tmp_path):
    import hashlib

    import torch

    from gentlegrasp_min.model import load_model, load_pretrained, save_model

    net = load_pretrained()
    state = net.state_dict()
    name = next(k for k, v in state.items() if v.is_floating_point() and v.numel() > 1)
    with torch.no_grad():
        state[name].view(-1)[0] = float("nan")
    with pytest.raises(ValueError, match="non-finite weights"):
        save_model(net, tmp_path / "m")
    pt = _shipped_model_copy(tmp_path)
    torch.save({k: v.clone() for k, v in state.items()}, pt)
    js = pt.with_suffix(".json")
    side = json.loads(js.read_text())
    side["weights_sha256"] = hashlib.sha256(pt.read_bytes()).hexdigest()
    js.write_text(json.dumps(side))
    with pytest.raises(ValueError, match=rf"non-finite \(NaN or inf\) weights in \['{name}'\]"):
        load_model(pt)


_MODEL_SETUP = textwrap.dedent("""
    from gentlegrasp_min import model as M
    net = M.load_pretrained()
    arrays, _ = io.load_arrays(M.PRETRAINED_PATH.with_name("dual_cnn_check.npz"), M.CHECK_KIND)
""")


def test_a_model_save_killed_at_every_step_keeps_a_consistent_model_and_check_batch(tmp_path):
    """The weights, the sidecar and the check batch are one save: never a stale check batch."""
    from gentlegrasp_min import model as M

    net = M.load_pretrained()
    arrays, _ = io.load_arrays(M.PRETRAINED_PATH.with_name("dual_cnn_check.npz"), M.CHECK_KIND)

    def save(which):
        lo = 0 if which == "old" else 4
        M.save_model(net, tmp_path / "m", metadata={"v": which},
                     check=(arrays["coords"][lo:lo + 4], arrays["forces"][lo:lo + 4]))

    save("old")
    seen = set()

    def check(step, finished):
        back = M.load_model(tmp_path / "m")   # verifies the check batch named by the sidecar
        which = back.sidecar["metadata"]["v"]
        batch, _ = io.load_arrays(tmp_path / "m_check.npz", M.CHECK_KIND)
        lo = 0 if which == "old" else 4
        np.testing.assert_array_equal(batch["coords"], arrays["coords"][lo:lo + 4])
        assert not _leftovers(tmp_path), f"step {step}: left {_leftovers(tmp_path)}"
        seen.add(which)
        if which == "new":
            save("old")

    _crash_at_each_step(tmp_path, _MODEL_SETUP, 'M.save_model(net, "m", metadata={"v": "new"}, '
                        'check=(arrays["coords"][4:8], arrays["forces"][4:8]))', check)
    assert seen == {"old", "new"}


def test_a_stale_check_batch_is_refused(tmp_path):
    from gentlegrasp_min import model as M

    net = M.load_pretrained()
    arrays, _ = io.load_arrays(M.PRETRAINED_PATH.with_name("dual_cnn_check.npz"), M.CHECK_KIND)
    M.save_model(net, tmp_path / "m", check=(arrays["coords"][:4], arrays["forces"][:4]))
    M.save_check_batch(net, arrays["coords"][4:], arrays["forces"][4:], tmp_path / "m_check.npz")
    with pytest.raises(ValueError, match="stale check batch"):
        M.load_model(tmp_path / "m")


# ---------------------------------------------------------------- interrupts, time limit

psutil = pytest.importorskip("psutil")


def _interrupt_run(tmp_path, argv, sig, group: bool, after_trials: int = 0):
    """Start ``python -m gentlegrasp_min ARGV`` in its own session, wait for its 2 worker processes,
    send ``sig`` (to the whole group, as a terminal's Ctrl-C does, or to the main process, as
    ``kill`` does); returns (exit code, stdout, stderr).  Every worker must be gone.

    With ``after_trials`` the run's progress bar (on stderr) is read as it goes and the signal is
    sent once it shows that many trials finished (a fixed wait is not enough on a loaded machine)."""
    import re
    import signal
    import threading
    import time

    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.pop("TQDM_DISABLE", None) if after_trials else env.update(TQDM_DISABLE="1")
    proc = subprocess.Popen([sys.executable, "-m", "gentlegrasp_min", *argv], cwd=tmp_path, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    err_chunks: list[str] = []
    out_chunks: list[str] = []
    readers = [threading.Thread(target=lambda: err_chunks.extend(iter(lambda: proc.stderr.read(1), "")), daemon=True),
               threading.Thread(target=lambda: out_chunks.append(proc.stdout.read()), daemon=True)]
    for reader in readers:
        reader.start()

    def finished() -> int:
        counts = re.findall(r"(\d+)/\d+ \[", "".join(err_chunks))
        return int(counts[-1]) if counts else 0

    try:
        parent = psutil.Process(proc.pid)
        deadline = time.monotonic() + 120
        while len(parent.children(recursive=True)) < 2 and time.monotonic() < deadline:
            time.sleep(0.2)
        children = [c.pid for c in parent.children(recursive=True)]
        assert len(children) >= 2, "the workers never started"
        if after_trials:
            while finished() < after_trials and time.monotonic() < deadline and proc.poll() is None:
                time.sleep(0.2)
            assert finished() >= after_trials, "no trial finished before the deadline"
        else:
            time.sleep(3.0)   # let some tasks finish
        os.killpg(proc.pid, sig) if group else proc.send_signal(sig)
        try:
            proc.wait(timeout=60)   # "within a few seconds"; generous on a loaded machine
        except subprocess.TimeoutExpired:
            pytest.fail(f"the run did not stop within 60 s of {sig!r}:\n" + "".join(err_chunks)[-2000:])
        for reader in readers:
            reader.join(10)
        out, err = "".join(out_chunks), "".join(err_chunks)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    time.sleep(0.5)
    alive = [pid for pid in children if psutil.pid_exists(pid) and psutil.Process(pid).status() != "zombie"]
    assert not alive, f"worker processes {alive} outlived the interrupted run"
    return proc.returncode, out, err


@pytest.mark.parametrize("sig_name, group", [("SIGINT", True), ("SIGTERM", False)])
def test_an_interrupted_evaluation_ends_its_workers_and_keeps_the_finished_trials(tmp_path, sig_name, group):
    import signal

    code, out, err = _interrupt_run(tmp_path, ["evaluate", "--controller", "constant", "--objects", "online",
                                               "--trials", "200", "--workers", "2", "--out", "r.json"],
                                    getattr(signal, sig_name), group, after_trials=1)
    assert code == 130, err
    assert "interrupted" in err and "the table above holds only those trials" in err
    assert "nothing was written to r.json" in err and not (tmp_path / "r.json").exists()
    assert "| object |" in out   # the finished trials' table
    assert "Traceback" not in err


@pytest.mark.parametrize("sig_name, group", [("SIGINT", True), ("SIGTERM", False)])
def test_an_interrupted_generation_ends_its_workers_and_says_it_discarded_the_data(tmp_path, sig_name, group):
    import signal

    code, out, err = _interrupt_run(tmp_path, ["generate", "--objects", "1,2", "--grasps", "200", "--fast",
                                               "--workers", "2", "--out", "d.npz"], getattr(signal, sig_name), group)
    assert code == 130, err
    assert "partial dataset was discarded" in err and not (tmp_path / "d.npz").exists()
    assert not _leftovers(tmp_path)


class _SlowController:
    """Sleeps 2 s a frame: without a time limit one trial takes many minutes."""

    name = "slow"

    def reset(self, **info):
        pass

    def __call__(self, obs):
        import time

        time.sleep(2.0)
        return 0.5


def test_a_trial_over_its_time_limit_is_a_failed_record(tmp_path):
    from gentlegrasp_min.evaluate import evaluate_controller

    res = evaluate_controller(_SlowController(), [8], 2, time_limit=0.5, progress=False, keep_traces=False)
    assert len(res) == 2
    for rec in res.records:
        assert not rec["success"] and rec["failure"] == "time limit"
        assert rec["stop_reason"] == "time limit: the trial ran over 0.5 s"
    with pytest.raises(ValueError, match="time_limit"):
        evaluate_controller(_SlowController(), [8], 1, time_limit=-1.0, progress=False)


def test_a_time_limit_off_the_main_thread_is_checked_at_every_frame():
    from concurrent.futures import ThreadPoolExecutor

    from gentlegrasp_min.evaluate import evaluate_controller

    with ThreadPoolExecutor(1) as pool:
        res = evaluate_controller(_SlowController(), [8], 1, time_limit=0.5, workers=pool, progress=False,
                                  keep_traces=False)
    assert res.records[0]["failure"] == "time limit"


def test_in_process_interrupt_propagates_and_keeps_the_finished_trials(monkeypatch):
    from gentlegrasp_min.demos import RunInterrupted
    from gentlegrasp_min.evaluate import evaluate_controller, make_controller
    from gentlegrasp_min.evaluate import sweep

    real = sweep._run_trial
    calls = []

    def run(*a, **k):   # Ctrl-C during the third trial
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(*a, **k)

    monkeypatch.setattr(sweep, "_run_trial", run)
    with pytest.raises(RunInterrupted, match="after 2 of 6 trials") as info:
        evaluate_controller(make_controller("constant"), [8, 9], 3, progress=False, keep_traces=False)
    assert len(info.value.partial) == 2 and "interrupted" in info.value.partial.meta
    assert len(calls) == 3   # nothing ran after the interrupt


class _Uncopyable:
    def reset(self, **info):
        pass

    def __call__(self, obs):
        return 0.5

    def __deepcopy__(self, memo):
        raise RuntimeError("holds a device handle")


def test_a_controller_that_cannot_be_copied_is_refused_once_up_front():
    from gentlegrasp_min.demos import generate_demos
    from gentlegrasp_min.evaluate import evaluate_controller

    with pytest.raises(TypeError, match=r"controller cannot be copied with copy.deepcopy \(RuntimeError: holds"):
        evaluate_controller(_Uncopyable(), [8], 2, progress=False)
    with pytest.raises(TypeError, match=r"controller cannot be copied with copy.deepcopy"):
        generate_demos([1], 1, controller=_Uncopyable(), mu={1: 0.5}, progress=False)


# ---------------------------------------------------------------- rejected inputs

@pytest.mark.parametrize("bad, match", [
    ("5", "got str"), (None, "got NoneType"), (1 + 2j, r"found \(1\+2j\)"),
    (np.array([1.0 + 1.0j]), "complex array"), ([1.0, None], "found None"), (np.array(["1"]), "dtype <U1"),
])
def test_strings_none_and_complex_numbers_are_refused(bad, match):
    from gentlegrasp_min.control import safety_margin

    with pytest.raises(TypeError, match=match):
        safety_margin(bad)


def test_mu_keys_must_be_object_ids():
    from gentlegrasp_min.demos import generate_demos

    with pytest.raises(TypeError, match=r"mu's keys must be object ids \(int\), got '1'"):
        generate_demos([1], 1, mu={"1": 0.3}, progress=False)


def test_a_huge_load_time_is_refused_up_front_with_the_memory_it_needs():
    from gentlegrasp_min.evaluate import make_controller
    from gentlegrasp_min.objects import get_object
    from gentlegrasp_min.sim.episode import run_episode

    with pytest.raises(ValueError, match=r"would need [\d.]+ GiB .* may be at most \d+ s"):
        run_episode(get_object(8), make_controller("constant"), max_load_time=1e6)


#: ``python -m gentlegrasp_min`` without importing the package each time: a child that imports it once
#: (no torch operation runs, so no thread pool exists to fork), then for each job read from stdin forks a
#: process that runs the package's ``__main__`` in the job's folder and environment, its output in files,
#: and answers "rc=<exit status>" (an uncaught exception: its traceback and status 1, as the interpreter).
_CLI_SERVER = textwrap.dedent("""
    import atexit, json, os, runpy, sys, traceback
    import gentlegrasp_min.cli
    for line in sys.stdin:
        job = json.loads(line)
        pid = os.fork()
        if pid == 0:
            code = 1
            try:
                os.chdir(job["cwd"])
                os.environ.clear()
                os.environ.update(job["env"])
                for fd, name in ((1, job["out"]), (2, job["err"])):
                    os.dup2(os.open(name, os.O_WRONLY | os.O_CREAT | os.O_TRUNC), fd)
                sys.argv = ["-m"] + job["argv"]
                try:
                    runpy.run_module("gentlegrasp_min", run_name="__main__", alter_sys=True)
                    code = 0
                except SystemExit as exc:
                    code = exc.code if isinstance(exc.code, int) else 0 if exc.code is None else 1
                    if not isinstance(exc.code, (int, type(None))):
                        print(exc.code, file=sys.stderr)
                except BaseException:
                    traceback.print_exc()
                atexit._run_exitfuncs()
                sys.stdout.flush()
                sys.stderr.flush()
            finally:
                os._exit(code)
        _, status = os.waitpid(pid, 0)
        print(f"rc={os.waitstatus_to_exitcode(status)}", flush=True)
""")
_server: list = []


@pytest.fixture(autouse=True, scope="module")
def _cli_server():
    yield
    for child in _server:
        child.stdin.close()
        child.wait(timeout=60)
    _server.clear()


def _cli(tmp_path, *argv):
    """``python -m gentlegrasp_min ARGV`` in ``tmp_path``: its exit status, stdout and stderr."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "TQDM_DISABLE": "1"}
    if not _server:
        _server.append(subprocess.Popen([sys.executable, "-c", _CLI_SERVER], env=env, stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE, text=True))
    child = _server[0]
    out, err = tmp_path.parent / f"{tmp_path.name}-cli.out", tmp_path.parent / f"{tmp_path.name}-cli.err"
    child.stdin.write(json.dumps({"cwd": str(tmp_path), "env": env, "argv": list(argv), "out": str(out),
                                  "err": str(err)}) + "\n")
    child.stdin.flush()
    if not select.select([child.stdout], [], [], 300)[0]:
        child.kill()
        _server.clear()
        raise AssertionError(f"python -m gentlegrasp_min {' '.join(argv)} did not end within 300 s")
    line = child.stdout.readline()
    assert line.startswith("rc="), f"the CLI server ended: {line!r}"
    return subprocess.CompletedProcess(["python", "-m", "gentlegrasp_min", *argv], int(line[3:]),
                                       out.read_text(), err.read_text())


@pytest.mark.parametrize("argv, match", [
    (["evaluate", "--workers", "-3"], "--workers must be 0 (one per core) or a number of processes 1-256"),
    (["generate", "--workers", "-3"], "--workers must be 0"),
    (["generate", "--out", "sub/"], "'sub/' is a folder"),
    (["evaluate", "--out", "missing/r.json"], "the folder 'missing' does not exist"),
    (["generate", "--grasps", "0", "--objects", "1"], "error: grasps_per_object must be >= 1, got 0"),
    (["train", "--data", "none.npz"], "error: no such file"),
])
def test_cli_bad_arguments_are_one_clean_error_line(tmp_path, argv, match):
    (tmp_path / "sub").mkdir()
    r = _cli(tmp_path, *argv)
    assert r.returncode == 2 and match in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_out_never_overwrites_a_users_file_silently(tmp_path):
    (tmp_path / "notes.npz").write_bytes(b"my own work")
    r = _cli(tmp_path, "generate", "--objects", "1", "--grasps", "1", "--out", "notes.npz")
    assert r.returncode == 2 and "notes.npz exists and was not written by gentlegrasp_min" in r.stderr
    assert "--force" in r.stderr and (tmp_path / "notes.npz").read_bytes() == b"my own work"
    (tmp_path / "r.json").write_text("{}")
    r = _cli(tmp_path, "evaluate", "--controller", "constant", "--objects", "8", "--trials", "1", "--out", "r.json")
    assert r.returncode == 2 and "r.json exists" in r.stderr and (tmp_path / "r.json").read_text() == "{}"
    (tmp_path / "m.pt").write_bytes(b"weights of mine")
    r = _cli(tmp_path, "train", "--data", "x.npz", "--out", "m")
    assert r.returncode == 2 and "m.pt exists" in r.stderr and (tmp_path / "m.pt").read_bytes() == b"weights of mine"


def test_out_replaces_its_own_result(tmp_path):
    argv = ["evaluate", "--controller", "constant", "--objects", "8", "--trials", "1", "--workers", "1",
            "--out", "r.json"]
    assert _cli(tmp_path, *argv).returncode == 0
    r = _cli(tmp_path, *argv)
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "r.json").read_text())["name"]


# ------------------------------------------------------------------------------------------------
# sizes whose memory would not fit: refused up front, with the need and the allowed range

@pytest.mark.parametrize("make, match", [
    ("marker_grid(100_000, 100_000)", r"marker_grid\(100000, 100000\) would need 223\.5 GiB .* rows \* cols may be "
                                      r"at most 89,478,485"),
    ("GelPad(rows=10_000, cols=10_000)", r"mesh of 399,920,004 elements would need 7449\.1 GiB .* \(rows - 1\) \* "
                                         r"\(cols - 1\) \* layers \* refine\*\*3 may be at most 107,374"),
    ("GelPad(refine=10)", r"mesh of 1,444,000 elements would need 26\.9 GiB"),
    ("build_force_map(GelPad(refine=4), cache=False)", r"force map .* would need 14\.1 GiB .* the top surface.* may "
                                                       r"have at most 2,229"),
    ("generate_demos([1, 2], 10 ** 9, progress=False)", r"dataset of 2 object\(s\) x 1,000,000,000 grasps would need "
                                                        r"\d+\.\d GiB .* grasps_per_object may be at most [\d,]+ for 2"),
    ("quad4_mesh(10 ** 6, 10 ** 6, 1.0, 1.0)", r"quad4_mesh\(1000000, 1000000\) would need [\d.]+ GiB .* \(nx \+ 1\) \* "
                                               r"\(ny \+ 1\) may be at most [\d,]+"),
    ("noise_amplification(build_force_map(), 3e-6, n_samples=10 ** 8)",
     r"noise_amplification with 100,000,000 samples would need [\d.]+ GiB .* n_samples may be at most [\d,]+ for this pad"),
    ("ArchConfig(rows=4096, cols=4096)", r"network for a 4096 x 4096 grid \([\d,]+ features x 128 hidden units\) "
                                         r"would need [\d.]+ GiB .* features x hidden may be at most 134,217,728"),
    ("evaluate_controller(make_controller('constant'), [8], 10 ** 9, progress=False)",
     r"1 object\(s\) x 1,000,000,000 trials would need \d+\.\d GiB .* trials may be at most [\d,]+ for 1 object"),
])
def test_a_size_too_big_for_memory_is_refused_up_front(make, match):
    """Today these die with MemoryError (or run for ever): the need is stated before anything is built."""
    from gentlegrasp_min.demos import generate_demos  # noqa: F401
    from gentlegrasp_min.evaluate import evaluate_controller, make_controller  # noqa: F401
    from gentlegrasp_min.fem import GelPad, build_force_map, noise_amplification, quad4_mesh  # noqa: F401
    from gentlegrasp_min.markers import marker_grid  # noqa: F401
    from gentlegrasp_min.model import ArchConfig  # noqa: F401

    with pytest.raises(ValueError, match=match + r".*limit 2 GiB; set GENTLEGRASP_MEMORY_LIMIT"):
        eval(make)


def test_the_stated_range_is_the_true_boundary(monkeypatch):
    """The largest size the message allows is accepted, one more is refused (the limit read from
    $GENTLEGRASP_MEMORY_LIMIT)."""
    import re

    from gentlegrasp_min.fem import GelPad
    from gentlegrasp_min.markers import marker_grid

    monkeypatch.setenv("GENTLEGRASP_MEMORY_LIMIT", "0.0001")
    with pytest.raises(ValueError, match="limit 0.0001 GiB") as err:
        marker_grid(1, 10 ** 6)
    most = int(re.search(r"at most ([\d,]+)", str(err.value)).group(1).replace(",", ""))
    assert marker_grid(1, most).shape == (1, most, 3)
    with pytest.raises(ValueError):
        marker_grid(1, most + 1)
    with pytest.raises(ValueError, match=r"may be at most 5\b") as err:   # 107,374 B / 20 kB per element
        GelPad(rows=2, cols=7, layers=1)
    assert GelPad(rows=2, cols=6, layers=1).rows == 2
    monkeypatch.setenv("GENTLEGRASP_MEMORY_LIMIT", "lots")
    with pytest.raises(ValueError, match="GENTLEGRASP_MEMORY_LIMIT must be a positive number of GiB, got 'lots'"):
        marker_grid(2, 2)


def test_the_default_sizes_fit():
    from gentlegrasp_min.fem import GelPad
    from gentlegrasp_min.fem.forcemap import _check_force_map_memory

    _check_force_map_memory(GelPad(refine=2))   # the benchmark's refined default pad (about 0.9 GB)
    GelPad(rows=6, cols=6, layers=2, refine=4)  # notebook 02's convergence study


# ------------------------------------------------------------------------------------------------
# a worker process that dies (not an interrupt): nothing hangs, nothing is lost silently

_MAIN_PID = os.getpid()


class _DiesOn:
    """A constant 1 N controller whose worker process dies (``how``) at the third frame of a grasp of
    object ``victim``; in the main process it never dies (the up-front probes run there)."""

    name = "dies"

    def __init__(self, victim: int, how: str = "exit"):
        self.victim, self.how = victim, how

    def reset(self, **info):
        self.object_id, self.k = info.get("object_id"), 0

    def __call__(self, obs):
        self.k += 1
        if self.object_id == self.victim and self.k == 3 and os.getpid() != _MAIN_PID:
            if self.how == "segfault":
                import signal

                os.kill(os.getpid(), signal.SIGSEGV)
            os._exit(3)
        return 1.0


@pytest.mark.parametrize("how, death", [("exit", r"exit code 3"), ("segfault", r"killed by SIGSEGV")])
def test_evaluate_a_dying_worker_fails_its_trial_and_loses_no_other(how, death):
    """Today every batch pending when the pool breaks is recorded failed ('BrokenProcessPool'), the
    other objects' trials included.  Now only the trial that was running in the process that died
    fails, with the reason; every other trial is run again and equals the 1-worker run."""
    import multiprocessing

    from gentlegrasp_min.evaluate import evaluate_controller

    res = evaluate_controller(_DiesOn(9, how), [8, 9, 10], 8, workers=2, progress=False, keep_traces=False)
    assert len(res) == 24 and not multiprocessing.active_children()
    dead = [r for r in res.records if r["object_id"] == 9]
    assert all(not r["success"] and r["controller_error"] for r in dead)
    assert all(re.fullmatch(rf"worker process \d+ died \({death}\) during this trial .*", r["failure"])
               for r in dead), [r["failure"] for r in dead]
    alone = evaluate_controller(_DiesOn(9, how), [8, 10], 8, workers=1, progress=False, keep_traces=False)
    assert [r for r in res.records if r["object_id"] != 9] == alone.records


def test_generate_a_dying_worker_is_a_clear_error_naming_what_was_lost():
    """Today the grasps pending when the pool breaks are silently 'skipped' (or 'every episode
    failed'); now the run stops with an error naming the grasp whose process died."""
    import multiprocessing

    from gentlegrasp_min.demos import WorkerDied, generate_demos

    with pytest.raises(WorkerDied, match=r"died while running object 2 grasp \d+ \(episode \d+\): worker process "
                                         r"\d+ died \(exit code 3\).*\d+ grasp\(s\) had not finished.*nothing was saved"):
        generate_demos([1, 2], 3, mu={1: 0.5, 2: 0.5}, controller=_DiesOn(2), workers=2, progress=False)
    assert not multiprocessing.active_children()


def test_generate_cli_worker_death_is_one_error_line(tmp_path, monkeypatch):
    script = textwrap.dedent("""
        import os, sys
        sys.path.insert(0, %r)
        import test_faults
        from gentlegrasp_min import demos
        real = demos.generate_demos
        demos.generate_demos = lambda *a, **k: real(*a, **{**k, "controller": test_faults._DiesOn(1),
                                                           "mu": {1: 0.5}})
        test_faults._MAIN_PID = os.getpid()
        from gentlegrasp_min.cli import main
        sys.exit(main(["generate", "--objects", "1", "--grasps", "2", "--workers", "2", "--out", "d.npz"]))
    """ % str(Path(__file__).resolve().parent))
    env = {**os.environ, "PYTHONPATH": str(ROOT), "TQDM_DISABLE": "1"}
    r = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 1 and "error: generate_demos: a worker process died" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "d.npz").exists()


# ------------------------------------------------------------------------------------------------
# reproduce --out DIR and table1 --out: a user's file is never overwritten; the reports are one save

def test_a_listed_save_killed_at_every_step_keeps_the_old_group_or_the_new(tmp_path):
    """report.md, report.json and a figure with the manifest last: old or new as a whole, and the
    manifest recognises exactly the files it lists."""
    setup = ('from pathlib import Path\n'
             'files = lambda v: [(Path(n), f"{n} {v}".encode()) for n in ("report.md", "report.json", "f.png")]')
    io.write_listed(tmp_path / "MANIFEST.json", "k", [(tmp_path / n, f"{n} old".encode())
                                                       for n in ("report.md", "report.json", "f.png")])
    seen = set()

    def check(step, finished):
        ours = io.listed_in(tmp_path / "MANIFEST.json", "k")
        assert ours(tmp_path / "MANIFEST.json")   # completes a save killed after its commit point
        texts = {(tmp_path / n).read_text().split()[1] for n in ("report.md", "report.json", "f.png")}
        assert len(texts) == 1, f"step {step}: a mixture {texts}"
        assert all(ours(tmp_path / n) for n in ("report.md", "report.json", "f.png", "MANIFEST.json"))
        assert not _leftovers(tmp_path), f"step {step}: left {_leftovers(tmp_path)}"
        seen.update(texts)
        if texts == {"new"}:
            io.write_listed(tmp_path / "MANIFEST.json", "k", [(tmp_path / n, f"{n} old".encode())
                                                               for n in ("report.md", "report.json", "f.png")])

    _crash_at_each_step(tmp_path, setup, 'io.write_listed("MANIFEST.json", "k", files("new"))', check)
    assert seen == {"old", "new"}
    (tmp_path / "f.png").write_text("edited by hand")
    assert not io.listed_in(tmp_path / "MANIFEST.json", "k")(tmp_path / "f.png")
    assert not io.listed_in(tmp_path / "MANIFEST.json", "other kind")(tmp_path / "report.md")


def test_reproduce_refuses_a_users_file_before_the_run(tmp_path):
    from gentlegrasp_min.study.reproduce import Scale, reproduce

    tiny = Scale("tiny", grasps=1, train_epochs=1, train_minutes=0.1, table1_epochs=1, table1_minutes=0.05,
                 trials=1, baseline_trials=1, ood_trials=1, workers=1, seeds=1,
                 friction_hold_time=0.5)   # the files, not the claims
    (tmp_path / "report.md").write_text("my own notes")
    lines = []
    with pytest.raises(FileExistsError, match=r"report\.md exists and was not written by gentlegrasp_min .*--force"):
        reproduce(tmp_path, scale=tiny, progress=False, log=lines.append)
    assert lines == [] and (tmp_path / "report.md").read_text() == "my own notes"   # nothing ran
    (tmp_path / "report.md").unlink()
    (tmp_path / "notes.txt").write_text("untouched")
    reproduce(tmp_path, scale=tiny, progress=False, log=None)
    manifest = json.loads((tmp_path / "MANIFEST.json").read_text())
    assert {"report.md", "report.json", "table1_tac3d.md", "table1_tac3d.json", "fig7_online_tac3d.png",
            "dual_cnn_tac3d.pt", "dual_cnn_tac3d.json"} <= set(manifest["files"]) and "notes.txt" not in manifest["files"]
    first = (tmp_path / "report.json").read_text()
    reproduce(tmp_path, scale=tiny, progress=False, log=None)   # its own files: replaced
    assert json.loads((tmp_path / "report.json").read_text())["seed"] == json.loads(first)["seed"]
    assert (tmp_path / "notes.txt").read_text() == "untouched" and not _leftovers(tmp_path)
    (tmp_path / "table1_tac3d.md").write_text("edited after the run")   # changed since: not ours any more
    with pytest.raises(FileExistsError, match=r"table1_tac3d\.md exists"):
        reproduce(tmp_path, scale=tiny, progress=False, log=None)
    assert (tmp_path / "table1_tac3d.md").read_text() == "edited after the run"
    reproduce(tmp_path, scale=tiny, progress=False, log=None, force=True)
    assert (tmp_path / "table1_tac3d.md").read_text() != "edited after the run"   # --force: replaced
    assert io.listed_in(tmp_path / "MANIFEST.json", "gentlegrasp_min.study.reproduce")(tmp_path / "table1_tac3d.md")


def test_reproduce_and_table1_cli_refuse_before_the_run(tmp_path):
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "report.json").write_text('{"mine": 1}')
    r = _cli(tmp_path, "reproduce", "--fast", "--out", "out")
    assert r.returncode == 2 and "error: out/report.json exists" in r.stderr and "--force" in r.stderr, r.stderr
    assert "[1/6]" not in r.stdout and "Traceback" not in r.stderr
    (tmp_path / "t.md").write_text("my table")
    r = _cli(tmp_path, "table1", "--data", "missing.npz", "--out", "t")   # refused before the data is read
    assert r.returncode == 2 and "error: t.md exists" in r.stderr and "Traceback" not in r.stderr, r.stderr
    (tmp_path / "afile").write_text("x")
    r = _cli(tmp_path, "reproduce", "--fast", "--out", "afile")
    assert r.returncode == 2 and "is a file; reproduce writes a folder" in r.stderr, r.stderr


def test_table1_save_replaces_its_own_pair_and_refuses_a_users_file(tmp_path):
    from gentlegrasp_min.study.ablation import Table1

    table = Table1(rows=[], params={"n_frames": 0})
    md, js = table.save(tmp_path / "t")
    assert json.loads(js.read_text())["files"] == {"t.md": __import__("hashlib").sha256(md.read_bytes()).hexdigest()}
    table.save(tmp_path / "t")   # its own: replaced
    md.write_text("edited")
    with pytest.raises(FileExistsError, match=r"t\.md exists .* --force"):
        table.save(tmp_path / "t")
    assert md.read_text() == "edited"
    table.save(tmp_path / "t", force=True)
    assert md.read_text() != "edited"
