"""Forward kinematics of the Barrett pads in numpy, with their Jacobian in the actuated DoF.

The descent of realisation (:mod:`fingertip_grasp_ros.core.grasp.realize`) asks for the pad frames
tens of thousands of times a plan; through pybullet (reset 8 joints, read 3 link states) each
costs tens of microseconds, and finite differences in the 4 joints need 5 per step. Here the
chains palm -> pad link are read once from the URDF and evaluated in numpy, and the Jacobian is
analytic (a revolute joint with axis a through o moves a point p by a x (p - o) and turns a
direction n by a x n), so a step costs one evaluation.

Frames: everything is in the hand frame (``palm_link``). Actuation as in
:mod:`fingertip_grasp_ros.core.hand.barrett`: ``(spread, flex_1, flex_2, flex_3)``, the spread turning
both spread joints, each distal joint following its proximal one with ratio ``DISTAL_RATIO``.
"""
from __future__ import annotations

import numpy as np

from fingertip_grasp_ros.core.hand.barrett import DISTAL_RATIO, FINGERS, JOINT_NAMES
from fingertip_grasp_ros.core.geometry.rigid import cross, skew_matrices
from fingertip_grasp_ros.core.hand.urdf import UrdfModel


class PadKinematics:
    """The three palm -> pad chains of a Barrett URDF, evaluated together.

    Each chain is a sequence of steps "fixed origin, then a turn about an axis"; chains are
    padded at the palm with identity steps to one length, and fixed joints have a zero axis
    (no turn), so the three fingers go through the same array operations.

    Parameters
    ----------
    urdf_path : str, optional
        Defaults to :func:`~fingertip_grasp_ros.core.hand.urdf.default_urdf_path`.
    """

    def __init__(self, urdf_path: str | None = None):
        model = UrdfModel(urdf_path)
        joints = [model.chain(f'{finger}_pad_link') for finger in FINGERS]
        chains = [[_step(joint, finger_index) for joint in chain]
                  for finger_index, chain in enumerate(joints)]
        length = max(len(chain) for chain in chains)
        identity = (np.eye(4), np.zeros(3), 0, 0.0)
        chains = [[identity] * (length - len(chain)) + chain for chain in chains]
        # [step, finger, ...]
        self._origin_rotations = np.array([[s[0][:3, :3] for s in steps]
                                           for steps in zip(*chains)])
        self._origin_translations = np.array([[s[0][:3, 3] for s in steps]
                                              for steps in zip(*chains)])
        self._axes = np.array([[s[1] for s in steps] for steps in zip(*chains)])
        axis_skew = skew_matrices(self._axes)
        self._skew, self._skew_squared = axis_skew, axis_skew @ axis_skew
        self._dofs = np.array([[s[2] for s in steps] for steps in zip(*chains)])
        self._ratios = np.array([[s[3] for s in steps] for steps in zip(*chains)])
        # [step, finger, dof]: how much each step turns per unit of each actuated DoF
        self._dof_weights = np.zeros(self._dofs.shape + (4,))
        np.put_along_axis(self._dof_weights, self._dofs[..., None], self._ratios[..., None],
                          axis=-1)
        # [step, finger]: the index in JOINT_NAMES of the URDF joint each step turns, -1 for
        # fixed joints and padding
        self._step_joints = np.array([
            [-1] * (length - len(chain)) + [JOINT_NAMES.index(joint.name)
                                            if joint.name in JOINT_NAMES else -1
                                            for joint in chain] for chain in joints]).T

    def pad_frames(self, actuated, with_jacobian: bool = False, points=None, directions=None):
        """Pad centres and normals in the hand frame for one actuated configuration, or other
        points and directions fixed to the pad links.

        Parameters
        ----------
        actuated : array-like, shape (4,)
            ``(spread, flex_1, flex_2, flex_3)``, radians, within the joint limits (not
            clipped here).
        with_jacobian : bool
            Also return the derivatives in the 4 actuated DoF.
        points : array-like, shape (3, 3), optional
            One point per finger in its pad link's frame (default: the origin, the pad centre).
        directions : array-like, shape (3, 3), optional
            One unit direction per finger in its pad link's frame (default: z, the pad normal).

        Returns
        -------
        positions : ndarray, shape (3, 3)
            Pad centres (or ``points``), one row per finger, hand frame.
        normals : ndarray, shape (3, 3)
            Unit pad normals (the pad link's z axis, or ``directions``), hand frame.
        position_jacobian, normal_jacobian : ndarray, shape (3, 3, 4)
            ``[finger, coordinate, dof]``; only with ``with_jacobian``.
        """
        angles = self._ratios * np.asarray(actuated, dtype=float)[self._dofs]
        turns = (np.eye(3) + np.sin(angles)[..., None, None] * self._skew
                 + (1.0 - np.cos(angles))[..., None, None] * self._skew_squared)
        rotation, translation = np.broadcast_to(np.eye(3), (3, 3, 3)), np.zeros((3, 3))
        axes, pivots = [], []
        for step in range(len(angles)):
            translation = translation + np.einsum('fij,fj->fi', rotation,
                                                  self._origin_translations[step])
            rotation = rotation @ self._origin_rotations[step]
            if with_jacobian:
                axes.append(np.einsum('fij,fj->fi', rotation, self._axes[step]))
                pivots.append(translation)
            rotation = rotation @ turns[step]
        positions = (translation if points is None else
                     translation + np.einsum('fij,fj->fi', rotation, points))
        normals = (rotation[:, :, 2] if directions is None else
                   np.einsum('fij,fj->fi', rotation, directions))
        if not with_jacobian:
            return positions, normals
        axes, pivots = np.array(axes), np.array(pivots)  # [step, finger, 3]
        position_rates = cross(axes, positions - pivots)
        normal_rates = cross(axes, np.broadcast_to(normals, axes.shape))
        position_jacobian = np.einsum('sfc,sfd->fcd', position_rates, self._dof_weights)
        normal_jacobian = np.einsum('sfc,sfd->fcd', normal_rates, self._dof_weights)
        return positions, normals, position_jacobian, normal_jacobian

    def link_points(self, actuated, points) -> np.ndarray:
        """Points fixed to the pad links, in the hand frame, for many configurations at once.

        Parameters
        ----------
        actuated : array-like, shape (K, 4)
            ``(spread, flex_1, flex_2, flex_3)`` per configuration, radians.
        points : array-like, shape (3, P, 3)
            P points per finger, in its pad link's frame.

        Returns
        -------
        ndarray, shape (K, 3, P, 3)
            ``[configuration, finger, point, coordinate]``, hand frame.
        """
        actuated = np.asarray(actuated, dtype=float).reshape(-1, 4)
        points = np.asarray(points, dtype=float)
        angles = self._ratios * actuated[:, self._dofs]                    # (K, step, finger)
        sin, cos = np.sin(angles)[..., None, None], np.cos(angles)[..., None, None]
        turns = np.eye(3) + sin * self._skew + (1.0 - cos) * self._skew_squared
        rotation = np.broadcast_to(np.eye(3), (len(actuated), 3, 3, 3))
        translation = np.zeros((len(actuated), 3, 3))
        for step in range(angles.shape[1]):
            translation = translation + np.einsum('kfij,fj->kfi', rotation,
                                                  self._origin_translations[step])
            rotation = rotation @ self._origin_rotations[step] @ turns[:, step]
        return translation[:, :, None, :] + np.einsum('kfij,fpj->kfpi', rotation, points)

    def joint_jacobians(self, joint_positions, points):
        """The Jacobian of points fixed to the distal links in each URDF joint, at any joint
        values (the distal joints need not follow the coupling: after breakaway they do not).

        Parameters
        ----------
        joint_positions : array-like, shape (8,)
            Radians, :data:`~fingertip_grasp_ros.core.hand.barrett.JOINT_NAMES` order.
        points : array-like, shape (3, 3)
            One point per finger, hand frame, at these joint values, taken as fixed to that
            finger's distal link (a contact on it).

        Returns
        -------
        pad_positions, pad_normals : ndarray, shape (3, 3)
            The pad centres and normals at these joints, hand frame.
        jacobian : ndarray, shape (3, 3, 8)
            ``[finger, coordinate, joint]``: the velocity of each finger's point per unit rate
            of each joint (zero for the joints not on its chain), hand frame. Its transpose
            maps a force at the point to the joint torques that balance it.
        """
        joints = np.asarray(joint_positions, dtype=float)
        points = np.asarray(points, dtype=float)
        if joints.shape != (len(JOINT_NAMES),) or points.shape != (3, 3):
            raise ValueError(f'need 8 joint values and (3, 3) points, got shapes '
                             f'{joints.shape} and {points.shape}')
        angles = np.where(self._step_joints >= 0, joints[np.maximum(self._step_joints, 0)],
                          0.0)
        turns = (np.eye(3) + np.sin(angles)[..., None, None] * self._skew
                 + (1.0 - np.cos(angles))[..., None, None] * self._skew_squared)
        rotation, translation = np.broadcast_to(np.eye(3), (3, 3, 3)), np.zeros((3, 3))
        jacobian = np.zeros((3, 3, len(JOINT_NAMES)))
        for step in range(len(angles)):
            translation = translation + np.einsum('fij,fj->fi', rotation,
                                                  self._origin_translations[step])
            rotation = rotation @ self._origin_rotations[step]
            axes = np.einsum('fij,fj->fi', rotation, self._axes[step])
            rates = cross(axes, points - translation)
            for finger, joint in enumerate(self._step_joints[step]):
                if joint >= 0:
                    jacobian[finger, :, joint] += rates[finger]
            rotation = rotation @ turns[step]
        return translation, rotation[:, :, 2], jacobian


def _step(joint, finger_index: int):
    """A joint (:class:`~fingertip_grasp_ros.core.hand.urdf.UrdfJoint`) as a chain step: (origin
    (4, 4), unit axis (3,) or zeros if fixed, the actuated DoF it follows, the ratio it
    follows with)."""
    if joint.kind == 'fixed':
        return joint.origin, np.zeros(3), 0, 0.0
    if joint.kind != 'revolute':
        raise ValueError(f'{joint.name}: joint type {joint.kind!r} is not supported')
    if joint.name.endswith('_spread_joint'):
        dof, ratio = 0, 1.0
    elif joint.name.endswith('_proximal_joint'):
        dof, ratio = 1 + finger_index, 1.0
    elif joint.name.endswith('_distal_joint'):
        dof, ratio = 1 + finger_index, DISTAL_RATIO
    else:
        raise ValueError(f'{joint.name}: not a spread, proximal or distal joint')
    return joint.origin, joint.axis, dof, ratio
