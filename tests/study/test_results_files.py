"""The shared result container (gentlegrasp_min.results): the committed results load and save again to
the bytes on disk, and a save refuses what it did not write."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from gentlegrasp_min.results import JsonResult, PairedResult, Result

DATA = Path(__file__).resolve().parents[2] / "data"


def test_table1_study_resaves_to_the_committed_bytes(tmp_path):
    from gentlegrasp_min.study import Table1Study

    study = Table1Study.load(DATA / "table1_study")
    assert isinstance(study, PairedResult)
    md, js = study.save(tmp_path / "table1_study")
    assert js.read_bytes() == (DATA / "table1_study.json").read_bytes()
    assert md.read_bytes() == (DATA / "table1_study.md").read_bytes()


def test_virtual_study_resaves_to_the_committed_bytes(tmp_path):
    from gentlegrasp_min.study import VirtualStudy

    study = VirtualStudy.load(DATA / "virtual_study.json")
    assert isinstance(study, JsonResult)
    assert study.save(tmp_path / "v.json").read_bytes() == (DATA / "virtual_study.json").read_bytes()
    assert study.to_markdown() == (DATA / "virtual_study.md").read_text()


def test_measured_table1_loads_and_saves_its_rows(tmp_path):
    """The committed Table I (an older file, without kind; its .md holds notes) saves the same rows."""
    from gentlegrasp_min.study.ablation import Table1 as Alias
    from gentlegrasp_min.study.table1 import TABLE1_KIND, Table1, load_measured

    assert Alias is Table1
    table = load_measured()
    md, js = table.save(tmp_path / "t1")
    saved, committed = json.loads(js.read_text()), json.loads((DATA / "table1_measured.json").read_text())
    assert saved["kind"] == TABLE1_KIND and set(saved["files"]) == {"t1.md"}
    for key in ("rows", "confusion", "edges", "params", "ratio"):
        assert saved[key] == committed[key], key
    assert Table1.load(tmp_path / "t1") == table
    again = table.files(tmp_path / "t1")
    assert [b for _, b in again] == [md.read_bytes(), js.read_bytes()]


@pytest.mark.parametrize("stem", ["eq13_readings", "history_study"])
def test_one_shot_results_rebuild_from_their_json(stem):
    from gentlegrasp_min.study import HistoryStudy, ReadingsResult

    d = json.loads((DATA / f"{stem}.json").read_text())
    if stem == "eq13_readings":
        parts = {None: d}
        cls = ReadingsResult
    else:
        parts, cls = d["profiles"], HistoryStudy
    for part in parts.values():
        res = cls.from_dict(part)
        assert isinstance(res, Result) and res.KIND == d["kind"]
        assert all(res.to_dict()[k] == part[k] for k in res.to_dict())


def test_a_paired_save_refuses_a_file_it_did_not_write(tmp_path):
    from gentlegrasp_min.study import Table1Study

    study = Table1Study.load(DATA / "table1_study")
    (tmp_path / "mine.md").write_text("my notes")
    with pytest.raises(FileExistsError, match="mine.md"):
        study.save(tmp_path / "mine")
    assert (tmp_path / "mine.md").read_text() == "my notes"
    study.save(tmp_path / "mine", force=True)
    study.save(tmp_path / "mine")                      # its own pair: replaced without force
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(ValueError, match="not valid JSON"):
        Table1Study.load(tmp_path / "bad")
