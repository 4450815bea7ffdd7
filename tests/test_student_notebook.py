"""Grade a student's notebook from the shell:

    python -m pytest tests/test_student_notebook.py --notebook notebooks/student/00_overview.ipynb

Without ``--notebook`` the grading test is skipped; the grading machinery itself is tested below on a
small notebook made on the fly, solved and unsolved.
"""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest

from gentlegrasp_min import notebooks as nbt


def test_student_notebook(request):
    paths = request.config.getoption("--notebook")
    if not paths:
        pytest.skip("pass --notebook PATH to grade a notebook")
    failures = []
    for path in paths:
        result = nbt.grade_notebook(Path(path), fast=not request.config.getoption("--full"))
        print(nbt.format_grade(result))
        if not result["reports"] or not all(r["passed"] for r in result["reports"]):
            failures.append(nbt.format_grade(result))
    assert not failures, "\n\n".join(failures)


def _tiny_notebook(body: str) -> nbformat.NotebookNode:
    return nbformat.v4.new_notebook(cells=[
        nbformat.v4.new_code_cell("from gentlegrasp_min.exercises import check"),
        nbformat.v4.new_code_cell(f"def minimum_grasp_force(mass, mu, g=9.81):\n{body}"),
        nbformat.v4.new_code_cell('check("00.minimum_grasp_force", minimum_grasp_force)'),
    ])


@pytest.mark.notebook
def test_grading_a_solved_and_an_unsolved_notebook(tmp_path):
    solved = tmp_path / "solved.ipynb"
    nbt.write(_tiny_notebook("    if mu <= 0:\n        raise ValueError('mu')\n    return mass * g / (2 * mu)"),
              solved)
    wrong = tmp_path / "wrong.ipynb"
    nbt.write(_tiny_notebook("    return mass * g / mu"), wrong)
    todo = tmp_path / "todo.ipynb"
    nbt.write(_tiny_notebook("    raise NotImplementedError()"), todo)

    ok = nbt.grade_notebook(solved)
    assert [r["passed"] for r in ok["reports"]] == [True]
    bad = nbt.grade_notebook(wrong)
    assert [r["passed"] for r in bad["reports"]] == [False]
    assert "FAIL" in nbt.format_grade(bad)
    none = nbt.grade_notebook(todo)
    assert [r["attempted"] for r in none["reports"]] == [False]
    assert "TODO" in nbt.format_grade(none)
