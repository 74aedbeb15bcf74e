"""A planned grasp as a ``moveit_msgs/msg/Grasp``, for MoveIt's pick pipeline and MoveIt Task
Constructor.

``moveit_msgs`` is imported only when a message is made, so the package runs without it: in a
ROS workspace it is the installed ``ros-jazzy-moveit-msgs``; in the venv, the wire-compatible
``interfaces/moveit_msgs`` (``Grasp`` and ``GripperTranslation`` only, the same type hashes).
:func:`moveit_msgs_available` says which is the case.

How the grasp's execution-ready parts fill the message (all in ``header``'s frame):

- ``pre_grasp_posture``: the hand's trajectory up to the pre-shape (one point, ending at rest:
  the arm then approaches with the hand still);
- ``grasp_posture``: the rest of it, timed from the pre-shape: the grasp's joints, then the
  squeezed joints (positions and velocities; no efforts, which a ``JointTrajectoryController``
  without an effort command interface refuses);
- ``grasp_pose``: the palm frame (``palm_link``). MoveIt takes the pose of the end-effector's
  parent link: where the hand is mounted on a wrist link other than ``palm_link``, the fixed
  mount transform is the user's to apply;
- ``pre_grasp_approach``: along the palm's +z, the palm path's pre-grasp-to-grasp distance
  (or the node's ``pregrasp_distance``);
  ``post_grasp_retreat``: along the path's lift, its length; ``post_place_retreat``: back
  along the approach, the approach's distance. Each ``min_distance`` is ``min_share`` of its
  ``desired_distance``;
- ``grasp_quality``: Q; ``max_contact_force``: the BH8-282's rated fingertip force.
"""
from __future__ import annotations

import importlib
from dataclasses import replace

import numpy as np
from scipy.spatial.transform import Rotation
from geometry_msgs.msg import Vector3, Vector3Stamped
from std_msgs.msg import Header

from fingertip_grasp_ros.core.planner_results import Grasp
from fingertip_grasp_ros.ros.grasp_frames import check_finite_grasp
from fingertip_grasp_ros.ros.messages import joint_trajectory_message, pose_stamped

#: N: Barrett's rated load of 2 kg a finger, about 20 N at the fingertip (the stall torques of
#: core/grasp/equilibrium.py are sized from it).
MAX_CONTACT_FORCE = 20.0
#: The share of each translation's desired distance MoveIt must reach for the grasp to be
#: tried: the palm path's distances are stand-offs chosen for comfort, not clearances needed.
MIN_DISTANCE_SHARE = 0.5
_SHORTEST = 1e-9  # m: a translation shorter than this has no direction of its own


def moveit_msgs_available() -> bool:
    """Whether ``moveit_msgs.msg.Grasp`` imports here (a ROS workspace's or the venv's)."""
    try:
        importlib.import_module('moveit_msgs.msg').Grasp
    except (ImportError, AttributeError):
        return False
    return True


def grasp_id(header: Header, rank: int, count: int) -> str:
    """The ``id`` of a plan's grasp: the cloud's stamp, its rank (1: best) and how many the
    plan published, e.g. ``'1712.000000001:1/3'``."""
    return f'{int(header.stamp.sec)}.{int(header.stamp.nanosec):09d}:{rank}/{count}'


def _vector(direction) -> Vector3:
    return Vector3(x=float(direction[0]), y=float(direction[1]), z=float(direction[2]))


def gripper_translation(direction, distance: float, header: Header, min_share: float):
    """A ``moveit_msgs/msg/GripperTranslation`` of ``distance`` m along the unit
    ``direction`` (3,), in ``header``'s frame."""
    from moveit_msgs.msg import GripperTranslation
    return GripperTranslation(
        direction=Vector3Stamped(header=header, vector=_vector(direction)),
        desired_distance=float(distance), min_distance=float(min_share * distance))


def _split_postures(trajectory):
    """The hand trajectory cut at the pre-shape: (up to the pre-shape, ending at rest; the
    rest, timed from the pre-shape)."""
    preshape, *closing = trajectory.points
    start = preshape.time_from_start
    before = replace(trajectory, points=(replace(
        preshape, velocities=np.zeros_like(preshape.velocities)),))
    after = replace(trajectory, points=tuple(
        replace(point, time_from_start=point.time_from_start - start) for point in closing))
    return before, after


def moveit_grasp(grasp: Grasp, header: Header, grasp_id: str = '',
                 allowed_touch_objects=(), min_share: float = MIN_DISTANCE_SHARE,
                 approach_distance: float | None = None):
    """``grasp`` (already in ``header``'s frame) as a ``moveit_msgs/msg/Grasp``.

    Parameters
    ----------
    grasp : Grasp
        With its ``trajectory`` and ``palm_path`` (every plan's grasps carry them).
    header : std_msgs/Header
        Frame and stamp of the poses and directions (the postures' headers stay zero: start
        now).
    grasp_id : str
    allowed_touch_objects : sequence of str
        Planning scene object ids the hand may touch (the grasped object's, for one).
    min_share : float
        ``min_distance`` as a share of ``desired_distance``, in [0, 1].
    approach_distance : float, optional
        Metres of the approach and the post-place retreat (the node's ``pregrasp_distance``,
        so the approach starts at the typed answer's ``pregrasp_pose``); default the palm
        path's pre-grasp-to-grasp distance.

    Raises
    ------
    ValueError
        A grasp without trajectory or palm path, a non-finite value, a bad ``min_share`` or
        ``approach_distance``.
    ImportError
        Without ``moveit_msgs`` (:func:`moveit_msgs_available`).
    """
    from moveit_msgs.msg import Grasp as MoveItGrasp
    if grasp.trajectory is None or grasp.palm_path is None:
        raise ValueError('the grasp has no hand trajectory or palm path to make a MoveIt '
                         'grasp of')
    if not 0 <= min_share <= 1:
        raise ValueError(f'min_share must be in [0, 1], got {min_share}')
    check_finite_grasp(grasp)
    path = np.asarray(grasp.palm_path.positions, dtype=float)
    if path.shape != (3, 3) or not np.all(np.isfinite(path)):
        raise ValueError(f'the palm path must be 3 finite positions, got shape {path.shape}')
    if len(grasp.trajectory.points) < 2:
        raise ValueError('the hand trajectory needs its pre-shape and closing points')
    approach = Rotation.from_quat(grasp.quat_xyzw).as_matrix()[:, 2]
    if approach_distance is None:
        approach_distance = float(np.linalg.norm(path[1] - path[0]))
    elif not (np.isfinite(approach_distance) and approach_distance >= 0):
        raise ValueError(f'approach_distance must be a finite distance >= 0 m, got '
                         f'{approach_distance}')
    lift = path[2] - path[1]
    lift_distance = float(np.linalg.norm(lift))
    retreat = lift / lift_distance if lift_distance > _SHORTEST else -approach
    before, after = _split_postures(grasp.trajectory)
    return MoveItGrasp(
        id=str(grasp_id),
        pre_grasp_posture=joint_trajectory_message(before),
        grasp_posture=joint_trajectory_message(after),
        grasp_pose=pose_stamped(grasp, header),
        grasp_quality=float(grasp.quality),
        pre_grasp_approach=gripper_translation(approach, approach_distance, header, min_share),
        post_grasp_retreat=gripper_translation(retreat, lift_distance, header, min_share),
        post_place_retreat=gripper_translation(-approach, approach_distance, header,
                                               min_share),
        max_contact_force=MAX_CONTACT_FORCE,
        allowed_touch_objects=[str(name) for name in allowed_touch_objects])
