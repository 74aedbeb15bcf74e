"""The Barrett BH8-282's joints, limits and coupling, in numpy only.

Joint order everywhere is :data:`JOINT_NAMES` (the URDF's joints). Actuation has 4 DoF,
``(spread, flex_1, flex_2, flex_3)``: the spread turns fingers 1 and 2 symmetrically
(mirrored); each distal joint follows its proximal one with ratio :data:`DISTAL_RATIO` (on top
of the fixed rest bend in the URDF), except after *breakaway*: a finger whose proximal link is
stopped keeps closing its distal joint alone. The figures and their sources are in
``docs/hand.md``.
"""
from __future__ import annotations

import numpy as np

JOINT_NAMES = (
    'f1_spread_joint', 'f1_proximal_joint', 'f1_distal_joint',
    'f2_spread_joint', 'f2_proximal_joint', 'f2_distal_joint',
    'f3_proximal_joint', 'f3_distal_joint',
)
FINGERS = ('f1', 'f2', 'f3')
#: distal = proximal * DISTAL_RATIO: the motor drives the proximal link 125:1 and the distal
#: 93.75:1, so the distal turns 125 / 93.75 - 1 = 1/3 as far relative to the proximal.
DISTAL_RATIO = 1.0 / 3.0
SPREAD_LIMITS = (0.0, np.pi)
PROXIMAL_LIMITS = (0.0, 2.44)
DISTAL_LIMITS = (0.0, 0.84)
#: Links that may touch the object in a precision grasp: the distal links (the pads).
FINGERTIP_LINKS = ('f1_distal_link', 'f2_distal_link', 'f3_distal_link')
#: Indices into :data:`JOINT_NAMES` of each finger's (proximal, distal) joints.
FINGER_JOINTS = ((1, 2), (4, 5), (6, 7))
JOINT_LOWER, JOINT_UPPER = (np.array([s, p, d, s, p, d, p, d]) for s, p, d in
                            zip(SPREAD_LIMITS, PROXIMAL_LIMITS, DISTAL_LIMITS))


def coupled_joints(spread: float, flex) -> np.ndarray:
    """Joint values (8,) in :data:`JOINT_NAMES` order for the 4 actuated DoF.

    Parameters
    ----------
    spread : float
        Spread of fingers 1 and 2, radians in [0, pi].
    flex : array-like, shape (3,)
        Proximal flexion of fingers 1, 2, 3, radians in [0, 2.44].
    """
    flex = np.clip(np.asarray(flex, dtype=float), *PROXIMAL_LIMITS)
    distal = np.clip(flex * DISTAL_RATIO, *DISTAL_LIMITS)
    spread = float(np.clip(spread, *SPREAD_LIMITS))
    return np.array([spread, flex[0], distal[0], spread, flex[1], distal[1], flex[2], distal[2]])


def opened_flex(flex, opening: float) -> np.ndarray:
    """Proximal flexions (3,) opened by ``opening`` radians, not below the joint limit."""
    return np.maximum(np.asarray(flex, dtype=float) - opening, PROXIMAL_LIMITS[0])


def preshape_joints(joint_positions, opening: float, planned=None) -> np.ndarray:
    """The pre-shape (8,) a grasp closes from: ``planned`` (its
    :attr:`~fingertip_grasp_ros.core.planner_results.Grasp.preshape_positions`) when given, else its
    joints (8,) with every finger opened by ``opening`` (a grasp recorded without one)."""
    if planned is not None:
        return np.asarray(planned, dtype=float)
    joints = np.asarray(joint_positions, dtype=float)
    return coupled_joints(joints[0], opened_flex(joints[[1, 4, 6]], opening))
