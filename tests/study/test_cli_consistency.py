"""The commands agree with each other: one --workers rule, one --sensor default for the studies, the
options study table1 takes study virtual takes too, defaults that never point at committed results."""

from __future__ import annotations

import pytest

from gentlegrasp_min.cli import build_parser
from gentlegrasp_min.cli import study as cli_study
from gentlegrasp_min.cli.args import run_command
from gentlegrasp_min.sim.runner import RunInterrupted
from gentlegrasp_min.study import virtual as V

COMMANDS = (["evaluate"], ["train"], ["generate"], ["reproduce"], ["study", "table1"],
            ["study", "virtual"], ["study", "readings"], ["study", "history"], ["study", "closed-loop"])


def _sub(*names):
    """The argparse parser of a (sub-)command."""
    p = build_parser()
    for n in names:
        act = next(a for a in p._actions if a.__class__.__name__ == "_SubParsersAction")
        p = act.choices[n]
    return p


@pytest.mark.parametrize("cmd", COMMANDS, ids=" ".join)
def test_every_workers_option_defaults_to_one_per_core(cmd):
    p = _sub(*cmd)
    act = next((a for a in p._actions if "--workers" in a.option_strings), None)
    assert act.default == 0 and "one per core" in act.help
    with pytest.raises(SystemExit):
        p.parse_args(["--workers", "-1"])


def test_the_studies_default_to_both_sensors():
    assert build_parser().parse_args(["study", "table1"]).sensor == "both"
    assert build_parser().parse_args(["study", "virtual"]).profiles == ["both"]
    assert cli_study._virtual_profiles(["both"]) == ["ideal", "tac3d"]
    assert cli_study._virtual_profiles(["tac3d", "ideal"]) == ["tac3d", "ideal"]


def test_table1_help_shows_a_single_percent_sign():
    text = _sub("study", "table1").format_help()
    assert "100 %" in text and "%%" not in text


def _virtual_args(*extra):
    return build_parser().parse_args(["study", "virtual", "--fast", "--ns", "2", "--seeds", "0", *extra])


def test_virtual_takes_no_progress_and_writes_to_the_working_directory(tmp_path, monkeypatch):
    seen = {}

    class Done:
        def to_markdown(self):
            return "the table"

        def json_bytes(self):
            return b"{}"

    def fake(*a, **kw):
        seen.update(kw)
        return Done()

    monkeypatch.setattr(cli_study, "run_virtual_study", fake)
    monkeypatch.chdir(tmp_path)
    args = _virtual_args("--no-progress")
    assert run_command(args.func, args) == 0
    assert seen["progress"] is False and seen["out"] == "virtual_study_fast.json"
    assert seen["profiles"] == ["ideal", "tac3d"] and seen["workers"] >= 1
    assert "--out virtual_study_fast.json" in seen["command"] and str(seen["table"]) == "virtual_study_fast.md"
    args = build_parser().parse_args(["study", "virtual", "--ns", "2"])
    run_command(args.func, args)
    assert seen["out"] == "virtual_study.json" and (tmp_path / "virtual_study.md").exists()


def test_virtual_interrupt_names_the_command(tmp_path, monkeypatch, capsys):
    def interrupted(*a, **kw):
        raise RunInterrupted("run_virtual_study interrupted; the same call resumes",
                             partial=V.VirtualStudy(sizes={}, points=[{}, {}]))

    monkeypatch.setattr(cli_study, "run_virtual_study", interrupted)
    args = _virtual_args("--out", str(tmp_path / "v.json"))
    assert run_command(args.func, args) == 130
    err = capsys.readouterr().err
    assert "2 finished points are kept" in err and "call" not in err
    assert "the same command resumes: python -m gentlegrasp_min study virtual --ns 2 --seeds 0" in err


def test_a_mismatch_on_the_committed_study_never_suggests_restart():
    sizes = V._resolve_sizes(True, {})          # the fast sizes: not the committed study's
    with pytest.raises(ValueError, match="committed result") as err:
        V._open_store(V.DEFAULT_PATH, sizes)
    assert "--restart" not in str(err.value)


# ---------------------------------------------------------------------- the smaller inconsistencies
def test_a_profile_name_given_as_sensor_hints_at_profile():
    from gentlegrasp_min.control import ConstantForce
    from gentlegrasp_min.sim import run_episode

    with pytest.raises(TypeError, match=r"sensor must be a TactileSensor, got str; for a sensor profile pass "
                                        r"profile='tac3d'"):
        run_episode(8, ConstantForce(3.0), sensor="tac3d")


@pytest.mark.slow
def test_a_dataset_of_a_profile_object_saves_and_says_its_profile(tmp_path):
    from gentlegrasp_min.demos import DemoDataset, dataset_profile, generate_demos
    from gentlegrasp_min.sim.profiles import TAC3D

    prof = TAC3D.with_(name="tac3d-stiffer", modulus_spread=0.2)
    ds = generate_demos([1], 1, seed=0, progress=False, load_time=(1.0, 1.0), lift_time=0.8,
                        episode_kwargs={"profile": prof})
    back = DemoDataset.load(ds.save(tmp_path / "d.npz"))
    assert dataset_profile(back) == dataset_profile(ds) == "tac3d-stiffer"
    assert back.metadata["sensor_profile"]["modulus_spread"] == 0.2
    assert back.metadata["sensor_profile"]["noise"]["drift_corr"] == list(TAC3D.noise.drift_corr)


def test_the_tac3d_recordings_follow_their_cache_variable(tmp_path, monkeypatch, capsys):
    from gentlegrasp_min.markers import tac3d

    monkeypatch.setenv(tac3d.CACHE_ENV, str(tmp_path))
    assert tac3d.examples_dir() == tmp_path / f"tac3d-{tac3d.SDK_VERSION}" / "example_data"
    with pytest.raises(FileNotFoundError, match=str(tmp_path)):
        tac3d.fetch_examples(download=False)
    args = build_parser().parse_args(["tac3d"])
    assert args.func(args) == 1 and str(tmp_path) in capsys.readouterr().err   # the CLI reads the same folder


def test_a_dual_variant_name_points_at_dual_3x3():
    from gentlegrasp_min.model import variant

    with pytest.raises(ValueError, match=r"name: unknown variant 'dual'; the paper's Dual-CNN .* is 'dual_3x3'"):
        variant("dual")
    assert variant("dual_3x3").branches == ("coords", "forces")
