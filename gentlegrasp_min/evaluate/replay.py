"""Run a saved evaluation result again from its file alone (:func:`rerun`)."""

from __future__ import annotations

import base64
import json
import pickle
from pathlib import Path

from .spec import rebuild
from .sweep import evaluate_controller

__all__ = ["rerun"]


def _meta_of(source) -> dict:
    from .result import EvalResult

    if isinstance(source, EvalResult):
        return source.meta
    if isinstance(source, dict):
        return source.get("meta", source)
    path = Path(source)
    try:
        d = json.loads(path.read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f"source: no result file {path}") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"source: {path} is not valid JSON ({exc})") from None
    if not isinstance(d, dict) or not isinstance(d.get("meta"), dict):
        raise ValueError(f"source: {path} is not an evaluation result (no 'meta')")
    return d["meta"]


def rerun(source, controller=None, *, workers=1, progress: bool = False):
    """Run the evaluation a saved result describes again: ``source`` is the path of its JSON
    (``evaluate --out``, ``json.dumps(result.to_dict())``), that dict, or an :class:`EvalResult`.
    Objects, sensor profile, episode keywords, trials, seed and grasp randomisation come from its
    ``meta``; ``controller`` (an instance or a factory) is needed only when the result holds none
    (a network's controller is too large to keep: pass e.g. ``DualCNNController()``).  The result
    unpickles its stored controller, so rerun only files you trust or pass ``controller``.  Returns
    the new :class:`EvalResult`, equal in records to the original on the same machine."""
    meta = _meta_of(source)
    need = ("objects", "episode_kwargs", "seed", "trials", "offset_range", "height_range")
    missing = [k for k in need if k not in meta]
    objs = meta.get("objects") or []
    if missing or not all(isinstance(o, dict) and o.get("type") == "GraspObject" for o in objs):
        raise ValueError(f"source: its meta does not describe the objects by value ({missing or 'objects'}): "
                         f"a result of an older version, which cannot be re-run from its file alone")
    if controller is None:
        spec = meta.get("controller_spec") or {}
        if not spec.get("pickle"):
            raise ValueError(f"controller: the result keeps no controller ({spec.get('why_not', 'none recorded')}); "
                             f"pass controller= (a {spec.get('class', 'controller')})")
        controller = pickle.loads(base64.b64decode(spec["pickle"]))
    kwargs = rebuild(meta["episode_kwargs"])
    if "sensor" not in kwargs and isinstance(meta.get("sensor_profile"), dict):   # the profile by value
        kwargs["profile"] = rebuild(meta["sensor_profile"]["profile"])
    return evaluate_controller(controller, [rebuild(o) for o in objs], meta["trials"], seed=meta["seed"],
                               workers=workers, progress=progress, keep_traces=meta.get("keep_traces", False),
                               offset_range=meta["offset_range"], height_range=meta["height_range"],
                               name=meta.get("controller"), time_limit=meta.get("time_limit"), **kwargs)
