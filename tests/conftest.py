"""Test-suite set-up: fast mode, Agg, no progress bars, a private cache folder, and the course
notebooks' runs started at the session's start (notebook_pool.py), their tests last."""

from __future__ import annotations

import os

os.environ.setdefault("GENTLEGRASP_FAST", "1")
os.environ["MPLBACKEND"] = "Agg"
os.environ.setdefault("TQDM_DISABLE", "1")

import matplotlib  # noqa: E402

matplotlib.use("Agg")

import pytest  # noqa: E402

from notebook_pool import AUDIT_ENV, ROOT, NotebookRuns, job_of  # noqa: E402


def pytest_addoption(parser):
    parser.addoption("--notebook", action="append", default=[], metavar="PATH",
                     help="grade this (student's) notebook in tests/course/test_student_notebook.py; repeatable")
    parser.addoption("--full", action="store_true", default=False,
                     help="run notebooks at full size instead of fast mode")


def pytest_collection_modifyitems(session, config, items):
    """The notebook tests last: first those that wait for a run of notebook_pool.py (started beside the
    rest of the suite), then the ones that start kernels of their own (grading, the lab, the browser)."""
    def rank(item):
        if item.get_closest_marker("notebook") is None:
            return 0
        return 1 if item.path.name in ("test_notebooks.py", "test_student_versions.py") else 2

    items.sort(key=rank)   # a stable sort: the order within each group is kept


def _suite_cache(tmp_path_factory) -> str | None:
    """The cache folder of every test (``_private_cache``), None where it is the user's own."""
    if "GENTLEGRASP_CACHE" not in os.environ or os.environ.get("GENTLEGRASP_TEST_CACHE"):
        cache = tmp_path_factory.getbasetemp() / "gentlegrasp-cache"
        cache.mkdir(exist_ok=True)
        return str(cache)
    return None


@pytest.fixture(scope="session", autouse=True)
def notebook_runs(request, tmp_path_factory):
    """The session's runs of whole course notebooks (notebook_pool.py), started before the first test
    when any is selected; fast mode unless --full (the student versions always fast)."""
    jobs = dict.fromkeys(job for job in map(job_of, request.session.items) if job is not None)
    if not jobs:
        yield None
        return
    env = {k: v for k, v in os.environ.items() if k not in ("IPYTHONDIR", AUDIT_ENV)}
    cache = _suite_cache(tmp_path_factory)
    if cache:
        env.update(GENTLEGRASP_CACHE=cache, GENTLEGRASP_TEST_CACHE="1")
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    runs = NotebookRuns(list(jobs), not request.config.getoption("--full"), env,
                        tmp_path_factory.mktemp("notebook-runs"))
    yield runs
    runs.close()


@pytest.fixture(autouse=True)
def _private_cache(tmp_path_factory, monkeypatch):
    """Every test caches into one session-wide temporary folder, never the user's home."""
    cache = _suite_cache(tmp_path_factory)
    if cache:
        monkeypatch.setenv("GENTLEGRASP_CACHE", cache)
        monkeypatch.setenv("GENTLEGRASP_TEST_CACHE", "1")


@pytest.fixture
def fresh_cache(tmp_path, monkeypatch):
    """An empty cache folder for this test alone, and no force maps memoised in this process."""
    from gentlegrasp_min.fem import clear_memo

    monkeypatch.setenv("GENTLEGRASP_CACHE", str(tmp_path / "cache"))
    clear_memo()
    yield tmp_path / "cache"
    clear_memo()


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import matplotlib.pyplot as plt

    plt.close("all")
