"""The student versions: generated deterministically, no solution leaks, and they still run."""

from __future__ import annotations

import nbformat
import pytest

from gentlegrasp_min.course import notebooks as nbt

NOTEBOOKS = nbt.course_notebooks()
IDS = [p.stem for p in NOTEBOOKS]


def test_there_are_course_notebooks():
    assert NOTEBOOKS, "no numbered notebooks found in notebooks/"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_committed_without_outputs(path):
    assert nbt.output_problems(nbt.read(path)) == [], f"{path.name}: strip outputs before committing"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_every_notebook_has_an_exercise_with_a_check(path):
    nb = nbt.read(path)
    sources = [c.source for c in nb.cells if c.cell_type == "code"]
    n_solutions = sum(s.count(nbt.BEGIN) for s in sources)
    n_checks = sum(s.count("check(") for s in sources)
    assert n_solutions >= 1, f"{path.name} has no exercise"
    assert n_checks >= 1, f"{path.name} has no check cell"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_student_version_hides_every_solution(path):
    master = nbt.read(path)
    student = nbt.make_student_version(master, name=path.name)
    text = "\n".join(c.source for c in student.cells)
    assert nbt.BEGIN not in text and nbt.END not in text
    student_lines = {line.strip() for line in text.splitlines()}
    leaked = [line for line in nbt.solution_lines(master) if line in student_lines]
    assert leaked == [], f"solution lines leak into the student copy of {path.name}: {leaked}"
    assert text.count("raise NotImplementedError()") >= 1
    assert nbt.output_problems(student) == []


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_student_version_is_deterministic(path, tmp_path):
    a = nbt.generate_student_notebooks(tmp_path / "a", [path])[0].read_bytes()
    b = nbt.generate_student_notebooks(tmp_path / "b", [path])[0].read_bytes()
    assert a == b


@pytest.mark.notebook
@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_student_version_runs_with_only_not_implemented(path, notebook_runs):
    # run by the session's pool (tests/notebook_pool.py): make_student_version, then run_notebook
    # with fast=True, allow_errors=True, cwd=path.parent
    nb = notebook_runs.result("student", path.name)
    unexpected = [e for e in nbt.cell_errors(nb) if e.ename != "NotImplementedError"]
    assert unexpected == [], "\n".join(f"cell {e.cell_index}: {e.ename}: {e.evalue}" for e in unexpected)
    # every check cell reported the exercise as not attempted rather than crashing
    outputs = "".join(o.get("text", "") for c in nb.cells for o in c.get("outputs", []))
    assert "Not attempted yet" in outputs


def test_strip_solutions_keeps_indentation_and_rejects_broken_markers():
    cell = nbformat.v4.new_code_cell("def f(x):\n    '''doc'''\n    ### BEGIN SOLUTION\n    return 2 * x\n"
                                     "    ### END SOLUTION\n")
    nb = nbformat.v4.new_notebook(cells=[cell])
    student = nbt.make_student_version(nb)
    assert student.cells[0].source == ("def f(x):\n    '''doc'''\n    # YOUR CODE HERE\n"
                                       "    raise NotImplementedError()")
    bad = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("### BEGIN SOLUTION\nx = 1\n")])
    with pytest.raises(ValueError, match="never closed"):
        nbt.make_student_version(bad)
    bad = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("x = 1\n### END SOLUTION\n")])
    with pytest.raises(ValueError, match="without"):
        nbt.make_student_version(bad)


def test_markdown_answers_are_stripped_too():
    cell = nbformat.v4.new_markdown_cell("Why?\n### BEGIN SOLUTION\nBecause.\n### END SOLUTION")
    student = nbt.make_student_version(nbformat.v4.new_notebook(cells=[cell]))
    assert student.cells[0].source == "Why?\n" + nbt.MARKDOWN_STUB


def test_percent_round_trip():
    text = "# %% [markdown]\n# # Title\n#\n# Some *prose*.\n\n# %%\nx = 1\nprint(x)\n"
    nb = nbt.from_percent(text)
    assert [c.cell_type for c in nb.cells] == ["markdown", "code"]
    assert nb.cells[0].source == "# Title\n\nSome *prose*."
    assert nbt.from_percent(nbt.to_percent(nb)).cells[1].source == "x = 1\nprint(x)"


def test_clean_strips_outputs():
    cell = nbformat.v4.new_code_cell("1 + 1")
    cell.outputs = [nbformat.v4.new_output("execute_result", {"text/plain": "2"}, execution_count=1)]
    cell.execution_count = 1
    nb = nbformat.v4.new_notebook(cells=[cell])
    assert nbt.output_problems(nb)
    assert nbt.output_problems(nbt.clean(nb)) == []
