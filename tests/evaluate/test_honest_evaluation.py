"""Issue 10 sections 2-4: the evaluation runs the object it is given, user objects everywhere, any
executor (dask.distributed too); metrics of the applied force that count failures honestly; clear
errors before any trial; value equality of results and datasets."""

from __future__ import annotations

import copy
import json
import math
import os
from concurrent.futures import ThreadPoolExecutor
from unittest import mock

import numpy as np
import pytest

from gentlegrasp_min import objects
from gentlegrasp_min.control import ConstantForce, Controller, DemoController
from gentlegrasp_min.demos import generate_demos, measure_friction
from gentlegrasp_min.evaluate import EvalResult, evaluate_controller, make_controller, ranking
from gentlegrasp_min.evaluate.result import is_gentle
from gentlegrasp_min.objects import get_object, objects_in, register, unregister
from gentlegrasp_min.course.playground import check_controller
from gentlegrasp_min.sim import run_episode

#: short episodes: a 2 s load limit and a 0.8 s lift (8 mm, above the 5 mm of success)
SHORT = dict(max_load_time=2.0, lift_time=0.8)


@pytest.fixture
def jar():
    """A user object with a new id and no split: the catalog bottle made heavier and slipperier."""
    return get_object(12).replace(id=501, name="heavy jar", mass=0.6, mu=0.35, split=None)


@pytest.fixture(autouse=True)
def _clean_registry():
    yield
    objects._REGISTERED.clear()


# ---------------------------------------------------------------------------------------- section 2
@pytest.mark.parametrize("workers", [1, 2])
def test_the_evaluation_runs_the_object_it_is_given_not_the_catalog_entry(workers):
    changed = get_object(12).replace(mass=0.6, mu=0.35)          # same id as the catalog bottle
    res = evaluate_controller(make_controller("oracle"), [changed], 2, workers=workers, progress=False,
                              **SHORT)
    for r in res.records:
        assert r["mu"] == 0.35 and r["f_min"] == pytest.approx(0.6 * 9.81 / 0.7)
        assert r["f_min"] == pytest.approx(8.41, abs=0.01)
    assert all(t["mu"] == 0.35 for t in res.traces)


def test_a_new_object_is_accepted_everywhere(jar):
    ep = run_episode(jar, DemoController(), seed=0, record_frames=False, **SHORT)
    assert ep.object_id == 501 and ep.mu == 0.35 and ep.f_min == pytest.approx(jar.minimum_grasp_force)
    mu_hat = measure_friction(jar, seed=0, hold_time=0.3, rtol=0.05)
    assert mu_hat == pytest.approx(0.35, rel=0.1)
    ds = generate_demos([jar], 1, seed=0, progress=False, mu={501: 0.35}, load_time=(2.0, 2.0),
                        lift_time=0.8, workers=2)
    assert set(ds.object_id.tolist()) == {501} and np.all(ds.mu_true == 0.35)
    res = evaluate_controller(make_controller("oracle"), [jar, 13], 1, workers=2, progress=False, **SHORT)
    assert res.object_ids == [501, 13] and res.records[0]["mu"] == 0.35
    rep = check_controller(make_controller("oracle"), [jar], **SHORT)
    assert rep.episodes[0]["object_id"] == 501


def test_register_adds_objects_with_clear_errors(jar, tmp_path):
    with pytest.raises(ValueError, match="unknown object id 501.*register"):
        get_object(501)
    assert register(jar) == (jar,)
    assert get_object(501) is jar and 501 in objects.object_ids()
    assert register(jar) == (jar,)                               # the same object again: a no-op
    with pytest.raises(ValueError, match=r"object id 501 \(other\) is already in the catalog as 'heavy jar'"):
        register(jar.replace(name="other"))
    with pytest.raises(ValueError, match=r"object id 12 .* already in the catalog .*shipped"):
        register(get_object(12).replace(mass=0.6))
    with pytest.raises(TypeError, match="GraspObjects or catalog file paths"):
        register(12)
    with pytest.raises(ValueError, match="split must be a non-empty string"):
        jar.replace(split="")
    # a catalog file whose objects are added to the shipped ones, under a split of their own
    entry = {k: getattr(jar, k) for k in objects._FIELDS}
    entry.update(id=502, name="tin", split="kitchen", size=list(jar.size), com_offset=list(jar.com_offset))
    doc = {"format": "gentlegrasp_min.objects", "objects": [entry]}
    path = tmp_path / "mine.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    (tin,) = register(path)
    assert tin.id == 502 and [o.id for o in objects_in("kitchen")] == [502]
    assert len(objects.catalog()) == 16 + 2 and [o.id for o in objects_in("online")] == [8, 9, 10, 11, 12]
    res = evaluate_controller(make_controller("oracle"), "kitchen", 1, progress=False, **SHORT)
    assert res.object_ids == [502]
    bad = copy.deepcopy(doc)
    bad["objects"][0].update(id=503, mu=-1.0)
    path.write_text(json.dumps(bad), encoding="utf-8")
    with pytest.raises(ValueError, match=r"object 503 \(tin\): mu must be > 0"):
        register(path)
    with pytest.raises(ValueError, match="is a shipped one"):
        unregister(3)
    assert unregister(502) is tin and unregister(501) is jar
    with pytest.raises(ValueError, match="not registered"):
        unregister(501)


def test_a_dask_local_cluster_gives_the_results_of_one_worker(jar):
    """Same code, same machine: two dask worker processes give bit-identical records and traces."""
    try:
        import distributed
    except ImportError:
        reason = ("dask.distributed is not installed (a test dependency: "
                  "python -m pip install -r tests/requirements.txt)")
        if os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no"):
            pytest.fail(reason + "; CI must install it", pytrace=False)
        pytest.skip(reason)
    kw = dict(seed=3, progress=False, **SHORT)
    ref = evaluate_controller(make_controller("oracle"), [8, jar], 2, workers=1, **kw)
    # distributed's nanny sets OMP/MKL/OPENBLAS_NUM_THREADS=1 in this process's environment: restored
    # after, so that the processes later tests start get the thread counts they ask for
    with mock.patch.dict(os.environ), \
            distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                     dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        on_client = evaluate_controller(make_controller("oracle"), [8, jar], 2, workers=client, **kw)
        on_executor = evaluate_controller(make_controller("oracle"), [8, jar], 2,
                                          workers=client.get_executor(), **kw)
    assert on_client == ref and on_executor == ref
    assert on_client.records[2]["mu"] == 0.35      # the user object travelled by value


def test_a_thread_pool_the_user_owns_is_accepted_and_not_shut_down():
    with ThreadPoolExecutor(2) as pool:
        a = evaluate_controller(make_controller("oracle"), [13], 2, workers=pool, progress=False, **SHORT)
        assert pool.submit(int, "3").result() == 3            # still usable
    assert a == evaluate_controller(make_controller("oracle"), [13], 2, progress=False, **SHORT)


# ---------------------------------------------------------------------------------------- section 3
def test_a_command_above_max_force_is_saturated_and_the_applied_force_counts():
    res = evaluate_controller(ConstantForce(50.0), [12], 1, progress=False, **SHORT)
    (r,) = res.records
    assert r["final_command"] == 50.0 and r["saturated"] and r["max_force"] == 20.0
    assert r["final_grasp_force"] == pytest.approx(20.0, abs=1e-6)
    assert r["final_ratio"] == pytest.approx(r["final_grasp_force"] / r["f_min"])
    assert r["peak_ratio"] == pytest.approx(20.0 / r["f_min"], rel=1e-6)
    assert res.overall()["saturated"] == 1
    assert "| saturated |" in res.to_markdown() and "| 1 |" in res.to_markdown()
    rep = check_controller(ConstantForce(50.0), [12], **SHORT)
    assert rep.episodes[0]["saturated"] and any("saturates" in p and "max_force 20" in p for p in rep.problems)
    assert "SATURATED" in str(rep)


class _Overshoot(Controller):
    """2.5 F_min for the first 8 frames, then 1.3 F_min (gentle, but it squeezed on the way).  8 frames:
    object 13's load phase now ends after ~15 (the gel's shear stiffness in series with the arm), and
    the squeeze must end inside it with time for the grip to come down (the gripper's 40 ms)."""

    def reset(self, **info):
        self.f_min = info["mass"] * 9.81 / (2 * info["mu"])

    def __call__(self, obs):
        return (2.5 if obs.frame_index < 8 else 1.3) * self.f_min


def test_peak_ratio_shows_an_overshoot_that_the_final_ratio_hides():
    res = evaluate_controller(_Overshoot(), [13], 1, progress=False, **SHORT)
    (r,) = res.records
    assert r["success"] and r["final_ratio"] == pytest.approx(1.3, abs=0.02)
    assert r["peak_ratio"] == pytest.approx(2.5, abs=0.05) and is_gentle(r)
    o = res.overall()
    assert o["gentle_rate"] == 1.0 and o["peak_ratio_median"] == pytest.approx(r["peak_ratio"])


class _Release(Controller):
    def __call__(self, obs):
        return 1.2 if obs.frame_index < 60 else 0.1


def test_a_drop_is_called_a_drop_and_never_gentle():
    res = evaluate_controller(_Release(), [3], 1, progress=False, steady_tol=0.0)
    (r,) = res.records
    assert not r["success"] and r["stop_reason"].startswith("dropped") and r["failure"] == r["stop_reason"]
    kept = run_episode(3, _Release(), steady_tol=0.0, stop_on_drop=False, record_frames=False)
    assert kept.stop_reason == "dropped" and not kept.success
    weak = run_episode(13, ConstantForce(0.5 * get_object(13).minimum_grasp_force), record_frames=False)
    assert not weak.success and weak.stop_reason.startswith(("slipped", "not lifted"))
    # a drop whose final ratio lies in the band is neither gentle nor "within the band"
    fell = dict(r, success=False, final_ratio=1.3)
    held = dict(r, success=True, final_ratio=1.3, failure="")
    assert not is_gentle(fell) and is_gentle(held)
    s = EvalResult("x", [fell, fell, held]).overall()
    assert s["gentle_rate"] == pytest.approx(1 / 3) and s["within_safety_fraction"] == 1.0
    assert s["ratios_over"] == "successful trials" and s["safety_distance_mean"] == 0.0
    assert math.isnan(EvalResult("x", [fell]).overall()["within_safety_fraction"])


def _records(n_ok: int, n: int, ratio: float) -> list[dict]:
    base = evaluate_controller(make_controller("oracle"), [13], 1, progress=False, keep_traces=False,
                               **SHORT).records[0]
    return [dict(base, trial=t, success=t < n_ok, final_ratio=ratio, peak_ratio=ratio,
                 failure="" if t < n_ok else "slipped: test") for t in range(n)]


def test_ranking_puts_a_squeezer_below_a_controller_that_is_gentle_more_often():
    squeezer = EvalResult("squeezer", _records(10, 10, 6.0))      # always lifts, at 6 F_min
    gentle = EvalResult("gentle", _records(8, 10, 1.3))           # drops 2 in 10, gentle otherwise
    rows = ranking({"squeezer": squeezer, "gentle": gentle})
    assert [r["name"] for r in rows] == ["gentle", "squeezer"]
    assert rows[0]["gentle_rate"] == 0.8 and rows[1]["gentle_rate"] == 0.0
    assert rows[1]["peak_ratio_median"] == 6.0 and rows[1]["success_rate"] == 1.0
    from gentlegrasp_min.course.playground import ranking_table

    table = ranking_table(rows)
    assert "gentle" in table.splitlines()[0] and "peak" in table and "successful trials" in table


# ---------------------------------------------------------------------------------------- section 4
class _NoReset:
    def __call__(self, obs):
        return 1.0


def test_a_controller_without_reset_is_named_as_such():
    pattern = r"_NoReset has __call__ but no reset; a controller needs reset\(\*\*info\) and __call__\(obs\)"
    with pytest.raises(TypeError, match=pattern):
        evaluate_controller(_NoReset(), [13], 1, progress=False)
    with pytest.raises(TypeError, match=pattern):
        run_episode(13, _NoReset())
    with pytest.raises(TypeError, match=pattern):
        check_controller(_NoReset(), [13])
    with pytest.raises(TypeError, match=pattern):
        generate_demos([13], 1, controller=_NoReset(), progress=False, mu={13: 0.5})
    with pytest.raises(TypeError, match="factory returned a non-controller: _NoReset has __call__"):
        evaluate_controller(_NoReset, [13], 1, progress=False)   # the class is a factory of non-controllers


@pytest.mark.parametrize("kwargs, error, pattern", [
    ({"preload": -1.0}, ValueError, "preload must be > 0"),
    ({"preload": 0.0}, ValueError, "preload must be > 0"),
    ({"preload": 25.0}, ValueError, r"preload must be <= max_force = 20"),
    ({"preload": 6.0, "max_force": 5.0}, ValueError, r"preload must be <= max_force = 5"),
    ({"lift_time": -1.0}, ValueError, "lift_time"),
    ({"gripper_lag": -0.1}, ValueError, "gripper_lag"),
    ({"success_height": 0.0}, ValueError, "success_height"),
    ({"sense_lift": "no"}, TypeError, "sense_lift"),
    ({"trials": 0}, ValueError, "trials"),
    ({"trials": 1.5}, TypeError, "trials"),
    ({"seed": -1}, ValueError, "seed"),
    ({"max_load_tim": 2.0}, TypeError, "max_load_tim"),
])
def test_bad_arguments_raise_before_any_trial_runs(kwargs, error, pattern, monkeypatch):
    from gentlegrasp_min.evaluate import sweep

    def no_trial(*a, **k):
        raise AssertionError("a trial ran")

    monkeypatch.setattr(sweep, "_run_trial", no_trial)
    kw = {"trials": 1, **kwargs}
    with pytest.raises(error, match=pattern):
        evaluate_controller(make_controller("oracle"), [8, 13], kw.pop("trials"), progress=False, **kw)


def test_generate_demos_checks_its_episode_arguments_up_front():
    with pytest.raises(ValueError, match="preload must be <= max_force"):
        generate_demos([13], 1, preload_range=(0.3, 30.0), progress=False, mu={13: 0.5})
    with pytest.raises(TypeError, match=r"sets \['max_load_time'\] itself"):
        generate_demos([13], 1, episode_kwargs={"max_load_time": 2.0}, progress=False, mu={13: 0.5})
    with pytest.raises(ValueError, match="gripper_lag"):
        generate_demos([13], 1, episode_kwargs={"gripper_lag": -1.0}, progress=False, mu={13: 0.5})


def test_results_and_datasets_compare_by_value():
    kw = dict(seed=0, progress=False, **SHORT)
    a = evaluate_controller(make_controller("oracle"), [13], 2, **kw)
    b = evaluate_controller(make_controller("oracle"), [13], 2, **kw)
    assert a == b and a.equals(b) and not a.equals(b, meta=True)     # wall times differ
    assert a.equals(copy.deepcopy(a), meta=True)
    c = evaluate_controller(make_controller("oracle"), [13], 2, **{**kw, "seed": 1})
    assert a != c and (a == "a") is False
    with pytest.raises(TypeError, match="unhashable"):
        hash(a)
    d1 = generate_demos([13], 1, seed=0, progress=False, mu={13: 0.5}, load_time=(1.0, 1.0), lift_time=0.8)
    d2 = generate_demos([13], 1, seed=0, progress=False, mu={13: 0.5}, load_time=(1.0, 1.0), lift_time=0.8)
    assert d1 == d2 and d1.equals(d2)
    assert d1 != d1.subset(np.arange(len(d1) - 1)) and d1 != 3
    other = copy.deepcopy(d1)
    other.target[0] += 1e-9
    assert d1 != other
