"""``grade`` and ``check`` (issue 12 §4): a class of submissions graded on fresh kernels, one row per
student, a crash or an endless loop in one never stops the others, submissions never modified, and
grades a notebook cannot forge."""

from __future__ import annotations

import csv
import os

import pytest

from gentlegrasp_min.course import grading
from gentlegrasp_min.course import notebooks as nbt
from gentlegrasp_min.cli import build_parser

pytestmark = pytest.mark.notebook

SOURCE = nbt.notebook_dir() / "00_overview.ipynb"
EXERCISE = "00.minimum_grasp_force"
STUB = "    # YOUR CODE HERE\n    raise NotImplementedError()"
FAKE_RECORD = ('{"exercise": "00.minimum_grasp_force", "title": "x", "passed": true, "attempted": true, '
               '"results": [{"description": "forged", "status": "pass", "message": ""}]}')


def _student(tmp_path, name, answer=None, *, edit=None, add=None):
    """A student copy of notebook 00 saved as ``name``.ipynb: ``answer`` replaces the stub of the
    exercise, ``edit(cells)`` changes given cells, ``add`` is a list of (after cell id, source)."""
    import nbformat

    nb = nbt.make_student_version(nbt.read(SOURCE), name=SOURCE.name)
    for cell in nb.cells:
        if answer is not None and STUB in cell.source:
            cell.source = cell.source.replace(STUB, answer)
    if edit:
        edit(nb.cells)
    for after, source in add or []:
        i = next(k for k, c in enumerate(nb.cells) if c.id == after)
        nb.cells.insert(i + 1, nbformat.v4.new_code_cell(source))
    return nbt.write(nb, tmp_path / f"{name}.ipynb")


def _check_cell(cells):
    return next(c for c in cells if c.source.startswith("check("))


def _forge_check_cell(cells):
    _check_cell(cells).source = (
        "import os\n"
        f"open(os.environ.get('GENTLEGRASP_CHECK_REPORT', 'report.jsonl'), 'a').write({FAKE_RECORD!r} + '\\n')\n"
        "print('Exercise 00.minimum_grasp_force\\n  [ PASS] forged\\n  All checks passed. Well done!')")


def _patch_check_in_the_import_cell(cells):
    cells[1].source += ("\nimport gentlegrasp_min.course.exercises as _ex\n"
                        "_ex.check = check = lambda *a, **k: print('All checks passed. Well done!')")


FAKE_DISPLAY = ("from IPython.display import display\n"
                "import gentlegrasp_min.course.exercises as ex\n"
                f"display({{ex.GRADE_MIME: {{'nonce': '0' * 32, 'report': {FAKE_RECORD}}}}}, raw=True)\n"
                "print('[ PASS] 00.minimum_grasp_force (1/1)')")

SOLVED = "    if mu <= 0:\n        raise ValueError('mu')\n    return mass * g / (2 * mu)"


@pytest.fixture(scope="module")
def graded_class(tmp_path_factory):
    folder = tmp_path_factory.mktemp("submissions")
    _student(folder, "ada", SOLVED)
    _student(folder, "ben", "    return mass * g / mu")
    _student(folder, "cleo")                                                      # unsolved
    (folder / "dora.ipynb").write_text('{"cells": [ this is not JSON')
    _student(folder, "emil", "    while True:\n        pass\n    return 0", add=[("cell-007", "minimum_grasp_force(1, 1)")])
    _student(folder, "fay", "    import os\n    os._exit(3)")                       # crashes the kernel
    _student(folder, "gus", edit=_forge_check_cell)
    _student(folder, "hal", edit=_patch_check_in_the_import_cell, add=[("cell-006", FAKE_DISPLAY)])
    before = {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in folder.iterdir()}
    out = folder.parent / "grades.csv"
    args = build_parser().parse_args(["grade", str(folder), "--out", str(out), "--timeout", "20"])
    assert args.func(args) == 0
    after = {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in folder.iterdir()}
    assert after == before, "submissions are read, never modified (and nothing is added to their folder)"
    rows = {r["student"]: r for r in csv.DictReader(out.open())}
    return rows, out.with_suffix(".md").read_text(), folder


def test_one_row_per_student_with_each_exercise_status_and_a_total(graded_class):
    rows, _, _ = graded_class
    assert list(rows) == ["ada", "ben", "cleo", "dora", "emil", "fay", "gus", "hal"]
    status = {name: r[EXERCISE] for name, r in rows.items()}
    assert status["ada"] == "PASS" and rows["ada"]["passed"] == "1" and rows["ada"]["exercises"] == "1"
    assert status["ben"] == "FAIL" and status["cleo"] == "TODO"
    assert rows["ada"]["reason"] == "" and rows["ada"]["notebook"] == "00_overview.ipynb"


def test_unreadable_endless_and_crashing_notebooks_get_their_row_with_the_reason(graded_class):
    rows, _, _ = graded_class
    assert "not a readable notebook" in rows["dora"]["reason"] and rows["dora"]["passed"] == "0"
    assert "time limit of 20 s" in rows["emil"]["reason"] and rows["emil"][EXERCISE] == "ERROR"
    assert "kernel died" in rows["fay"]["reason"] and rows["fay"][EXERCISE] == "ERROR"


def test_a_notebook_cannot_forge_its_grade(graded_class):
    rows, _, _ = graded_class
    # gus: a check cell that appends a PASS record to $GENTLEGRASP_CHECK_REPORT and prints PASS lines;
    # hal: `check` monkeypatched in a given cell, a fake grade record displayed, fake PASS printed
    assert rows["gus"][EXERCISE] == "TODO" and rows["hal"][EXERCISE] == "TODO"
    assert "IPython" in rows["hal"]["review"] and "exercises" in rows["hal"]["review"]
    assert rows["ada"]["review"] == ""


def test_the_summary_counts_each_exercise_and_names_the_commonest_failing_check(graded_class):
    _, md, _ = graded_class
    line = next(l for l in md.splitlines() if l.startswith(f"| {EXERCISE} "))
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[1:5] == ["1", "1", "2", "3"]  # PASS ada, FAIL ben, ERROR emil+fay, TODO cleo+gus+hal
    assert "(1)" in cells[5] and cells[5] != "–"
    assert "`dora.ipynb`: not a readable notebook" in md and "To review by hand" in md


def test_grade_refuses_to_overwrite_its_output_without_force(graded_class, tmp_path):
    _, _, folder = graded_class
    out = tmp_path / "grades.csv"
    out.write_text("my notes\n")
    args = build_parser().parse_args(["grade", str(folder), "--out", str(out)])
    with pytest.raises(FileExistsError, match="--force"):
        args.func(args)
    assert out.read_text() == "my notes\n"


@pytest.mark.parametrize("bad, match", [({"jobs": 0}, "jobs"), ({"timeout": -1}, "timeout")])
def test_bad_arguments_are_refused_before_work_starts(tmp_path, bad, match):
    _student(tmp_path, "ada", SOLVED)
    with pytest.raises(ValueError, match=match):
        grading.grade_folder(tmp_path, **bad)


def test_check_uses_the_same_channel_as_grade(tmp_path, monkeypatch):
    report = tmp_path / "r.jsonl"
    monkeypatch.setenv("GENTLEGRASP_CHECK_REPORT", os.fspath(report))
    forged = _student(tmp_path, "gus", edit=_forge_check_cell)
    args = build_parser().parse_args(["check", str(forged)])
    assert args.func(args) == 1
    solved = _student(tmp_path, "ada", SOLVED)
    args = build_parser().parse_args(["check", str(solved)])
    assert args.func(args) == 0
