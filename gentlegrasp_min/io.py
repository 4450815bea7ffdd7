"""Atomic, validated storage of arrays: ``numpy.savez_compressed`` plus a JSON sidecar.

Every artefact of the pipeline (cached force maps, demonstration datasets, reports) is saved the same
way (DESIGN.md):

* ``<name>.npz`` holds the arrays; ``<name>.json`` beside it holds the metadata: the artefact
  ``kind``, the package version, free-form parameters, and for each array its shape, dtype and SHA-256.
* Both files are written to a temporary name in the same folder and moved into place with
  ``os.replace``, so a crash never leaves a half-written file under the real name.
* :func:`load_arrays` refuses a file whose kind, shapes or checksums do not match, with a
  :class:`ValueError` that says what is wrong (a truncated download, a file of another kind, …).
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import zipfile
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from . import __version__

FORMAT_VERSION = 1


def _sidecar(path: Path) -> Path:
    return path.with_suffix(".json")


def _npz_path(path: str | os.PathLike) -> Path:
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_suffix(path.suffix + ".npz") if path.suffix else path.with_suffix(".npz")
    return path


def array_checksum(arr: np.ndarray) -> str:
    """SHA-256 of an array's dtype, shape and C-ordered bytes."""
    arr = np.ascontiguousarray(arr)
    h = hashlib.sha256()
    h.update(str(arr.dtype).encode())
    h.update(str(arr.shape).encode())
    h.update(arr.tobytes())
    return h.hexdigest()


def jsonable(obj: Any) -> Any:
    """``obj`` with numpy scalars and arrays turned into Python numbers and lists, tuples into lists,
    dict keys into strings and non-finite floats into None, so that ``json.dumps`` writes strict JSON."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj


def _atomic_write_bytes(target: Path, write) -> None:
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def save_arrays(path: str | os.PathLike, kind: str, arrays: Mapping[str, np.ndarray],
                metadata: Mapping[str, Any] | None = None) -> Path:
    """Save ``arrays`` to ``path`` (``.npz``) with a JSON sidecar; both written atomically.

    Returns the path of the ``.npz`` file.  ``metadata`` must be JSON-serialisable.
    """
    path = _npz_path(path)
    arrays = {k: np.asarray(v) for k, v in arrays.items()}
    meta = {
        "format_version": FORMAT_VERSION,
        "kind": kind,
        "package_version": __version__,
        "metadata": dict(metadata or {}),
        "arrays": {k: {"shape": list(v.shape), "dtype": str(v.dtype), "sha256": array_checksum(v)}
                   for k, v in arrays.items()},
    }
    text = json.dumps(meta, indent=2, sort_keys=True)  # fails early if metadata is not JSON
    _atomic_write_bytes(path, lambda fh: np.savez_compressed(fh, **arrays))
    _atomic_write_bytes(_sidecar(path), lambda fh: fh.write(text.encode()))
    return path


def load_arrays(path: str | os.PathLike, kind: str) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Load and validate what :func:`save_arrays` wrote; returns ``(arrays, metadata)``.

    Raises ``FileNotFoundError`` for a missing file and ``ValueError`` for a sidecar of another kind, a
    missing or extra array, a shape/dtype mismatch, a checksum mismatch or a corrupt archive.
    """
    path = _npz_path(path)
    side = _sidecar(path)
    if not path.exists():
        raise FileNotFoundError(f"no such file: {path}")
    if not side.exists():
        raise ValueError(f"{path} has no metadata sidecar {side.name}; it was not written by gentlegrasp_min")
    try:
        meta = json.loads(side.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"metadata sidecar {side} is not valid JSON ({exc})") from None
    if not isinstance(meta, dict) or meta.get("kind") != kind:
        got = meta.get("kind") if isinstance(meta, dict) else type(meta).__name__
        raise ValueError(f"{path} holds a {got!r}, expected a {kind!r}")
    if meta.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{path} has format version {meta.get('format_version')}, expected {FORMAT_VERSION}")
    spec = meta.get("arrays", {})
    try:
        with np.load(path, allow_pickle=False) as npz:
            names = set(npz.files)
            if names != set(spec):
                raise ValueError(f"{path} holds arrays {sorted(names)}, its sidecar lists {sorted(spec)}")
            arrays = {k: npz[k] for k in npz.files}
    except (zipfile.BadZipFile, EOFError, OSError) as exc:
        raise ValueError(f"{path} is truncated or corrupt ({exc})") from None
    for k, v in arrays.items():
        want = spec[k]
        if list(v.shape) != want["shape"] or str(v.dtype) != want["dtype"]:
            raise ValueError(f"array {k!r} in {path} has shape {v.shape} {v.dtype}, "
                             f"sidecar says {tuple(want['shape'])} {want['dtype']}")
        if array_checksum(v) != want["sha256"]:
            raise ValueError(f"array {k!r} in {path} fails its checksum (file modified or corrupt)")
    return arrays, meta


def cache_dir() -> Path:
    """Folder for cached artefacts: ``$GENTLEGRASP_CACHE`` or ``~/.cache/gentlegrasp_min``."""
    env = os.environ.get("GENTLEGRASP_CACHE")
    base = Path(env) if env else Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "gentlegrasp_min"
    return base
