"""The virtual-object study (issue 16, section 2) on tiny sizes: schema, resume, the training sets,
bad arguments, the table and the figure."""
from __future__ import annotations

import json

import numpy as np
import pytest

from gentlegrasp_min.objects import get_object
from gentlegrasp_min.study import VirtualStudy, run_virtual_study
from gentlegrasp_min.study import virtual as V

#: the smallest sizes that run every stage: 2 sampled objects x 1 grasp, 1 epoch, 1 trial per object
TINY = dict(total_grasps=2, epochs=1, trials=1, friction_hold_time=0.5, workers=1, progress=False)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("virtual") / "study.json"
    study = run_virtual_study(ns=(2,), seeds=(0,), out=out, **TINY)
    return study, out


def test_schema_of_points_and_file(tiny):
    study, out = tiny
    assert study.keys() == [("tac3d", "catalog", 7, 0), ("tac3d", "sampled", 2, 0)]
    assert study.profiles == ["tac3d"]
    on_disk = json.loads(out.read_text())
    assert on_disk["kind"] == V.STUDY_KIND and on_disk["sizes"] == study.sizes
    assert [(p["profile"], p["training"], p["n_objects"], p["seed"]) for p in on_disk["points"]] == study.keys()
    for p in study.points:
        assert p["frames"] > 0 and p["epochs_run"] == 1 and np.isfinite(p["test_mse"])
        assert p["demo_grasps"] == p["grasps_per_object"] * p["n_objects"]
        assert set(p["groups"]) == set(V.EVAL_GROUPS)
        for g, ids in V.EVAL_GROUPS.items():
            grp = p["groups"][g]
            assert grp["object_ids"] == list(ids)
            assert grp["trials"] == len(ids) * TINY["trials"]
            assert grp["success_rate"] == grp["successes"] / grp["trials"]
            assert grp["gentle_rate"] == grp["gentle"] / grp["trials"] and grp["gentle"] <= grp["successes"]
            assert set(grp["per_object"]) == {str(i) for i in ids}
            assert grp["outside_count"] == sum(bool(o["outside"]) for o in grp["per_object"].values())
        assert set(p["seconds"]) == {"demos", "train", "evaluate"} and isinstance(p["training_stopped"], str)


def test_total_grasps_are_held_fixed(tiny):
    study, _ = tiny
    # 2 grasps in total: 1 per sampled object; the catalog's 7 objects get round(2/7) -> at least 1
    assert study.point("sampled", 2, 0)["grasps_per_object"] == 1
    assert study.point("catalog", 7, 0)["grasps_per_object"] == 1
    sizes = V.VirtualSizes(total_grasps=700)
    assert [sizes.grasps_for(n) for n in (7, 30, 100)] == [100, 23, 7]
    assert V.VirtualSizes(total_grasps=None, grasps_per_object=5).grasps_for(100) == 5


def test_catalog_baseline_is_labelled_and_is_objects_1_to_7(tiny):
    study, _ = tiny
    base = study.point("catalog", 7, 0)
    assert base["object_ids"] == list(range(1, 8))
    assert "7-object model" in base["label"] and "catalog" in base["label"]
    sampled = study.point("sampled", 2, 0)
    assert sampled["object_ids"] == [1000, 1001] and "sampled" in sampled["label"]
    table = study.to_markdown()
    assert "catalog objects 1-7 (the 7-object model)" in table and "2 sampled objects" in table


def test_no_evaluation_object_among_training_objects(tiny):
    study, _ = tiny
    eval_ids = {i for ids in V.EVAL_GROUPS.values() for i in ids}
    for p in study.points:
        assert not eval_ids & set(p["object_ids"])
    for n, seed in ((100, 0), (100, 2)):   # the full study's largest sets, by id and by value
        objs = V.training_objects("sampled", n, seed)
        V._check_disjoint(objs, V._evaluation_objects())
        values = {(o.mass, o.mu) for o in objs}
        assert not values & {(get_object(i).mass, get_object(i).mu) for i in eval_ids}
    with pytest.raises(RuntimeError, match="evaluation object 10"):
        V._check_disjoint([get_object(1), get_object(10).replace(id=1999)], V._evaluation_objects())


def test_resume_does_not_recompute_and_adds_new_points(tiny, monkeypatch):
    study, out = tiny
    ran = []
    real = V.run_point

    def counting(training, n, seed, sizes, **kw):
        ran.append((kw["profile"], training, n, seed))
        return real(training, n, seed, sizes, **kw)

    monkeypatch.setattr(V, "run_point", counting)
    again = run_virtual_study(ns=(2,), seeds=(0,), out=out, **TINY)
    assert ran == [] and again.points == study.points
    bigger = run_virtual_study(ns=(2, 3), seeds=(0,), out=out, baseline=False, **TINY)
    assert ran == [("tac3d", "sampled", 3, 0)]
    assert set(bigger.keys()) == {("tac3d", "catalog", 7, 0), ("tac3d", "sampled", 2, 0), ("tac3d", "sampled", 3, 0)}
    assert VirtualStudy.load(out).keys() == bigger.keys()
    # the sittings that computed points are recorded with their wall time; one that ran none is not
    runs = VirtualStudy.load(out).meta["runs"]
    assert [(r["points"], r["workers"]) for r in runs] == [(2, 1), (1, 1)]
    assert all(r["wall_s"] > 0 for r in runs)


def test_table_states_the_measured_time(tiny):
    study, _ = tiny
    s = study.seconds()
    assert s["total"] == pytest.approx(sum(sum(p["seconds"].values()) for p in study.points))
    assert s["total"] == pytest.approx(s["demos"] + s["train"] + s["evaluate"])
    table = study.to_markdown()
    assert "Time: the points' own time sums to" in table and "Wall time" in table and "1 sitting" in table
    old = VirtualStudy(sizes=study.sizes, points=study.points, meta={})     # a file from before runs were kept
    assert "Time: the points' own time" in old.to_markdown() and "Wall time" not in old.to_markdown()


def test_resume_refuses_other_sizes_and_other_files(tiny, tmp_path):
    _, out = tiny
    with pytest.raises(ValueError, match="epochs 1 there, 2 here"):
        run_virtual_study(ns=(2,), seeds=(0,), out=out, **{**TINY, "epochs": 2})
    user = tmp_path / "mine.json"
    user.write_text('{"my": "notes"}')
    with pytest.raises(ValueError, match="expected a 'gentlegrasp_min.study.virtual'"):
        run_virtual_study(ns=(2,), seeds=(0,), out=user, **TINY)
    assert user.read_text() == '{"my": "notes"}'


def test_resume_refuses_points_of_another_simulator_and_restart_starts_over(tiny, tmp_path, monkeypatch):
    """Each point records the simulator that made it; a file with points of another simulator (or
    points that recorded none, as files from before did) is refused before any work, and
    restart=True starts it over."""
    from gentlegrasp_min.study.table1 import simulator_fingerprint

    study, out = tiny
    assert all(p["simulator"] == simulator_fingerprint() for p in study.points)
    data = json.loads(out.read_text())
    data["points"][0]["simulator"] = "0123456789ab"
    del data["points"][1]["simulator"]
    old = tmp_path / "old.json"
    old.write_text(json.dumps(data))
    ran = []
    monkeypatch.setattr(V, "run_point", lambda *a, **k: ran.append(a) or {})
    with pytest.raises(ValueError, match=rf"holds 2 of its {len(data['points'])} points made by simulator "
                                         r"0123456789ab, code that did not record it, not by this code's "
                                         r"simulator .*--restart"):
        run_virtual_study(ns=(2,), seeds=(0,), out=old, **TINY)
    assert ran == [] and json.loads(old.read_text()) == data       # refused before any work
    monkeypatch.undo()
    fresh = run_virtual_study(ns=(2,), seeds=(0,), out=old, restart=True, **{**TINY, "baseline": False})
    assert fresh.keys() == [("tac3d", "sampled", 2, 0)] and VirtualStudy.load(old).keys() == fresh.keys()
    assert fresh.points[0]["simulator"] == simulator_fingerprint()
    with pytest.raises(TypeError, match="restart"):
        run_virtual_study(ns=(2,), seeds=(0,), out=old, restart="yes", **TINY)


@pytest.mark.parametrize("kwargs, error, match", [
    ({"ns": (0,)}, ValueError, r"ns\[0\]"),
    ({"ns": (7, 7)}, ValueError, "repeated"),
    ({"ns": ()}, ValueError, "at least one"),
    ({"ns": 7}, TypeError, "ns must be a sequence"),
    ({"seeds": (-1,)}, ValueError, r"seeds\[0\]"),
    ({"profiles": ("gelsight",)}, ValueError, "profile must be one of"),
    ({"profiles": "tac3d"}, TypeError, "profiles must be a non-empty sequence"),
    ({"profiles": ("tac3d", "tac3d")}, ValueError, "repeated"),
    ({"total_grasps": 10, "grasps_per_object": 3}, ValueError, "at most one"),
    ({"total_grasps": 0}, ValueError, "total_grasps"),
    ({"trials": 0}, ValueError, "trials"),
    ({"epochs": 0}, ValueError, "epochs"),
    ({"workers": 0}, ValueError, "workers"),
    ({"friction_hold_time": 0.0}, ValueError, "friction_hold_time"),
    ({"baseline": "yes"}, TypeError, "baseline"),
])
def test_bad_arguments_raise_before_any_work(kwargs, error, match, monkeypatch, tmp_path):
    monkeypatch.setattr(V, "run_point", lambda *a, **k: pytest.fail("ran a point"))
    with pytest.raises(error, match=match):
        run_virtual_study(**{"ns": (2,), "seeds": (0,), "progress": False, "out": tmp_path / "s.json", **kwargs})
    assert not (tmp_path / "s.json").exists()


def test_training_sets():
    assert [o.id for o in V.training_objects("catalog", 7, 3)] == list(range(1, 8))
    assert V.training_objects("sampled", 30, 1)[:7] == V.training_objects("sampled", 7, 1)   # nested
    with pytest.raises(ValueError, match="catalog training set has 7"):
        V.training_objects("catalog", 30, 0)
    with pytest.raises(ValueError, match="training must be one of"):
        V.training_objects("human", 7, 0)


def _fake_point(training, n, seed, success, gentle):
    groups = {g: {"object_ids": list(ids), "trials": 10 * len(ids), "successes": 0, "success_rate": success,
                  "gentle": 0, "gentle_rate": gentle, "outside_count": 1, "per_object": {}}
              for g, ids in V.EVAL_GROUPS.items()}
    return {"profile": "tac3d", "training": training, "label": V.TRAININGS["catalog"] if training == "catalog" else f"{n} sampled objects",
            "n_objects": n, "seed": seed, "object_ids": [], "grasps_per_object": 1, "demo_grasps": n,
            "skipped_grasps": 0, "frames": 100 * (seed + 1), "test_mse": 0.01, "epochs_run": 1,
            "groups": groups, "seconds": {}}


def test_rows_mean_and_sample_std_over_seeds():
    points = [_fake_point("sampled", 30, s, x, x / 2) for s, x in enumerate((0.5, 0.7, 0.9))]
    points.append(_fake_point("catalog", 7, 0, 0.8, 0.4))
    study = VirtualStudy(sizes=V.FULL.to_dict(), points=points)
    rows = study.rows()
    assert [r["training"] for r in rows] == ["catalog", "sampled"]
    r = rows[1]
    assert r["seeds"] == 3 and r["8-14_success_mean"] == pytest.approx(0.7)
    assert r["8-14_success_std"] == pytest.approx(np.std([0.5, 0.7, 0.9], ddof=1))
    assert r["frames_mean"] == pytest.approx(200.0)
    assert np.isnan(rows[0]["8-14_success_std"])   # one seed: no spread, shown without one
    table = study.to_markdown()
    assert "70 ± 20 %" in table and "| 80 % |" in table
    short = study.summary_markdown().splitlines()
    assert short[0] == "| sensor | training | 8-14 success | 8-14 gentle | 15-16 success | 15-16 gentle |"
    assert short[2:] == ["| tac3d | catalog objects 1-7 | 80 % | 40 % | 80 % | 40 % |",
                         "| tac3d | 30 sampled objects | 70 ± 20 % | 35 ± 10 % | 70 ± 20 % | 35 ± 10 % |"]


def test_plot_is_legible(tiny):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gentlegrasp_min import plotstyle

    study, _ = tiny
    fig = study.plot()
    assert plotstyle.audit(fig) == []
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert any("7-object model" in s for s in labels) and any("sampled" in s for s in labels)
    plt.close(fig)


def test_points_in_parallel_processes_match_the_serial_ones(tiny, tmp_path):
    """Demonstrations bit for bit; the training (one thread in the main process or in a worker) to
    float32 rounding only, so the closed loop is compared by its counts, not bit for bit."""
    serial, _ = tiny
    parallel = run_virtual_study(ns=(2,), seeds=(0,), out=tmp_path / "p.json", **{**TINY, "workers": 2})
    assert parallel.keys() == serial.keys()
    for key in serial.keys():
        a, b = parallel.point(*key[1:], profile=key[0]), serial.point(*key[1:])
        for k in ("object_ids", "grasps_per_object", "demo_grasps", "skipped_grasps", "frames", "epochs_run"):
            assert a[k] == b[k], k
        assert a["test_mse"] == pytest.approx(b["test_mse"], rel=1e-4)
        for g in V.EVAL_GROUPS:
            assert a["groups"][g]["trials"] == b["groups"][g]["trials"]
            assert a["groups"][g]["per_object"].keys() == b["groups"][g]["per_object"].keys()


def _parser():
    import argparse

    from gentlegrasp_min.cli.study import add_virtual

    parser = argparse.ArgumentParser(prog="python -m gentlegrasp_min study")
    add_virtual(parser.add_subparsers(dest="command", required=True))
    return parser


def test_cli_runs_a_tiny_study_and_writes_json_and_table(tmp_path, capsys):
    from gentlegrasp_min.cli.args import run_command

    out = tmp_path / "v.json"
    args = _parser().parse_args(["virtual", "--fast", "--ns", "2", "--seeds", "0", "--no-baseline",
                                 "--total-grasps", "2", "--epochs", "1", "--trials", "1", "--workers", "1", "--sensor", "tac3d",
                                 "--out", str(out)])
    assert run_command(args.func, args) == 0
    study = VirtualStudy.load(out)
    assert study.keys() == [("tac3d", "sampled", 2, 0)]
    assert study.command == ("python -m gentlegrasp_min study virtual --ns 2 --seeds 0 --sensor tac3d --total-grasps 2 "
                             f"--epochs 1 --trials 1 --no-baseline --fast --workers 1 --out {out}")
    assert out.with_suffix(".md").read_text() == study.to_markdown()
    assert "2 sampled objects" in capsys.readouterr().out
    # a finished study moved elsewhere and resumed there: nothing computed, and the file and its table
    # both name the command that now stands for it (before, only the table did)
    moved = tmp_path / "moved.json"
    moved.write_text(out.read_text())
    args = _parser().parse_args(["virtual", "--fast", "--ns", "2", "--seeds", "0", "--no-baseline",
                                 "--total-grasps", "2", "--epochs", "1", "--trials", "1", "--workers", "1", "--sensor", "tac3d",
                                 "--out", str(moved)])
    assert run_command(args.func, args) == 0
    again = VirtualStudy.load(moved)
    assert again.points == study.points and again.command.endswith(f"--out {moved}")
    assert moved.with_suffix(".md").read_text() == again.to_markdown()


def test_cli_never_overwrites_a_table_it_did_not_write(tmp_path, capsys):
    from gentlegrasp_min.cli.args import run_command

    out = tmp_path / "notes.json"
    mine = out.with_suffix(".md")
    mine.write_text("# my notes\n")
    argv = ["virtual", "--fast", "--ns", "2", "--seeds", "0", "--no-baseline", "--total-grasps", "2",
            "--epochs", "1", "--trials", "1", "--workers", "1", "--sensor", "tac3d", "--out", str(out)]
    args = _parser().parse_args(argv)
    assert run_command(args.func, args) == 2                      # refused before any work
    assert "notes.md exists and was not written by gentlegrasp_min" in capsys.readouterr().err
    assert mine.read_text() == "# my notes\n" and not out.exists()
    args = _parser().parse_args(argv + ["--force"])
    assert run_command(args.func, args) == 0
    assert mine.read_text() == VirtualStudy.load(out).to_markdown()
    args = _parser().parse_args(argv)                             # its own table: rewritten on resume
    assert run_command(args.func, args) == 0
    data = json.loads(out.read_text())                            # points of another simulator:
    data["points"][0]["simulator"] = "0123456789ab"               # one clean error, then --restart
    out.write_text(json.dumps(data))
    assert run_command(args.func, _parser().parse_args(argv)) == 2
    assert "made by simulator 0123456789ab" in capsys.readouterr().err
    args = _parser().parse_args(argv + ["--restart"])
    assert run_command(args.func, args) == 0
    assert VirtualStudy.load(out).points[0]["simulator"] != "0123456789ab"


def test_cli_bad_arguments_are_one_clean_error(tmp_path, capsys):
    from gentlegrasp_min.cli.args import run_command

    with pytest.raises(SystemExit):
        _parser().parse_args(["virtual", "--total-grasps", "7", "--grasps-per-object", "1"])
    args = _parser().parse_args(["virtual", "--ns", "0", "--out", str(tmp_path / "v.json")])
    assert run_command(args.func, args) == 2
    assert "ns[0]" in capsys.readouterr().err


def test_profiles_are_part_of_the_point(tiny):
    study, _ = tiny
    other = dict(study.point("sampled", 2, 0), profile="ideal")
    both = VirtualStudy(sizes=study.sizes, points=study.points + [other])
    assert both.profiles == ["ideal", "tac3d"]
    with pytest.raises(KeyError, match="several profiles"):
        both.point("sampled", 2, 0)
    assert both.point("sampled", 2, 0, profile="ideal") is other
    rows = both.rows()
    assert [(r["profile"], r["training"]) for r in rows] == [("ideal", "sampled"), ("tac3d", "catalog"),
                                                             ("tac3d", "sampled")]
    assert "| ideal | 2 sampled objects |" in both.to_markdown()
    import matplotlib.pyplot as plt

    from gentlegrasp_min import plotstyle

    fig = both.plot()
    assert plotstyle.audit(fig) == []
    assert any(", ideal, " in s for s in fig.axes[0].get_legend_handles_labels()[1])
    plt.close(fig)


def test_paired_difference_pairs_by_seed_and_rejects_bad_arguments():
    points = [_fake_point("sampled", 30, s, x, g) for s, x, g in ((2, 0.9, 0.5), (0, 0.5, 0.3), (1, 0.7, 0.1))]
    points += [_fake_point("catalog", 7, s, 0.8, g) for s, g in ((1, 0.2), (0, 0.1))]
    study = VirtualStudy(sizes=V.FULL.to_dict(), points=points)
    got = study.paired_difference(30)
    assert list(got) == [0, 1] and got[0] == pytest.approx(0.2) and got[1] == pytest.approx(-0.1)   # seed 2: no pair
    assert study.paired_difference(30, quantity="success") == pytest.approx({0: -0.3, 1: -0.1})
    assert V.paired_gain(study, 30) == got
    with pytest.raises(ValueError, match="quantity"):
        study.paired_difference(30, quantity="drops")
    with pytest.raises(ValueError, match="group"):
        study.paired_difference(30, group="1-7")
    with pytest.raises(KeyError, match="N=100"):
        study.paired_difference(100)
    both = VirtualStudy(sizes=study.sizes, points=points + [dict(points[0], profile="ideal")])
    with pytest.raises(ValueError, match="name one with profile"):
        both.paired_difference(30)
    assert both.paired_difference(30, profile="tac3d") == got


def test_per_object_table_is_the_mean_over_seeds(tiny):
    study, _ = tiny
    table = study.per_object_markdown("gentle")
    head = table.splitlines()[0]
    assert all(f" {i} |" in head for i in range(8, 17))
    p = study.point("sampled", 2, 0)
    want = f"{100 * p['groups']['15-16']['per_object']['16']['gentle_rate']:.0f}"
    assert table.splitlines()[3].rstrip(" |").endswith(want) and "mean over the seeds" in table
    with pytest.raises(ValueError, match="quantity"):
        study.per_object_markdown("drops")
