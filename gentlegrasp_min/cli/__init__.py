"""The command line: ``python -m gentlegrasp_min <command>`` (``--help`` lists them).

Every argparse parser of the package is here, one module per part of the pipeline (:mod:`.course`,
:mod:`.sensor`, :mod:`.demos`, :mod:`.model`, :mod:`.evaluate`, :mod:`.reproduce`, :mod:`.study`),
calling the library functions the tests exercise; :mod:`.args` holds the shared option types.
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
                evaluate.add_cli, reproduce.add_cli, study.add_cli, study.add_load_phase, course.add_student,
                course.add_check, course.add_grade, course.add_lab, course.add_notebooks, course.add_playground,
                course.add_authoring):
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
