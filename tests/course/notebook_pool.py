"""The notebook runs of test_notebooks.py and test_student_versions.py, executed two at a time by one
pool of processes (each run is still one test with its own assertions); a module of its own so that the
pool's spawned processes can import ``_execute``."""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os
import pickle
import traceback
from pathlib import Path

from gentlegrasp_min.plotstyle import AUDIT_ENV

#: the IPython startup file that installs the figure audit in a kernel (tests/course/test_notebooks.py)
AUDIT_STARTUP = "from gentlegrasp_min.plotstyle import _install_from_environment\n_install_from_environment()\n"
#: kernels at a time; the test process only waits while they run
WORKERS = 2


def audit_environment(folder) -> dict[str, str]:
    """IPYTHONDIR with the audit's startup file, and the audit's report file, both in ``folder``."""
    startup = folder / "ipython" / "profile_default" / "startup"
    startup.mkdir(parents=True)
    (startup / "00-figure-audit.py").write_text(AUDIT_STARTUP)
    return {"IPYTHONDIR": str(folder / "ipython"), AUDIT_ENV: str(folder / "figures.jsonl")}


def _execute(kind: str, name: str, fast: bool, env: dict):
    """In a pool process: run notebook ``name`` (in notebooks/ or a path; ``kind`` "master": as it is;
    "student": its student version, errors allowed) with ``env`` set (None: unset); returns
    (notebook, None) or (None, the exception)."""
    from gentlegrasp_min.course import notebooks as nbt

    saved = {k: os.environ.get(k) for k in env}
    for k, v in env.items():
        os.environ.pop(k, None) if v is None else os.environ.__setitem__(k, v)
    try:
        path = nbt.notebook_dir() / name
        if kind == "master":
            return nbt.run_notebook(path, fast=fast), None
        student = nbt.make_student_version(nbt.read(path), name=path.name)
        return nbt.run_notebook(student, fast=fast, allow_errors=True, cwd=path.parent), None
    except BaseException as exc:   # handed to the test that asked for this run
        try:
            pickle.dumps(exc)
        except Exception:
            exc = RuntimeError(f"{kind} run of {name}: {''.join(traceback.format_exception(exc))}")
        return None, exc
    finally:
        for k, v in saved.items():
            os.environ.pop(k, None) if v is None else os.environ.__setitem__(k, v)


def job_of(item) -> tuple[str, str] | None:
    """(kind, notebook) of a test that runs a whole course notebook, else None."""
    from gentlegrasp_min.course import notebooks as nbt

    file = item.path.name
    if file == "test_notebooks.py" and item.name.startswith("test_0"):
        stem = item.name[len("test_"):]
        return ("master", stem + ".ipynb") if (nbt.notebook_dir() / f"{stem}.ipynb").exists() else None
    if file == "test_student_versions.py" and item.name.startswith("test_student_version_runs_with_only"):
        return "student", item.callspec.id + ".ipynb"
    return None


class NotebookRuns:
    """Every selected notebook run, submitted at once to a pool of WORKERS processes; ``result``
    waits for one and returns the executed notebook (or raises what its run raised)."""

    def __init__(self, jobs, fast: bool, cache: str, folder):
        self.fast, self.folder, self.cache = fast, folder, cache
        ctx = multiprocessing.get_context("spawn")   # no fork of this process's threads
        self.pool = concurrent.futures.ProcessPoolExecutor(max(1, min(WORKERS, len(jobs))), mp_context=ctx)
        self.futures = {}
        self.audit = {}
        for job in jobs:
            self._submit(job)

    def _submit(self, job):
        kind, name = job
        env = {"GENTLEGRASP_CACHE": self.cache, "IPYTHONDIR": None, AUDIT_ENV: None}
        if kind == "master":   # with the figure audit, fast unless --full
            folder = self.folder / f"{len(self.futures)}-{Path(name).name}"
            folder.mkdir()
            self.audit[job] = audit_environment(folder)
            env.update(self.audit[job])
        self.futures[job] = self.pool.submit(_execute, kind, name, self.fast or kind == "student", env)

    def result(self, kind: str, name: str):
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
