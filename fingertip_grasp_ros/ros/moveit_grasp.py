"""A planned grasp as a ``moveit_msgs/msg/Grasp``, for MoveIt's pick pipeline and MoveIt Task
Constructor.

``moveit_msgs`` is imported only when a message is made, so the package runs without it: in a
ROS workspace it is the installed ``ros-jazzy-moveit-msgs``; in the venv, the wire-compatible
``interfaces/moveit_msgs`` (``Grasp`` and ``GripperTranslation`` only, the same type hashes).
:func:`moveit_msgs_available` says which is the case.

What goes in each field is the core's
:func:`~fingertip_grasp_ros.core.hand.moveit_grasp.moveit_grasp` (ROS-free, also what
``fingertip-grasp plan --moveit`` writes); this module only copies its
:class:`~fingertip_grasp_ros.core.hand.moveit_grasp.MoveItGrasp` into the message, with
``header`` on the grasp pose and the translations' directions.
"""
from __future__ import annotations

import importlib

from geometry_msgs.msg import Vector3, Vector3Stamped
from std_msgs.msg import Header

from fingertip_grasp_ros.core.hand import moveit_grasp as core
from fingertip_grasp_ros.core.hand.moveit_grasp import (  # noqa: F401 (the ROS layer's names)
    MAX_CONTACT_FORCE, MIN_DISTANCE_SHARE, MoveItGrasp)
from fingertip_grasp_ros.core.planner_results import Grasp
from fingertip_grasp_ros.ros.messages import joint_trajectory_message, pose_stamped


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
    return core.grasp_id((header.stamp.sec, header.stamp.nanosec), rank, count)


def _vector(direction) -> Vector3:
    return Vector3(x=float(direction[0]), y=float(direction[1]), z=float(direction[2]))


def gripper_translation(translation: core.GripperTranslation, header: Header):
    """A ``moveit_msgs/msg/GripperTranslation`` of ``translation``, its direction in
    ``header``'s frame."""
    from moveit_msgs.msg import GripperTranslation
    return GripperTranslation(
        direction=Vector3Stamped(header=header, vector=_vector(translation.direction)),
        desired_distance=float(translation.desired_distance),
        min_distance=float(translation.min_distance))


def moveit_grasp_message(description: MoveItGrasp, header: Header):
    """``description`` as a ``moveit_msgs/msg/Grasp``, its poses and directions in
    ``header`` (the postures' headers stay zero: start now)."""
    from moveit_msgs.msg import Grasp as MoveItGraspMessage
    return MoveItGraspMessage(
        id=description.id,
        pre_grasp_posture=joint_trajectory_message(description.pre_grasp_posture),
        grasp_posture=joint_trajectory_message(description.grasp_posture),
        grasp_pose=pose_stamped(description, header),
        grasp_quality=float(description.grasp_quality),
        pre_grasp_approach=gripper_translation(description.pre_grasp_approach, header),
        post_grasp_retreat=gripper_translation(description.post_grasp_retreat, header),
        post_place_retreat=gripper_translation(description.post_place_retreat, header),
        max_contact_force=float(description.max_contact_force),
        allowed_touch_objects=list(description.allowed_touch_objects))


def moveit_grasp(grasp: Grasp, header: Header, grasp_id: str = '',
                 allowed_touch_objects=(), min_share: float = MIN_DISTANCE_SHARE,
                 approach_distance: float | None = None):
    """``grasp`` (already in ``header``'s frame) as a ``moveit_msgs/msg/Grasp``: the core's
    :func:`~fingertip_grasp_ros.core.hand.moveit_grasp.moveit_grasp` of it (same parameters)
    as a message.

    Raises
    ------
    ValueError
        A grasp without trajectory or palm path, a non-finite value, a bad ``min_share`` or
        ``approach_distance``.
    ImportError
        Without ``moveit_msgs`` (:func:`moveit_msgs_available`).
    """
    description = core.moveit_grasp(grasp, grasp_id, allowed_touch_objects, min_share,
                                    approach_distance)
    return moveit_grasp_message(description, header)
