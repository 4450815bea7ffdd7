"""Student copies never destroy a student's work (issue 12 §1): ``prepare`` and ``student`` leave a
changed notebook alone and say so; ``--force`` replaces it only after a timestamped backup."""

from __future__ import annotations

import json

import nbformat
import pytest

from gentlegrasp_min.course import notebooks as nbt
from gentlegrasp_min.cli import build_parser

SOURCE = nbt.notebook_dir() / "00_overview.ipynb"
STUB = "raise NotImplementedError()"
ANSWER = "    return mass * g / (2.0 * mu)"


def _save_like_jupyterlab(nb: nbformat.NotebookNode, path, *, solve: bool) -> None:
    """What a student's notebook looks like after working in JupyterLab and saving: outputs, execution
    counts, cell execution metadata, a fuller kernel description, sources as lists of lines."""
    for n, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            if solve and STUB in cell.source:
                cell.source = cell.source.replace("# YOUR CODE HERE\n    " + STUB, ANSWER)
            cell.execution_count = n + 1
            cell.outputs = [nbformat.v4.new_output("stream", name="stdout", text=f"ran cell {n}\n")]
            cell.metadata["execution"] = {"iopub.status.idle": "2026-12-16T10:00:00.000Z"}
    nb.metadata["language_info"] = {"name": "python", "version": "3.11.2", "file_extension": ".py"}
    path.write_text(nbformat.writes(nb) + "\n")  # JupyterLab's format: indent 1, sources as line lists


def _actions(copies):
    return [c.action for c in copies]


def test_a_solved_notebook_survives_two_prepares_and_force_keeps_a_backup(tmp_path):
    (first,) = nbt.update_student_notebooks(tmp_path, [SOURCE])
    assert first.action == "written"
    _save_like_jupyterlab(nbt.read(first.path), first.path, solve=True)
    solved = first.path.read_bytes()
    assert ANSWER.encode() in solved

    for _ in range(2):
        (again,) = nbt.update_student_notebooks(tmp_path, [SOURCE])
        assert again.action == "kept" and "edited since it was generated" in again.reason
        assert first.path.read_bytes() == solved

    (forced,) = nbt.update_student_notebooks(tmp_path, [SOURCE], force=True)
    assert forced.action == "replaced" and forced.backup is not None
    assert forced.backup.parent == tmp_path / "backups" and forced.backup.name.startswith("00_overview-")
    assert forced.backup.read_bytes() == solved
    fresh = nbt.read(first.path)
    assert nbt.content_hash(fresh) == fresh.metadata["gentlegrasp_min"]["content_sha256"]
    assert ANSWER not in nbformat.writes(fresh) and not nbt.output_problems(fresh)

    (forced_twice,) = nbt.update_student_notebooks(tmp_path, [SOURCE], force=True)
    assert forced_twice.action == "unchanged", "a pristine copy is never replaced nor backed up"
    assert len(list((tmp_path / "backups").iterdir())) == 1


def test_running_cells_is_not_a_change_and_the_outputs_stay(tmp_path):
    (first,) = nbt.update_student_notebooks(tmp_path, [SOURCE])
    _save_like_jupyterlab(nbt.read(first.path), first.path, solve=False)
    ran = first.path.read_bytes()
    (again,) = nbt.update_student_notebooks(tmp_path, [SOURCE])
    assert again.action == "unchanged" and first.path.read_bytes() == ran


def test_an_untouched_copy_of_an_older_version_is_updated_and_its_outputs_backed_up(tmp_path):
    old_source = tmp_path / "src" / SOURCE.name
    old = nbt.read(SOURCE)
    old.cells[0].source += "\n\nAn older sentence."
    nbt.write(old, old_source)
    (first,) = nbt.update_student_notebooks(tmp_path / "student", [old_source])
    (updated,) = nbt.update_student_notebooks(tmp_path / "student", [SOURCE])
    assert updated.action == "updated" and updated.backup is None  # nothing but generated content
    _save_like_jupyterlab(nbt.read(first.path), first.path, solve=False)
    nbt.write(old, old_source)
    ran = first.path.read_bytes()
    (back,) = nbt.update_student_notebooks(tmp_path / "student", [old_source])
    assert back.action == "updated" and back.backup.read_bytes() == ran


@pytest.mark.parametrize("content", [b"{ not json", json.dumps({"cells": []}).encode()])
def test_a_foreign_or_corrupt_file_is_kept_and_force_backs_it_up(tmp_path, content):
    target = tmp_path / SOURCE.name
    target.write_bytes(content)
    (kept,) = nbt.update_student_notebooks(tmp_path, [SOURCE])
    assert kept.action == "kept" and target.read_bytes() == content
    (forced,) = nbt.update_student_notebooks(tmp_path, [SOURCE], force=True)
    assert forced.action == "replaced" and forced.backup.read_bytes() == content


def test_a_copy_made_before_content_hashes_is_treated_as_possibly_edited(tmp_path):
    target = tmp_path / SOURCE.name
    legacy = nbt.make_student_version(nbt.read(SOURCE), name=SOURCE.name)
    del legacy.metadata["gentlegrasp_min"]["content_sha256"]
    legacy.cells[6].source = legacy.cells[6].source.replace(STUB, "return 1.0")
    nbt.write(legacy, target)
    (kept,) = nbt.update_student_notebooks(tmp_path, [SOURCE])
    assert kept.action == "kept" and "no record" in kept.reason


@pytest.mark.parametrize("command", ["student", "prepare"])
def test_the_commands_say_what_they_left_alone(tmp_path, capsys, command):
    parser = build_parser()
    args = parser.parse_args([command, "--out", str(tmp_path)])
    assert args.func(args) == 0
    path = tmp_path / SOURCE.name
    _save_like_jupyterlab(nbt.read(path), path, solve=True)
    solved = path.read_bytes()
    capsys.readouterr()
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert f"kept      {path}" in out and "left alone" in out and "--force" in out
    assert path.read_bytes() == solved
    forced = parser.parse_args([command, "--out", str(tmp_path), "--force"])
    assert forced.func(forced) == 0
    assert "replaced" in capsys.readouterr().out
    assert [p.read_bytes() for p in (tmp_path / "backups").iterdir()] == [solved]
