"""Where a reachability sample would put the palm, and whether the object is in the way.

The paper's reachability residual R only compares fingertip codes, so a hypothesis can be
perfectly reachable for the free hand and still need the palm inside the object (three
contacts around the widest part of a bunny). The search then finds it, realisation fails, and
the planner restarts. This module is our extension that lets the search see it cheaply: align
the nearest samples' pads onto the contacts (batched Kabsch) and measure how deep object
points reach into the palm region, a cylinder around the approach axis up to just above the
palm plate (:data:`PALM_RADIUS`, :data:`PALM_TOP`, hand frame). Knuckles and proximal links
are left to the exact pybullet check in realisation.
"""
from __future__ import annotations

import numpy as np

#: Radius (m) around the palm's z axis that holds the palm plate and the finger knuckles.
PALM_RADIUS = 0.07
#: Height (m) above the wrist of the knuckles' tops (flex axes at 0.0754, knuckle radius 0.015),
#: with a few millimetres to spare.
PALM_TOP = 0.095
#: Object points further below the wrist than this (m) are not counted (that is the arm's
#: business, not the hand's).
PALM_BOTTOM = -0.05
#: Poses per point product in :func:`palm_intrusion` (a few MiB for a thinned cloud).
_POSES_PER_PRODUCT = 256


def align_pads(contacts, normals, pad_positions, pad_normals, normal_weight: float):
    """Rigid transforms that best map each sample's pads onto the contacts (Kabsch).

    Pads should sit on the contacts and face into the object: the pad centres and points
    ``normal_weight`` metres along the pad normals are matched to the contacts and points the
    same distance inside the object.

    Parameters
    ----------
    contacts : array-like, shape (3, 3) or (k, 3, 3)
        Contact points, fingers 1, 2, 3, object frame: one hypothesis for all samples, or
        one per sample.
    normals : array-like, shape like ``contacts``
        Outward object normals at the contacts.
    pad_positions, pad_normals : array-like, shape (k, 3, 3)
        The samples' pad centres and pad normals (into the grasp), hand frame.
    normal_weight : float
        Metres.

    Returns
    -------
    rotations : ndarray, shape (k, 3, 3)
        Hand-to-object rotation matrices.
    translations : ndarray, shape (k, 3)
        Palm origins in the object frame: ``x_object = R @ x_hand + t``.
    """
    contacts = np.asarray(contacts, dtype=float)
    normals = np.asarray(normals, dtype=float)
    pads = np.asarray(pad_positions, dtype=float)
    pad_normals = np.asarray(pad_normals, dtype=float)
    source = np.concatenate([pads, pads + normal_weight * pad_normals], axis=1)   # (k, 6, 3)
    target = np.concatenate([contacts, contacts - normal_weight * normals], axis=-2)
    if target.ndim == 2:
        target = target[None]                                                     # (1, 6, 3)
    source_centre = source.mean(axis=1, keepdims=True)
    target_centre = target.mean(axis=1, keepdims=True)
    covariance = np.einsum('kni,knj->kij', source - source_centre, target - target_centre)
    u, _, vt = np.linalg.svd(covariance)
    flip = np.sign(np.linalg.det(np.einsum('kij,kjl->kil', u, vt)))
    correction = np.broadcast_to(np.eye(3), u.shape).copy()
    correction[:, 2, 2] = flip
    rotations = np.einsum('kji,kjl,klm->kim', vt, correction, np.transpose(u, (0, 2, 1)))
    translations = target_centre[:, 0] - np.einsum('kij,kj->ki', rotations, source_centre[:, 0])
    return rotations, translations


def palm_intrusion(points, rotations, translations) -> np.ndarray:
    """How deep object points reach into the palm region of each placed hand.

    Parameters
    ----------
    points : array-like, shape (n, 3)
        Object points, object frame (a thinned cloud is enough).
    rotations : array-like, shape (k, 3, 3)
    translations : array-like, shape (k, 3)
        Hand poses as returned by :func:`align_pads`.

    Returns
    -------
    ndarray, shape (k,)
        The largest ``PALM_TOP - z`` of points inside the region (hand frame), metres; 0 when
        the region is empty.
    """
    points = np.asarray(points, dtype=float)
    rotations = np.asarray(rotations, dtype=float)
    translations = np.asarray(translations, dtype=float)
    if len(points) == 0:
        return np.zeros(len(rotations))
    if len(rotations) > _POSES_PER_PRODUCT:  # bound the (n, k, 3) product's memory
        return np.concatenate([
            palm_intrusion(points, rotations[start:start + _POSES_PER_PRODUCT],
                           translations[start:start + _POSES_PER_PRODUCT])
            for start in range(0, len(rotations), _POSES_PER_PRODUCT)])
    # hand-frame coordinates R^T (x - t), as rows x R - t R, for every pose in one product
    count = len(rotations)
    stacked = rotations.transpose(1, 0, 2).reshape(3, 3 * count)
    offsets = np.einsum('ki,kij->kj', translations, rotations).reshape(-1)
    local = (points @ stacked - offsets).reshape(len(points), count, 3)
    height = local[..., 2]
    inside = ((local[..., 0] ** 2 + local[..., 1] ** 2 < PALM_RADIUS ** 2)
              & (height < PALM_TOP) & (height > PALM_BOTTOM))
    return np.where(inside, PALM_TOP - height, 0.0).max(axis=0)


def palm_height(normal, offset: float, rotations, translations) -> np.ndarray:
    """How high above the plane ``normal . x + offset = 0`` (``normal`` up) the lowest point
    of each placed hand's palm region is (metres; negative: below it). The region is the
    cylinder of :data:`PALM_RADIUS` about the approach axis from :data:`PALM_BOTTOM` (the
    wrist's end towards the arm) to :data:`PALM_TOP`: a hand approaching from below a table
    has it under the table top.

    Parameters
    ----------
    normal : array-like, shape (3,)
    offset : float
    rotations : array-like, shape (k, 3, 3)
    translations : array-like, shape (k, 3)
        Hand poses as returned by :func:`align_pads`.

    Returns
    -------
    ndarray, shape (k,)
    """
    normal = np.asarray(normal, dtype=float)
    rotations = np.asarray(rotations, dtype=float)
    axis_up = rotations[:, :, 2] @ normal                     # cos of the approach to normal
    base = np.asarray(translations, dtype=float) @ normal + offset
    ends = base[:, None] + np.outer(axis_up, [PALM_BOTTOM, PALM_TOP])
    radial = PALM_RADIUS * np.sqrt(np.clip(1.0 - axis_up ** 2, 0.0, 1.0))
    return ends.min(axis=1) - radial
