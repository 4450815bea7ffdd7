"""``python -m gentlegrasp_min evaluate`` (or ``python -m gentlegrasp_min.evaluate``): one sweep, a table.

    python -m gentlegrasp_min.evaluate --controller dual_cnn --objects online --trials 30 --workers 2
    python -m gentlegrasp_min.evaluate --controller slip_detection --objects 13,14 --out slip.json

Prints the markdown table of :meth:`~gentlegrasp_min.evaluate.EvalResult.to_markdown` and, with
``--out``, writes :meth:`~gentlegrasp_min.evaluate.EvalResult.to_dict` as JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from ..cli import objects_arg


def _cmd_evaluate(args) -> int:
    from .controllers import BASELINES, DualCNNController, make_controller
    from .sweep import evaluate_controller

    if args.controller not in BASELINES:
        print(f"error: --controller must be one of {sorted(BASELINES)}", file=sys.stderr)
        return 2
    if args.model is not None and args.controller != "dual_cnn":
        print("error: --model only goes with --controller dual_cnn", file=sys.stderr)
        return 2
    if args.model is not None:
        from ..model import load_model

        ctrl = DualCNNController(load_model(args.model))
    else:
        ctrl = make_controller(args.controller)
    workers = args.workers if args.workers > 0 else (os.cpu_count() or 1)
    try:
        res = evaluate_controller(ctrl, args.objects, args.trials, seed=args.seed, workers=workers,
                                  progress=not args.no_progress, keep_traces=False)
    except (TypeError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(res.to_markdown())
    print(f"\n{len(res)} trials in {res.meta['wall_time_s']:.1f} s with {workers} worker(s)")
    if args.out:
        out = Path(args.out)
        out.write_text(json.dumps(res.to_dict(), indent=1) + "\n")
        print(f"wrote {out}")
    return 0


def add_cli(subparsers) -> None:
    """Register ``evaluate`` on an ``argparse`` sub-parsers object."""
    p = subparsers.add_parser("evaluate", help="closed-loop evaluation of a controller (notebook 07)",
                              description="Grasp objects in closed loop with a controller of the "
                              "registry and print the per-object table (success, final force / F_min, "
                              "load time, ...).")
    add_arguments(p)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--controller", default="dual_cnn",
                   help="dual_cnn (default), online_friction, slip_detection, oracle or constant")
    p.add_argument("--model", default=None, help="with dual_cnn: a saved model (default: the shipped one)")
    p.add_argument("--objects", type=objects_arg, default="online",
                   help="group (train, online, comparison, ood) or comma-separated ids (default: online)")
    p.add_argument("--trials", type=int, default=30, help="trials per object (default 30, the paper's)")
    p.add_argument("--seed", type=int, default=0, help="master seed (default 0)")
    p.add_argument("--workers", type=int, default=0, help="processes (default 0: one per core)")
    p.add_argument("--out", default=None, help="write the result as JSON here")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_evaluate)


def main(argv: list[str] | None = None) -> int:
    """``python -m gentlegrasp_min.evaluate [options]`` (the options of the ``evaluate`` command)."""
    p = argparse.ArgumentParser(prog="python -m gentlegrasp_min.evaluate", description=__doc__.splitlines()[0])
    add_arguments(p)
    args = p.parse_args(argv)
    return args.func(args)
