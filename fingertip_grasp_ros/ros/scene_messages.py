"""A :class:`~fingertip_grasp_ros.core.perception.scene_report.SceneReport` as ROS messages: the typed
``fingertip_grasp_interfaces/SceneObjects`` and RViz markers of the objects and the plane.

Markers (one DELETEALL first, then): namespace ``objects``, each object's axis-aligned box
(the taken one green, the others grey) and ``object_labels``, its number above it (with
"taken" on the taken one); ``support_plane``, a thin square on the plane under the objects.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation
from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from fingertip_grasp_ros.core.perception.scene_report import SceneReport

_TAKEN_RGBA = (0.1, 0.8, 0.2, 0.5)
_OTHER_RGBA = (0.6, 0.6, 0.6, 0.4)
_PLANE_RGBA = (0.3, 0.4, 0.9, 0.3)
_LABEL_RGBA = (1.0, 1.0, 1.0, 1.0)
#: The plane is drawn this much wider (m) than the objects on it on every side.
_PLANE_MARGIN = 0.15
_PLANE_THICKNESS = 0.002


def _point(p) -> Point:
    return Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))


def _vector(v) -> Vector3:
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _colour(rgba) -> ColorRGBA:
    return ColorRGBA(r=float(rgba[0]), g=float(rgba[1]), b=float(rgba[2]), a=float(rgba[3]))


def scene_objects_message(report: SceneReport | None, header: Header):
    """The ``fingertip_grasp_interfaces/SceneObjects`` of ``report`` (stamped with
    ``header``'s stamp, in the report's frame); with no report, an empty one whose frame_id is
    empty and ``taken`` -1."""
    from fingertip_grasp_interfaces.msg import SceneObject, SceneObjects
    if report is None:
        return SceneObjects(header=Header(stamp=header.stamp), taken=-1)
    message = SceneObjects(header=Header(stamp=header.stamp, frame_id=report.frame),
                           taken=int(report.taken), taken_reason=report.taken_reason,
                           description=report.description, warnings=list(report.warnings))
    if report.plane_normal is not None:
        message.has_plane = True
        message.plane_normal = _vector(report.plane_normal)
        message.plane_offset = float(report.plane_offset)
        message.plane_inferred = bool(report.plane_inferred)
        message.plane_points = int(report.plane_points)
    message.objects = [SceneObject(
        centroid=_point(o.centroid), box_min=_point(o.box_min), box_max=_point(o.box_max),
        size_on_plane=_vector(o.size_on_plane), points=int(o.points),
        cut_by_border=bool(o.cut_by_border)) for o in report.objects]
    return message


def _plane_pose(normal: np.ndarray, offset: float, around: np.ndarray) -> Pose:
    """A pose on the plane under ``around`` (3,), its z along the normal."""
    centre = around - (normal @ around + offset) * normal
    turn, _ = Rotation.align_vectors([normal], [[0.0, 0.0, 1.0]])
    q = turn.as_quat()
    return Pose(position=_point(centre), orientation=Quaternion(
        x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])))


def scene_markers(report: SceneReport | None, header: Header) -> MarkerArray:
    """RViz markers of ``report`` (see the module docstring); a DELETEALL alone without one."""
    markers = [Marker(header=header, ns='', id=0, action=Marker.DELETEALL)]
    if report is None:
        return MarkerArray(markers=markers)
    header = Header(stamp=header.stamp, frame_id=report.frame)

    def add(ns, kind, **fields):
        marker = Marker(header=header, ns=ns, id=len(markers), type=kind, action=Marker.ADD,
                        **fields)
        if 'pose' not in fields:
            marker.pose.orientation.w = 1.0
        markers.append(marker)
        return marker
    up = np.array([0.0, 0.0, 1.0]) if report.plane_normal is None else report.plane_normal
    for number, item in enumerate(report.objects):
        taken = number == report.taken
        size = np.maximum(item.box_max - item.box_min, 1e-3)
        middle = 0.5 * (item.box_min + item.box_max)
        marker = add('objects', Marker.CUBE, scale=_vector(size),
                     color=_colour(_TAKEN_RGBA if taken else _OTHER_RGBA))
        marker.pose.position = _point(middle)
        label = add('object_labels', Marker.TEXT_VIEW_FACING, scale=Vector3(z=0.02),
                    color=_colour(_LABEL_RGBA),
                    text=f'object {number + 1}' + (' (taken)' if taken else ''))
        # above the box along up (the plane's normal), beside it without a plane
        label.pose.position = _point(middle + (0.5 * np.linalg.norm(size) + 0.02) * up)
    if report.plane_normal is not None:
        normal = np.asarray(report.plane_normal, dtype=float)
        if report.objects:
            low = np.min([o.box_min for o in report.objects], axis=0)
            high = np.max([o.box_max for o in report.objects], axis=0)
        else:
            low = high = -report.plane_offset * normal
        side = float(np.max(high - low)) + 2 * _PLANE_MARGIN
        add('support_plane', Marker.CUBE, pose=_plane_pose(normal, report.plane_offset,
                                                           0.5 * (low + high)),
            scale=Vector3(x=side, y=side, z=_PLANE_THICKNESS), color=_colour(_PLANE_RGBA))
    return MarkerArray(markers=markers)
