"""Every exercise check passes on the package's reference solution (the same assertions grade students)."""

from __future__ import annotations

import re

import pytest

from gentlegrasp_min.course import exercises as ex
from gentlegrasp_min.course import notebooks as nbt

EXERCISES = ex.all_exercises()


@pytest.mark.parametrize("exercise_id", sorted(EXERCISES))
def test_reference_passes_every_check(exercise_id):
    exercise = EXERCISES[exercise_id]
    assert exercise.checks, f"{exercise_id} has no checks"
    report = ex.run_checks(exercise, exercise.reference_object())
    assert report.passed, str(report)


def test_a_wrong_answer_fails_and_an_unfinished_one_is_todo():
    wrong = ex.run_checks(EXERCISES["00.minimum_grasp_force"], lambda m, mu, g=9.81: m * g / mu)
    assert not wrong.passed and wrong.attempted
    assert any("half the weight" in r.message for r in wrong.results)

    def todo(m, mu, g=9.81):
        raise NotImplementedError

    unfinished = ex.run_checks(EXERCISES["00.minimum_grasp_force"], todo)
    assert not unfinished.attempted and "Not attempted yet" in str(unfinished)


def test_a_crashing_answer_is_reported_not_raised():
    report = ex.run_checks(EXERCISES["00.minimum_grasp_force"], lambda m, mu, g=9.81: 1 / 0)
    assert report.results[0].status == ex.ERROR and not report.passed
    assert "ZeroDivisionError" in report.results[0].message


def test_check_prints_and_writes_no_report_a_grader_would_trust(tmp_path, monkeypatch, capsys):
    from gentlegrasp_min.objects.grasp import minimum_grasp_force

    path = tmp_path / "r.jsonl"
    monkeypatch.setenv("GENTLEGRASP_CHECK_REPORT", str(path))
    report = ex.check("00.minimum_grasp_force", minimum_grasp_force)
    assert report.passed and "All checks passed" in capsys.readouterr().out
    assert not path.exists()  # grading re-runs the checks itself (tests/course/test_grading.py)


def test_unknown_exercise_names_the_known_ones():
    with pytest.raises(KeyError, match="00.minimum_grasp_force"):
        ex.get_exercise("99.nope")


def test_every_check_cell_in_the_notebooks_names_a_registered_exercise():
    used = set()
    for path in nbt.course_notebooks():
        for cell in nbt.read(path).cells:
            used |= set(re.findall(r"check\(\s*[\"']([0-9]{2}\.[A-Za-z0-9_]+)[\"']", cell.source))
    assert used, "no check() calls found in the notebooks"
    assert used <= set(EXERCISES), f"unregistered exercise ids: {sorted(used - set(EXERCISES))}"
