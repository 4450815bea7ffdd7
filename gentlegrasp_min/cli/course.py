"""The course's commands: ``prepare``, ``student``, ``check``, ``grade``, ``lab``, ``notebooks``,
``playground`` and the notebook authoring tools ``student-run``, ``strip``, ``from-percent``, ``to-percent``."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from ..course import notebooks, playground
from ..course.grading import DEFAULT_TIMEOUT, format_report, grade_submission, main_grade
from ..course.lab import DEFAULT_PORT, run_lab
from .sensor import forcemap

__all__ = ["add_prepare", "add_student", "add_check", "add_grade", "add_lab", "add_notebooks", "add_playground",
           "add_authoring", "add_student_arguments", "run_all"]


def run_all(paths=None, *, full: bool = False) -> int:
    """Run notebooks (default: every course notebook) top to bottom, printing each one's time."""
    paths = list(paths) if paths else notebooks.course_notebooks()
    for p in paths:
        t0 = time.perf_counter()
        print(f"running {p} ({'full size' if full else 'fast mode'}) ...", flush=True)
        notebooks.run_notebook(p, fast=not full)
        print(f"  ok in {time.perf_counter() - t0:.1f} s", flush=True)
    print(f"{len(paths)} notebook(s) ran top to bottom")
    return 0


def _cmd_prepare(args: argparse.Namespace) -> int:
    """What an instructor runs before a lab: cache the force map and write the student notebooks."""
    status = forcemap(cache=True)   # the force map built and cached, as 'forcemap' does
    notebooks.print_student_copies(notebooks.update_student_notebooks(args.out, force=args.force))
    return status


def _cmd_student(args: argparse.Namespace) -> int:
    notebooks.print_student_copies(notebooks.update_student_notebooks(args.out, force=args.force))
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    """Grade a notebook the way ``grade`` does, print the report; 0 when every exercise check passed."""
    if not (args.timeout > 0):
        raise ValueError(f"--timeout must be a number of seconds > 0, got {args.timeout:g}")
    path = Path(args.notebook)
    if path.is_dir():
        raise IsADirectoryError(f"{path} is a folder; give a notebook file (grade takes a folder)")
    if not (path.exists() or path.is_symlink()):
        raise FileNotFoundError(f"no such notebook: {path}")
    graded = grade_submission(path, fast=not args.full, timeout=args.timeout)
    print(format_report(graded))
    return 0 if graded.passed else 1


def _cmd_student_run(args: argparse.Namespace) -> int:
    """Generate one student version and run it: 1 if a cell raised anything but NotImplementedError."""
    path = args.notebook
    student = notebooks.make_student_version(notebooks.read(path), name=path.name)
    nb = notebooks.run_notebook(student, fast=not args.full, allow_errors=True, cwd=path.resolve().parent)
    bad = [e for e in notebooks.cell_errors(nb) if e.ename != "NotImplementedError"]
    for e in notebooks.cell_errors(nb):
        print(f"cell {e.cell_index}: {e.ename}: {e.evalue}")
    print(f"student version of {path.name}: {len(bad)} unexpected error(s)")
    return 1 if bad else 0


def _cmd_strip(args: argparse.Namespace) -> int:
    for p in args.notebooks:
        notebooks.write(notebooks.clean(notebooks.read(p)), p)
    return 0


def _cmd_from_percent(args: argparse.Namespace) -> int:
    notebooks.write(notebooks.from_percent(args.source.read_text()), args.target)
    return 0


def _cmd_to_percent(args: argparse.Namespace) -> int:
    args.target.write_text(notebooks.to_percent(notebooks.read(args.source)))
    return 0


def _cmd_playground(args: argparse.Namespace) -> int:
    """Check the two reference controllers of notebook 08 and print their per-frame cost."""
    for ctrl in (playground.ContactFactorController(), playground.FieldFrictionCFController()):
        print(playground.check_controller(ctrl, (8, 11, 12)))
        cost = playground.frame_cost(ctrl)
        print(f"  replayed frames: median {cost['median_ms']:.3f} ms = {cost['fraction_of_budget']:.2%} of "
              f"the camera period\n")
    return 0


def add_student_arguments(p: argparse.ArgumentParser) -> None:
    """``--out`` and ``--force`` of the commands that write student notebooks."""
    p.add_argument("--out", type=Path, default=None, help="student notebook folder (default notebooks/student)")
    p.add_argument("--force", action="store_true",
                   help="also replace student notebooks a person has changed (each is first backed up "
                        "in backups/ next to it); without it they are left alone")


def add_prepare(sub) -> None:
    p = sub.add_parser("prepare", help="prepare a lab: build and cache the force map, write student notebooks "
                                       "(never overwriting one a student changed)")
    add_student_arguments(p)
    p.set_defaults(func=_cmd_prepare)


def add_student(sub) -> None:
    p = sub.add_parser("student", help="generate the student notebooks (solutions removed; never overwriting "
                                       "one a student changed)")
    add_student_arguments(p)
    p.set_defaults(func=_cmd_student)


def _notebook_command(sub, name: str, help: str, func, *, timeout: bool = False) -> None:
    """A command on one notebook with ``--full`` (and ``--timeout``)."""
    p = sub.add_parser(name, help=help)
    p.add_argument("notebook", type=Path)
    p.add_argument("--full", action="store_true", help="full size instead of fast mode")
    if timeout:
        p.add_argument("--timeout", type=float, default=600, help="seconds before the notebook is stopped (default 600)")
    p.set_defaults(func=func, clean_errors=True)


def add_check(sub) -> None:
    _notebook_command(sub, "check", "grade one (student's) notebook the way 'grade' does and report every "
                      "exercise check", _cmd_check, timeout=True)


def add_notebooks(sub) -> None:
    p = sub.add_parser("notebooks", help="run course notebooks top to bottom on a real kernel")
    p.add_argument("notebooks", nargs="*", type=Path, help="default: every course notebook")
    p.add_argument("--full", action="store_true", help="full size instead of fast mode")
    p.set_defaults(func=lambda a: run_all(a.notebooks, full=a.full))


def add_authoring(sub) -> None:
    """The maintainers' notebook tools: ``student-run``, ``strip``, ``from-percent``, ``to-percent``
    (percent format: ``# %%`` code cells, ``# %% [markdown]`` cells; the ``.ipynb`` stays the source)."""
    _notebook_command(sub, "student-run", "generate one student version and run it (only NotImplementedError "
                      "may be raised)", _cmd_student_run)
    p = sub.add_parser("strip", help="remove outputs and execution counts of notebooks in place")
    p.add_argument("notebooks", nargs="+", type=Path)
    p.set_defaults(func=_cmd_strip)
    for name, help, func in (("from-percent", "convert a percent-format script to a clean notebook", _cmd_from_percent),
                             ("to-percent", "convert a notebook to percent format", _cmd_to_percent)):
        p = sub.add_parser(name, help=help)
        p.add_argument("source", type=Path)
        p.add_argument("target", type=Path)
        p.set_defaults(func=func)


def add_playground(sub) -> None:
    p = sub.add_parser("playground", help="check notebook 08's two reference controllers on objects 8, 11, 12 "
                                          "and print their per-frame cost")
    p.set_defaults(func=_cmd_playground)


def _cmd_grade(args: argparse.Namespace) -> int:
    """``grade``: its values checked before the work (one ``error:`` line for a bad one)."""
    if not args.submissions.is_dir():
        raise FileNotFoundError(f"SUBMISSIONS must be a folder of notebooks, got {args.submissions}"
                                + ("" if args.submissions.exists() else " (no such folder)"))
    if not args.jobs >= 1:
        raise ValueError(f"--jobs must be an integer >= 1, got {args.jobs}")
    if not args.timeout > 0:
        raise ValueError(f"--timeout must be a number of seconds > 0, got {args.timeout:g}")
    return main_grade(args.submissions, args.out, timeout=args.timeout, jobs=args.jobs, force=args.force)


def add_grade(subparsers) -> None:
    p = subparsers.add_parser(
        "grade", help="grade a folder of submitted notebooks (one per student) into a CSV and a summary",
        description="Run every submitted notebook on a fresh kernel (fast mode), re-run the exercise checks "
                    "the grader's way and write one CSV row per student plus a markdown summary next to it. "
                    "This runs the students' code: see the README's 'Grading a class'.")
    p.add_argument("submissions", type=Path, help="folder of .ipynb files, one per student (named after them)")
    p.add_argument("--out", type=Path, default=Path("grades.csv"), help="CSV to write (default grades.csv; "
                   "the summary goes to the same name with .md)")
    p.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT,
                   help=f"seconds per notebook before it is stopped (default {DEFAULT_TIMEOUT:g})")
    p.add_argument("--jobs", type=int, default=2, help="notebooks graded at a time (default 2, for 2 cores)")
    p.add_argument("--force", action="store_true", help="replace an existing --out CSV and its summary")
    p.set_defaults(func=_cmd_grade, clean_errors=True)


def add_lab(subparsers) -> None:
    p = subparsers.add_parser(
        "lab", help="open the course: prepare what is missing and start JupyterLab on the student notebooks",
        description="Build the cached force map and the missing student notebooks (never overwriting one a "
                    "student changed), then start JupyterLab from this Python environment on 127.0.0.1 with a "
                    "token, and print its URL.")
    p.add_argument("--out", type=Path, default=None,
                   help="student notebook folder (default notebooks/student); existing notebooks are never replaced")
    p.add_argument("--fast", action="store_true",
                   help="fast mode for every kernel of this lab (GENTLEGRASP_FAST=1: small sizes, quick runs)")
    p.add_argument("--ip", default="127.0.0.1", help="address to serve on (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=int, default=None, help=f"port (default: the first free one from {DEFAULT_PORT})")
    p.add_argument("--no-browser", action="store_true",
                   help="do not open a browser (never opened on a machine without a display)")
    p.set_defaults(func=lambda a: run_lab(a.out, fast=a.fast, ip=a.ip, port=a.port, no_browser=a.no_browser),
                   clean_errors=True)
