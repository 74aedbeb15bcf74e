"""Where a reachability sample's fingers go, cheaply: the corners of each distal link.

The search's support check (:func:`~fingertip_grasp_ros.core.hand.clearance.palm_height`) sees
the palm region only. On an object under 10 cm tall many hypotheses that keep the palm above
the table still put a distal link into it, at the contacts or once the fingers open to the
pre-shape (a pad low on a side, the finger reaching down past it); realisation then finds no
start clear of the table and the round is lost. The distal links' collision boxes, read from
the URDF and placed by the pad kinematics at each configuration closed, half open and
pre-shaped, let the search see that too: the lowest corner's height is one dot product a
pose. The proximal links and knuckles are left to realisation's exact check.
"""
from __future__ import annotations

import itertools

import numpy as np

from fingertip_grasp_ros.core.hand.barrett import FINGERS, opened_flex
from fingertip_grasp_ros.core.hand.pad_kinematics import PadKinematics
from fingertip_grasp_ros.core.hand.urdf import UrdfModel

#: Where on the closing the corners are taken: closed on the contacts, half way, pre-shaped
#: (a corner's height along a finger's turn can dip between its ends).
CLOSING_SHARES = (0.0, 0.5, 1.0)
_CACHE = {}  # id(manifold) -> (manifold, {opening: corners}): the manifold is built once


def distal_corners_in_pads(urdf_path: str | None = None) -> np.ndarray:
    """The 8 corners of each finger's distal-link collision box in its pad link's frame.

    Returns
    -------
    ndarray, shape (3, 8, 3)
        ``[finger, corner, coordinate]``, metres.
    """
    model = UrdfModel(urdf_path)
    signs = np.array(list(itertools.product((-0.5, 0.5), repeat=3)))
    corners = []
    for finger in FINGERS:
        box = next(shape for shape in model.shapes
                   if shape.link == f'{finger}_distal_link' and shape.kind == 'box')
        in_link = (signs * box.dimensions) @ box.origin[:3, :3].T + box.origin[:3, 3]
        pad = model.joints[f'{finger}_pad_joint'].origin   # distal link -> pad link
        corners.append((in_link - pad[:3, 3]) @ pad[:3, :3])
    return np.array(corners)


def finger_corners(manifold, opening: float, urdf_path: str | None = None) -> np.ndarray:
    """Each configuration's distal-link corners in the hand frame, closed on its contacts, half
    open and pre-shaped (every finger opened by ``opening`` radians, :data:`CLOSING_SHARES`),
    kept per manifold and opening.

    Parameters
    ----------
    manifold : ReachabilityManifold
    opening : float
        Radians (the realisation's ``preshape_opening``).
    urdf_path : str, optional

    Returns
    -------
    ndarray, shape (K, 72, 3)
        Per configuration (row of ``manifold.actuated``): 3 fingers x 8 corners at each of
        :data:`CLOSING_SHARES`, hand frame.
    """
    entry = _CACHE.get(id(manifold))
    if entry is None or entry[0] is not manifold:
        entry = _CACHE[id(manifold)] = (manifold, {})
    key = (float(opening), urdf_path)
    if key not in entry[1]:
        kinematics = PadKinematics(urdf_path)
        corners = distal_corners_in_pads(urdf_path)
        actuated = np.asarray(manifold.actuated, dtype=float)
        poses = []
        for share in CLOSING_SHARES:
            joints = actuated.copy()
            joints[:, 1:] = opened_flex(actuated[:, 1:], share * opening)
            poses.append(kinematics.link_points(joints, corners).reshape(len(actuated), -1, 3))
        entry[1][key] = np.concatenate(poses, axis=1)
    return entry[1][key]


def lowest_corner_height(corners, normal, offset: float, rotations, translations
                         ) -> np.ndarray:
    """How high above the plane ``normal . x + offset = 0`` the lowest corner of each placed
    hand is (metres; negative: below it).

    Parameters
    ----------
    corners : array-like, shape (k, c, 3)
        Each pose's corners, hand frame (rows of :func:`finger_corners`).
    normal : array-like, shape (3,)
    offset : float
    rotations : array-like, shape (k, 3, 3)
    translations : array-like, shape (k, 3)
        Hand poses, ``x_object = R @ x_hand + t``.

    Returns
    -------
    ndarray, shape (k,)
    """
    normal = np.asarray(normal, dtype=float)
    local_up = np.einsum('kji,j->ki', np.asarray(rotations, dtype=float), normal)  # R^T n
    base = np.asarray(translations, dtype=float) @ normal + offset
    return np.einsum('kci,ki->kc', np.asarray(corners, dtype=float), local_up).min(axis=1) \
        + base
