"""README's lab, student-copy and grading sections describe the commands as they are (issue 12)."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from gentlegrasp_min import FAST_ENV, fast_mode
from gentlegrasp_min.course import notebooks as nbt
from gentlegrasp_min.cli import build_parser

README = (Path(__file__).resolve().parents[2] / "README.md").read_text()


def _section(title: str) -> str:
    start = README.index(f"## {title}\n")
    end = README.find("\n## ", start + 1)
    return README[start:end if end > 0 else None]


def _commands(text: str) -> list[list[str]]:
    out = []
    for m in re.finditer(r"python -m gentlegrasp_min ([a-z0-9][^`\n]*)", text):
        line = m.group(1).split("#")[0].replace("…", "").strip()
        out.append(shlex.split(line))
    return out


@pytest.mark.parametrize("title", ["Open the course", "Grading a class"])
def test_every_command_in_the_section_parses(title):
    commands = _commands(_section(title))
    assert commands
    parser = build_parser()
    for argv in commands:
        parser.parse_args(argv)  # SystemExit (a test error) for an unknown command or flag


def test_open_the_course_uses_lab_and_says_how_fast_mode_is_switched(monkeypatch):
    text = _section("Open the course")
    assert "python -m gentlegrasp_min lab" in text and "--fast" in text and "--allow-root" in text
    assert "127.0.0.1" in text and "token" in text
    m = re.search(r"%env (\w+)=1", text)
    assert m and m.group(1) == FAST_ENV
    monkeypatch.setenv(m.group(1), "1")
    assert fast_mode()
    monkeypatch.setenv(m.group(1), "0")
    assert not fast_mode()
    assert re.search(r"backups/02_fem_force_map-YYYYmmdd-HHMMSS\.ipynb", text)
    assert nbt.backup_path(Path("notebooks/student/02_fem_force_map.ipynb")).parent.name == "backups"


def test_the_notebook_table_gives_a_full_and_a_fast_time_for_every_notebook():
    text = _section("Open the course")
    header = next(l for l in text.splitlines() if l.startswith("| notebook |"))
    assert "full size" in header and "fast" in header
    for path in nbt.course_notebooks():
        row = next(l for l in text.splitlines() if l.startswith(f"| `{path.name}`"))
        assert len(re.findall(r"\d+(?:\.\d+)? (?:s|min)", row)) >= 2, row


def test_grading_section_warns_that_it_runs_student_code_and_states_the_class_time():
    text = _section("Grading a class")
    assert "runs the students' code" in text.replace("**", "")
    assert "--timeout" in text and "grades.md" in text and "class of 30" in text
    assert "GRADE_" not in text, "the measured grading time is filled in"
    for status in ("PASS", "FAIL", "ERROR", "TODO"):
        assert f"`{status}`" in text
