"""Checks for notebook 00 (overview): the slip threshold of a two-finger grasp."""

from __future__ import annotations

import numpy as np

from . import assert_close, exercise

ex_fmin = exercise("00.minimum_grasp_force", "The minimum grasp force F_min = m g / (2 mu)",
                   "gentlegrasp_min.objects.grasp:minimum_grasp_force")


@ex_fmin.check("a 0.2 kg object with mu = 0.5 needs 1.962 N")
def _(f):
    assert_close(f(0.2, 0.5), 0.2 * 9.81 / (2 * 0.5), "minimum_grasp_force(0.2, 0.5)", rtol=1e-6)


@ex_fmin.check("two pads share the weight (the factor 2 is there)")
def _(f):
    value = f(1.0, 1.0)
    if np.isclose(value, 9.81, rtol=1e-3):
        raise AssertionError("got m g / mu: remember that each of the two pads carries half the weight")
    assert_close(value, 9.81 / 2, "minimum_grasp_force(1.0, 1.0)", rtol=1e-6)


@ex_fmin.check("twice the friction halves the force; twice the mass doubles it")
def _(f):
    base = f(0.3, 0.4)
    assert_close(f(0.3, 0.8), base / 2, "F_min with mu doubled", rtol=1e-6)
    assert_close(f(0.6, 0.4), base * 2, "F_min with the mass doubled", rtol=1e-6)


@ex_fmin.check("the g argument is used (the same grasp on the Moon, g = 1.62 m/s^2)")
def _(f):
    value = f(0.2, 0.5, g=1.62)
    if np.isclose(value, 0.2 * 9.81 / (2 * 0.5), rtol=1e-6):
        raise AssertionError("minimum_grasp_force(0.2, 0.5, g=1.62) gave the value for g = 9.81: use the g "
                             "you are given, not a fixed 9.81")
    assert_close(value, 0.2 * 1.62 / (2 * 0.5), "minimum_grasp_force(0.2, 0.5, g=1.62)", rtol=1e-6)


@ex_fmin.check("bad input (mu <= 0) raises ValueError")
def _(f):
    for bad in (0.0, -0.5):
        try:
            f(0.2, bad)
        except ValueError:
            continue
        except NotImplementedError:
            raise
        except Exception as exc:  # noqa: BLE001 - report what the student raised
            raise AssertionError(f"mu={bad} raised {type(exc).__name__}, expected ValueError") from None
        raise AssertionError(f"mu={bad} returned a value; a grasp with no friction cannot lift anything: "
                             "raise ValueError('mu must be > 0')")
