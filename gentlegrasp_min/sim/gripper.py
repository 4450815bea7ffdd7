"""The force-controlled gripper (s, N): the actual force ``F`` follows the command ``u`` delayed by
``delay`` through a first-order lag, ``tau dF/dt = u(t - delay) - F``, integrated exactly per step;
commands are held (zero-order hold), finite, >= 0 and saturate at ``max_force``.  The paper bounds the
control lag by 50 ms (Section III-B).  One update per physics sub-step of the world.
"""

from __future__ import annotations

import math
from collections import deque

from .. import _checks

#: Default first-order time constant of the grasp force (s): a fast gripper with a force loop.
DEFAULT_LAG = 0.02
#: Default command delay (s); with the lag, 40 ms, within the paper's 50 ms bound.
DEFAULT_DELAY = 0.02
#: Default saturation of the gripper (N).
DEFAULT_MAX_FORCE = 20.0


class GripperActuator:
    """Grasp force following a delayed command through a first-order lag (units: s, N).

    Parameters
    ----------
    initial : float
        Force (N) at time 0; the command history before time 0 is this value too.
    lag : float
        Time constant (s) of the first-order lag, >= 0 (0 = no lag).
    delay : float
        Command delay (s), in [0, 0.1].
    max_force : float
        Saturation (N), > 0.  Commands above it are clipped to it.
    noise : float
        Standard deviation (N) of a Gaussian ripple added to each issued command, >= 0.
    seed : int or numpy Generator
        Random source of the ripple.

    >>> act = GripperActuator(1.0, lag=0.0, delay=0.01)
    >>> act.command(2.0)
    >>> [act.advance(0.005) for _ in range(3)]
    [1.0, 1.0, 2.0]
    """

    def __init__(self, initial: float = 0.4, *, lag: float = DEFAULT_LAG, delay: float = DEFAULT_DELAY,
                 max_force: float = DEFAULT_MAX_FORCE, noise: float = 0.0, seed=0):
        self.lag = _checks.non_negative("gripper_lag", lag)
        self.delay = _checks.in_range("command_delay", delay, 0.0, 0.1)
        self.max_force = _checks.positive("max_force", max_force)
        self.noise = _checks.non_negative("force_noise", noise)
        self._rng = _checks.rng(seed)
        self.reset(initial)

    def reset(self, force: float, time: float = 0.0) -> None:
        """Set the force and the whole command history to ``force`` at clock ``time``."""
        force = self._check_command("force", force)
        self.time = _checks.real("time", time)
        self.force = force
        self.current_command = force
        self.last_command = force
        self._pending: deque[tuple[float, float]] = deque()

    def _check_command(self, name: str, value) -> float:
        value = _checks.non_negative(name, value)
        return min(value, self.max_force)

    def command(self, value: float) -> None:
        """Issue a command (N, >= 0) now; it takes effect ``delay`` seconds later."""
        value = self._check_command("command", value)
        self.last_command = value
        if self.noise > 0:
            value = min(max(value + self.noise * float(self._rng.standard_normal()), 0.0), self.max_force)
        self._pending.append((self.time + self.delay, value))

    def advance(self, dt: float) -> float:
        """Advance the clock by ``dt`` (s, > 0) and return the force (N) at the end of the step.

        The command in effect over the step is the latest one whose delayed activation time is at or
        before the start of the step, up to a rounding tolerance of 1e-9 s.
        """
        pending = self._pending
        while pending and pending[0][0] <= self.time + 1e-9:
            self.current_command = pending.popleft()[1]
        u = self.current_command
        if self.lag > 0:
            self.force = u + (self.force - u) * math.exp(-dt / self.lag)
        else:
            self.force = u
        self.time += dt
        return self.force


__all__ = ["GripperActuator", "DEFAULT_LAG", "DEFAULT_DELAY", "DEFAULT_MAX_FORCE"]
