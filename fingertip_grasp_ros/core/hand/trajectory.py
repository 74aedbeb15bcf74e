"""An execution-ready grasp: the hand's joint trajectory and the palm's path (ROS-free).

A hand controller (ros2_control's ``JointTrajectoryController``) plays a joint trajectory; an
arm moves the palm through poses. :func:`hand_trajectory` makes the hand's: from the open hand
(every flexion joint at 0, the spread already at the pre-shape's) to the pre-shape, then
closing onto the grasp's joints and on by ``trajectory_squeeze`` radians on every flexion joint, so the
fingers press on the object as the planner's closing did (:class:`HandTrajectory`). Each
segment takes as long as its slowest joint needs at :data:`JOINT_SPEEDS`.
:func:`palm_path` makes the palm's: pre-grasp (``pregrasp_distance`` back along the approach)
→ grasp → lift (``lift_distance`` along up) (:class:`PalmPath`).

Joint speeds: the URDF's velocity limits (``urdf/barrett_hand.urdf``: 1.0 rad/s on every
joint), which the physics tests' finger drive closes at (``sim/finger_drive.py``
``closing_speed``); the distal joints follow the proximal ones at a third of their rate
through the BH8-282's coupling (docs/hold.md, section 3), well within their limit.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.hand.barrett import (
    DISTAL_LIMITS, JOINT_NAMES, PROXIMAL_LIMITS, SPREAD_LIMITS)
from fingertip_grasp_ros.core.tunables import tunable, validate_tunables

#: Each joint's speed limit (rad/s), :data:`JOINT_NAMES` order (see the module docstring).
JOINT_SPEEDS = np.full(len(JOINT_NAMES), 1.0)
#: Which joints flex (close a finger); the others spread.
FLEXION = np.array(['spread' not in name for name in JOINT_NAMES])
#: Metres the pre-grasp pose stands back along the approach (the node's
#: ``pregrasp_distance`` default).
PREGRASP_DISTANCE = 0.10
#: The shortest segment (s): a pre-shape equal to the open hand still gets a later point.
MIN_SEGMENT = 0.05
_UPPER = np.array([SPREAD_LIMITS[1] if 'spread' in n else PROXIMAL_LIMITS[1] if 'proximal' in n
                   else DISTAL_LIMITS[1] for n in JOINT_NAMES])


@dataclass(frozen=True)
class ExecutionConfig:
    """Tunables of the execution-ready answer.

    Attributes
    ----------
    trajectory_squeeze : float
        Radians every flexion joint closes past the grasp's joints at the trajectory's end
        (the squeeze margin). Range [0, 0.5] rad.
    lift_distance : float
        Metres the palm path lifts the object after the grasp, along up. Range [0, 1] m.
    """

    trajectory_squeeze: float = tunable(0.1, 0, 0.5, unit='rad',
                                        doc='the hand trajectory closes every flexion '
                                            'joint this far past the grasp')
    lift_distance: float = tunable(0.10, 0, 1, unit='m',
                                   doc='the palm path lifts the object this far along up')

    def __post_init__(self):
        validate_tunables(self)


@dataclass(frozen=True)
class TrajectoryPoint:
    """One point of a joint trajectory: positions (rad) and velocities (rad/s), shape (8,)
    each in :data:`JOINT_NAMES` order, and seconds from the trajectory's start."""

    positions: np.ndarray
    velocities: np.ndarray
    time_from_start: float

    def to_dict(self) -> dict:
        return {'positions': self.positions.tolist(), 'velocities': self.velocities.tolist(),
                'time_from_start': self.time_from_start}


@dataclass(frozen=True)
class HandTrajectory:
    """The hand's joint trajectory (``trajectory_msgs/JointTrajectory`` without the header).

    Attributes
    ----------
    joint_names : tuple of str
    points : tuple of TrajectoryPoint
        Pre-shape, grasp joints, squeezed joints; times strictly increasing.
    """

    joint_names: tuple
    points: tuple

    def to_dict(self) -> dict:
        return {'joint_names': list(self.joint_names),
                'points': [p.to_dict() for p in self.points]}


@dataclass(frozen=True)
class PalmPath:
    """The palm's poses (the cloud's frame): pre-grasp, grasp, lift.

    Attributes
    ----------
    positions : ndarray, shape (3, 3)
        Palm origins (m), one row per pose.
    quat_xyzw : ndarray, shape (4,)
        The palm's orientation, the same at every pose.
    names : tuple of str
    """

    positions: np.ndarray
    quat_xyzw: np.ndarray
    names: tuple = ('pregrasp', 'grasp', 'lift')

    def to_dict(self) -> dict:
        return {name: {'position': p.tolist(), 'orientation_xyzw': self.quat_xyzw.tolist()}
                for name, p in zip(self.names, self.positions)}


def squeezed(joint_positions, squeeze: float) -> np.ndarray:
    """The joints (8,) with each flexion joint ``squeeze`` rad further closed, within the
    joint limits."""
    return np.minimum(np.asarray(joint_positions, float) + squeeze * FLEXION, _UPPER)


def hand_trajectory(preshape, closed, squeeze: float,
                    speeds: np.ndarray = JOINT_SPEEDS) -> HandTrajectory:
    """The hand's trajectory for a grasp (see the module docstring).

    Parameters
    ----------
    preshape, closed : array-like, shape (8,)
        The grasp's pre-shape and closed joints, :data:`JOINT_NAMES` order.
    squeeze : float
        Radians (>= 0) past ``closed`` on every flexion joint.
    speeds : ndarray, shape (8,)
        Joint speed limits (rad/s).
    """
    preshape, closed = np.asarray(preshape, float), np.asarray(closed, float)
    if preshape.shape != (len(JOINT_NAMES),) or closed.shape != preshape.shape:
        raise ValueError(f'joints are {len(JOINT_NAMES)} values, got {preshape.shape} and '
                         f'{closed.shape}')
    if not squeeze >= 0:
        raise ValueError(f'squeeze must be >= 0 rad, got {squeeze}')
    opened = np.where(FLEXION, 0.0, preshape)
    waypoints = [preshape, closed, squeezed(closed, squeeze)]
    times, previous, clock = [], opened, 0.0
    for target in waypoints:
        clock += max(float(np.max(np.abs(target - previous) / speeds)), MIN_SEGMENT)
        times.append(clock)
        previous = target
    # the velocity at an inner point: the slower of its two segments' mean rates when they
    # go the same way, else 0 (no overshoot, never above a segment's mean, so within limits)
    rates = [(b - a) / (tb - ta) for a, b, ta, tb in
             zip([opened] + waypoints[:-1], waypoints, [0.0] + times[:-1], times)]
    velocities = []
    for k in range(len(waypoints)):
        if k == len(waypoints) - 1:
            velocities.append(np.zeros(len(JOINT_NAMES)))
            continue
        before, after = rates[k], rates[k + 1]
        same = np.sign(before) == np.sign(after)
        velocities.append(np.where(same, np.sign(after) * np.minimum(np.abs(before),
                                                                     np.abs(after)), 0.0))
    points = tuple(TrajectoryPoint(p.copy(), v, t)
                   for p, v, t in zip(waypoints, velocities, times))
    return HandTrajectory(tuple(JOINT_NAMES), points)


def palm_path(position, quat_xyzw, up, pregrasp_distance: float,
              lift_distance: float) -> PalmPath:
    """Pre-grasp (``pregrasp_distance`` m back along the palm's approach, its +z), grasp and
    lift (``lift_distance`` m along the unit ``up`` (3,), the cloud's frame) palm poses."""
    position = np.asarray(position, float)
    up = np.asarray(up, float)
    up = up / max(np.linalg.norm(up), 1e-12)
    approach = Rotation.from_quat(quat_xyzw).as_matrix()[:, 2]
    return PalmPath(np.array([position - pregrasp_distance * approach, position,
                              position + lift_distance * up]), np.asarray(quat_xyzw, float))
