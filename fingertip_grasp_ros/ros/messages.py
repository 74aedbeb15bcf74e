"""Planner results as ROS messages: PoseStamped, JointState, PoseArray, MarkerArray and the
typed ``fingertip_grasp_interfaces/Grasp``.

Everything is stamped with the cloud's header and expressed in the header's frame: the
cloud's, or another one the grasp was moved into with
:func:`~fingertip_grasp_ros.ros.grasp_frames.transformed_grasp`. Nothing
non-finite is ever written: :func:`check_finite_grasp` refuses a grasp that would need it.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation
from geometry_msgs.msg import Point, Pose, PoseArray, PoseStamped, Quaternion, Vector3
from builtin_interfaces.msg import Duration
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from fingertip_grasp_ros.core.planner_results import Grasp
from fingertip_grasp_ros.ros.grasp_frames import (  # noqa: F401 - re-exported
    check_finite_grasp, transformed_grasp)
from fingertip_grasp_ros.core.geometry.rigid import tangent_basis
from fingertip_grasp_ros.core.grasp.disturbance import GRAVITY
from fingertip_grasp_ros.core.hand.moveit_grasp import duration_parts
from fingertip_grasp_ros.core.hand.urdf import UrdfModel

_CONTACT_RGBA = (0.9, 0.1, 0.1, 1.0)
_CONE_RGBA = (0.95, 0.6, 0.1, 0.35)
_HAND_RGBA = (0.35, 0.35, 0.4, 0.6)
#: Fingertip units are told apart by 20 colours (matplotlib's "tab20", written out).
_UNIT_PALETTE = tuple(
    tuple(int(code[i:i + 2], 16) / 255 for i in (0, 2, 4)) + (1.0,) for code in (
        '1f77b4', 'aec7e8', 'ff7f0e', 'ffbb78', '2ca02c', '98df8a', 'd62728', 'ff9896',
        '9467bd', 'c5b0d5', '8c564b', 'c49c94', 'e377c2', 'f7b6d2', '7f7f7f', 'c7c7c7',
        'bcbd22', 'dbdb8d', '17becf', '9edae5'))


def _pose(position, quat_xyzw) -> Pose:
    quat = np.asarray(quat_xyzw, dtype=float)
    quat = quat / np.linalg.norm(quat)
    return Pose(position=Point(x=float(position[0]), y=float(position[1]),
                               z=float(position[2])),
                orientation=Quaternion(x=float(quat[0]), y=float(quat[1]), z=float(quat[2]),
                                       w=float(quat[3])))


def _point(p) -> Point:
    return Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))


def _colour(rgba) -> ColorRGBA:
    return ColorRGBA(r=float(rgba[0]), g=float(rgba[1]), b=float(rgba[2]), a=float(rgba[3]))


def pose_stamped(grasp: Grasp, header: Header) -> PoseStamped:
    """The palm frame (``palm_link``) of the grasp."""
    return PoseStamped(header=header, pose=_pose(grasp.position, grasp.quat_xyzw))


def joint_state(grasp: Grasp, header: Header, preshape: bool = False) -> JointState:
    """Every joint of the URDF by name, radians: the grasp's, or (``preshape``) the pre-shape
    to approach in before closing."""
    values = grasp.preshape_positions if preshape else grasp.joint_positions
    return JointState(header=header, name=list(grasp.joint_names),
                      position=[float(v) for v in values])


def pose_array(grasps, header: Header) -> PoseArray:
    """The palm poses of the k best grasps, best first."""
    return PoseArray(header=header, poses=[_pose(g.position, g.quat_xyzw) for g in grasps])


def _cone_triangles(apex, axis, friction: float, height: float, edges: int = 8):
    """Triangles (3 points each) of a linearised friction cone opening from ``apex`` along
    ``axis`` (outward: drawn outside the object, where the finger pushes from)."""
    axis = axis / np.linalg.norm(axis)
    t1, t2 = tangent_basis(axis)
    angles = 2 * np.pi * np.arange(edges + 1) / edges
    rim = [apex + height * (axis + friction * (np.cos(a) * t1 + np.sin(a) * t2))
           for a in angles]
    return [p for k in range(edges) for p in (apex, rim[k], rim[k + 1])]


def grasp_markers(grasp: Grasp, header: Header, friction: float, hand: UrdfModel,
                  unit_positions=None, unit_labels=None, scale: float = 0.02) -> MarkerArray:
    """Markers of one grasp, namespaced for RViz, from the grasp alone.

    Parameters
    ----------
    grasp : Grasp
    header : std_msgs/Header
    friction : float
        mu, for the cone's opening.
    hand : UrdfModel
        The hand's URDF: its collision primitives are drawn at the grasp's pose and joints.
    unit_positions : ndarray, shape (M, 3), optional
        Fingertip units (:attr:`PlanResult.unit_positions`), drawn as points coloured by
        ``unit_labels`` (their top-level cell).
    unit_labels : ndarray of int, shape (M,), optional
    scale : float
        Length of normals and cones, metres.
    """
    hand_geometry = hand.posed_shapes(dict(zip(grasp.joint_names, grasp.joint_positions)),
                                      grasp.position, grasp.quat_xyzw)
    markers = [Marker(header=header, ns='', id=0, action=Marker.DELETEALL)]

    def add(ns, kind, **fields):
        marker = Marker(header=header, ns=ns, id=len(markers), type=kind, action=Marker.ADD,
                        **fields)
        marker.pose.orientation.w = 1.0
        markers.append(marker)
        return marker

    add('contacts', Marker.SPHERE_LIST, scale=Vector3(x=0.008, y=0.008, z=0.008),
        color=_colour(_CONTACT_RGBA), points=[_point(p) for p in grasp.contacts])
    normals = []
    for p, n in zip(grasp.contacts, grasp.contact_normals):
        normals += [_point(p), _point(p + scale * n)]
    add('contact_normals', Marker.LINE_LIST, scale=Vector3(x=0.002, y=0.0, z=0.0),
        color=_colour(_CONTACT_RGBA), points=normals)
    cones = [t for p, n in zip(grasp.contacts, grasp.contact_normals)
             for t in _cone_triangles(p, n, friction, scale)]
    add('friction_cones', Marker.TRIANGLE_LIST, scale=Vector3(x=1.0, y=1.0, z=1.0),
        color=_colour(_CONE_RGBA), points=[_point(p) for p in cones])
    if unit_positions is not None and len(unit_positions):
        labels = np.zeros(len(unit_positions), int) if unit_labels is None else unit_labels
        add('fingertip_units', Marker.POINTS, scale=Vector3(x=0.003, y=0.003, z=0.0),
            color=_colour((1, 1, 1, 1)), points=[_point(p) for p in unit_positions],
            colors=[_colour(_UNIT_PALETTE[int(label) % len(_UNIT_PALETTE)])
                    for label in labels])
    for link, kind, dimensions, position, quat in hand_geometry:
        if kind == 'box':
            size = Vector3(x=float(dimensions[0]), y=float(dimensions[1]),
                           z=float(dimensions[2]))
            marker = add('hand', Marker.CUBE, scale=size, color=_colour(_HAND_RGBA))
        elif kind == 'cylinder':
            diameter = 2 * float(dimensions[1])
            marker = add('hand', Marker.CYLINDER, color=_colour(_HAND_RGBA),
                         scale=Vector3(x=diameter, y=diameter, z=float(dimensions[0])))
        else:
            diameter = 2 * float(dimensions[0])
            marker = add('hand', Marker.SPHERE, color=_colour(_HAND_RGBA),
                         scale=Vector3(x=diameter, y=diameter, z=diameter))
        marker.pose = _pose(position, quat)
        marker.text = link
    return MarkerArray(markers=markers)


def pregrasp_position(grasp: Grasp, distance: float) -> np.ndarray:
    """The palm origin ``distance`` metres back along the approach (the palm's z axis, which
    points at the object) from the grasp's, shape (3,)."""
    approach = Rotation.from_quat(grasp.quat_xyzw).as_matrix()[:, 2]
    return np.asarray(grasp.position, dtype=float) - distance * approach


def grasp_message(grasp: Grasp, header: Header, pregrasp_distance: float):
    """A ``fingertip_grasp_interfaces/msg/Grasp`` of ``grasp`` (already in ``header``'s
    frame): poses, joints, quality, contacts, ``unbalanced_wrench`` (NaN unless the planner
    computed it), the hand's trajectory and the palm's path (pre-grasp ``pregrasp_distance``
    back, grasp, lift)."""
    from fingertip_grasp_interfaces.msg import Grasp as GraspMessage
    message = GraspMessage()
    message.pose = pose_stamped(grasp, header)
    message.pregrasp_pose = PoseStamped(header=header, pose=_pose(
        pregrasp_position(grasp, pregrasp_distance), grasp.quat_xyzw))
    message.preshape = joint_state(grasp, header, preshape=True)
    message.joints = joint_state(grasp, header)
    message.quality = float(grasp.quality)
    message.reachability_residual = float(grasp.residual)
    message.contacts = [_point(p) for p in grasp.contacts]
    message.contact_normals = [Vector3(x=float(n[0]), y=float(n[1]), z=float(n[2]))
                               for n in grasp.contact_normals]
    message.contact_observed = [bool(v) for v in grasp.contact_observed]
    message.unbalanced_wrench = unbalanced_wrench(grasp)
    if grasp.trajectory is not None:  # zero stamp: a controller starts it when received
        message.trajectory = joint_trajectory_message(grasp.trajectory)
    message.palm_path = PoseArray(header=header, poses=[message.pregrasp_pose.pose,
                                                        message.pose.pose])
    if grasp.palm_path is not None:
        message.palm_path.poses.append(_pose(grasp.palm_path.positions[-1], grasp.quat_xyzw))
    return message


def unbalanced_wrench(grasp: Grasp) -> float:
    """The wrench (N) the closing torques leave unbalanced: the planner's share of the
    object's weight (``Grasp.unbalanced``) times that weight; NaN when it was not computed."""
    share = float(getattr(grasp, 'unbalanced', math.nan))
    mass = float(getattr(grasp, 'mass', math.nan))
    return share * mass * GRAVITY if math.isfinite(share) and math.isfinite(mass) else math.nan


def joint_trajectory_message(trajectory, header: Header | None = None) -> JointTrajectory:
    """A ``trajectory_msgs/JointTrajectory`` of a grasp's
    :class:`~fingertip_grasp_ros.core.hand.trajectory.HandTrajectory`, for a hand's
    ``JointTrajectoryController``. The header's stamp is left as given (zero: start now)."""
    def duration(seconds: float) -> Duration:
        sec, nanosec = duration_parts(seconds)
        return Duration(sec=sec, nanosec=nanosec)
    return JointTrajectory(
        header=Header() if header is None else header,
        joint_names=list(trajectory.joint_names),
        points=[JointTrajectoryPoint(positions=[float(v) for v in p.positions],
                                     velocities=[float(v) for v in p.velocities],
                                     time_from_start=duration(p.time_from_start))
                for p in trajectory.points])
