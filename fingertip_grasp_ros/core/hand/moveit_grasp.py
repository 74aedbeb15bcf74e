"""A planned grasp in the terms of ``moveit_msgs/msg/Grasp``, with no ROS types (ROS-free).

MoveIt's pick pipeline and MoveIt Task Constructor take a grasp as postures of the hand, a pose
of the end-effector, and straight moves before and after. :func:`moveit_grasp` makes them from
a planned grasp's execution-ready parts (:mod:`~fingertip_grasp_ros.core.hand.trajectory`),
all in the grasp's frame:

- ``pre_grasp_posture``: the hand's trajectory up to the pre-shape (one point, ending at rest:
  the arm then approaches with the hand still);
- ``grasp_posture``: the rest of it, timed from the pre-shape: the grasp's joints, then the
  squeezed joints (positions and velocities; no efforts, which a ``JointTrajectoryController``
  without an effort command interface refuses);
- ``grasp_pose``: the palm frame (``palm_link``). MoveIt takes the pose of the end-effector's
  parent link: where the hand is mounted on a wrist link other than ``palm_link``, the fixed
  mount transform is the user's to apply;
- ``pre_grasp_approach``: along the palm's +z, the palm path's pre-grasp-to-grasp distance
  (or a given one, e.g. the node's ``pregrasp_distance``);
  ``post_grasp_retreat``: along the path's lift, its length (back along the approach when it
  does not lift); ``post_place_retreat``: back along the approach, the approach's distance.
  Each ``min_distance`` is ``min_share`` of its ``desired_distance``;
- ``grasp_quality``: Q; ``max_contact_force``: the BH8-282's rated fingertip force.

:meth:`MoveItGrasp.to_dict` lays it out field by field as the message is (the layout
``ros2 topic echo`` prints); the ROS layer's ``ros/moveit_grasp.py`` makes the message from the
same :class:`MoveItGrasp`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.hand.trajectory import HandTrajectory

#: N: Barrett's rated load of 2 kg a finger, about 20 N at the fingertip (the stall torques of
#: core/grasp/equilibrium.py are sized from it).
MAX_CONTACT_FORCE = 20.0
#: The share of each translation's desired distance MoveIt must reach for the grasp to be
#: tried: the palm path's distances are stand-offs chosen for comfort, not clearances needed.
MIN_DISTANCE_SHARE = 0.5
_SHORTEST = 1e-9  # m: a translation shorter than this has no direction of its own


def duration_parts(seconds: float) -> tuple[int, int]:
    """``seconds`` (>= 0) as a ``builtin_interfaces`` time's (sec, nanosec)."""
    whole = int(math.floor(seconds))
    return whole, min(int(round((seconds - whole) * 1e9)), 999999999)


def grasp_id(stamp: tuple[int, int], rank: int, count: int) -> str:
    """The ``id`` of a plan's grasp: the cloud's stamp (sec, nanosec), its rank (1: best) and
    how many the plan gave, e.g. ``'1712.000000001:1/3'``."""
    return f'{int(stamp[0])}.{int(stamp[1]):09d}:{rank}/{count}'


@dataclass(frozen=True)
class GripperTranslation:
    """A straight move of the hand: ``desired_distance`` m along the unit ``direction`` (3,),
    in the grasp's frame; MoveIt tries the grasp when ``min_distance`` m of it is free."""

    direction: np.ndarray
    desired_distance: float
    min_distance: float


@dataclass(frozen=True)
class MoveItGrasp:
    """The fields of a ``moveit_msgs/msg/Grasp`` (see the module docstring).

    Attributes
    ----------
    id : str
    frame_id : str
        The frame of ``position``, ``quat_xyzw`` and the translations' directions.
    pre_grasp_posture, grasp_posture : HandTrajectory
    position : ndarray, shape (3,)
        The palm frame's origin at the grasp, metres.
    quat_xyzw : ndarray, shape (4,)
    grasp_quality : float
    pre_grasp_approach, post_grasp_retreat, post_place_retreat : GripperTranslation
    max_contact_force : float
        Newtons.
    allowed_touch_objects : tuple of str
    """

    id: str
    frame_id: str
    pre_grasp_posture: HandTrajectory
    grasp_posture: HandTrajectory
    position: np.ndarray
    quat_xyzw: np.ndarray
    grasp_quality: float
    pre_grasp_approach: GripperTranslation
    post_grasp_retreat: GripperTranslation
    post_place_retreat: GripperTranslation
    max_contact_force: float = MAX_CONTACT_FORCE
    allowed_touch_objects: tuple = ()

    def to_dict(self, stamp: tuple[int, int] = (0, 0)) -> dict:
        """The message's fields in its order, as ``ros2 topic echo`` prints them: headers
        with ``stamp`` (sec, nanosec; the postures' stay zero: start now), durations as
        sec/nanosec, lists of floats."""
        header = {'stamp': {'sec': int(stamp[0]), 'nanosec': int(stamp[1])},
                  'frame_id': self.frame_id}
        x, y, z, w = (float(v) for v in self.quat_xyzw)
        return {
            'id': self.id,
            'pre_grasp_posture': _trajectory_dict(self.pre_grasp_posture),
            'grasp_posture': _trajectory_dict(self.grasp_posture),
            'grasp_pose': {'header': header, 'pose': {
                'position': _xyz(self.position),
                'orientation': {'x': x, 'y': y, 'z': z, 'w': w}}},
            'grasp_quality': float(self.grasp_quality),
            'pre_grasp_approach': _translation_dict(self.pre_grasp_approach, header),
            'post_grasp_retreat': _translation_dict(self.post_grasp_retreat, header),
            'post_place_retreat': _translation_dict(self.post_place_retreat, header),
            'max_contact_force': float(self.max_contact_force),
            'allowed_touch_objects': [str(name) for name in self.allowed_touch_objects],
        }


def _xyz(values) -> dict:
    return {'x': float(values[0]), 'y': float(values[1]), 'z': float(values[2])}


def _translation_dict(translation: GripperTranslation, header: dict) -> dict:
    return {'direction': {'header': header, 'vector': _xyz(translation.direction)},
            'desired_distance': float(translation.desired_distance),
            'min_distance': float(translation.min_distance)}


def _trajectory_dict(trajectory: HandTrajectory) -> dict:
    """A ``trajectory_msgs/JointTrajectory``'s fields (header zero, no accelerations or
    efforts)."""
    def point(p):
        sec, nanosec = duration_parts(p.time_from_start)
        return {'positions': [float(v) for v in p.positions],
                'velocities': [float(v) for v in p.velocities],
                'accelerations': [], 'effort': [],
                'time_from_start': {'sec': sec, 'nanosec': nanosec}}
    return {'header': {'stamp': {'sec': 0, 'nanosec': 0}, 'frame_id': ''},
            'joint_names': list(trajectory.joint_names),
            'points': [point(p) for p in trajectory.points]}


def _split_postures(trajectory: HandTrajectory) -> tuple[HandTrajectory, HandTrajectory]:
    """The hand trajectory cut at the pre-shape: (up to the pre-shape, ending at rest; the
    rest, timed from the pre-shape)."""
    preshape, *closing = trajectory.points
    start = preshape.time_from_start
    before = replace(trajectory, points=(replace(
        preshape, velocities=np.zeros_like(preshape.velocities)),))
    after = replace(trajectory, points=tuple(
        replace(point, time_from_start=point.time_from_start - start) for point in closing))
    return before, after


def moveit_grasp(grasp, grasp_id: str = '', allowed_touch_objects=(),
                 min_share: float = MIN_DISTANCE_SHARE,
                 approach_distance: float | None = None) -> MoveItGrasp:
    """``grasp`` as the fields of a ``moveit_msgs/msg/Grasp``, in ``grasp.frame_id``.

    Parameters
    ----------
    grasp : Grasp
        A planned grasp (:class:`~fingertip_grasp_ros.core.planner_results.Grasp`) with its
        ``trajectory`` and ``palm_path`` (every plan's grasps carry them).
    grasp_id : str
    allowed_touch_objects : sequence of str
        Planning scene object ids the hand may touch (the grasped object's, for one).
    min_share : float
        ``min_distance`` as a share of ``desired_distance``, in [0, 1].
    approach_distance : float, optional
        Metres of the approach and the post-place retreat; default the palm path's
        pre-grasp-to-grasp distance.

    Raises
    ------
    ValueError
        A grasp without trajectory or palm path, a non-finite value, a bad ``min_share`` or
        ``approach_distance``.
    """
    if grasp.trajectory is None or grasp.palm_path is None:
        raise ValueError('the grasp has no hand trajectory or palm path to make a MoveIt '
                         'grasp of')
    if not 0 <= min_share <= 1:
        raise ValueError(f'min_share must be in [0, 1], got {min_share}')
    for name in ('joint_positions', 'preshape_positions', 'position', 'quat_xyzw'):
        if not np.all(np.isfinite(getattr(grasp, name))):
            raise ValueError(f'grasp has non-finite {name}')
    if not abs(np.linalg.norm(grasp.quat_xyzw) - 1.0) < 1e-6:
        raise ValueError('grasp orientation is not a unit quaternion')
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

    def move(direction, distance):
        return GripperTranslation(np.asarray(direction, dtype=float), float(distance),
                                  float(min_share * distance))
    before, after = _split_postures(grasp.trajectory)
    return MoveItGrasp(
        id=str(grasp_id), frame_id=str(grasp.frame_id),
        pre_grasp_posture=before, grasp_posture=after,
        position=np.asarray(grasp.position, dtype=float),
        quat_xyzw=np.asarray(grasp.quat_xyzw, dtype=float),
        grasp_quality=float(grasp.quality),
        pre_grasp_approach=move(approach, approach_distance),
        post_grasp_retreat=move(retreat, lift_distance),
        post_place_retreat=move(-approach, approach_distance),
        allowed_touch_objects=tuple(str(name) for name in allowed_touch_objects))


def moveit_grasps(grasps, stamp: tuple[int, int] = (0, 0), **options) -> list[MoveItGrasp]:
    """A plan's ``grasps`` (best first) as MoveIt grasps, each ``id`` naming ``stamp``, its
    rank and the count (:func:`grasp_id`); ``options`` go to :func:`moveit_grasp`."""
    return [moveit_grasp(grasp, grasp_id(stamp, rank, len(grasps)), **options)
            for rank, grasp in enumerate(grasps, start=1)]
