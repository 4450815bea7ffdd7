"""README and docs describe the commands, paths and committed tables as they are."""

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


def test_open_the_course_says_where_the_cache_is_and_how_to_clear_it(monkeypatch, tmp_path):
    from gentlegrasp_min import io

    text = _section("Open the course")
    m = re.search(r"set\s+`(\w+)` to a folder", text)
    assert m and "MB" in text and "rm -rf ~/.cache/gentlegrasp_min" in text
    monkeypatch.setenv(m.group(1), str(tmp_path))
    assert io.cache_dir() == tmp_path
    monkeypatch.delenv(m.group(1))
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    assert io.cache_dir() == Path.home() / ".cache" / "gentlegrasp_min"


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


# ------------------------------------------------------------------ the documents' paths and tables

ROOT = Path(__file__).resolve().parents[2]
DOCS = [ROOT / "README.md", ROOT / "data" / "README.md", ROOT / "benchmarks" / "README.md",
        *sorted((ROOT / "docs").glob("*.md"))]
TOP = ("notebooks/", "gentlegrasp_min/", "data/", "docs/", "tests/", "benchmarks/", ".ci/")
GENERATED = ("notebooks/student/",)   # written by `prepare` / `student`, not committed


def _alternatives(path: str) -> list[str]:
    m = re.search(r"\{([^}]*)\}", path)
    if not m:
        return [path]
    return [a for alt in m.group(1).split(",") for a in _alternatives(path[:m.start()] + alt + path[m.end():])]


def _paths(doc: Path) -> list[str]:
    out = []
    for token in re.findall(r"`([^`\n]+)`", doc.read_text()):
        word = token.split()[0].rstrip(".,;:)")
        if doc.parent.name in ("data", "benchmarks") and re.fullmatch(r"[\w.*-]+\.(?:py|json|md|pt|npz|\*|\{[\w,]+\})",
                                                                        word):
            word = f"{doc.parent.name}/{word}"
        if word.startswith(TOP) and not word.startswith(GENERATED):
            out.append(word)
    return out


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_path_a_document_names_exists(doc):
    """Each repository path written in backticks exists (a file stem such as ``data/dual_cnn`` or a
    pattern such as ``data/table1_measured.*`` counts when some file matches it)."""
    missing = [p for p in _paths(doc)
               if not any(list(ROOT.glob(alt)) or list(ROOT.glob(alt + ".*")) for alt in _alternatives(p))]
    assert not missing, f"{doc.name} names paths that do not exist: {missing}"


def test_readme_layout_lists_every_stage_folder_of_the_package():
    text = _section("Layout")
    listed = set(re.findall(r"^\| `(\w+)/` \|", text, re.M))
    on_disk = {p.parent.name for p in (ROOT / "gentlegrasp_min").glob("*/__init__.py")}
    assert listed == on_disk - {"exercises"}, (listed ^ on_disk)


def test_results_quote_the_table1_study_as_the_file_has_it():
    """docs/results.md's ratio table is data/table1_study.md's ratio rows, cell for cell."""
    data = (ROOT / "data" / "table1_study.md").read_text()
    want = {}
    for profile in ("ideal", "tac3d"):
        part = data.split(f"## Profile `{profile}`")[1].split("## Profile")[0]
        for line in part.splitlines():
            cells = [c.strip() for c in line.strip("|").split("|")]
            if len(cells) == 5 and cells[1].startswith("ratio"):
                for split, cell in zip(("random", "grasp", "object"), cells[2:]):
                    want[profile, split, cells[0]] = cell.split(" [")[0]
    splits = {"random frames": "random", "unseen grasps": "grasp", "object held out (mean of 7 folds)": "object"}
    fractions = ("0.01", "0.03", "0.1", "0.3", "1")
    rows = 0
    for line in (ROOT / "docs" / "results.md").read_text().splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) == 7 and cells[0] in ("ideal", "tac3d") and cells[1] in splits:
            rows += 1
            assert cells[2:] == [want[cells[0], splits[cells[1]], f] for f in fractions], line
    assert rows == 6


STAGES = ("markers", "fem", "contact", "objects", "controllers", "control", "sim", "demos", "model", "evaluate",
          "study", "course", "cli", "io", "blas", "results", "plotstyle")


def _dotted_names(doc: Path) -> list[str]:
    names = []
    for token in re.findall(r"`([^`\n]+)`", doc.read_text()):
        word = re.sub(r"\(.*", "", token.split()[0]).rstrip(".,;:")
        word = word.removeprefix("gentlegrasp_min.")
        if (re.fullmatch(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)+", word) and word.split(".")[0] in STAGES
                and not re.search(r"\.(py|md|json|pt|npz|txt)$", word)):
            names.append(word)
    return names


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_package_name_a_document_names_exists(doc):
    """Each ``stage.module.name`` written in backticks (``gentlegrasp_min.`` optional) imports."""
    import importlib

    missing = []
    for name in _dotted_names(doc):
        parts, obj = name.split("."), None
        for i in range(len(parts), 0, -1):
            try:
                obj = importlib.import_module("gentlegrasp_min." + ".".join(parts[:i]))
            except ImportError:
                continue
            for attr in parts[i:]:
                obj = getattr(obj, attr, None)
            break
        if obj is None:
            missing.append(name)
    assert not missing, f"{doc.name} names what the package does not have: {missing}"


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_command_a_document_gives_parses(doc):
    """Each ``python -m gentlegrasp_min ...`` written out in full (no ``[...]`` or ``a|b`` synopsis) is
    a command the parser accepts."""
    parser = build_parser()
    for argv in _commands(doc.read_text()):
        if any("[" in a or "|" in a for a in argv):
            continue
        parser.parse_args(argv)  # SystemExit (a test error) for an unknown command or flag
