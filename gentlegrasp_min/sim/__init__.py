"""The simulator: takes a catalog object and a controller, gives a closed-loop grasp with simulated Tac3D
frames.  :class:`GraspWorld` (pymunk world, :class:`WorldState` per 30 Hz frame) with its
:class:`GripperActuator`; :class:`TactileSensor` (contact -> FEM -> noisy markers -> reconstruction ->
mask, a :class:`TactileReading` per frame) under a sensor profile (:mod:`.profiles`); the protocol
(:class:`LoadLiftProtocol`); :func:`run_episode` -> :class:`Episode`.  Notebook 04.
"""

from .gripper import GripperActuator
from .protocol import (LIFT_SPEED, LOAD_SPEED, LoadLiftProtocol, Trajectory, find_slip_threshold,
                       run_constant_force, simulate)
from .world import FRAME_RATE, LEFT, RIGHT, GraspWorld, WorldState
from .sensor import DEFAULT_NOISE_SIGMA, TactileReading, TactileSensor, contact_geometry
from .episode import Episode, EpisodeError, lowest_holding_force, run_episode, stability_violations

__all__ = ["GripperActuator", "GraspWorld", "WorldState", "FRAME_RATE", "LEFT", "RIGHT",
           "LoadLiftProtocol", "Trajectory", "simulate", "run_constant_force", "find_slip_threshold",
           "LOAD_SPEED", "LIFT_SPEED",
           "TactileSensor", "TactileReading", "DEFAULT_NOISE_SIGMA", "contact_geometry",
           "Episode", "EpisodeError", "run_episode", "lowest_holding_force", "stability_violations"]
