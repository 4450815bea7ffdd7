"""The notebook-03 exercise checks pass on the reference and fail on plausible wrong answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gentlegrasp_min.contact import decompose, surface_normals
from gentlegrasp_min.course.exercises import get_exercise, run_checks

IDS = ["03.contact_factor", "03.safety_margin", "03.target_normal_force"]


@pytest.mark.parametrize("ex_id", IDS)
def test_reference_passes(ex_id):
    ex = get_exercise(ex_id)
    report = run_checks(ex, ex.reference_object())
    assert report.passed, str(report)


def _cf_vector_resultants(forces, points, mu):
    fn, ft = decompose(forces, surface_normals(points))
    return 1 - np.linalg.norm(ft.sum(axis=(0, 1))) / (mu * np.linalg.norm(fn.sum(axis=(0, 1))))


def _cf_flat_normals(forces, points, mu):
    f = np.asarray(forces)
    return 1 - np.linalg.norm(f[..., :2], axis=-1).sum() / (mu * np.abs(f[..., 2]).sum())


def _cf_mu_times(forces, points, mu):
    fn, ft = decompose(forces, surface_normals(points))
    return 1 - mu * np.linalg.norm(ft, axis=-1).sum() / np.linalg.norm(fn, axis=-1).sum()


def _beta_decreasing(t, beta_max=2.0, beta_min=1.2, k=0.1, t_bias=20.0, t_m=180):
    t = np.asarray(t, dtype=float)
    return np.where(t >= t_m, beta_min, beta_max - (beta_max - beta_min) / (1 + np.exp(-k * (t - t_bias))))


def _beta_swapped(t, beta_max=2.0, beta_min=1.2, k=0.1, t_bias=20.0, t_m=180):
    t = np.asarray(t, dtype=float)
    return np.where(t >= t_m, beta_min, beta_max + (beta_min - beta_max) / (1 + np.exp(-k * (t - t_bias))))


def _beta_no_t_m(t, beta_max=2.0, beta_min=1.2, k=0.1, t_bias=20.0, t_m=180):
    return beta_min + (beta_max - beta_min) / (1 + np.exp(-k * (np.asarray(t, dtype=float) - t_bias)))


def _beta_scalar_only(t, beta_max=2.0, beta_min=1.2, k=0.1, t_bias=20.0, t_m=180):
    t = float(np.ravel(t)[0])
    return beta_max if t >= t_m else beta_min + (beta_max - beta_min) / (1 + math.exp(-k * (t - t_bias)))


def _beta_fixed_defaults(t, beta_max=2.0, beta_min=1.2, k=0.1, t_bias=20.0, t_m=180):
    t = np.asarray(t, dtype=float)
    return np.where(t >= 180, 2.0, 1.2 + 0.8 / (1 + np.exp(-0.1 * (t - 20))))


def _target_min(f_mer_t, f_m_prev, mu, beta):
    return beta / mu * min(f_mer_t, f_m_prev)


def _target_mu_times(f_mer_t, f_m_prev, mu, beta):
    return beta * mu * max(f_mer_t, f_m_prev)


def _target_no_history(f_mer_t, f_m_prev, mu, beta):
    return beta / mu * f_mer_t


def _not_done(*args, **kw):
    raise NotImplementedError()


@pytest.mark.parametrize("ex_id, wrong", [
    ("03.contact_factor", _cf_vector_resultants), ("03.contact_factor", _cf_flat_normals),
    ("03.contact_factor", _cf_mu_times),
    ("03.safety_margin", _beta_decreasing), ("03.safety_margin", _beta_swapped),
    ("03.safety_margin", _beta_no_t_m), ("03.safety_margin", _beta_scalar_only),
    ("03.safety_margin", _beta_fixed_defaults),
    ("03.target_normal_force", _target_min), ("03.target_normal_force", _target_mu_times),
    ("03.target_normal_force", _target_no_history)])
def test_wrong_answers_fail(ex_id, wrong):
    report = run_checks(get_exercise(ex_id), wrong)
    assert not report.passed, f"{wrong.__name__} should fail {ex_id}"
    assert report.attempted


def test_messages_point_at_the_mistake():
    r = run_checks(get_exercise("03.contact_factor"), _cf_vector_resultants)
    assert "norm" in str(r)
    r = run_checks(get_exercise("03.safety_margin"), _beta_decreasing)
    assert "decreases" in str(r)
    r = run_checks(get_exercise("03.target_normal_force"), _target_min)
    assert "max" in str(r)


@pytest.mark.parametrize("ex_id", IDS)
def test_unsolved_is_not_attempted(ex_id):
    assert not run_checks(get_exercise(ex_id), _not_done).attempted
