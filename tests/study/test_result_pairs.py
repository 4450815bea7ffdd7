"""A study's ``.json`` and ``.md`` are one save: a kill at any step of writing them leaves the old
pair or the new one (completed by the next run or check), never a new JSON beside an old table."""

from __future__ import annotations

import json
import os
from pathlib import Path


from gentlegrasp_min import io
from gentlegrasp_min.cli import study as cli_study


def _killed_at(monkeypatch, step: int, write) -> bool:
    """``write()`` with its ``step``-th ``os.replace`` raising (as a kill would stop it); True if it
    finished first."""
    real, calls = os.replace, [0]

    def replace(*a, **k):
        calls[0] += 1
        if calls[0] == step:
            raise KeyboardInterrupt("killed")
        return real(*a, **k)

    monkeypatch.setattr(os, "replace", replace)
    try:
        write()
        return True
    except KeyboardInterrupt:
        return False
    finally:
        monkeypatch.setattr(os, "replace", real)


def _pair(js: Path, md: Path) -> tuple:
    return json.loads(js.read_text())["v"], md.read_text().split()[-1]


def test_a_study_result_killed_at_every_step_is_the_old_pair_or_the_new(tmp_path, monkeypatch, capsys):
    js, md = tmp_path / "r.json", tmp_path / "r.md"
    kind = cli_study.READINGS_KIND

    def write(v):
        cli_study._write_result(js, md, {"kind": kind, "v": v}, f"table {v}")

    write("old")
    seen = set()
    for step in range(1, 20):
        finished = _killed_at(monkeypatch, step, lambda: write("new"))
        assert io.result_written_by(kind)(md)   # what the rerun checks first: it completes the pair
        v_js, v_md = _pair(js, md)
        assert v_js == v_md, f"step {step}: a new JSON beside an old table"
        assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]
        seen.add(v_js)
        if finished:
            break
        write("old")
    assert seen == {"old", "new"}
    capsys.readouterr()


def test_study_virtual_writes_its_json_and_table_as_one_save(tmp_path, monkeypatch, capsys):
    """The resumable JSON is written by the study at every point; the final JSON and its table are
    then one save."""
    out = tmp_path / "v.json"
    md = out.with_suffix(".md")
    version, step = ["old"], [0]

    class Study:
        def __init__(self, v):
            self.v = v

        def to_markdown(self):
            return f"table {self.v}"

        def json_bytes(self):
            return json.dumps({"kind": cli_study.VIRTUAL_KIND, "v": self.v}).encode()

    def fake_study(*a, out, table=None, **k):
        s = Study(version[0])
        if table is None:   # the last point's save, as the study makes it
            io.atomic_write_bytes(Path(out), lambda fh: fh.write(s.json_bytes()))
        else:
            io.write_pair([(table, s.to_markdown().encode()), (Path(out), s.json_bytes())])
        s.v = version[0] + "!"   # the study's final state differs from the last point's file
        if step[0]:
            arm(step[0])
        return s

    real = os.replace

    def arm(n):
        calls = [0]

        def replace(*a, **k):
            calls[0] += 1
            if calls[0] == n:
                raise KeyboardInterrupt("killed")
            return real(*a, **k)
        monkeypatch.setattr(os, "replace", replace)

    monkeypatch.setattr(cli_study, "run_virtual_study", fake_study)
    import argparse

    parser = argparse.ArgumentParser()
    cli_study.add_cli(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["study", "virtual", "--out", str(out), "--fast"])
    assert args.func(args) == 0
    seen = set()
    for n in range(1, 12):
        version[0], step[0] = "new", n
        try:
            args.func(args)
            finished = True
        except KeyboardInterrupt:
            finished = False
        monkeypatch.setattr(os, "replace", real)
        assert io.result_written_by(cli_study.VIRTUAL_KIND)(md)
        v_js, v_md = _pair(out, md)
        assert v_md.startswith(v_js.rstrip("!")) and v_js.endswith("!") == v_md.endswith("!"), \
            f"step {n}: JSON {v_js!r} beside table {v_md!r}"
        seen.add(v_md)
        if finished:
            break
        version[0], step[0] = "old", 0
        args.func(args)
    assert "new!" in seen
    capsys.readouterr()
