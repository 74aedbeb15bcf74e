"""Which points of a frame lie inside the hand at a grasp: the URDF's collision primitives
(the shapes pybullet collides with), posed by numpy forward kinematics, against raw points.

A grasp planned on one frame is checked so on the next without a collision surface: a point
more than ``depth`` inside a primitive is something the hand would go through. The distal links
touch the object, so their depth is larger: there the object's own noisy surface lies on the
link's face.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.geometry.cloud import in_box
from fingertip_grasp_ros.core.hand.barrett import FINGERTIP_LINKS, JOINT_NAMES
from fingertip_grasp_ros.core.hand.urdf import UrdfModel


@dataclass(frozen=True)
class HandIntrusion:
    """The points found inside the hand.

    Attributes
    ----------
    count : int
        Points inside some link (deeper than its allowed depth).
    links : tuple of str
        The links they are in, sorted.
    deepest : float
        The largest depth (m) of a point inside a link (0 when none is).
    """

    count: int
    links: tuple
    deepest: float


def _depth_inside(local: np.ndarray, kind: str, dimensions: np.ndarray) -> np.ndarray:
    """How deep (m) each point (n, 3), in a primitive's frame, lies inside it; negative
    outside (for a box: minus the distance to the nearest face, a lower bound outside)."""
    if kind == 'box':
        return np.min(0.5 * dimensions - np.abs(local), axis=1)
    if kind == 'cylinder':
        length, radius = dimensions
        radial = radius - np.sqrt(local[:, 0] ** 2 + local[:, 1] ** 2)
        return np.minimum(radial, 0.5 * length - np.abs(local[:, 2]))
    return dimensions[0] - np.linalg.norm(local, axis=1)  # sphere


def points_in_hand(model: UrdfModel, joint_positions, position, quat_xyzw, points,
                   depth: float, fingertip_depth: float) -> HandIntrusion:
    """The points inside the hand posed at a grasp.

    Parameters
    ----------
    model : UrdfModel
        The hand's URDF.
    joint_positions : array-like, shape (8,)
        Radians, in :data:`~fingertip_grasp_ros.core.hand.barrett.JOINT_NAMES` order.
    position : array-like, shape (3,)
        The palm frame's origin, in the points' frame (m).
    quat_xyzw : array-like, shape (4,)
        The palm frame's orientation in the points' frame.
    points : array-like, shape (n, 3)
        The frame's points, metres.
    depth : float
        How deep (m) a point may lie inside the palm, knuckles and proximal links (noise).
    fingertip_depth : float
        The same for the distal links, which touch the object.

    Returns
    -------
    HandIntrusion
    """
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f'points must have shape (n, 3), got {points.shape}')
    joints = np.asarray(joint_positions, dtype=float)
    if joints.shape != (len(JOINT_NAMES),):
        raise ValueError(f'joint positions must have shape (8,), got {joints.shape}')
    base = np.eye(4)
    base[:3, :3] = Rotation.from_quat(np.asarray(quat_xyzw, dtype=float)).as_matrix()
    base[:3, 3] = np.asarray(position, dtype=float)
    frames = model.link_frames(dict(zip(JOINT_NAMES, joints.tolist())))
    poses = [base @ frames[shape.link] @ shape.origin for shape in model.shapes]
    # One pass over the frame: the box around every primitive's bounding sphere.
    radii = np.array([0.5 * np.linalg.norm(shape.dimensions) if shape.kind == 'box' else
                      float(np.hypot(*shape.dimensions)) if shape.kind == 'cylinder' else
                      float(shape.dimensions[0]) for shape in model.shapes])
    centres = np.array([pose[:3, 3] for pose in poses])
    low, high = (centres - radii[:, None]).min(axis=0), (centres + radii[:, None]).max(axis=0)
    near = points[in_box(points, low, high)]
    inside = np.zeros(len(near), dtype=bool)
    links, deepest = set(), 0.0
    for shape, pose, radius in zip(model.shapes, poses, radii):
        offset = near - pose[:3, 3]
        close = np.flatnonzero(np.einsum('ij,ij->i', offset, offset) < radius * radius)
        if len(close) == 0:
            continue
        local = offset[close] @ pose[:3, :3]
        allowed = fingertip_depth if shape.link in FINGERTIP_LINKS else depth
        below = _depth_inside(local, shape.kind, shape.dimensions)
        hit = below > allowed
        if np.any(hit):
            links.add(shape.link)
            deepest = max(deepest, float(below[hit].max()))
            inside[close[hit]] = True
    return HandIntrusion(int(np.count_nonzero(inside)), tuple(sorted(links)), deepest)
