"""Fixtures of the course tests: one pool for the runs of the course notebooks (notebook_pool.py)."""

from __future__ import annotations

import os

import pytest

from notebook_pool import NotebookRuns, job_of


@pytest.fixture(scope="session")
def notebook_runs(request, tmp_path_factory):
    """The shared pool of the session's notebook runs, caching where tests/conftest.py's
    ``_private_cache`` points every test."""
    jobs = dict.fromkeys(job for job in map(job_of, request.session.items) if job is not None)
    cache = os.environ.get("GENTLEGRASP_CACHE")
    if cache is None or os.environ.get("GENTLEGRASP_TEST_CACHE"):
        cache = tmp_path_factory.getbasetemp() / "gentlegrasp-cache"
        cache.mkdir(exist_ok=True)
    runs = NotebookRuns(list(jobs), not request.config.getoption("--full"), str(cache),
                        tmp_path_factory.mktemp("notebook-runs"))
    yield runs
    runs.pool.shutdown(wait=True, cancel_futures=True)
