"""Alignment and descent (realisation's steps 1 and 2): the palm pose and actuated joints that
put the hand's touching points on chosen contacts, in numpy.

1. *Alignment.* The hand takes a reachability sample's joints, and the rigid transform that
   best maps the sample's pads onto the contacts C* (Kabsch on the pad centres plus points
   ``normal_weight`` metres along the pad normals, so pads face their contacts) places the
   palm.
2. *Descent.* A least-squares descent (analytic Jacobian) on the palm pose and the 4 actuated
   joints brings the touching points onto C*, aimed ``squeeze`` inside the surface (at most
   ``squeeze_share`` of the object's thickness behind the contact), and their normals against
   the contact normals, within the joint limits (less ``closing_reserve``) and
   ``spread_window`` of the start's spread.

The pads come from :class:`~fingertip_grasp_ros.core.hand.pad_kinematics.PadKinematics` in the hand
frame and the palm pose is applied in numpy, so nothing here touches pybullet (nor depends on
where a pybullet hand was left).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.hand.barrett import PROXIMAL_LIMITS, SPREAD_LIMITS
from fingertip_grasp_ros.core.hand.clearance import align_pads
from fingertip_grasp_ros.core.hand.pad_kinematics import PadKinematics
from fingertip_grasp_ros.core.geometry.rigid import rotvec_left_jacobian, rotvec_matrix, skew_matrices
from fingertip_grasp_ros.core.grasp.surface_normals import SurfaceNormals

#: The descent stops when an iteration changes the cost or the variables by less than this share:
#: 1e-4 takes far fewer function evaluations than scipy's default 1e-8, and the palm ends near
#: where 1e-8 takes it but in flat valleys; the closing decides anyway.
DESCENT_TOLERANCE = 1e-4


class HandPose(NamedTuple):
    """A hand placed for a grasp, in the object (cloud) frame.

    Attributes
    ----------
    position : ndarray, shape (3,)
        Palm frame origin, metres.
    rotation : scipy.spatial.transform.Rotation
        Palm frame orientation.
    actuated : ndarray, shape (4,)
        Spread and the three proximal flexions, radians.
    """

    position: np.ndarray
    rotation: Rotation
    actuated: np.ndarray


def same_pose(first: HandPose, second: HandPose, metres=4e-3, radians=4e-2) -> bool:
    """Whether two hands are the same to within ``metres`` and ``radians``."""
    return bool(np.max(np.abs(first.position - second.position)) < metres
                and (first.rotation.inv() * second.rotation).magnitude() < radians
                and np.max(np.abs(first.actuated - second.actuated)) < radians)


class PadDescent:
    """Steps 1 and 2 for one object.

    Parameters
    ----------
    kinematics : PadKinematics
        Of the hand being realised.
    surface_normals : SurfaceNormals
        The object's surface (for the thickness that caps the squeeze).
    config : RealizationConfig
        Reads ``normal_weight``, ``descent_iterations``, ``squeeze``, ``squeeze_share``,
        ``thickness_width``, ``closing_reserve`` and ``spread_window``.
    """

    def __init__(self, kinematics: PadKinematics, surface_normals: SurfaceNormals, config):
        self.kinematics = kinematics
        self.surface_normals = surface_normals
        self.config = config
        self._depths = (None, None)  # see squeeze_depths

    def align(self, contacts, normals, pad_positions, pad_normals):
        """Palm pose ``(position, Rotation)`` that maps a sample's pads onto the contacts."""
        rotations, translations = align_pads(contacts, normals, pad_positions[None],
                                             pad_normals[None], self.config.normal_weight)
        return translations[0], Rotation.from_matrix(rotations[0])

    def descend(self, contacts, normals, hand: HandPose, contact_frames=None, offset=None,
                spread_centre=None) -> HandPose:
        """Least squares on (palm translation, palm rotation vector, spread, 3 flexions) with
        the analytic Jacobian, from ``hand``; returns the improved hand.

        ``contact_frames`` are the touching points and normals (3, 3) each in the pad links'
        frames (:meth:`ReachabilityConfig.contact_frames_in_pads`; the pads by default). The
        spread stays within ``spread_window`` of ``spread_centre`` (the start's spread by
        default).

        The pads come from :class:`PadKinematics` in the hand frame and the palm pose is
        applied in numpy: an analytic Jacobian instead of finite differences through pybullet's
        forward kinematics.
        """
        position, rotation, actuated = hand
        w = self.config.normal_weight
        lower = np.r_[[-np.inf] * 6, SPREAD_LIMITS[0], [PROXIMAL_LIMITS[0]] * 3]
        upper = np.r_[[np.inf] * 6, SPREAD_LIMITS[1],
                      [PROXIMAL_LIMITS[1] - self.config.closing_reserve] * 3]
        aims = contacts - self.squeeze_depths(contacts, normals)[:, None] * normals
        if offset is not None:
            aims = aims + offset
        start = np.r_[np.zeros(6), np.clip(actuated, lower[6:], upper[6:])]
        centre = start[6] if spread_centre is None else spread_centre
        lower[6] = max(lower[6], centre - self.config.spread_window)
        upper[6] = min(upper[6], centre + self.config.spread_window)
        start[6] = np.clip(start[6], lower[6], upper[6])
        base = rotation.as_matrix()
        touching = (None, None) if contact_frames is None else contact_frames
        frames = {}  # the Jacobian is asked at the point the residuals were just evaluated

        def pads_and_turn(x):
            """The pads (positions, normals and their Jacobians) and the palm's rotation."""
            key = x.tobytes()
            if key not in frames:
                frames.clear()
                frames[key] = (*self.kinematics.pad_frames(x[6:], True, *touching),
                               rotvec_matrix(x[3:6]) @ base)
            return frames[key]

        def residuals(x):
            pad_positions, pad_normals, _, _, turn = pads_and_turn(x)
            world_pads = pad_positions @ turn.T + (position + x[:3])
            world_normals = pad_normals @ turn.T
            return np.concatenate([(world_pads - aims).ravel(),
                                   w * (world_normals + normals).ravel()])

        def jacobian(x):
            pad_positions, pad_normals, position_rates, normal_rates, turn = pads_and_turn(x)
            left = rotvec_left_jacobian(x[3:6])
            # d(turn a)/d(rotvec) = -[turn a]x J_l(rotvec); joints turn in the hand frame
            rows = np.zeros((2, 3, 3, 10))  # [position/normal, finger, coordinate, variable]
            rows[0, :, :, :3] = np.eye(3)
            rows[0, :, :, 3:6] = -skew_matrices(pad_positions @ turn.T) @ left
            rows[1, :, :, 3:6] = -w * skew_matrices(pad_normals @ turn.T) @ left
            rows[0, :, :, 6:] = turn @ position_rates
            rows[1, :, :, 6:] = w * (turn @ normal_rates)
            return rows.reshape(18, 10)

        solution = least_squares(residuals, start, jac=jacobian, bounds=(lower, upper),
                                 max_nfev=self.config.descent_iterations * len(start),
                                 ftol=DESCENT_TOLERANCE, xtol=DESCENT_TOLERANCE,
                                 x_scale=np.r_[[0.01] * 3, [0.1] * 3, [0.1] * 4])
        x = solution.x
        return HandPose(position + x[:3], Rotation.from_rotvec(x[3:6]) * rotation, x[6:])

    def squeeze_depths(self, contacts, normals) -> np.ndarray:
        """``squeeze``, capped by ``squeeze_share`` of the thickness behind each contact; the
        last hypothesis's are kept, as its corrections descend again."""
        key = (contacts.tobytes(), normals.tobytes())
        if self._depths[0] != key:
            thickness = self.surface_normals.thickness(contacts, normals,
                                                       self.config.thickness_width)
            self._depths = key, np.minimum(self.config.squeeze,
                                           self.config.squeeze_share * thickness)
        return self._depths[1]
