"""Grade a student's notebook from the shell:

    python -m pytest tests/course/test_student_notebook.py --notebook notebooks/student/00_overview.ipynb

Without ``--notebook`` the grading test is skipped.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from gentlegrasp_min.course import grading


def test_student_notebook(request):
    paths = request.config.getoption("--notebook")
    if not paths:
        pytest.skip("pass --notebook PATH to grade a notebook")
    failures = []
    for path in paths:
        result = grading.grade_notebook(Path(path), fast=not request.config.getoption("--full"))
        print(grading.format_grade(result))
        if not result["reports"] or not all(r["passed"] for r in result["reports"]):
            failures.append(grading.format_grade(result))
    assert not failures, "\n\n".join(failures)


# The grading machinery itself (solved, wrong, unsolved, corrupt, endless, crashing and forging
# notebooks) is tested in tests/course/test_grading.py.
