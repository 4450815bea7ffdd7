"""Command line of the course: ``python -m gentlegrasp_min <command>`` (``--help`` lists them).

One home for every command: each module of this package registers the commands of one part of the
pipeline and calls the package functions that the tests exercise; the stage modules are library code
only.

* :mod:`.args` — the common option types and :func:`run_command` (one clean error line);
* :mod:`.course` — ``prepare``, ``student``, ``check``, ``grade``, ``lab``, ``notebooks``;
* :mod:`.sensor` — ``forcemap``, ``tac3d``;
* :mod:`.demos` — ``generate``;
* :mod:`.model` — ``train``, ``table1``;
* :mod:`.evaluate` — ``evaluate`` (also ``python -m gentlegrasp_min evaluate``);
* :mod:`.reproduce` — ``reproduce``;
* :mod:`.study` — ``study table1``.
"""

from __future__ import annotations

import argparse

from .. import __version__
from . import course, demos, evaluate, model, reproduce, sensor, study
from .args import objects_arg, out_file_arg, resolve_workers, run_command, workers_arg

__all__ = ["build_parser", "main", "objects_arg", "workers_arg", "resolve_workers", "out_file_arg", "run_command"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m gentlegrasp_min",
        description="gentlegrasp_min: learning gentle grasping from human-free force-control "
                    "demonstrations — course tools and pipeline stages.")
    parser.add_argument("--version", action="version", version=f"gentlegrasp_min {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add in (course.add_prepare, sensor.add_forcemap, sensor.add_tac3d, demos.add_cli, model.add_cli,
                evaluate.add_cli, reproduce.add_cli, study.add_cli, course.add_student, course.add_check, course.add_grade,
                course.add_lab, course.add_notebooks):
        add(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if getattr(args, "clean_errors", False):
        return run_command(args.func, args)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    from .args import exit_process

    exit_process(main())
