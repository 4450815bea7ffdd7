"""What the grasp world reports once per camera frame: :class:`WorldState`, the frame rate and the pad
indices (SI units; per-pad arrays are ``[left, right]``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Camera frame rate of the tactile sensor (Hz); one :meth:`GraspWorld.step_frame` is one frame.
FRAME_RATE = 30.0

#: Indices of the two pads in every per-pad array.
LEFT, RIGHT = 0, 1

__all__ = ["WorldState", "FRAME_RATE", "LEFT", "RIGHT"]


@dataclass(frozen=True)
class WorldState:
    """The mechanical state at the end of one camera frame (SI units; per-pad arrays are [left, right]).

    Attributes
    ----------
    frame, t, phase
        Frame counter since the grasp started, time (s), and the phase label the driver set.
    arm_speed, arm_height
        Carrier speed (m/s) and carrier rise since time 0 (m).
    grasp_command, grasp_force
        The latest command (N) and the actual force (N) the gripper presses each pad with.
    normal_force : (2,)
        P, pad-object normal contact force (N, >= 0), from the contact impulses of the last sub-step.
    tangential_force : (2,)
        Q, pad-object tangential contact force (N), positive when the pad pushes the object *up*
        (the load force).  The force *on the gel* is the opposite: the object drags the pad down.
    spring_force : (2,)
        Vertical pull (N, + up) of the arm's tangential compliance on each pad.
    shear_stiffness : (2,)
        The series stiffness ``1 / (1 / k_gel + 1 / k_arm)`` (N/m) of each pad's tangential compliance
        during this frame (``docs/design/simulator.md``).
    contact : (2,) bool
        Whether the pad touches the object.
    contact_offset : (2,)
        Position (m) of the contact point along the pad, measured upward from the pad centre; in the
        sensor frame the contact sits at ``(x, y) = (0, contact_offset)`` with sensor y = world up and
        sensor x along the depth axis (0 in this 2D world).  0 without contact.
    contact_normal : (2, 2)
        World unit normal of each contact, pointing from the pad into the object.
    position, angle, velocity, angular_velocity
        Object centre of mass (m), angle (rad, counter-clockwise), velocity (m/s), angular velocity
        (rad/s).
    height
        Height (m) of the object's lowest point above the ground (about -1e-5 when resting on it).
    on_ground : bool
        Whether the object touches the ground.
    slip_velocity : (2,)
        Relative tangential speed (m/s) of object minus pad at the contact, averaged over the frame
        (negative: the object slides down relative to the pad).
    slip_displacement : (2,)
        Accumulated relative tangential displacement (m) since time 0, same sign.
    slipping : (2,) bool
        ``|slip_velocity| > slip_speed`` in this frame.
    macro_slip : bool
        A pad has slipped for more than one frame in a row (the documented macro-slip criterion).
    lifted : bool
        The object's lowest point is above ``lift_detect`` and it is off the ground.
    dropped : bool
        The object was lifted and has since touched the ground again or lost both pads (sticky).
    penetration
        Deepest overlap (m, >= 0) among the object's contacts.
    """

    frame: int
    t: float
    phase: str
    arm_speed: float
    arm_height: float
    grasp_command: float
    grasp_force: float
    normal_force: np.ndarray
    tangential_force: np.ndarray
    spring_force: np.ndarray
    contact: np.ndarray
    contact_offset: np.ndarray
    contact_normal: np.ndarray
    position: np.ndarray
    angle: float
    velocity: np.ndarray
    angular_velocity: float
    height: float
    on_ground: bool
    slip_velocity: np.ndarray
    slip_displacement: np.ndarray
    slipping: np.ndarray
    macro_slip: bool
    lifted: bool
    dropped: bool
    penetration: float
    shear_stiffness: np.ndarray | None = None

    @property
    def load_force(self) -> float:
        """Mean tangential force of the two pads (N): the load force of the paper's Fig. 1."""
        return float(np.mean(self.tangential_force))
