"""The closed-loop table of every controller: the counts are the evaluation's, every controller appears,
the file round-trips and refuses a user's file, bad input is named."""

from __future__ import annotations

import pytest

from gentlegrasp_min.evaluate import evaluate_controller, make_controller
from gentlegrasp_min.evaluate.result import is_gentle
from gentlegrasp_min.study.closed_loop import CONTROLLERS, ClosedLoopTable, closed_loop_table

PICK = ["teacher (decreasing eq. 13)", "constant 3 N"]


@pytest.fixture(scope="module")
def table():
    return closed_loop_table(PICK, groups={"9": (9,), "8,10": (8, 10)}, profiles=("tac3d",), seeds=(0, 1), trials=2,
                             require_lift_off=True)


def test_counts_are_those_of_the_same_evaluation(table):
    assert len(table.rows) == 2 * 2 * 2          # controllers x groups x seeds
    for c in PICK:
        name, kw = CONTROLLERS[c]
        for seed in (0, 1):
            res = evaluate_controller(make_controller(name, **kw), [8, 10], 2, seed=seed, profile="tac3d",
                                      progress=False, keep_traces=False, require_lift_off=True)
            row = next(r for r in table.rows if (r["controller"], r["group"], r["seed"]) == (c, "8,10", seed))
            assert row["trials"] == 4
            assert row["held"] == sum(bool(r["success"]) for r in res.records)
            assert row["gentle"] == sum(is_gentle(r) for r in res.records)
            assert sum(row["failures"].values()) == row["trials"] - row["held"]
            assert [sum(v[k] for v in row["per_object"].values()) for k in range(3)] == \
                [row["held"], row["gentle"], row["trials"]]


def test_rates_are_per_seed_means_and_every_controller_is_in_the_markdown(table, tmp_path):
    r = table.rates(PICK[1], "tac3d", "9")
    per_seed = [row["held"] / row["trials"] for row in table.rows
                if (row["controller"], row["group"]) == (PICK[1], "9")]
    assert r["success"][0] == pytest.approx(sum(per_seed) / 2) and r["trials"] == 4
    text = table.to_markdown()
    assert all(f"| {c} |" in text for c in PICK) and "require_lift_off" in text
    md, js = table.save(tmp_path / "t")
    back = ClosedLoopTable.load(tmp_path / "t")
    assert back.rows == table.rows and back.to_markdown() == text
    (tmp_path / "mine.md").write_text("my notes")
    with pytest.raises(FileExistsError):
        table.save(tmp_path / "mine")


def test_bad_input_is_named_before_any_trial():
    with pytest.raises(ValueError, match="controllers"):
        closed_loop_table(["teacher"])
    with pytest.raises(ValueError, match="profiles"):
        closed_loop_table(PICK, profiles=("tac3d-2mm",))
    with pytest.raises(ValueError, match="trials"):
        closed_loop_table(PICK, trials=0)
    with pytest.raises(KeyError):
        ClosedLoopTable([], {}).rates("x", "tac3d", "9")


@pytest.mark.parametrize("value", ["abc", "-1", "inf"])
def test_a_bad_steadiness_tolerance_is_one_error_line_before_any_trial(value, tmp_path, capsys):
    from gentlegrasp_min.cli import main

    assert main(["study", "closed-loop", "--steady-tol", value, "--out", str(tmp_path / "t")]) == 2
    assert "--steady-tol must be" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())
