"""The course's commands: ``prepare``, ``student``, ``check``, ``grade``, ``lab`` and ``notebooks``."""

from __future__ import annotations

import argparse
from pathlib import Path

from .. import fem
from ..course import notebooks
from ..course.grading import DEFAULT_TIMEOUT, main_grade
from ..course.lab import DEFAULT_PORT, run_lab

__all__ = ["add_prepare", "add_student", "add_check", "add_grade", "add_lab", "add_notebooks"]


def _cmd_prepare(args: argparse.Namespace) -> int:
    """What an instructor runs before a lab: cache the force map and write the student notebooks."""
    status = fem.main(cache=True)   # the force map built and cached, as 'forcemap' does
    notebooks.print_student_copies(notebooks.update_student_notebooks(args.out, force=args.force))
    return status


def _cmd_student(args: argparse.Namespace) -> int:
    notebooks.print_student_copies(notebooks.update_student_notebooks(args.out, force=args.force))
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    return notebooks.check_notebook(args.notebook, full=args.full, timeout=args.timeout)


def _cmd_notebooks(args: argparse.Namespace) -> int:
    return notebooks.run_all(args.notebooks, full=args.full)


def add_prepare(sub) -> None:
    p = sub.add_parser("prepare", help="prepare a lab: build and cache the force map, write student notebooks "
                                       "(never overwriting one a student changed)")
    notebooks.add_student_arguments(p)
    p.set_defaults(func=_cmd_prepare)


def add_student(sub) -> None:
    p = sub.add_parser("student", help="generate the student notebooks (solutions removed; never overwriting "
                                       "one a student changed)")
    notebooks.add_student_arguments(p)
    p.set_defaults(func=_cmd_student)


def add_check(sub) -> None:
    p = sub.add_parser("check", help="grade one (student's) notebook the way 'grade' does and report every "
                                     "exercise check")
    p.add_argument("notebook", type=Path)
    p.add_argument("--full", action="store_true", help="full size instead of fast mode")
    p.add_argument("--timeout", type=int, default=600, help="seconds before the notebook is stopped (default 600)")
    p.set_defaults(func=_cmd_check)


def add_notebooks(sub) -> None:
    p = sub.add_parser("notebooks", help="run course notebooks top to bottom on a real kernel")
    p.add_argument("notebooks", nargs="*", type=Path, help="default: every course notebook")
    p.add_argument("--full", action="store_true", help="full size instead of fast mode")
    p.set_defaults(func=_cmd_notebooks)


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
    p.set_defaults(func=lambda a: main_grade(a.submissions, a.out, timeout=a.timeout, jobs=a.jobs, force=a.force))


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
    p.set_defaults(func=run_lab)
