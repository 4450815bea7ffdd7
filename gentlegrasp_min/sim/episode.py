"""One closed-loop grasp with tactile frames: :func:`run_episode` → :class:`Episode`.

Taught in notebook 04 (``notebooks/04_tactile_simulator.ipynb``); used by the demonstrations
(``gentlegrasp_min.demos``) and the closed-loop evaluation.

The loop (30 Hz camera frames, SI units)::

    world = GraspWorld(obj, preload)           # pads press with the preload, contacts seated
    protocol = LoadLiftProtocol(...)           # load at 1 mm/s until 4 s or a steady load, then lift
    row k = 0, 1, ...:                         # k = 0 is the first load frame (t = 0)
        reading_k = sensor.sense(state_k)      # contact → compliance → noisy markers → FEM → mask
        load phase: command_k = controller(Observation from reading_k)
        lift phase: command_k = the last load-phase command (held, as in the paper)
        state_{k+1} = world.step_frame(command_k)   # the gripper lag/delay acts inside the world
        phase = protocol.update(F_MER,t of reading_k)   # the measured signal, not the world's

So ``command[k]`` is the command issued *after* seeing row ``k``: the target for the next frame.  The
phase logic is the protocol object's (:class:`~gentlegrasp_min.sim.LoadLiftProtocol`, fed with the
measured ``F_MER,t`` of the newest frame, as the robot would: the decision lags the world by one
frame, 33 ms, within the paper's 50 ms; NaN without contact); the last row is the
state at the end of the lift (labelled ``"lift"``).  With the defaults an episode has at most
120 + 30 + 1 = 151 rows.

Only the LEFT pad's sensor is read, as in the paper.  The controller sees the measured quantities of
that frame (``forces`` masked, ``positions``, ``frame`` — the sensor's
:class:`~gentlegrasp_min.sim.sensor.TactileReading`, which has a Frame's attributes and builds the real
:class:`~gentlegrasp_min.markers.Frame` as ``.frame`` on demand —, ``f_mer_n``/``f_mer_t``, eq. 11's grasp force,
the measured load force ``|Σ f_xy|`` and the last command); ``contact_factor`` is left None so that the
true ``mu`` is never handed over implicitly (``reset(mu=...)`` does pass the truth — controllers that
must not know it, e.g. demos with a *measured* mu, ignore it or are built with their own).

Success: at the end the object is at least ``success_height`` (5 mm) above the ground, touched by both
pads and never dropped.  ``stop_reason`` says why the loop ended: ``"completed"`` (a success), or why
the grasp failed: ``"dropped at frame k"`` (lifted, then fell: ``stop_on_drop``; ``"dropped"`` without
it), ``"slipped: ..."`` (the pads slid and the object ended below ``success_height``), ``"not lifted:
..."``, ``"lost contact with a pad"``, or the controller's failure (``"controller returned nan at frame 12"``,
``"controller returned a negative force -0.5 N at frame 3"``, ``"controller raised ZeroDivisionError: ...
at frame 0"``); ``strict=True`` raises a ValueError with that message instead.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field as dc_field
from typing import Any

import numpy as np

from .. import _checks
from ..controllers import Observation, is_controller, not_a_controller
from ..contact import contact_factor, mer_forces
from ..objects.grasp import SAFETY_FACTOR
from ..markers import Frame
from ..objects import GraspObject, get_object
from ..blas import ONE_BLAS_THREAD
from . import plots
from .profiles import get_profile, world_kwargs_for
from .protocol import LoadLiftProtocol, lowest_holding_force, measured_load
from .sensor import DEFAULT_NOISE_SIGMA, TactileSensor
from .world import FRAME_RATE, LEFT, GraspWorld

__all__ = ["Episode", "run_episode", "check_episode_args", "EpisodeError", "lowest_holding_force",
           "stability_violations"]


class EpisodeError(ValueError):
    """Raised by ``run_episode(..., strict=True)`` when the controller fails (a ValueError)."""


@dataclass
class Episode:
    """Per-frame record of one closed-loop grasp (``n`` rows, one per camera frame from the first
    load frame through the lift; SI units).

    Scalars: ``object_id``, ``mu`` (the truth), ``mass`` (kg), ``f_min`` (``m g / (2 mu)``, N),
    ``preload`` (N), ``seed``, ``grasp_offset`` (m), ``success``, ``stop_reason``, ``load_end_frame``
    (the first lift row = the number of load rows, or None), ``load_end_reason``
    (``"steady"``/``"timeout"``/None).

    Arrays ``(n,)``: ``t`` (s), ``frame_index`` (frames since the start of the load phase),
    ``phase`` (``"load"``/``"lift"``), ``command`` (N, issued after seeing the row), ``grasp_force``
    (N, the world's actual force), ``measured_grasp_force`` (eq. 11 from the frame), ``load_force``
    (N, the world's mean tangential force per pad), ``measured_load_force`` (N, ``|Σ f_xy|`` of the
    frame), ``normal_force``/``tangential_force`` (N, the world's P and Q of the read pad), ``f_mer_n``,
    ``f_mer_t`` (eqs. 9-10), ``contact_factor`` (eq. 8 with the true mu, for plots), ``height`` (m,
    the object's lowest point), ``slip`` (bool, the world's macro slip), ``stick_ratio`` (analytic),
    ``arm_height`` (m); world poses for :meth:`animate`: ``object_pose (n, 3)`` (x, y, angle of the
    object's geometric centre), ``pad_positions (n, 2, 2)``.

    Fields (only with ``record_frames=True``, else None): ``coords (n, rows, cols, 3)`` deformed
    marker positions (m), ``forces (n, rows, cols, 3)`` reconstructed and masked forces (N), and
    ``raw_forces`` (unmasked; only with ``record_raw=True``).  :attr:`frames` builds the
    :class:`~gentlegrasp_min.markers.Frame` list from them (cached).
    """

    object_id: int
    mu: float
    mass: float
    f_min: float
    preload: float
    seed: Any
    t: np.ndarray
    frame_index: np.ndarray
    phase: np.ndarray
    command: np.ndarray
    grasp_force: np.ndarray
    measured_grasp_force: np.ndarray
    load_force: np.ndarray
    measured_load_force: np.ndarray
    normal_force: np.ndarray
    tangential_force: np.ndarray
    f_mer_n: np.ndarray
    f_mer_t: np.ndarray
    contact_factor: np.ndarray
    height: np.ndarray
    slip: np.ndarray
    stick_ratio: np.ndarray
    arm_height: np.ndarray
    object_pose: np.ndarray
    pad_positions: np.ndarray
    coords: np.ndarray | None
    forces: np.ndarray | None
    success: bool
    stop_reason: str
    load_end_frame: int | None
    load_end_reason: str | None
    grasp_offset: float = 0.0
    raw_forces: np.ndarray | None = None
    reference: np.ndarray | None = dc_field(default=None, repr=False)
    params: dict = dc_field(default_factory=dict)
    _frames: list | None = dc_field(default=None, repr=False, compare=False)

    # ------------------------------------------------------------------ sizes
    @property
    def frames_count(self) -> int:
        """Number of rows ``n``."""
        return len(self.t)

    def __len__(self) -> int:
        return len(self.t)

    @property
    def frames(self) -> list[Frame]:
        """The :class:`~gentlegrasp_min.markers.Frame` of every row (built once from ``coords`` and
        ``forces``); ValueError if the episode was run with ``record_frames=False``."""
        if self.coords is None or self.forces is None:
            raise ValueError("frames: this episode was run with record_frames=False (no marker fields)")
        if self._frames is None:
            ref = self.reference
            self._frames = [Frame.from_fields(c - ref, f, reference=ref, time=float(t), index=int(k))
                            for c, f, t, k in zip(self.coords, self.forces, self.t, self.frame_index)]
        return self._frames

    @property
    def load_mask(self) -> np.ndarray:
        """``(n,)`` bool, the load-phase rows."""
        return self.phase == "load"

    @property
    def final_command(self) -> float:
        """The last load-phase command (N), the one held through the lift; may exceed ``max_force``."""
        return float(self.command[-1])

    @property
    def final_grasp_force(self) -> float:
        """The grasp force the gripper actually held at the end (N): after its lag, saturated at its
        ``max_force`` (the last row's ``grasp_force``)."""
        return float(self.grasp_force[-1])

    @property
    def final_force(self) -> float:
        """Same as :attr:`final_grasp_force`: the force applied, not the command."""
        return self.final_grasp_force

    @property
    def final_ratio(self) -> float:
        """``final_grasp_force / f_min``: 1 is the slip threshold, 1.6 the safety boundary."""
        return self.final_grasp_force / self.f_min

    @property
    def saturated(self) -> bool:
        """The final command exceeded the gripper's ``max_force`` (the applied force was capped)."""
        return bool(self.final_command > self.params.get("max_force", math.inf))

    @property
    def stability_boundary(self) -> np.ndarray:
        """``(n,)`` N, the lowest force that holds the current load: ``|load_force| / mu``."""
        return np.abs(self.load_force) / self.mu

    @property
    def safety_boundary(self) -> float:
        """``1.6 F_min`` (N), the paper's safety boundary."""
        return SAFETY_FACTOR * self.f_min

    def summary(self) -> dict:
        """A few numbers for tables: success, stop reason, rows, final force and its ratio to F_min."""
        return dict(object_id=self.object_id, success=self.success, stop_reason=self.stop_reason,
                    frames=len(self), load_end_frame=self.load_end_frame,
                    load_end_reason=self.load_end_reason, final_command=self.final_command,
                    final_grasp_force=self.final_grasp_force, saturated=self.saturated,
                    final_force=self.final_force, f_min=self.f_min, final_ratio=self.final_ratio,
                    slip_frames=int(self.slip.sum()))

    # ------------------------------------------------------------------ plots (gentlegrasp_min.sim.plots)
    def plot_forces(self, ax=None, *, title: str | None = None, measured: bool = True,
                    legend: str | None = "right"):
        """Grasp force, command, load force, the boundaries and the lift phase against time
        (:func:`gentlegrasp_min.sim.plots.plot_forces`); returns the axes."""
        return plots.plot_forces(self, ax, title=title, measured=measured, legend=legend)

    def plot_frame(self, k: int, axes=None, *, arrow_scale: float | None = None,
                   vmax: float | None = None):
        """The sensor's view of row ``k`` in three panels (:func:`gentlegrasp_min.sim.plots.plot_frame`;
        needs ``record_frames=True``); returns the three axes."""
        return plots.plot_frame(self, k, axes, arrow_scale=arrow_scale, vmax=vmax)

    def object_outline(self, k: int) -> np.ndarray:
        """(m, 2) world outline (m) of the object at row ``k`` (from ``object_pose``)."""
        shape, size = self.params["shape"], self.params["size"]
        x, y, a = self.object_pose[k]
        if shape == "sphere":
            s = np.linspace(0.0, 2.0 * np.pi, 49)
            return np.c_[x + size[0] * np.cos(s), y + size[0] * np.sin(s)]
        w, h = (size[0], size[1]) if shape == "block" else (2.0 * size[0], size[1])
        loc = np.array([[-w, -h], [w, -h], [w, h], [-w, h], [-w, -h]]) / 2.0
        c, s_ = math.cos(a), math.sin(a)
        return np.c_[x + c * loc[:, 0] - s_ * loc[:, 1], y + s_ * loc[:, 0] + c * loc[:, 1]]

    def draw(self, k: int = -1, ax=None, *, scale: float = 1e3):
        """Draw the world at row ``k`` in mm (:func:`gentlegrasp_min.sim.plots.draw`); returns the axes."""
        return plots.draw(self, k, ax, scale=scale)

    def animate(self, *, step: int | None = None, interval: float | None = None, scale: float = 1e3,
                figsize=(9.6, 4.4), with_forces: bool = True, dpi: float | None = None):
        """A matplotlib ``FuncAnimation`` of the grasp next to its force curves
        (:func:`gentlegrasp_min.sim.plots.animate`); show it with ``HTML(anim.to_jshtml())``."""
        return plots.animate(self, step=step, interval=interval, scale=scale, figsize=figsize,
                             with_forces=with_forces, dpi=dpi)


# ---------------------------------------------------------------------------------------------------
_DEFAULT_SENSORS: dict = {}


def requested_profile(profile=None):
    """The :class:`~gentlegrasp_min.sim.profiles.SensorProfile` a ``profile`` argument asks for (None:
    the functions' default, ``"ideal"``)."""
    return get_profile("ideal" if profile is None else profile)


def sensor_key(noise_sigma=None, profile=None) -> tuple:
    """A hashable key of the sensor ``noise_sigma``/``profile`` ask for (None: the defaults)."""
    prof = requested_profile(profile)
    if not prof.ideal:
        if noise_sigma is not None:
            raise ValueError(f"noise_sigma: the {prof.name!r} profile brings its own tracking noise; "
                             f"leave noise_sigma out or use profile='ideal'")
        return (prof,)
    sigma = DEFAULT_NOISE_SIGMA if noise_sigma is None else noise_sigma
    return ("ideal", sigma if np.ndim(sigma) == 0 else tuple(np.asarray(sigma, dtype=float).ravel()))


def make_sensor(noise_sigma=None, profile=None) -> TactileSensor:
    """A new :class:`TactileSensor` of ``profile`` (default ``"ideal"``) with ``noise_sigma`` (ideal only)."""
    key = sensor_key(noise_sigma, profile)
    if key[0] == "ideal":
        return TactileSensor(noise_sigma=key[1])
    return TactileSensor(profile=key[0])


def _default_sensor(noise_sigma=None, profile=None) -> TactileSensor:
    key = sensor_key(noise_sigma, profile)
    sensor = _DEFAULT_SENSORS.get(key)
    if sensor is None:
        sensor = _DEFAULT_SENSORS[key] = make_sensor(noise_sigma, profile)
    return sensor


def _checked_scalars(preload, grasp_offset, sensor, noise_sigma, success_height, sense_lift,
                     default_sensor: bool = True, profile=None):
    """run_episode's own argument checks: ``(preload, grasp_offset, sensor, success_height,
    sense_lift)`` normalised (the sensor is the process's default one when None is given, unless
    ``default_sensor`` is False and no ``noise_sigma`` asks for one to be checked)."""
    preload = _checks.positive("preload", preload)
    grasp_offset = _checks.real("grasp_offset", grasp_offset)
    if sensor is None and noise_sigma is None and profile is None and not default_sensor:
        pass
    elif sensor is None:
        sensor = _default_sensor(noise_sigma, profile)
    elif not isinstance(sensor, TactileSensor):
        raise TypeError(f"sensor must be a TactileSensor, got {type(sensor).__name__}")
    elif noise_sigma is not None:
        raise ValueError("noise_sigma: give the noise to the TactileSensor, not both sensor and noise_sigma")
    elif profile is not None:
        raise ValueError("profile: give the profile to the TactileSensor, not both sensor and profile")
    success_height = _checks.positive("success_height", success_height)
    if not isinstance(sense_lift, (bool, np.bool_)):
        raise TypeError(f"sense_lift must be True or False, got {type(sense_lift).__name__}")
    return preload, grasp_offset, sensor, success_height, bool(sense_lift)


def check_episode_args(obj: GraspObject, *, preload: float = 0.4, grasp_offset: float = 0.0,
                       noise_sigma=None, sensor: TactileSensor | None = None, profile=None,
                       max_load_time: float = 4.0,
                       lift_time: float = 1.0, success_height: float = 5e-3, sense_lift: bool = True,
                       steady_tol: float | None = None, record_frames: bool = True, strict: bool = False,
                       stop_on_drop: bool = True, record_raw: bool = False, observe_mer: bool = True,
                       **world_kwargs) -> None:
    """Raise the TypeError/ValueError that ``run_episode(obj, ..., **kwargs)`` would raise for a bad
    argument, without running a grasp: ``preload`` in (0, ``max_force``], the protocol's times, the
    world's parameters (it builds the protocol and the world once, a few ms).  Sweeps that run many
    episodes (``evaluate_controller``, ``generate_demos``) call it before the first trial, so that a
    bad value is one clear error instead of every trial failing."""
    if not isinstance(obj, GraspObject):
        raise TypeError(f"obj must be a GraspObject, got {type(obj).__name__}")
    preload, *_ = _checked_scalars(preload, grasp_offset, sensor, noise_sigma, success_height, sense_lift,
                                   default_sensor=False, profile=profile)
    LoadLiftProtocol(max_load_time=max_load_time, lift_time=lift_time, steady_tol=steady_tol)
    prof = sensor.profile if sensor is not None else requested_profile(profile)
    GraspWorld(obj, preload=preload, **world_kwargs_for(world_kwargs, prof, sensor.pad if sensor is not None else None))


def _controller_failure(value, k: int) -> tuple[float | None, str | None]:
    """(command, None) for a valid command, (None, reason) otherwise."""
    if isinstance(value, bool) or not isinstance(value, (numbers.Real, np.floating, np.integer)):
        if isinstance(value, np.ndarray) and value.ndim == 0 and np.issubdtype(value.dtype, np.number):
            value = value.item()
        else:
            return None, f"controller returned a non-number ({type(value).__name__}) at frame {k}"
    value = float(value)
    if math.isnan(value):
        return None, f"controller returned nan at frame {k}"
    if math.isinf(value):
        return None, f"controller returned {value} at frame {k}"
    if value < 0:
        return None, f"controller returned a negative force {value:g} N at frame {k}"
    return value, None


#: bytes an episode may preallocate for its frames (the default 4 s + 1 s episode needs about 5 MB): the
#: package's one memory limit, :data:`gentlegrasp_min._checks.MEMORY_LIMIT`
EPISODE_MEMORY_LIMIT = _checks.MEMORY_LIMIT


def episode_bytes(frames: int, markers: int, record_raw: bool = False) -> int:
    """Bytes the frame arrays of an episode of ``frames`` frames of ``markers`` markers take."""
    return frames * (markers * 3 * 8 * (3 if record_raw else 2) + 200)


def _check_episode_memory(frames: int, markers: int, record_raw: bool) -> None:
    """ValueError, before anything is allocated, for an episode whose frame arrays would not fit the
    memory limit (:func:`gentlegrasp_min._checks.memory`: a huge ``max_load_time`` or marker grid)."""
    per_frame = episode_bytes(1, markers, record_raw)
    _checks.memory(f"this episode ({frames} frames of {markers} markers)", frames * per_frame,
                   lambda limit: f"max_load_time + lift_time may be at most {limit / per_frame / FRAME_RATE:.0f} s "
                                 f"with this grid")


def run_episode(obj, controller, *, preload: float = 0.4, seed=0, grasp_offset: float = 0.0,
                noise_sigma=None, record_frames: bool = True, sensor: TactileSensor | None = None,
                profile=None,
                max_load_time: float = 4.0, lift_time: float = 1.0, strict: bool = False,
                stop_on_drop: bool = True, record_raw: bool = False, success_height: float = 5e-3,
                observe_mer: bool = True, sense_lift: bool = True,
                steady_tol: float | None = None, **world_kwargs) -> Episode:
    """Run one grasp of ``obj`` under ``controller`` with simulated Tac3D frames (module docstring).

    Parameters
    ----------
    obj : :class:`~gentlegrasp_min.objects.GraspObject` or an int id (:func:`get_object`).
    controller : ``reset(**episode_info)`` + ``__call__(Observation) -> float`` (N).  ``reset`` gets
        ``mu`` (the true friction), ``preload``, ``mass``, ``object_id`` and ``frame_rate``.
    preload : N (> 0), the force the pads hold at the start of the load phase (paper: 0.4 N).
    seed : int or Generator: all randomness (world, marker noise); the same seed gives a bit-identical
        episode on the same machine (the same CPU and OpenBLAS kernel); another CPU or kernel rounds
        the sensor's float32 products differently (README, "Determinism").
    grasp_offset : m, where along the pad's x (the depth axis) the object is grasped.
    noise_sigma : m, marker noise (default :data:`~gentlegrasp_min.sim.sensor.DEFAULT_NOISE_SIGMA`,
        3 µm); not together with ``sensor``.
    profile : the sensor profile, ``"ideal"`` (default) or ``"tac3d"``
        (:mod:`gentlegrasp_min.sim.profiles`); not together with ``sensor`` (whose own profile is
        used).  The episode's ``params["sensor_profile"]`` says which one ran.  A profile's timing
        (``latency``, ``frame_rate``, ``drop_fraction``; :mod:`gentlegrasp_min.sim.profiles`, "How
        timing acts"): rows stay on the world's 30 Hz exposure clock, the controller sees row ``k``
        at ``t[k] + latency`` (``Observation.time``), the world applies its command after
        ``command_delay + latency``, and a tick whose frame was lost repeats the previous one (the
        recorded fields are the frames delivered).
    record_frames : keep ``coords`` and ``forces`` per row (else None).  ``record_raw``: keep the
        unmasked forces too.
    sensor : a :class:`~gentlegrasp_min.sim.sensor.TactileSensor` (its noise is reseeded from ``seed``).
        Without it a default sensor shared within the process is used: it is stateful, so threads
        running episodes concurrently must each pass their own.
    max_load_time, lift_time, steady_tol : the protocol's 4 s load limit, 1 s lift and the steadiness
        tolerance (N) over 0.2 s of the measured ``F_MER,t`` (None: stated against the sensor
        profile's measured noise, :func:`~gentlegrasp_min.sim.protocol.steady_tolerance`).
    strict : raise a ValueError (:class:`EpisodeError`) when the controller fails, instead of stopping
        the episode with ``success=False`` and the reason in ``stop_reason``.
    stop_on_drop : end the episode at the frame the object is dropped.
    success_height : m, the object's lowest point must end above it.
    observe_mer : compute ``F_MER,n``/``F_MER,t`` for every observation (default).  ``False`` leaves
        them None — a controller that calls ``obs.mer()`` (as :class:`~gentlegrasp_min.control.
        DemoController` does) computes them from the fields itself, so the episode is identical and
        ~0.35 ms per frame cheaper; the recorded values are then computed batched at the end.
    sense_lift : run the sensor on the lift-phase rows (default).  ``False`` skips it: those rows'
        ``coords``/``forces``/``raw_forces`` are NaN and their ``f_mer_n``, ``f_mer_t``,
        ``contact_factor``, measured forces and ``stick_ratio`` NaN (the world's columns are
        unchanged, and so are the load-phase rows, bit for bit: the lift rows come last and the
        sensor's noise products have a fixed shape, whatever the noise banks).  For callers
        that keep load-phase frames only, such as the demonstrations (about 0.45 ms per lift row).
    world_kwargs : passed to :class:`~gentlegrasp_min.sim.GraspWorld` (``gripper_lag``,
        ``command_delay``, ``arm_stiffness``, ``grasp_height``, ...).

    Returns an :class:`Episode`.  Bad arguments always raise (TypeError/ValueError).
    """
    if isinstance(obj, GraspObject):
        pass
    elif isinstance(obj, numbers.Integral) and not isinstance(obj, bool):
        obj = get_object(int(obj))
    else:
        raise TypeError(f"obj must be a GraspObject or an object id (int), got {type(obj).__name__}")
    if not is_controller(controller):
        raise not_a_controller(controller)
    preload, grasp_offset, sensor, success_height, sense_lift = _checked_scalars(
        preload, grasp_offset, sensor, noise_sigma, success_height, sense_lift, profile=profile)
    gen = _checks.rng(seed)
    world_gen, noise_gen = gen.spawn(2)

    protocol = LoadLiftProtocol(max_load_time=max_load_time, lift_time=lift_time, steady_tol=steady_tol,
                                profile=sensor.profile)
    world = GraspWorld(obj, preload=preload, seed=world_gen, **world_kwargs_for(world_kwargs, sensor.profile, sensor.pad))
    n_max = protocol.max_load_frames + protocol.lift_frames + 1
    _check_episode_memory(n_max, sensor.pad.rows * sensor.pad.cols, record_raw)
    sensor.reset(noise_gen, frames=n_max)
    controller.reset(mu=obj.mu, preload=preload, mass=obj.mass, object_id=obj.id, frame_rate=FRAME_RATE)
    rec = _Rows(n_max, sensor.pad.rows, sensor.pad.cols, record_raw)

    # the loop of the module docstring
    phase = protocol.reset()
    state = world.state
    state_load = state.load_force          # WorldState.load_force is an np.mean: once per state
    last = preload
    stop_reason = "completed"
    k = 0
    with ONE_BLAS_THREAD:  # the sensor's small float32 products on one BLAS thread (gentlegrasp_min.blas)
        while True:
            in_load = phase == "load"
            rd = sensor.deliver(sensor.sense(state, obj, LEFT, t=state.t, index=k, grasp_offset=grasp_offset,
                                             scalars=in_load and observe_mer)) if in_load or sense_lift else None
            rec.world_row(k, state, state_load, phase, world, rd)
            if in_load:
                obs = rec.observation(k, state, rd, observe_mer, last, sensor.latency)
                value, reason = _command(controller, obs, k, strict)
                if value is None:          # the controller failed: the episode ends here
                    stop_reason = reason
                    rec.scal["command"][k] = last
                    k += 1
                    break
                last = value
            rec.scal["command"][k] = last
            k += 1
            if phase == "done":
                break
            if stop_on_drop and state.dropped:
                stop_reason = f"dropped at frame {k - 1}"
                break
            world.phase = phase
            world.set_arm_speed(protocol.arm_speed)
            state = world.step_frame(last)
            state_load = state.load_force
            # the robot ends the load on what it measured: the newest frame it has, row k's F_MER,t
            phase = protocol.update(measured_load(rd) if in_load else math.nan)
    world.phase = "done"
    rec.measure_unobserved(k, obj.mu)

    last_state = world.state
    success = bool(stop_reason == "completed" and last_state.height >= success_height
                   and last_state.contact.all() and not last_state.dropped)
    if stop_reason == "completed" and not success:   # the protocol ran out, but the object fell
        stop_reason = _fall_reason(last_state, rec.slip[:k], success_height)
    n = k
    cut = {key: v[:n].copy() for key, v in rec.scal.items()}
    return Episode(
        object_id=obj.id, mu=obj.mu, mass=obj.mass, f_min=obj.minimum_grasp_force, preload=preload,
        seed=seed if not isinstance(seed, np.random.Generator) else "generator",
        t=cut["t"], frame_index=np.arange(n), phase=rec.phase[:n].astype(str), command=cut["command"],
        grasp_force=cut["grasp_force"], measured_grasp_force=cut["measured_grasp_force"],
        load_force=cut["load_force"], measured_load_force=cut["measured_load_force"],
        normal_force=cut["normal_force"], tangential_force=cut["tangential_force"],
        f_mer_n=cut["f_mer_n"], f_mer_t=cut["f_mer_t"], contact_factor=cut["contact_factor"],
        height=cut["height"], slip=rec.slip[:n].copy(), stick_ratio=cut["stick_ratio"],
        arm_height=cut["arm_height"], object_pose=rec.pose[:n].copy(), pad_positions=rec.pads[:n].copy(),
        coords=rec.positions[:n].copy() if record_frames else None,
        forces=rec.forces[:n].copy() if record_frames else None,
        raw_forces=rec.raw[:n].copy() if rec.raw is not None else None,
        success=success, stop_reason=stop_reason, load_end_frame=protocol.load_end_frame,
        load_end_reason=protocol.load_end_reason, grasp_offset=grasp_offset,
        reference=sensor.reference,
        params=dict(shape=obj.shape, size=tuple(obj.size), width=obj.width, height=obj.height,
                    pad_radius=world.pad_radius, noise_sigma=sensor.noise_sigma, n_sub=sensor.n_sub,
                    sensor_profile=sensor.profile.name, sensor_latency=sensor.latency,
                    sensor_frame_rate=sensor.profile.frame_rate,
                    contact_threshold=sensor.contact_threshold, max_load_time=max_load_time,
                    lift_time=lift_time, steady_tol=steady_tol, success_height=success_height,
                    controller=repr(controller), world_kwargs=dict(world_kwargs), sense_lift=sense_lift,
                    max_force=world.gripper.max_force),
    )


class _Rows:
    """The per-row arrays of an episode being run (at most ``n_max`` rows), filled by the loop."""

    SCALARS = ("t", "command", "grasp_force", "measured_grasp_force", "load_force", "measured_load_force",
               "normal_force", "tangential_force", "f_mer_n", "f_mer_t", "contact_factor", "height",
               "stick_ratio", "arm_height")

    def __init__(self, n_max: int, rows: int, cols: int, record_raw: bool):
        self.scal = {k: np.full(n_max, np.nan) for k in self.SCALARS}
        self.slip = np.zeros(n_max, dtype=bool)
        self.phase = np.empty(n_max, dtype=object)
        self.pose = np.zeros((n_max, 3))
        self.pads = np.zeros((n_max, 2, 2))
        self.forces = np.zeros((n_max, rows, cols, 3))  # kept for the batched eqs. 8-11 of unobserved rows
        self.raw = np.zeros((n_max, rows, cols, 3)) if record_raw else None
        self.positions = np.zeros((n_max, rows, cols, 3))
        self.need_batch = np.zeros(n_max, dtype=bool)   # rows whose eqs. 8-11 are computed at the end

    def world_row(self, k: int, state, state_load: float, phase: str, world, rd) -> None:
        """Row ``k``: the world's state and, when the sensor ran (``rd`` not None), its frame."""
        scal = self.scal
        scal["t"][k] = state.t
        scal["grasp_force"][k] = state.grasp_force
        scal["load_force"][k] = state_load
        scal["normal_force"][k] = state.normal_force[LEFT]
        scal["tangential_force"][k] = state.tangential_force[LEFT]
        scal["height"][k] = state.height
        scal["arm_height"][k] = state.arm_height
        self.slip[k] = state.macro_slip
        self.phase[k] = "lift" if phase == "done" else phase
        p = world.body.position
        self.pose[k] = (p.x, p.y, world.body.angle)
        self.pads[k] = [tuple(pb.position) for pb in world.pads]
        if rd is not None:
            scal["stick_ratio"][k] = rd.stick_ratio
            self.positions[k] = rd.positions
            self.forces[k] = rd.forces
            if self.raw is not None:
                self.raw[k] = rd.raw_forces
            self.need_batch[k] = phase != "load"       # a lift row: measured at the end
        else:                                          # sense_lift=False: no tactile frame for this row
            self.positions[k] = self.forces[k] = np.nan
            if self.raw is not None:
                self.raw[k] = np.nan

    def observation(self, k: int, state, rd, observe_mer: bool, last: float, latency: float = 0.0) -> Observation:
        """What the controller sees of load row ``k`` (its measured scalars recorded too), at its own
        clock ``t_k + latency`` (sim.profiles, "How timing acts")."""
        scal = self.scal
        if observe_mer:
            scal["f_mer_n"][k], scal["f_mer_t"][k] = rd.f_mer_n, rd.f_mer_t
            scal["contact_factor"][k] = rd.contact_factor
            gf, lf = rd.grasp_force, rd.load_force
        else:
            self.need_batch[k] = True
            fs = rd.forces
            gf = -float(fs[..., 2].sum())
            lf = math.hypot(float(fs[..., 0].sum()), float(fs[..., 1].sum()))
        scal["measured_grasp_force"][k], scal["measured_load_force"][k] = gf, lf
        return Observation(frame_index=k, time=state.t + latency, forces=rd.forces, positions=rd.positions,
                           frame=rd, f_mer_n=rd.f_mer_n if observe_mer else None,
                           f_mer_t=rd.f_mer_t if observe_mer else None, grasp_force=gf,
                           load_force=lf, contact_factor=None, command=last)

    def measure_unobserved(self, n: int, mu: float) -> None:
        """Eqs. 8-11 of the rows no controller saw, batched (the mer of many frames at once is cheaper)."""
        idx = np.flatnonzero(self.need_batch[:n])
        if not len(idx):
            return
        scal = self.scal
        f_b, p_b = self.forces[idx], self.positions[idx]
        fmn, fmt = mer_forces(f_b, p_b)
        scal["f_mer_n"][idx], scal["f_mer_t"][idx] = np.atleast_1d(fmn), np.atleast_1d(fmt)
        gf_b = -f_b[..., 2].sum(axis=(1, 2))
        lf_b = np.hypot(f_b[..., 0].sum(axis=(1, 2)), f_b[..., 1].sum(axis=(1, 2)))
        for key, val in (("measured_grasp_force", gf_b), ("measured_load_force", lf_b)):
            col = scal[key]
            col[idx] = np.where(np.isnan(col[idx]), val, col[idx])  # keep what the controller saw
        scal["contact_factor"][idx] = contact_factor(f_b, p_b, mu, empty=np.nan)   # eq. 8; NaN without contact


def _command(controller, obs: Observation, k: int, strict: bool) -> tuple[float | None, str | None]:
    """The controller's command for row ``k``, or ``(None, reason)`` when it raised or returned
    something that is not a force (``strict``: EpisodeError instead)."""
    try:
        value = controller(obs)
    except Exception as exc:  # noqa: BLE001 - any controller failure ends the episode
        reason = f"controller raised {type(exc).__name__}: {exc} at frame {k}"
        if strict:
            raise EpisodeError(reason) from exc
        return None, reason
    value, reason = _controller_failure(value, k)
    if value is None and strict:
        raise EpisodeError(reason)
    return value, reason


def _fall_reason(state, slip: np.ndarray, success_height: float) -> str:
    """Why a grasp that ran to the end of the protocol failed, in words."""
    if state.dropped:
        return "dropped"
    h = max(float(state.height), 0.0)   # the lowest point; a resting object sits at ~0 (or -1e-9)
    if slip.any() and h < success_height:
        return (f"slipped: {int(slip.sum())} slip frames, the object ended {h * 1e3:.1f} mm above the "
                f"ground (needs {success_height * 1e3:g} mm)")
    if h < success_height:
        return f"not lifted: the object ended {h * 1e3:.1f} mm above the ground"
    return "lost contact with a pad"


# ---------------------------------------------------------------------------------------------------
# two small tools of notebook 04 (exercises 04.slip_threshold and 04.stability_violations)


def stability_violations(episode, tol: float = 0.01) -> float:
    """Fraction of the load-phase frames at (or below) the stability boundary: the frames that slip.

    The boundary is ``|F_t| / mu`` with ``F_t`` the per-pad load force of that frame (Fig. 7 of the
    paper).  The world's load force cannot exceed ``mu`` times the grip (Coulomb caps it), so a slipping
    grasp sits *on* the boundary rather than below it: a frame counts when
    ``grasp_force <= (1 + tol) |F_t| / mu``.  ``episode`` is an :class:`Episode` or anything with the
    arrays ``phase``, ``grasp_force``, ``load_force`` and the scalar ``mu``.  Returns a float in [0, 1]
    (0 when there is no load-phase frame).  Exercise ``04.stability_violations``.
    """
    tol = _checks.non_negative("tol", tol)
    phase = np.asarray(episode.phase)
    load = phase == "load"
    if not load.any():
        return 0.0
    fg = np.asarray(episode.grasp_force, dtype=float)[load]
    ft = np.abs(np.asarray(episode.load_force, dtype=float)[load])
    return float(np.mean(fg <= (1.0 + tol) * ft / float(episode.mu)))
