"""Atomic, validated storage of arrays: ``<name>.npz`` (``numpy.savez_compressed``) plus a JSON
sidecar (kind, version, parameters, each array's shape, dtype and SHA-256), saved all-or-nothing;
:func:`load_arrays` refuses a mismatching file with a :class:`ValueError` saying what is wrong."""

from __future__ import annotations

import glob
import hashlib
import json
import os
import secrets
import zipfile
import zlib
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from . import __version__, _checks

FORMAT_VERSION = 1


def _sidecar(path: Path) -> Path:
    return path.with_suffix(".json")


def npz_path(path: str | os.PathLike) -> Path:
    """``path`` with the ``.npz`` suffix the arrays file of :func:`save_arrays` has (added if missing)."""
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_suffix(path.suffix + ".npz") if path.suffix else path.with_suffix(".npz")
    return path


def array_checksum(arr: np.ndarray) -> str:
    """SHA-256 of an array's dtype, shape and C-ordered bytes; a C-contiguous array is hashed in
    place (through a memoryview of its memory, no copy)."""
    arr = np.ascontiguousarray(arr)
    h = hashlib.sha256()
    h.update(str(arr.dtype).encode())
    h.update(str(arr.shape).encode())
    h.update(memoryview(arr.reshape(-1).view(np.uint8)) if arr.size else b"")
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


#: a temporary file of a save in progress: ``.<name>.<pid>-<random>.tmp`` beside its target
_TMP_SUFFIX = ".tmp"
#: a save's sidecar once every file of the save is complete: ``.<sidecar>.<pid>-<random>.commit``
_COMMIT_SUFFIX = ".commit"


def _token() -> str:
    return f"{os.getpid()}-{secrets.token_hex(4)}"


def _pending(target: Path, token: str, suffix: str = _TMP_SUFFIX) -> Path:
    return target.with_name(f".{target.name}.{token}{suffix}")


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _write_new(path: Path, write) -> None:
    """Create ``path`` (which must not exist) with ``write(fh)``, flushed to disk.  The file gets the
    mode ``0o666`` minus the umask, as any file a user's program creates (``tempfile.mkstemp`` would
    make it ``0o600``, unreadable to the other users of a shared cache)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException:
        _unlink(path)
        raise


def _unlink(path: Path) -> None:
    try:
        os.unlink(path)
    except FileNotFoundError:
        pass


def _check_target(target: Path) -> None:
    if target.is_dir():
        raise IsADirectoryError(f"{target} is a folder; give a file name inside it")


def atomic_write_bytes(target: Path, write) -> None:
    """Write one file atomically: to a temporary name beside it, then ``os.replace``."""
    target = Path(target)
    _check_target(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    _clean_stale([target])   # what a killed earlier write left
    tmp = _pending(target, _token())
    _write_new(tmp, write)
    try:
        os.replace(tmp, target)
    except BaseException:
        _unlink(tmp)
        raise
    _fsync_dir(target.parent)



def atomic_create(target: Path, write) -> None:
    """Write a new file atomically, never over an existing one: to a temporary name beside it, then a
    hard link (FileExistsError when ``target`` exists, even one that appeared meanwhile)."""
    target = Path(target)
    _check_target(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = _pending(target, _token())
    _write_new(tmp, write)
    try:
        os.link(tmp, target)
    finally:
        _unlink(tmp)
    _fsync_dir(target.parent)

def _writer_alive(name: str) -> bool:
    """Whether the process that wrote the pending file ``name`` (``.<x>.<pid>-<hex>.tmp``) still runs."""
    try:
        pid = int(name.rsplit(".", 2)[-2].split("-")[0])
    except (ValueError, IndexError):
        return False
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True   # it exists (another user's process)
    return True


def _clean_stale(targets) -> None:
    """Remove the temporary files that a killed writer left beside ``targets`` (never those of a save
    still running in another process; a committed save is rolled forward by :func:`recover`)."""
    for target in targets:
        target = Path(target)
        try:
            leftovers = list(target.parent.glob(f".{glob.escape(target.name)}.*{_TMP_SUFFIX}"))
        except OSError:
            return
        for tmp in leftovers:
            if not _writer_alive(tmp.name):
                try:
                    os.unlink(tmp)
                except OSError:
                    pass


def write_group(files) -> None:
    """Write several files as ONE all-or-nothing save; ``files`` is a list of ``(path, write)`` with
    ``write(fh)`` writing the bytes, the sidecar (which describes the others) LAST.

    Every file is first written complete under a temporary name; renaming the sidecar's temporary file
    to ``.<sidecar>.<token>.commit`` is the commit point; then the data files and last the sidecar
    replace the old ones.  A writer killed before the commit point leaves the old files untouched (and
    temporary files that the next save or load removes); killed after it, the next load or save finds
    the commit record and completes the save (:func:`recover`).  So a reader always sees the old pair or
    the new pair, never a mixture.
    """
    files = [(Path(p), w) for p, w in files]
    for p, _ in files:
        _check_target(p)
    folder = files[-1][0].parent
    folder.mkdir(parents=True, exist_ok=True)
    # a save killed after its commit point is completed first: its commit record must never be
    # applied later, over this save
    recover(files[-1][0], [p for p, _ in files[:-1]])
    token = _token()
    written = []
    try:
        for p, w in files:
            tmp = _pending(p, token)
            written.append(tmp)
            _write_new(tmp, w)
        _fsync_dir(folder)
        side = files[-1][0]
        os.replace(_pending(side, token), _pending(side, token, _COMMIT_SUFFIX))
    except BaseException:
        for tmp in written:
            _unlink(tmp)
        raise
    _roll_forward(side, token)


def _roll_forward(side: Path, token: str) -> None:
    """Move the files of the committed save ``token`` into place, the sidecar last."""
    for tmp in sorted(side.parent.glob(f".*.{token}{_TMP_SUFFIX}")):
        try:
            os.replace(tmp, tmp.with_name(tmp.name[1:-len(f".{token}{_TMP_SUFFIX}")]))
        except FileNotFoundError:
            pass   # another process completed this save
    try:
        os.replace(_pending(side, token, _COMMIT_SUFFIX), side)
    except FileNotFoundError:
        pass
    _fsync_dir(side.parent)


def recover(side: Path, others=()) -> bool:
    """Complete a save that was killed after its commit point (see :func:`write_group`) and remove the
    temporary files of killed saves of ``side`` and ``others``; True if a save was completed.  The
    newest commit record wins; older ones, and any older than the sidecar in place (a later save
    completed), are dropped with their files."""
    try:
        return _complete(side)
    finally:
        _clean_stale([side, *others])


def _complete(side: Path) -> bool:
    try:
        commits = sorted(side.parent.glob(f".{glob.escape(side.name)}.*{_COMMIT_SUFFIX}"),
                         key=lambda p: p.stat().st_mtime_ns)
        if not commits:
            return False
        # a record older than the sidecar in place belongs to a save that a later one superseded
        now = side.stat().st_mtime_ns if side.exists() else -1
        keep = commits[-1] if commits[-1].stat().st_mtime_ns >= now else None
        for old in commits:
            if old is not keep:
                tok = old.name[len(side.name) + 2:-len(_COMMIT_SUFFIX)]
                for tmp in side.parent.glob(f".*.{tok}{_TMP_SUFFIX}"):
                    _unlink(tmp)
                _unlink(old)
        if keep is None:
            return False
        _roll_forward(side, keep.name[len(side.name) + 2:-len(_COMMIT_SUFFIX)])
    except OSError:
        return False   # a read-only folder: the reader reports what it finds
    return True


def refuse_overwrite(path, *, force: bool, ours, flag: str = "--force") -> None:
    """FileExistsError if ``path`` exists and is not a file this package wrote (``ours(path)`` false:
    a user's file, or one edited since), unless ``force``; the message names the file and ``flag``."""
    path = Path(path)
    if force or not (path.exists() or path.is_symlink()):
        return
    if path.is_dir():
        raise IsADirectoryError(f"{path} is a folder; give a file name inside it")
    if not ours(path):
        raise FileExistsError(f"{path} exists and was not written by gentlegrasp_min (or was changed "
                              f"since): refusing to overwrite it; choose another name or pass {flag}")


def result_written_by(kind: str):
    """A check for :func:`refuse_overwrite`: whether a result's file (``<stem>.json`` or the
    ``<stem>.md`` beside it) belongs to a result of ``kind``, i.e. the JSON beside it carries that
    ``kind`` (a table beside a missing or foreign JSON is somebody else's).  A pair written with
    :func:`write_pair` and killed after its commit point is completed first."""
    def ours(path) -> bool:
        recover(Path(path).with_suffix(".json"), [path])
        try:
            d = read_json(Path(path).with_suffix(".json"), "study result")
        except (ValueError, OSError):
            return False
        return isinstance(d, dict) and d.get("kind") == kind
    return ours


def write_pair(files) -> None:
    """Write ``files``, a list of ``(path, bytes)`` (the one a reader checks first LAST, e.g. a result's
    JSON after its markdown), as ONE all-or-nothing save (:func:`write_group`)."""
    write_group([(Path(p), lambda fh, b=b: fh.write(b)) for p, b in files])


def _sha256_file(path: Path) -> str | None:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


def listing(kind: str, files, *, body: Mapping[str, Any] | None = None, also=()) -> bytes:
    """A manifest: the JSON ``body`` with the ``kind``, the package version and the name and SHA-256
    of every file of ``files`` (``(path, bytes)``) and of ``also`` (files already on disk)."""
    listed = {Path(p).name: hashlib.sha256(b).hexdigest() for p, b in files}
    listed.update({Path(p).name: _sha256_file(p) for p in also})
    return (json.dumps({**dict(body or {}), "kind": kind, "package_version": __version__, "files": listed},
                       indent=1) + "\n").encode()


def write_listed(manifest, kind: str, files, *, body: Mapping[str, Any] | None = None, also=()) -> None:
    """Write ``files`` (a list of ``(path, bytes)`` in the manifest's folder) and last ``manifest``
    (:func:`listing` of them) as ONE all-or-nothing save (:func:`write_group`); :func:`listed_in` then
    recognises the files as written by the package and not changed since."""
    text = listing(kind, files, body=body, also=also)
    write_group([(Path(p), lambda fh, b=b: fh.write(b)) for p, b in files]
                + [(Path(manifest), lambda fh: fh.write(text))])


def listed_in(manifest, kind: str):
    """``ours(path)`` for :func:`refuse_overwrite`: True for ``manifest`` itself (a JSON of ``kind``) and
    for a file beside it that it lists with the SHA-256 the file still has (so a file a user changed
    since is not ours any more).  A save that was killed after its commit point is completed first."""
    manifest = Path(manifest)

    def ours(path) -> bool:
        recover(manifest, [path])   # and remove a killed writer's temporary files of ``path``
        try:
            m = read_json(manifest, "manifest")
        except (ValueError, OSError):
            return False
        if not isinstance(m, dict) or m.get("kind") != kind or not isinstance(m.get("files"), dict):
            return False
        path = Path(path)
        if path.resolve() == manifest.resolve():
            return True
        sha = m["files"].get(path.name)
        return path.parent.resolve() == manifest.parent.resolve() and isinstance(sha, str) and \
            path.is_file() and _sha256_file(path) == sha

    return ours


def array_files(path: str | os.PathLike, kind: str, arrays: Mapping[str, np.ndarray],
                metadata: Mapping[str, Any] | None = None) -> list:
    """The ``[(npz, write), (sidecar, write)]`` of :func:`save_arrays`, for a :func:`write_group` of
    several pairs (a model and its check batch)."""
    path = npz_path(path)
    _check_target(path)
    arrays = {k: np.asarray(v) for k, v in arrays.items()}
    for k, v in arrays.items():
        if v.dtype.hasobject:
            raise TypeError(f"array {k!r} has dtype object; only numeric arrays are stored")
    meta = {
        "format_version": FORMAT_VERSION,
        "kind": kind,
        "package_version": __version__,
        "metadata": dict(metadata or {}),
        "arrays": {k: {"shape": list(v.shape), "dtype": str(v.dtype), "sha256": array_checksum(v)}
                   for k, v in arrays.items()},
    }
    text = json.dumps(meta, indent=2, sort_keys=True)  # fails early if metadata is not JSON
    return [(path, lambda fh: np.savez_compressed(fh, **arrays)),
            (_sidecar(path), lambda fh: fh.write(text.encode()))]


def save_arrays(path: str | os.PathLike, kind: str, arrays: Mapping[str, np.ndarray],
                metadata: Mapping[str, Any] | None = None) -> Path:
    """Save ``arrays`` to ``path`` (``.npz``) with a JSON sidecar, as one all-or-nothing save
    (:func:`write_group`).

    Returns the path of the ``.npz`` file.  ``metadata`` must be JSON-serialisable.
    """
    files = array_files(path, kind, arrays, metadata)
    write_group(files)
    return files[0][0]


def written_by_us(path: str | os.PathLike, kind: str) -> bool:
    """Whether ``path`` is a ``.npz`` that :func:`save_arrays` wrote as a ``kind`` and that still
    agrees with its sidecar (names, shapes and dtypes of its arrays; read from the headers only).
    A save that was killed after its commit point is completed first, as a load would."""
    path = npz_path(path)
    recover(_sidecar(path), [path])
    try:
        meta = read_json(_sidecar(path), "metadata sidecar")
        if not isinstance(meta, dict) or meta.get("kind") != kind:
            return False
        spec = _array_spec(_sidecar(path), meta.get("arrays"))
        with zipfile.ZipFile(path) as zf:
            if sorted(zf.namelist()) != sorted(k + ".npy" for k in spec):
                return False
            for k, (shape, dtype, _) in spec.items():
                with zf.open(k + ".npy") as fh:
                    got_shape, _, got_dtype = _read_header(fh, path, k)
                if got_shape != shape or got_dtype != dtype:
                    return False
    except (ValueError, OSError, zipfile.BadZipFile, zlib.error, EOFError):
        return False
    return True


def read_json(path: Path, what: str) -> Any:
    """The JSON of ``path``; ValueError naming the file for a folder, bytes that are not UTF-8 or
    text that is not JSON."""
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{what} {path} is a folder, not a file")
    try:
        return json.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ValueError(f"{what} {path} is not UTF-8 text ({exc})") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{what} {path} is not valid JSON ({exc})") from None


def read_kind(side: Path, what: str, kind: str, *, name: Any = None, version: int = FORMAT_VERSION) -> dict:
    """The JSON sidecar ``side`` (:func:`read_json`), checked to be a dict of ``kind`` and format
    ``version``; ValueError naming ``name`` (default the sidecar itself) otherwise."""
    meta = read_json(side, what)
    name = side if name is None else name
    if not isinstance(meta, dict) or meta.get("kind") != kind:
        got = meta.get("kind") if isinstance(meta, dict) else type(meta).__name__
        raise ValueError(f"{name} holds a {got!r}, expected a {kind!r}: not a {what} of that kind")
    got = meta.get("format_version")
    if got != version or type(got) is not type(version):
        if got is None:
            raise ValueError(f"{name} has no format_version, expected the integer {version!r}")
        if type(got) is type(version):
            said = repr(got)
        else:
            said = f"{got!r} ({ {str: 'a string', bool: 'a boolean', float: 'a float'}.get(type(got), type(got).__name__)})"
        raise ValueError(f"{name} has format version {said}, expected the integer {version!r}")
    return meta


def _array_spec(side: Path, spec: Any) -> dict[str, tuple[tuple[int, ...], np.dtype, str]]:
    """The sidecar's ``arrays`` entry validated: ``{name: (shape, dtype, sha256)}``."""
    if not isinstance(spec, dict):
        raise ValueError(f"metadata sidecar {side}: 'arrays' must be an object {{name: {{shape, dtype, "
                         f"sha256}}}}, got {type(spec).__name__}")
    out = {}
    for name, entry in spec.items():
        if not isinstance(entry, dict):
            raise ValueError(f"metadata sidecar {side}: arrays[{name!r}] must be an object, "
                             f"got {type(entry).__name__}")
        for key in ("shape", "dtype", "sha256"):
            if key not in entry:
                raise ValueError(f"metadata sidecar {side}: arrays[{name!r}] lacks {key!r}; the sidecar "
                                 f"is incomplete or was edited")
        shape, dtype, sha = entry["shape"], entry["dtype"], entry["sha256"]
        if not isinstance(shape, list) or not all(isinstance(n, int) and not isinstance(n, bool) and n >= 0
                                                  for n in shape):
            raise ValueError(f"metadata sidecar {side}: arrays[{name!r}]['shape'] must be a list of "
                             f"integers >= 0, got {shape!r}")
        try:
            dt = np.dtype(dtype) if isinstance(dtype, str) else None
        except TypeError:
            dt = None
        if dt is None or dt.hasobject:
            raise ValueError(f"metadata sidecar {side}: arrays[{name!r}]['dtype'] is not a numeric "
                             f"dtype: {dtype!r}")
        if not isinstance(sha, str):
            raise ValueError(f"metadata sidecar {side}: arrays[{name!r}]['sha256'] must be a string")
        out[name] = (tuple(shape), dt, sha)
    return out


def _read_header(fh, path: Path, name: str) -> tuple[tuple[int, ...], bool, np.dtype]:
    """``(shape, fortran_order, dtype)`` from the ``.npy`` header at the start of ``fh``."""
    version = np.lib.format.read_magic(fh)
    if version == (1, 0):
        shape, fortran, dtype = np.lib.format.read_array_header_1_0(fh)
    elif version in ((2, 0), (3, 0)):
        shape, fortran, dtype = np.lib.format.read_array_header_2_0(fh)
    else:
        raise ValueError(f"array {name!r} in {path} has an unknown .npy format version {version}")
    return tuple(shape), bool(fortran), dtype


#: the largest ratio of data to stored bytes of a zip member, by compression method (deflate: 1032)
_MAX_RATIO = {zipfile.ZIP_STORED: 1, zipfile.ZIP_DEFLATED: 1033}


def _nbytes(shape, dtype: np.dtype) -> int:
    n = dtype.itemsize
    for d in shape:
        n *= int(d)
    return n


def _read_member(zf: zipfile.ZipFile, path: Path, name: str, shape, dtype) -> np.ndarray:
    """Array ``name`` of the archive, its ``.npy`` header compared with the sidecar's shape and dtype
    (and the member's stored size with what they imply) BEFORE the data is decompressed."""
    info = zf.getinfo(name + ".npy")
    with zf.open(info) as fh:
        got_shape, fortran, got_dtype = _read_header(fh, path, name)
        if got_shape != shape or got_dtype != dtype:
            raise ValueError(f"array {name!r} in {path} has shape {tuple(got_shape)} {got_dtype}, "
                             f"sidecar says {shape} {dtype}")
        nbytes = _nbytes(shape, dtype)
        most = info.compress_size * _MAX_RATIO.get(info.compress_type, 1) + 1024
        if info.compress_type in _MAX_RATIO and fh.tell() + nbytes > most:
            raise ValueError(f"array {name!r} in {path} declares {shape} {dtype} ({_checks.nbytes_text(nbytes)}), "
                             f"more than its {info.compress_size} stored bytes can hold: a crafted or corrupt file")
        if info.file_size != fh.tell() + nbytes:
            raise ValueError(f"array {name!r} in {path} is truncated or padded: the archive member holds "
                             f"{info.file_size - fh.tell()} bytes of data, {shape} {dtype} needs {nbytes}")
        arr = np.empty(shape, dtype=dtype, order="F" if fortran else "C")
        buf = memoryview(arr.reshape(-1, order="A").view(np.uint8)) if nbytes else memoryview(b"")
        got = 0
        while got < nbytes:
            n = fh.readinto(buf[got:])
            if not n:
                break
            got += n
    if got != nbytes:
        raise ValueError(f"array {name!r} in {path} is truncated ({got} of {nbytes} bytes)")
    return arr


def load_arrays(path: str | os.PathLike, kind: str) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Load and validate what :func:`save_arrays` wrote; returns ``(arrays, metadata)``.

    Raises ``FileNotFoundError`` for a missing file and ``ValueError`` naming the file for a folder, a
    sidecar of another kind (or not UTF-8, not JSON, lacking an entry), a missing or extra array, a
    shape/dtype mismatch (found in the ``.npy`` headers before anything is decompressed), a checksum
    mismatch or a corrupt archive.  A save that was killed after its commit point is completed first
    (:func:`write_group`).
    """
    given = Path(path)
    if given.is_dir():
        raise ValueError(f"{given} is a folder; give the .npz file written by gentlegrasp_min")
    path = npz_path(path)
    if path != given and not path.exists() and given.is_file():
        raise ValueError(f"{given} is not a .npz file written by gentlegrasp_min (its files end in .npz, with "
                         f"a .json sidecar beside them)")
    side = _sidecar(path)
    recover(side, [path])
    if path.is_dir():
        raise ValueError(f"{path} is a folder, not a .npz file")
    if not path.exists():
        raise FileNotFoundError(f"no such file: {path}")
    if not side.exists():
        raise ValueError(f"{path} has no metadata sidecar {side.name}; it was not written by gentlegrasp_min")
    meta = read_kind(side, "metadata sidecar", kind, name=path)
    if "arrays" not in meta:
        raise ValueError(f"metadata sidecar {side} lacks 'arrays'; the sidecar is incomplete or was edited")
    spec = _array_spec(side, meta["arrays"])
    need = sum(_nbytes(shape, dtype) for shape, dtype, _ in spec.values())
    _checks.memory(f"loading {path} (the arrays its sidecar declares)", need,
                   lambda limit: "refused before decompressing anything")
    try:
        with zipfile.ZipFile(path) as zf:
            members = zf.namelist()
            names = {m[:-4] for m in members if m.endswith(".npy")}
            if names != set(spec) or len(members) != len(names):
                raise ValueError(f"{path} holds arrays {sorted(members)}, its sidecar lists {sorted(spec)}")
            arrays = {k: _read_member(zf, path, k, *spec[k][:2]) for k in sorted(spec)}
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError) as exc:
        raise ValueError(f"{path} is truncated or corrupt ({type(exc).__name__}: {exc})") from None
    for k, v in arrays.items():
        if array_checksum(v) != spec[k][2]:
            raise ValueError(f"array {k!r} in {path} fails its checksum (file modified or corrupt)")
    return arrays, meta


def cache_dir() -> Path:
    """Folder for cached artefacts: ``$GENTLEGRASP_CACHE`` or ``~/.cache/gentlegrasp_min``."""
    env = os.environ.get("GENTLEGRASP_CACHE")
    base = Path(env) if env else Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "gentlegrasp_min"
    return base

