"""``python -m gentlegrasp_min evaluate``: one closed-loop sweep, a table.

Prints :meth:`~gentlegrasp_min.evaluate.EvalResult.to_markdown` and, with ``--out``, writes
:meth:`~gentlegrasp_min.evaluate.EvalResult.to_dict` as JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..evaluate import BASELINES, make_controller
from ..evaluate import evaluate_controller
from ..io import atomic_write_bytes, read_json, refuse_overwrite
from ..model import load_model, trained_profile
from ..sim.runner import RunInterrupted
from ..sim.profiles import PROFILES
from .args import (INTERRUPTED, clean_error, objects_arg, out_file_arg, resolve_workers, run_command,
                   workers_arg)

__all__ = ["add_cli", "add_arguments", "main"]


def _result_json_ours(path: Path) -> bool:
    """Whether ``path`` is a result JSON that ``evaluate --out`` wrote (its package_version stamp)."""
    try:
        d = read_json(path, "result")
    except (ValueError, OSError):
        return False
    return isinstance(d, dict) and {"name", "meta", "per_object", "overall"} <= set(d) and \
        isinstance(d["meta"], dict) and "package_version" in d["meta"]


def _rerun_controller(args, meta: dict):
    """The controller of ``evaluate --rerun``: the one the result keeps (None), else the registry's of
    its name (with ``--model`` for a network)."""
    if (meta.get("controller_spec") or {}).get("pickle"):
        return None
    name = meta.get("controller")
    if name not in BASELINES:
        raise ValueError(f"--rerun: the result keeps no controller and {name!r} is no registry name "
                         f"({sorted(BASELINES)}); re-run it from Python with evaluate.rerun(path, controller=...)")
    return make_controller(name, **({"model": load_model(args.model)} if args.model else {}))


def _cmd_rerun(args) -> int:
    from ..evaluate import rerun

    meta = read_json(Path(args.rerun), "result")
    meta = meta.get("meta") if isinstance(meta, dict) else None
    if not isinstance(meta, dict):
        raise ValueError(f"--rerun {args.rerun}: not a result of evaluate --out (no 'meta')")
    if args.out is not None:
        refuse_overwrite(args.out, force=args.force, ours=_result_json_ours)
    workers = resolve_workers(args.workers)
    res = rerun(args.rerun, _rerun_controller(args, meta), workers=workers, progress=not args.no_progress)
    print(res.to_markdown())
    print(f"\nre-ran {args.rerun}: {len(res)} trials in {res.meta['wall_time_s']:.1f} s with {workers} worker(s)")
    _write_out(args, res)
    return 0


def _write_out(args, res) -> None:
    if args.out:
        out = Path(args.out)
        refuse_overwrite(out, force=args.force, ours=_result_json_ours)
        text = json.dumps(res.to_dict(), indent=1) + "\n"
        atomic_write_bytes(out, lambda fh: fh.write(text.encode()))
        print(f"wrote {out}")


def _cmd_evaluate(args) -> int:
    if args.rerun is not None:
        return _cmd_rerun(args)
    if args.controller not in BASELINES:
        return clean_error(f"--controller must be one of {sorted(BASELINES)}")
    if args.model is not None and args.controller not in ("dual_cnn", "dual_history"):
        return clean_error("--model only goes with --controller dual_cnn or dual_history")
    if args.model is None and args.controller == "dual_history":
        return clean_error("--controller dual_history needs --model, a trained dual_history network "
                           "(python -m gentlegrasp_min train --arch dual_history)")
    if args.out is not None:   # before the evaluation, not after it
        refuse_overwrite(args.out, force=args.force, ours=_result_json_ours)
    if args.model is not None:
        ctrl = make_controller(args.controller, model=load_model(args.model))
    else:
        ctrl = make_controller(args.controller)
    net = getattr(ctrl, "model", None)
    if net is not None and getattr(net, "sidecar", None) is not None and trained_profile(net) != args.sensor:
        print(f"note: the network was trained on demonstrations of the {trained_profile(net)!r} sensor and runs "
              f"here under the {args.sensor!r} one (--sensor {trained_profile(net)} runs it on its own sensor)")
    workers = resolve_workers(args.workers)
    try:
        res = evaluate_controller(ctrl, args.objects, args.trials, seed=args.seed, workers=workers,
                                  progress=not args.no_progress, keep_traces=False,
                                  time_limit=args.time_limit, profile=args.sensor)
    except RunInterrupted as exc:
        kept = exc.partial is not None and len(exc.partial) > 0
        if kept:
            print(exc.partial.to_markdown())
        print(f"\ninterrupted: {exc}; " + ("the table above holds only those trials" if kept else
                                          "no trial had finished, so there is no table")
              + (f"; nothing was written to {args.out}" if args.out else ""), file=sys.stderr)
        return INTERRUPTED
    print(res.to_markdown())
    print(f"\n{len(res)} trials in {res.meta['wall_time_s']:.1f} s with {workers} worker(s)")
    _write_out(args, res)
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
                   help="dual_cnn (default), online_friction, slip_detection, oracle, constant or dual_history")
    p.add_argument("--model", default=None, help="with dual_cnn: a saved model (default: the shipped one); "
                   "dual_history needs one")
    p.add_argument("--objects", type=objects_arg, default="online",
                   help="group (train, online, comparison, ood) or comma-separated ids (default: online)")
    p.add_argument("--trials", type=int, default=30, help="trials per object (default 30, the paper's)")
    p.add_argument("--sensor", choices=PROFILES, default="tac3d",
                   help="sensor profile of the trials (default tac3d, the one the shipped model was trained on; "
                        "ideal: the sensor that is the exact inverse of its reconstruction)")
    p.add_argument("--seed", type=int, default=0, help="master seed (default 0)")
    p.add_argument("--workers", type=workers_arg, default=0, help="processes (default 0: one per core)")
    p.add_argument("--out", type=out_file_arg, default=None,
                   help="write the result as JSON here (a result of evaluate is replaced, any other file "
                        "is refused without --force)")
    p.add_argument("--force", action="store_true", help="overwrite --out even if evaluate did not write it")
    p.add_argument("--time-limit", type=float, default=None,
                   help="seconds per trial; a trial over it fails with reason 'time limit' (default: none)")
    p.add_argument("--rerun", default=None, metavar="RESULT.json",
                   help="run a result written by --out again from its file (its objects, sensor profile, "
                        "trials and seed; --model for a network's controller, --workers, --out apply)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_evaluate, clean_errors=True)


def main(argv: list[str] | None = None) -> int:
    """``python -m gentlegrasp_min evaluate [options]`` (the options of the ``evaluate`` command)."""
    p = argparse.ArgumentParser(prog="python -m gentlegrasp_min evaluate", description=__doc__.splitlines()[0])
    add_arguments(p)
    args = p.parse_args(argv)
    return run_command(args.func, args)
