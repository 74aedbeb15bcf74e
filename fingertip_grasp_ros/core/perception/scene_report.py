"""What a plan's scene preparation found, in the frame an answer is given in: the support
plane, each object (centroid, axis-aligned box, size on the plane, points, cut by the image
border), and which object was taken and why (:class:`SceneReport`, ROS-free). The node turns it
into ``fingertip_grasp_interfaces/SceneObjects`` and RViz markers
(``ros/scene_messages.py``); :meth:`SceneReport.to_dict` gives the same fields for JSON
(``fingertip-grasp plan --json``).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from fingertip_grasp_ros.core.perception.scene import Scene

#: The node's ``target`` rule, in words.
RULES = {'nearest': 'the object nearest the camera\'s optical axis',
         'largest': 'the object with the most points'}


class ObjectReport(NamedTuple):
    """One object: centroid, box_min, box_max (m, ndarray (3,) each), size_on_plane (its two
    horizontal sides, larger first, and its height above the plane; m, ndarray (3,)),
    points (int) and cut_by_border (bool)."""

    centroid: np.ndarray
    box_min: np.ndarray
    box_max: np.ndarray
    size_on_plane: np.ndarray
    points: int
    cut_by_border: bool

    def to_dict(self) -> dict:
        return {'centroid': self.centroid.tolist(), 'box_min': self.box_min.tolist(),
                'box_max': self.box_max.tolist(), 'size_on_plane': self.size_on_plane.tolist(),
                'points': int(self.points), 'cut_by_border': bool(self.cut_by_border)}


class SceneReport(NamedTuple):
    """A scene in ``frame``: the plane (``plane_normal`` (3,) up, ``plane_offset`` m, or
    None), the objects, the taken one's index (-1: none) and why, a description and the
    warnings."""

    frame: str
    plane_normal: np.ndarray | None
    plane_offset: float
    plane_inferred: bool
    plane_points: int
    objects: list
    taken: int
    taken_reason: str
    description: str
    warnings: list

    def to_dict(self) -> dict:
        """JSON-ready, the fields of ``fingertip_grasp_interfaces/SceneObjects`` in its order
        (``frame_id`` for its header; ``plane_normal`` None without a plane)."""
        return {'frame_id': self.frame, 'has_plane': self.plane_normal is not None,
                'plane_normal': (None if self.plane_normal is None
                                 else np.asarray(self.plane_normal, dtype=float).tolist()),
                'plane_offset': float(self.plane_offset),
                'plane_inferred': bool(self.plane_inferred),
                'plane_points': int(self.plane_points),
                'objects': [item.to_dict() for item in self.objects],
                'taken': int(self.taken), 'taken_reason': self.taken_reason,
                'description': self.description, 'warnings': list(self.warnings)}


def taken_reason(scene: Scene, target_text: str, rule: str) -> str:
    """Why ``scene``'s target was taken, or why none was: ``target_text`` is the request's
    target in words ('' without one), ``rule`` the node's ``target`` parameter."""
    if scene.plane is None or scene.plane.inferred:
        if scene.target is None:
            return scene.target_note or 'no object'
        return 'the cloud shows no table: the whole cloud is taken as the object'
    if not scene.objects:
        return 'no object above the support plane'
    if scene.target_index < 0:
        return scene.target_note or 'no object taken'
    number = scene.target_index + 1
    if target_text:
        return f'object {number} is the one {target_text} names'
    if len(scene.objects) == 1:
        return 'object 1 is the only object found'
    return f'object {number} is {RULES.get(rule, rule)} (the target parameter, {rule!r})'


def _corners(low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """The eight corners (8, 3) of the box from ``low`` to ``high``."""
    pick = np.array([[i >> k & 1 for k in range(3)] for i in range(8)], dtype=bool)
    return np.where(pick, high, low)


def scene_report(scene: Scene, reason: str, frame: str, transform=None) -> SceneReport:
    """``scene`` (in the cloud's frame) as a report in ``frame``; ``transform`` (a
    RigidTransform, None for the identity) maps the cloud's frame to ``frame``."""
    rotation = np.eye(3) if transform is None else np.asarray(transform.rotation)
    shift = np.zeros(3) if transform is None else np.asarray(transform.translation)
    plane, normal, offset = scene.plane, None, 0.0
    if plane is not None:
        normal = rotation @ np.asarray(plane.normal, dtype=float)
        # a point x on the plane moves to R x + t: n' . (R x + t) + d' = 0 with d' = d - n'.t
        offset = float(plane.offset) - float(normal @ shift)
    objects = []
    for item in scene.objects:
        centroid = rotation @ np.asarray(item.centroid, dtype=float) + shift
        if item.box_min is not None:
            corners = _corners(np.asarray(item.box_min), np.asarray(item.box_max)) @ \
                rotation.T + shift
            low, high = corners.min(axis=0), corners.max(axis=0)
        else:
            low = high = centroid
        objects.append(ObjectReport(centroid, low, high, np.asarray(item.extent, dtype=float),
                                    int(item.points), bool(item.cut_by_border)))
    return SceneReport(frame, normal, offset, bool(plane is not None and plane.inferred),
                       0 if plane is None else int(plane.points), objects,
                       int(scene.target_index) if scene.objects else -1, reason,
                       scene.describe(), list(scene.warnings))


def plan_scene_report(result, target=None, rule: str = 'nearest') -> SceneReport | None:
    """The scene of a plan's ``result`` (a PlanResult) in its cloud's frame, or None when the
    plan prepared none. ``target`` is the ObjectTarget the plan was asked for (None: none);
    ``rule`` the planner's ``target`` setting, which chose the object without one."""
    if result.scene is None:
        return None
    why = taken_reason(result.scene, '' if target is None else target.describe(), rule)
    return scene_report(result.scene, why, result.frame_id)
