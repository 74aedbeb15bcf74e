"""Can the grasp resist a load? External forces along +-x, +-y, +-z against contact forces in
reduced friction cones and within the joints' torque limits.

After the analytic ``qp`` metric of BODex (Chen et al., ICRA 2025) as DexGraspBench computes
it (``src/task/eval_func/fc_metric/qp.py``): for each of the six directions d, the contact
forces f in the friction cones at *half* the friction coefficient (room for the errors of the
model) that come closest to cancelling the external wrench, min ||G f + w_d||^2; the metric
is the mean residual. DexGraspBench normalises the forces (each contact's pressure at most 1,
their sum at least 1, a load of 0.1) and takes torques about the contacts' mean. Here the
problem is physical instead: the load is a force of ``load`` newtons (the object's weight, say)
at the centre of mass, and the bound on the contact forces is what the hand's joints can hold,
``|J_j^T f| <= limit_j`` on every joint (the fingers' torque limits, not a unit pressure). A
direction is *resisted* when the residual is within ``tolerance`` of the load. The solve is
:func:`~fingertip_grasp_ros.core.grasp.equilibrium.quasistatic_equilibrium` with every joint locked
at its limit.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fingertip_grasp_ros.core.grasp.equilibrium import (
    BH8_282_STALL_TORQUES, barrett_contact_jacobians, quasistatic_equilibrium)

#: Standard gravity (m/s^2): an object's weight is its mass times this.
GRAVITY = 9.81
#: The six load directions, +x, -x, +y, -y, +z, -z (object frame).
DIRECTIONS = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0], [0, 0, 1.0],
                       [0, 0, -1.0]])
DIRECTION_NAMES = ('+x', '-x', '+y', '-y', '+z', '-z')
#: Default object density (kg/m^3) for a mass from a volume: the hold test's.
DENSITY = 400.0


@dataclass(frozen=True)
class DisturbanceResistance:
    """Which loads a grasp resists.

    Attributes
    ----------
    resisted : ndarray of bool, shape (d,)
        Per direction.
    residual : ndarray, shape (d,)
        The share of the load no admissible contact forces cancel (the unbalanced force, or
        torque per ``torque_scale``, over ``load``): 0 when resisted, 1 when the contacts
        cannot help at all.
    directions : ndarray, shape (d, 3)
    load : float
        N.
    """

    resisted: np.ndarray
    residual: np.ndarray
    directions: np.ndarray
    load: float

    @property
    def all_resisted(self) -> bool:
        return bool(np.all(self.resisted))

    @property
    def failed(self) -> list[str]:
        """Names of the directions not resisted (:data:`DIRECTION_NAMES` for the default
        directions, else their indices)."""
        names = (DIRECTION_NAMES if self.directions.shape == DIRECTIONS.shape
                 and np.allclose(self.directions, DIRECTIONS) else
                 [str(k) for k in range(len(self.directions))])
        return [names[k] for k in np.flatnonzero(~self.resisted)]


def hull_mass(points, density: float = DENSITY) -> float:
    """kg of an object of ``density`` filling the convex hull of ``points`` (n, 3), metres:
    the hold test's mass, from a cloud or a mesh's vertices. A flat cloud (one view of a
    plate) has a hull of (nearly) no volume, not an error: qhull joggles it ('QJ')."""
    from scipy.spatial import ConvexHull
    from scipy.spatial import QhullError
    points = np.asarray(points, dtype=float)
    try:
        return float(density * ConvexHull(points).volume)
    except QhullError:
        return float(density * ConvexHull(points, qhull_options='QJ').volume)


def disturbance_resistance(positions, outward_normals, jacobians, joint_limits, centre,
                           friction: float, load: float, *, directions=DIRECTIONS,
                           cone_edges: int = 8, torque_scale: float | None = None,
                           tolerance: float = 0.01) -> DisturbanceResistance:
    """Whether contact forces in the cones at ``friction`` and within ``joint_limits`` can
    balance a force of ``load`` newtons at ``centre`` along each of ``directions``.

    Parameters
    ----------
    positions, outward_normals : array-like, shape (n, 3)
        Contacts on the object and its outward normals there.
    jacobians : array-like, shape (n, 3, m)
        The contacts' Jacobians in the joints (see
        :func:`~fingertip_grasp_ros.core.grasp.equilibrium.quasistatic_equilibrium`).
    joint_limits : array-like, shape (m,)
        N m each joint holds at most (``inf``: unlimited).
    centre : array-like, shape (3,)
        The centre of mass, where the load acts.
    friction : float
        The Coulomb coefficient of the check (BODex takes half the true one).
    load : float
        N, > 0.
    directions : array-like, shape (d, 3)
        Unit directions; default :data:`DIRECTIONS`.
    tolerance : float
        Share of the load within which a direction counts as resisted.
    """
    if not load > 0:
        raise ValueError(f'load must be > 0 N, got {load}')
    directions = np.asarray(directions, dtype=float)
    if directions.ndim != 2 or directions.shape[1] != 3:
        raise ValueError(f'directions must be (d, 3), got {directions.shape}')
    jacobians = np.asarray(jacobians, dtype=float)
    m = jacobians.shape[2] if jacobians.ndim == 3 else 0
    residual = np.zeros(len(directions))
    for k, direction in enumerate(directions):
        wrench = np.concatenate([load * direction, np.zeros(3)])
        outcome = quasistatic_equilibrium(
            positions, outward_normals, jacobians, np.zeros(m), np.zeros(m, dtype=bool),
            centre, friction, cone_edges=cone_edges, locked_limits=joint_limits,
            external_wrench=wrench, torque_scale=torque_scale)
        residual[k] = outcome.unbalanced_share(load)
    return DisturbanceResistance(residual <= tolerance, residual, directions, float(load))


def barrett_disturbance_resistance(contacts, outward_normals, joint_positions, palm_position,
                                   palm_quat_xyzw, centre, friction: float, mass: float, *,
                                   friction_share: float = 0.5, acceleration: float = GRAVITY,
                                   joint_limits: dict | None = None, cone_edges: int = 8,
                                   torque_scale: float | None = None, tolerance: float = 0.01,
                                   kinematics=None) -> DisturbanceResistance:
    """:func:`disturbance_resistance` of a Barrett fingertip grasp: loads of ``mass`` times
    ``acceleration`` along +-x, +-y, +-z of the object frame, cones at ``friction_share``
    times ``friction``, joints holding at most ``joint_limits`` (``{'spread', 'proximal',
    'distal'}`` N m, default :data:`~fingertip_grasp_ros.core.grasp.equilibrium.
    BH8_282_STALL_TORQUES`: the torques the fingers are rated to carry).

    Parameters
    ----------
    contacts, outward_normals : array-like, shape (3, 3)
        Fingers 1, 2, 3 on their distal links, object frame.
    joint_positions : array-like, shape (8,)
        The hand's joints when touching.
    palm_position, palm_quat_xyzw : array-like
        The palm pose in the object frame.
    centre : array-like, shape (3,)
        Centre of mass, object frame.
    mass : float
        kg (:func:`hull_mass` for the hold test's).
    """
    limits = dict(BH8_282_STALL_TORQUES, **(joint_limits or {}))
    per_joint = np.array([limits['spread'], limits['proximal'], limits['distal']] * 2
                         + [limits['proximal'], limits['distal']])
    jacobians = barrett_contact_jacobians(contacts, joint_positions, palm_position,
                                          palm_quat_xyzw, kinematics)
    return disturbance_resistance(contacts, outward_normals, jacobians, per_joint, centre,
                                  friction_share * friction, mass * acceleration,
                                  cone_edges=cone_edges, torque_scale=torque_scale,
                                  tolerance=tolerance)
