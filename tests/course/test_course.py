"""The course map, the README and the CLI agree with what is on disk."""

from __future__ import annotations

import subprocess
import sys

from gentlegrasp_min import course
from gentlegrasp_min.course import notebooks as nbt
from gentlegrasp_min.cli import build_parser

README = nbt.repo_root() / "README.md"


def test_every_notebook_on_disk_is_in_the_course_map_and_the_readme():
    listed = {name for name, _ in course.NOTEBOOKS}
    readme = README.read_text()
    for path in nbt.course_notebooks():
        assert path.name in listed, f"{path.name} is missing from course.NOTEBOOKS"
        assert path.name in readme, f"{path.name} is missing from README.md"


def test_stage_modules_that_exist_import():
    import importlib

    for key in course.available_stages():
        stage = next(s for s in course.STAGES if s.key == key)
        importlib.import_module(stage.module)


def test_pipeline_figure_draws():
    ax = course.plot_pipeline(available={"markers"})
    assert len(ax.patches) == len(course.STAGES)


def test_cli_lists_its_commands():
    out = subprocess.run([sys.executable, "-m", "gentlegrasp_min", "--help"], capture_output=True,
                         text=True, check=True).stdout
    for cmd in ("prepare", "forcemap", "student", "check", "notebooks", "reproduce", "generate", "train",
                "table1"):
        assert cmd in out


def test_cli_writes_student_notebooks(tmp_path):
    parser = build_parser()
    args = parser.parse_args(["student", "--out", str(tmp_path)])
    assert args.func(args) == 0
    written = sorted(p.name for p in tmp_path.glob("*.ipynb"))
    assert written == [p.name for p in nbt.course_notebooks()]


def test_ci_runs_exactly_the_readme_commands():
    readme = README.read_text()
    ci = (nbt.repo_root() / ".ci" / "run").read_text()
    setup, extra, test = ("python -m pip install -r environment.txt",
                          "python -m pip install -r tests/requirements.txt", "python -m pytest")
    assert f"```bash\n{setup}\n{extra}\n{test}\n```" in readme
    ci_commands = [line.strip() for line in ci.splitlines() if line.strip().startswith("python -m")]
    assert ci_commands == [setup, extra, test]
    browser = "apt-get update && apt-get install -y --no-install-recommends chromium"
    assert f"```bash\n{browser}\n```" in readme and browser in ci


def test_readme_main_command_is_reproduce():
    readme = README.read_text()
    assert "```bash\npython -m pip install -r environment.txt\npython -m gentlegrasp_min reproduce\n```" in readme


def test_cli_prepare_builds_the_force_map_and_the_student_notebooks(tmp_path, capsys):
    parser = build_parser()
    args = parser.parse_args(["prepare", "--out", str(tmp_path)])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert "condensed onto 1200 marker DOFs" in out and "student notebook(s)" in out
    assert len(list(tmp_path.glob("*.ipynb"))) == len(nbt.course_notebooks())


def test_cli_check_grades_a_notebook(tmp_path):
    """``python -m gentlegrasp_min check`` exits 0 on the solved notebook 00, 1 on its student copy."""
    parser = build_parser()
    solved = parser.parse_args(["check", str(nbt.notebook_dir() / "00_overview.ipynb")])
    assert solved.func(solved) == 0
    student = nbt.generate_student_notebooks(tmp_path, [nbt.notebook_dir() / "00_overview.ipynb"])[0]
    unsolved = parser.parse_args(["check", str(student)])
    assert unsolved.func(unsolved) == 1
