"""A re-run after a crash: a save killed after its commit point never spoils a later save, the
"written by us" checks complete it first, and a crafted file is refused before it is inflated."""

from __future__ import annotations

import json
import re
import os
import struct
import zipfile

import numpy as np
import pytest

from gentlegrasp_min import io


def _arrays(n):
    return {"a": np.arange(float(n)), "b": np.full(n, n, dtype=np.int32)}


def _killed_save(monkeypatch, path, n, *, at_replace: int):
    """``save_arrays(path, n)`` stopped (as by a kill) at its ``at_replace``-th ``os.replace``: 1 is the
    commit point, 2 the first file moved into place, 3 the sidecar."""
    real, calls = os.replace, [0]

    def replace(*a, **k):
        calls[0] += 1
        if calls[0] == at_replace:
            raise KeyboardInterrupt("killed")
        return real(*a, **k)

    monkeypatch.setattr(os, "replace", replace)
    with pytest.raises(KeyboardInterrupt):
        io.save_arrays(path, "k", _arrays(n), {"n": n})
    monkeypatch.setattr(os, "replace", real)


def _leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def _loads_as(path, n):
    arrays, meta = io.load_arrays(path, "k")
    assert meta["metadata"]["n"] == n and np.array_equal(arrays["a"], np.arange(float(n)))


@pytest.mark.parametrize("at_replace", [2, 3])
def test_a_rerun_after_a_save_killed_past_its_commit_point_leaves_the_rerun(tmp_path, monkeypatch, at_replace):
    path = tmp_path / "d.npz"
    io.save_arrays(path, "k", _arrays(3), {"n": 3})
    _killed_save(monkeypatch, path, 5, at_replace=at_replace)
    io.save_arrays(path, "k", _arrays(7), {"n": 7})   # the user runs the command again
    _loads_as(path, 7)
    _loads_as(path, 7)
    assert not _leftovers(tmp_path)


def test_a_commit_record_older_than_the_sidecar_is_dropped_not_applied(tmp_path, monkeypatch):
    """As an earlier version left it: a killed save's commit record without its files, beside a later
    good save."""
    path = tmp_path / "d.npz"
    io.save_arrays(path, "k", _arrays(3), {"n": 3})
    _killed_save(monkeypatch, path, 5, at_replace=2)
    record = next(tmp_path.glob(".*.commit"))
    aside = tmp_path / "aside"
    os.rename(record, aside)
    for tmp in tmp_path.glob(".*.tmp"):
        tmp.unlink()
    io.save_arrays(path, "k", _arrays(7), {"n": 7})
    os.rename(aside, record)
    t = path.with_suffix(".json").stat().st_mtime_ns
    os.utime(record, ns=(t - 10**9, t - 10**9))
    _loads_as(path, 7)
    assert not _leftovers(tmp_path)


def test_written_by_us_completes_a_save_killed_while_moving_its_files(tmp_path, monkeypatch):
    """Killed between the data file and the sidecar: the rerun of ``generate`` must not be refused
    with "exists and was not written by gentlegrasp_min"."""
    path = tmp_path / "d.npz"
    io.save_arrays(path, "k", _arrays(3), {"n": 3})
    _killed_save(monkeypatch, path, 5, at_replace=3)
    assert io.written_by_us(path, "k")
    _loads_as(path, 5)
    assert not _leftovers(tmp_path)


def test_a_later_single_file_write_removes_a_killed_writes_temporary_file(tmp_path):
    target = tmp_path / "report.md"
    stale = tmp_path / ".report.md.999999999-abcd.tmp"   # a writer (no such process) killed mid-write
    stale.write_bytes(b"half")
    io.atomic_write_bytes(target, lambda fh: fh.write(b"done"))
    assert target.read_bytes() == b"done" and not _leftovers(tmp_path)


# ---------------------------------------------------------------- files that would eat the memory

def test_declared_sizes_beyond_the_memory_limit_are_refused_before_anything_is_allocated(tmp_path, monkeypatch):
    path = io.save_arrays(tmp_path / "z.npz", "k", {"a": np.zeros(2 ** 18)})   # 2 MiB of zeros, 2 kB on disk
    monkeypatch.setenv("GENTLEGRASP_MEMORY_LIMIT", str(1 / 1024))              # 1 MiB
    allocated = []
    real_empty = np.empty
    monkeypatch.setattr(np, "empty", lambda *a, **k: allocated.append(a) or real_empty(*a, **k))
    with pytest.raises(ValueError, match=r"z\.npz .* would need 2\.0 MiB of memory; refused before decompressing"):
        io.load_arrays(path, "k")
    assert not allocated


def _forge_sizes(path, member: str, file_size: int):
    """Rewrite the uncompressed size that the zip's headers give ``member``."""
    data = bytearray(path.read_bytes())
    name = member.encode()
    for sig, at in ((b"PK\x03\x04", 22), (b"PK\x01\x02", 24)):
        i = data.find(sig)
        while i >= 0:
            name_at = i + (30 if sig == b"PK\x03\x04" else 46)
            if data[name_at:name_at + len(name)] == name:
                data[i + at:i + at + 4] = struct.pack("<I", file_size)
            i = data.find(sig, i + 4)
    path.write_bytes(bytes(data))


def test_a_member_declaring_more_than_its_stored_bytes_can_hold_is_refused_uninflated(tmp_path, monkeypatch):
    path = io.save_arrays(tmp_path / "z.npz", "k", {"a": np.zeros(4)})
    shape = (2 ** 26,)   # 512 MiB, under the memory limit
    header = io_header(shape)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("a.npy", header + b"\0" * 4096)
    _forge_sizes(path, "a.npy", len(header) + 8 * shape[0])
    side = path.with_suffix(".json")
    meta = json.loads(side.read_text())
    meta["arrays"]["a"]["shape"] = list(shape)
    side.write_text(json.dumps(meta))
    allocated = []
    real_empty = np.empty
    monkeypatch.setattr(np, "empty", lambda *a, **k: allocated.append(a) or real_empty(*a, **k))
    with pytest.raises(ValueError, match=r"array 'a' in .*z\.npz declares \(67108864,\) float64 \(512\.0 MiB\), "
                                         r"more than its \d+ stored bytes can hold"):
        io.load_arrays(path, "k")
    assert not allocated


def io_header(shape) -> bytes:
    import io as _io

    buf = _io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": "<f8", "fortran_order": False, "shape": shape})
    return buf.getvalue()


def test_the_checksum_hashes_the_arrays_memory_without_a_copy():
    import tracemalloc

    arr = np.arange(5_000_000, dtype=np.float64)   # 40 MB
    want = io.array_checksum(arr)
    tracemalloc.start()
    try:
        assert io.array_checksum(arr) == want
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 1 << 20, f"the checksum allocated {peak} bytes"
    import hashlib

    h = hashlib.sha256(b"float64" + b"(5000000,)" + arr.tobytes())
    assert want == h.hexdigest()   # the same checksum as before: saved files still verify
    assert io.array_checksum(np.zeros((0, 3))) == io.array_checksum(np.zeros((0, 3)))


@pytest.mark.parametrize("value, said", [("1", "'1' (a string)"), (1.0, "1.0 (a float)"), (True, "True (a boolean)"),
                                         (2, "2,")])
def test_a_format_version_of_the_wrong_type_says_so(tmp_path, value, said):
    path = io.save_arrays(tmp_path / "d.npz", "k", _arrays(2))
    side = path.with_suffix(".json")
    meta = json.loads(side.read_text())
    meta["format_version"] = value
    side.write_text(json.dumps(meta))
    with pytest.raises(ValueError, match=rf"has format version {re.escape(said)} expected the integer 1"
                       if said.endswith(",") else rf"has format version {re.escape(said)}, expected the integer 1"):
        io.load_arrays(path, "k")


def test_an_existing_file_without_the_npz_suffix_is_named_not_reported_missing(tmp_path):
    notes = tmp_path / "passwd"
    notes.write_text("root:x:0:0")
    with pytest.raises(ValueError, match=r"passwd is not a \.npz file written by gentlegrasp_min"):
        io.load_arrays(notes, "k")


@pytest.mark.slow
def test_a_writer_killed_at_every_step_then_rerun_leaves_the_reruns_result(tmp_path):
    """kill -9 at every step of a save, then the same save run again (no load between): the re-run's
    result loads, and nothing of the killed save is applied over it later."""
    from test_faults import _crash_at_each_step

    path = tmp_path / "d.npz"
    io.save_arrays(path, "k", _arrays(3), {"n": 3})

    def check(step, finished):
        io.save_arrays(path, "k", _arrays(7), {"n": 7})   # the re-run
        _loads_as(path, 7)
        _loads_as(path, 7)
        assert not _leftovers(tmp_path), f"step {step}: left {_leftovers(tmp_path)}"
        io.save_arrays(path, "k", _arrays(3), {"n": 3})

    steps = _crash_at_each_step(tmp_path, "", 'io.save_arrays("d.npz", "k", {"a": np.arange(5.0), '
                                '"b": np.full(5, 5, dtype=np.int32)}, {"n": 5})', check)
    assert steps > 5
