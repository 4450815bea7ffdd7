"""The sensor's commands: ``forcemap`` (the FEM force map) and ``tac3d`` (the real recordings)."""

from __future__ import annotations

import argparse
import sys
import time

from .. import fem
from ..study.tac3d import describe
from ..markers.tac3d import fetch_examples

__all__ = ["add_forcemap", "add_tac3d", "forcemap"]


def forcemap(*, cache: bool = True) -> int:
    """Build (or load, with ``cache``) the default force map and print :func:`gentlegrasp_min.fem.describe`
    and the time it took.  Returns 0."""
    t0 = time.perf_counter()
    fm = fem.build_force_map(fem.GelPad(), cache=cache)
    print(fem.describe(fm))
    print(f"  total time: {time.perf_counter() - t0:.2f} s")
    return 0


def _cmd_forcemap(args: argparse.Namespace) -> int:
    return forcemap(cache=not args.no_cache)


def _cmd_tac3d(args: argparse.Namespace) -> int:
    """Print :func:`gentlegrasp_min.study.tac3d.describe` (fetching the recordings first with ``--fetch``).
    Returns 0, or 1 with a message when the recordings are not there."""
    fetch = args.fetch
    try:
        if fetch:
            print(f"example recordings in {fetch_examples()}")
        print(describe())
    except (FileNotFoundError, RuntimeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


def add_forcemap(sub) -> None:
    p = sub.add_parser("forcemap", help="build (or load from cache) the default 3D FEM force map and "
                                        "print its validation summary")
    p.add_argument("--no-cache", action="store_true", help="build from scratch, ignore the cache")
    p.set_defaults(func=_cmd_forcemap)


def add_tac3d(sub) -> None:
    p = sub.add_parser("tac3d", help="measure the sensor on the Tac3D SDK's real example recordings "
                                     "(pitch, dome, noise, timing, forces against our FEM)")
    p.add_argument("--fetch", action="store_true", help="first download the recordings (the pytac3d wheel, "
                                                        "about 14 MB, with pip) into the cache "
                                                        "($GENTLEGRASP_TAC3D_CACHE when set)")
    p.set_defaults(func=_cmd_tac3d)
