"""Grasps moved between frames and checked before anyone sees them (no ROS types here)."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.planner_results import Grasp


def check_finite_grasp(grasp: Grasp) -> None:
    """Raise ValueError when a grasp has a non-finite pose, joint or contact value."""
    for name in ('joint_positions', 'preshape_positions', 'position', 'quat_xyzw', 'contacts',
                 'contact_normals'):
        if not np.all(np.isfinite(getattr(grasp, name))):
            raise ValueError(f'grasp has non-finite {name}')
    if not abs(np.linalg.norm(grasp.quat_xyzw) - 1.0) < 1e-6:
        raise ValueError('grasp orientation is not a unit quaternion')


def transformed_grasp(grasp: Grasp, transform, frame_id: str) -> Grasp:
    """``grasp`` in ``frame_id``; ``transform`` (a RigidTransform) maps its frame to it."""
    rotation = np.asarray(transform.rotation)
    quat = (Rotation.from_matrix(rotation) * Rotation.from_quat(grasp.quat_xyzw)).as_quat()
    quat = quat / np.linalg.norm(quat)
    path = grasp.palm_path  # its poses move with the grasp (the joint trajectory has no frame)
    if path is not None:
        path = replace(path, positions=transform.apply(path.positions), quat_xyzw=quat)
    return replace(grasp, position=transform.apply(grasp.position), quat_xyzw=quat,
                   contacts=transform.apply(grasp.contacts),
                   contact_normals=np.asarray(grasp.contact_normals) @ rotation.T,
                   target_contacts=transform.apply(grasp.target_contacts), frame_id=frame_id,
                   palm_path=path)
