"""``grade``'s reports without running a kernel: formula-safe CSV cells, symbolic links and folders
reported unread, the CSV and summary as one save with the user's umask, what the review sees for
certain, and one ``error:`` line (exit 2) for a bad value of grade, check or lab."""

from __future__ import annotations

import csv
import io as _io
import os
import pytest

from gentlegrasp_min.cli import main
from gentlegrasp_min.course import grading
from gentlegrasp_min.course import notebooks as nbt

SOURCE = nbt.notebook_dir() / "00_overview.ipynb"


def _rows(text):
    return list(csv.DictReader(_io.StringIO(text)))


def test_csv_cells_that_look_like_formulas_are_text(tmp_path):
    grades = [grading.Graded(tmp_path / "=HYPERLINK(1).ipynb", reason="+1 -2"),
              grading.Graded(tmp_path / "@SUM(A1).ipynb", review=["-x"]), grading.Graded(tmp_path / "ann.ipynb")]
    rows = _rows(grading.to_csv(grades))
    assert rows[0]["student"] == "'=HYPERLINK(1)" and rows[0]["file"] == "'=HYPERLINK(1).ipynb"
    assert rows[0]["reason"] == "'+1 -2" and rows[1]["student"] == "'@SUM(A1)" and rows[1]["review"] == "'-x"
    assert rows[2]["student"] == "ann" and rows[2]["passed"] == "0"


def test_a_symlink_or_a_folder_named_like_a_notebook_gets_a_row_and_is_never_read(tmp_path, monkeypatch):
    secret = tmp_path / "secret.txt"
    secret.write_text("root:x:0:0:the grader's file")
    sub = tmp_path / "class"
    sub.mkdir()
    (sub / "eve.ipynb").symlink_to(secret)
    (sub / "bob.ipynb").symlink_to(SOURCE)   # the solution notebook
    (sub / "x.ipynb").mkdir()
    monkeypatch.setattr(grading, "_grade_in_worker", None)   # nothing may be graded (no worker started)
    grades = grading.grade_folder(sub, timeout=5, jobs=1, progress=None)
    by = {g.path.name: g for g in grades}
    assert sorted(by) == ["bob.ipynb", "eve.ipynb", "x.ipynb"]
    assert "symbolic link" in by["eve.ipynb"].reason and "the submission is a symbolic link" in by["eve.ipynb"].review
    assert "symbolic link" in by["bob.ipynb"].reason and by["bob.ipynb"].review
    assert "folder" in by["x.ipynb"].reason
    text = grading.to_csv(grades) + grading.summary_markdown(grades)
    assert "root:x" not in text and "x.ipynb" in text
    g = grading.grade_submission(sub / "eve.ipynb", timeout=5)   # what `check` runs: not read either
    assert "symbolic link" in g.reason and not g.exercises


@pytest.mark.slow   # reading notebooks imports nbformat (seconds)
def test_the_solution_notebook_submitted_as_it_is_is_flagged():
    review = grading.static_review(SOURCE, nbt.read(SOURCE))
    assert review and "BEGIN SOLUTION" in review[0]
    student = nbt.make_student_version(nbt.read(SOURCE), name=SOURCE.name)
    assert grading.static_review(SOURCE, student) == []


@pytest.mark.slow   # reading notebooks imports nbformat (seconds)
def test_the_graded_notebook_notes_the_checkers_identity_first_and_reports_it_last():
    solution = nbt.read(SOURCE)
    student = nbt.make_student_version(solution, name=SOURCE.name)
    graded, graders, _, _ = grading.build_graded_notebook(solution, student, name=SOURCE.name)
    index, nonce = graded.metadata["gentlegrasp_min_grader"]["identities"]
    assert "checker_identities()" in graded.cells[0].source and index == len(graded.cells) - 1
    assert nonce in graded.cells[-1].source and "_gg_report_" in graded.cells[-1].source
    assert graders and min(graders) > 0


def test_the_checkers_objects_replaced_through_computed_names_are_seen(monkeypatch):
    import gentlegrasp_min.course as pkg
    from gentlegrasp_min.course import exercises as ex

    before = ex.checker_identities()
    assert ex.changed_identities(before) == []
    mod = getattr(pkg, "exer" + "cises")
    monkeypatch.setattr(mod, "run_" + "checks", lambda e, obj: None)
    first = ex.get_exercise("00.minimum_grasp_force")
    monkeypatch.setattr(first, "checks", [])
    changed = ex.changed_identities(before)
    assert {"00.minimum_grasp_force.checks", "exercises.run_checks"} <= set(changed)
    assert not [c for c in changed if not c.startswith(("00.minimum_grasp_force.checks", "exercises.run_checks"))]


def test_an_answer_that_is_the_packages_reference_object_is_seen(monkeypatch):
    from gentlegrasp_min.course import exercises as ex
    from gentlegrasp_min.objects import grasp

    shown = []
    monkeypatch.setattr("IPython.display.display", lambda obj, raw=False: shown.append(obj))
    ex.record_check("00.minimum_grasp_force", lambda: grasp.minimum_grasp_force, "n1")
    ex.record_check("00.minimum_grasp_force", lambda: (lambda m, mu: grasp.minimum_grasp_force(m, mu)), "n2")
    assert [s[ex.GRADE_MIME]["is_reference"] for s in shown] == [True, False]
    assert shown[0][ex.GRADE_MIME]["report"]["passed"]


def test_grades_csv_and_summary_are_one_save_with_the_users_umask(tmp_path, monkeypatch, capsys):
    """A kill at any step of the write leaves the old pair or the new one (the next grade completes a
    pair killed while moving into place); the files are not 0600."""
    folder = tmp_path / "class"
    folder.mkdir()
    out = tmp_path / "grades.csv"
    version = ["old"]
    monkeypatch.setattr(grading, "grade_folder",
                        lambda *a, **k: [grading.Graded(folder / f"{version[0]}.ipynb", reason=version[0])])
    old_mask = os.umask(0o022)
    try:
        assert grading.main_grade(folder, out, force=True) == 0
    finally:
        os.umask(old_mask)
    assert out.stat().st_mode & 0o777 == 0o644 and out.with_suffix(".md").stat().st_mode & 0o777 == 0o644
    real = os.replace
    seen = set()
    for step in range(1, 12):
        calls = [0]

        def replace(*a, **k):
            calls[0] += 1
            if calls[0] == step:
                raise KeyboardInterrupt("killed")
            return real(*a, **k)

        version[0] = "new"
        monkeypatch.setattr(os, "replace", replace)
        try:
            grading.main_grade(folder, out, force=True)
            finished = True
        except KeyboardInterrupt:
            finished = False
        monkeypatch.setattr(os, "replace", real)
        grading.recover(out.with_suffix(".md"), [out])   # what the next grade does first
        in_csv = _rows(out.read_text())[0]["reason"]
        in_md = "new" if "`new.ipynb`" in out.with_suffix(".md").read_text() else "old"
        assert in_csv == in_md, f"step {step}: a {in_csv} CSV beside an {in_md} summary"
        assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]
        seen.add(in_csv)
        if finished:
            break
        version[0] = "old"
        grading.main_grade(folder, out, force=True)
    assert seen == {"old", "new"}
    capsys.readouterr()


@pytest.mark.parametrize("argv, match", [
    (["grade", "{tmp}", "--timeout", "-1"], "--timeout must be a number of seconds > 0, got -1"),
    (["grade", "{tmp}", "--timeout", "nan"], "--timeout must be a number of seconds > 0, got nan"),
    (["grade", "{tmp}", "--jobs", "0"], "--jobs must be an integer >= 1, got 0"),
    (["grade", "{tmp}/missing"], "SUBMISSIONS must be a folder of notebooks, got"),
    (["check", "{tmp}/missing.ipynb"], "no such notebook"),
    (["check", "{tmp}/a.ipynb", "--timeout", "-1"], "--timeout must be a number of seconds > 0, got -1"),
    (["lab", "--port", "99999"], "--port must be in 1..65535, got 99999"),
])
def test_bad_values_of_grade_check_and_lab_are_one_error_line(tmp_path, capsys, argv, match):
    (tmp_path / "a.ipynb").write_text("{}")
    status = main([a.replace("{tmp}", str(tmp_path)) for a in argv])
    err = capsys.readouterr().err
    assert status == 2 and err.startswith("error: ") and match in err and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1

