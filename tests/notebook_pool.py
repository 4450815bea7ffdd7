"""The whole-notebook runs of tests/course/test_notebooks.py and test_student_versions.py, started when
the session starts and executed beside the other tests (one at a time, two once a test waits for one);
each run is still its own test with its own assertions.  Run as a script, it executes one job."""

from __future__ import annotations

import concurrent.futures
import os
import pickle
import subprocess
import sys
import threading
import traceback
from pathlib import Path

from gentlegrasp_min.plotstyle import AUDIT_ENV

ROOT = Path(__file__).resolve().parents[1]
#: the IPython startup file that installs the figure audit in a kernel (tests/course/test_notebooks.py)
AUDIT_STARTUP = "from gentlegrasp_min.plotstyle import _install_from_environment\n_install_from_environment()\n"
#: runs at a time while the other tests run, and once a test waits for a run
BESIDE, WAITING = 1, 2


def audit_environment(folder: Path) -> dict[str, str]:
    """IPYTHONDIR with the audit's startup file, and the audit's report file, both in ``folder``."""
    startup = folder / "ipython" / "profile_default" / "startup"
    startup.mkdir(parents=True)
    (startup / "00-figure-audit.py").write_text(AUDIT_STARTUP)
    return {"IPYTHONDIR": str(folder / "ipython"), AUDIT_ENV: str(folder / "figures.jsonl")}


def execute(kind: str, name: str, fast: bool):
    """Run notebook ``name`` (in notebooks/, or a path): ``kind`` "master" as it is, "student" its
    student version with errors allowed (tests/course/test_student_versions.py)."""
    from gentlegrasp_min.course import notebooks as nbt

    path = nbt.notebook_dir() / name
    if kind == "master":
        return nbt.run_notebook(path, fast=fast)
    student = nbt.make_student_version(nbt.read(path), name=path.name)
    return nbt.run_notebook(student, fast=fast, allow_errors=True, cwd=path.parent)


def job_of(item) -> tuple[str, str] | None:
    """(kind, notebook) of a test that runs a whole course notebook, else None."""
    file = item.path.name
    if file == "test_notebooks.py" and item.name.startswith("test_0"):
        name = item.name[len("test_"):] + ".ipynb"
        return ("master", name) if (ROOT / "notebooks" / name).exists() else None
    if file == "test_student_versions.py" and item.name.startswith("test_student_version_runs_with_only"):
        return "student", item.callspec.id + ".ipynb"
    return None


class NotebookRuns:
    """Every selected notebook run, each in its own process (not a multiprocessing child, which the
    fault tests would count); ``result`` waits for one and returns the executed notebook, or raises
    what its run raised."""

    def __init__(self, jobs, fast: bool, env: dict[str, str], folder: Path):
        self.fast, self.env, self.folder = fast, env, folder
        self.slots = threading.Semaphore(BESIDE)
        self.waiting = False
        self.pool = concurrent.futures.ThreadPoolExecutor(WAITING, thread_name_prefix="notebook-run")
        self.futures, self.audit, self.procs = {}, {}, set()
        for job in jobs:
            self._submit(job)

    def _submit(self, job):
        kind, name = job
        folder = self.folder / f"{len(self.futures)}-{kind}-{Path(name).name}"
        folder.mkdir()
        env = {**self.env}
        if kind == "master":   # with the figure audit, fast unless --full
            self.audit[job] = audit_environment(folder)
            env.update(self.audit[job])
        self.futures[job] = self.pool.submit(self._run, kind, name, self.fast or kind == "student", env, folder)

    def _run(self, kind, name, fast, env, folder):
        with self.slots:
            (folder / "job.pkl").write_bytes(pickle.dumps((kind, name, fast)))
            with open(folder / "stderr.txt", "w") as err:
                proc = subprocess.Popen([sys.executable, __file__, str(folder)], env=env, cwd=ROOT,
                                        stdout=err, stderr=subprocess.STDOUT)
                self.procs.add(proc)
                proc.wait()
                self.procs.discard(proc)
        if not (folder / "result.pkl").exists():
            raise RuntimeError(f"the {kind} run of {name} ended with exit code {proc.returncode}:\n"
                               + (folder / "stderr.txt").read_text()[-3000:])
        return pickle.loads((folder / "result.pkl").read_bytes())

    def result(self, kind: str, name: str):
        if not self.waiting:   # the rest of the suite is done: both cores for the runs
            self.waiting = True
            for _ in range(WAITING - BESIDE):
                self.slots.release()
        job = (kind, name)
        if job not in self.futures:
            self._submit(job)
        nb, exc = self.futures[job].result()
        if exc is not None:
            raise exc
        return nb

    def report(self, name: str) -> Path:
        """The figure audit's report file of the master run of ``name``."""
        return Path(self.audit[("master", name)][AUDIT_ENV])

    def close(self):
        self.pool.shutdown(wait=False, cancel_futures=True)
        for proc in list(self.procs):
            proc.kill()


def _main(folder: Path) -> None:
    kind, name, fast = pickle.loads((folder / "job.pkl").read_bytes())
    try:
        out = execute(kind, name, fast), None
    except Exception as exc:   # handed to the test that asked for this run
        try:
            pickle.dumps(exc)
        except Exception:
            exc = RuntimeError(f"the {kind} run of {name}: {''.join(traceback.format_exception(exc))}")
        out = None, exc
    (folder / "result.tmp").write_bytes(pickle.dumps(out))
    os.replace(folder / "result.tmp", folder / "result.pkl")


if __name__ == "__main__":
    _main(Path(sys.argv[1]))
