"""``train``'s messages name the real problem: a file that is not a dataset, a NaN time budget."""

from __future__ import annotations

import pytest

from gentlegrasp_min.cli import main


@pytest.mark.parametrize("argv, match", [
    (["--data", "{tmp}/passwd"], "passwd is not a .npz file written by gentlegrasp_min"),
    (["--data", "{tmp}/passwd", "--max-minutes", "nan"], "--max-minutes must be a finite number of minutes"),
    (["--data", "{tmp}/missing.npz"], "no such file"),
])
def test_train_bad_values_name_the_problem(tmp_path, capsys, argv, match):
    (tmp_path / "passwd").write_text("root:x:0:0:root:/root:/bin/bash\n")
    status = main(["train", "--out", str(tmp_path / "m")] + [a.replace("{tmp}", str(tmp_path)) for a in argv])
    err = capsys.readouterr().err
    assert status == 2 and match in err and "Traceback" not in err, err
    assert "passwd.npz" not in err


def test_table1_names_max_minutes(tmp_path, capsys):
    status = main(["table1", "--data", str(tmp_path / "d.npz"), "--out", str(tmp_path / "t"), "--max-minutes", "nan"])
    assert status == 2 and "--max-minutes" in capsys.readouterr().err
