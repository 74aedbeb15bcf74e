"""Quasistatic equilibrium of a grasp under the torques the hand's joints apply.

Force closure (:mod:`~fingertip_grasp_ros.core.grasp.quality`) asks whether *some* contact forces in
the friction cones cancel any wrench. A hand does not choose its contact forces, though: its
motors press with their torques, and the forces at the contacts must balance those torques on
the fingers *and* leave the object in equilibrium. When they cannot, the squeeze itself pushes
or turns the object: it squirts out of the grasp before any load is applied.

The problem, after GraspIt!'s ``Grasp::computeQuasistaticForces`` (Ciocarlie and Allen, IROS
2009): contact i at p_i on the object takes a force f_i from the hand, a non-negative
combination of the ``cone_edges`` edges of its linearised friction cone (normal component 1,
tangential mu, as in :func:`~fingertip_grasp_ros.core.grasp.quality.contact_wrenches`). The columns
of the contact Jacobians (J_i[:, j] = velocity of the contact point per unit rate of joint j)
are the hand's joints (or any generalised coordinates: a coupled DoF is the weighted sum of its
joints' columns). Each joint is either

* *powered*: its motor presses with a known torque tau_j, so sum_i J_i[:, j]^T f_i = tau_j
  (an equality: a stalled motor presses with all of its stall torque), or
* *locked*: a non-backdrivable joint (a worm drive) that holds whatever torque the contacts
  put on it, ``|sum_i J_i[:, j]^T f_i| <= limit_j`` (``inf`` by default: no constraint).

Among the forces that meet the powered joints' torques, we take those that leave the least
object wrench ``w = sum_i (f_i, (p_i - c) x f_i) + w_ext`` (torque divided by a length to
weigh like a force), in the least-squares sense. The powered joints' equalities come first:
the problem is one non-negative least-squares problem (scipy's NNLS) in which their rows are
weighted by ``_EQUALITY_WEIGHT``, and each finite locked limit becomes two rows with slack
variables. What is left is the *unbalanced wrench*: zero when the squeeze is in equilibrium;
otherwise the force and torque with which the squeeze moves the object. When the powered
joints' torques cannot be met at all with forces in the cones (a finger would slide along the
surface), :attr:`Equilibrium.joint_torque_error` says by how much.

Units: metres, newtons, newton metres. Frames: whatever frame the positions, normals and
Jacobians share (the object frame, typically).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import nnls

from fingertip_grasp_ros.core.grasp.quality import cone_edge_mix, lever_tangent_bases

#: Weight of the powered joints' torque rows against the object-wrench rows: the torques are
#: then met to about 1e-10 of their size whenever the cones allow it, and an unbalanced force
#: is off by about 1e-9 of itself (1e4 left 1e-5).
_EQUALITY_WEIGHT = 1e6


@dataclass(frozen=True)
class Equilibrium:
    """The least unbalanced object wrench under given joint torques.

    Attributes
    ----------
    balanced : bool
        The powered joints' torques are met and the object is in equilibrium, both within
        ``tolerance`` (newtons, or newton metres per ``torque_scale``).
    unbalanced_force : ndarray, shape (3,)
        N: the net force on the object that no admissible contact forces cancel.
    unbalanced_torque : ndarray, shape (3,)
        N m about the centre.
    contact_forces : ndarray, shape (n, 3)
        N: the forces the hand exerts on the object at the contacts.
    joint_torques : ndarray, shape (m,)
        N m: what the contact forces put on each joint (``J^T f``).
    joint_torque_error : ndarray, shape (m,)
        N m: ``joint_torques`` minus the powered joints' torques (0 on locked joints).
    torque_scale : float
        m, the length the torque was weighed with.
    """

    balanced: bool
    unbalanced_force: np.ndarray
    unbalanced_torque: np.ndarray
    contact_forces: np.ndarray
    joint_torques: np.ndarray
    joint_torque_error: np.ndarray
    torque_scale: float

    def unbalanced_share(self, weight: float) -> float:
        """The unbalanced wrench as a share of a force ``weight`` (N, e.g. m g): the larger of
        the force and the torque per ``torque_scale``."""
        return float(max(np.linalg.norm(self.unbalanced_force),
                         np.linalg.norm(self.unbalanced_torque) / self.torque_scale) / weight)


def cone_edges_matrix(positions, inward_normals, centre, friction: float,
                      cone_edges: int = 8) -> np.ndarray:
    """The edges of each contact's linearised friction cone, shape (n, cone_edges, 3): forces
    with normal component 1 and tangential component ``friction`` (the tangent axes of
    :func:`~fingertip_grasp_ros.core.grasp.quality.contact_wrenches`, so the same cones)."""
    positions = np.asarray(positions, dtype=float)
    normals = np.asarray(inward_normals, dtype=float)
    normals = normals / np.linalg.norm(normals, axis=1)[:, None]
    t1, t2 = lever_tangent_bases(normals, positions - np.asarray(centre, dtype=float))
    basis = np.stack([normals, t1, t2], axis=1)  # (n, 3, 3)
    return np.einsum('ek,nkc->nec', cone_edge_mix(int(cone_edges), float(friction)), basis)


def quasistatic_equilibrium(positions, outward_normals, jacobians, joint_torques, powered,
                            centre, friction: float, *, cone_edges: int = 8,
                            locked_limits=None, external_wrench=None,
                            torque_scale: float | None = None,
                            tolerance: float = 1e-3) -> Equilibrium:
    """Contact forces in the friction cones that balance the powered joints' torques, with the
    least unbalanced object wrench (see the module docstring).

    Parameters
    ----------
    positions : array-like, shape (n, 3)
        Contact points on the object.
    outward_normals : array-like, shape (n, 3)
        The object's outward surface normals there (the hand pushes along minus these).
    jacobians : array-like, shape (n, 3, m)
        ``[contact, coordinate, joint]``: the contact point's velocity per unit rate of each
        joint (zero columns for joints not on the contact's chain).
    joint_torques : array-like, shape (m,)
        N m the powered joints' motors apply, positive in the joints' positive direction
        (for a finger: closing). Ignored on locked joints.
    powered : array-like of bool, shape (m,)
        Which joints press with their torque; the others are locked.
    centre : array-like, shape (3,)
        The object's centre of mass: torques are taken about it.
    friction : float
        Coulomb coefficient mu >= 0.
    cone_edges : int
        Edges of each linearised cone (>= 3).
    locked_limits : array-like, shape (m,), optional
        N m a locked joint holds at most; default ``inf`` (it holds anything).
    external_wrench : array-like, shape (6,), optional
        Force (N) and torque (N m, about ``centre``) applied to the object besides the
        contacts (its weight, a disturbance).
    torque_scale : float, optional
        Metres a torque is divided by to weigh like a force; default the largest distance
        from ``centre`` to a contact (at least 1 mm).
    tolerance : float
        N (and N m per ``torque_scale``) within which the grasp counts as balanced.

    Returns
    -------
    Equilibrium

    Raises
    ------
    ValueError
        For inconsistent shapes, a negative friction or fewer than 3 cone edges.
    """
    positions = np.asarray(positions, dtype=float)
    normals = np.asarray(outward_normals, dtype=float)
    jacobians = np.asarray(jacobians, dtype=float)
    n = len(positions)
    if positions.shape != (n, 3) or normals.shape != (n, 3) or jacobians.ndim != 3 \
            or jacobians.shape[:2] != (n, 3):
        raise ValueError(f'need positions and normals (n, 3) and jacobians (n, 3, m); got '
                         f'{positions.shape}, {normals.shape}, {jacobians.shape}')
    m = jacobians.shape[2]
    torques = np.broadcast_to(np.asarray(joint_torques, dtype=float), (m,))
    powered = np.broadcast_to(np.asarray(powered, dtype=bool), (m,))
    limits = (np.full(m, np.inf) if locked_limits is None else
              np.broadcast_to(np.asarray(locked_limits, dtype=float), (m,)))
    if not friction >= 0:
        raise ValueError(f'friction must be >= 0, got {friction}')
    if cone_edges < 3:
        raise ValueError(f'cone_edges must be at least 3, got {cone_edges}')
    centre = np.asarray(centre, dtype=float)
    external = np.zeros(6) if external_wrench is None else np.asarray(external_wrench, float)
    arms = positions - centre
    if torque_scale is None:
        torque_scale = max(float(np.max(np.linalg.norm(arms, axis=1), initial=0.0)), 1e-3)

    edges = cone_edges_matrix(positions, -normals, centre, friction, cone_edges)  # (n, e, 3)
    k = edges.shape[1]
    # object wrench (force, torque / scale) per unit of each edge: (6, n k)
    wrench = np.concatenate([edges, np.cross(arms[:, None, :], edges) / torque_scale], axis=2)
    wrench = wrench.reshape(n * k, 6).T
    # joint torque per unit of each edge: (m, n k)
    joint = np.einsum('ncm,nec->mne', jacobians, edges).reshape(m, n * k)

    rows, targets = [wrench], [-np.concatenate([external[:3], external[3:] / torque_scale])]
    slack_columns = []
    equality = powered.nonzero()[0]
    if len(equality):
        rows.append(_EQUALITY_WEIGHT * joint[equality])
        targets.append(_EQUALITY_WEIGHT * torques[equality])
    bounded = (~powered & np.isfinite(limits)).nonzero()[0]
    for sign in (1.0, -1.0):  # sign * J^T f + s = limit, s >= 0
        if len(bounded):
            rows.append(_EQUALITY_WEIGHT * sign * joint[bounded])
            targets.append(_EQUALITY_WEIGHT * limits[bounded])
            slack_columns.append(len(bounded))
    total_rows = sum(len(r) for r in rows)
    matrix = np.zeros((total_rows, n * k + sum(slack_columns)))
    row = 0
    for block in rows:
        matrix[row:row + len(block), :n * k] = block
        row += len(block)
    column, row = n * k, total_rows - sum(slack_columns)
    for count in slack_columns:
        matrix[row:row + count, column:column + count] = _EQUALITY_WEIGHT * np.eye(count)
        row += count
        column += count
    solution, _ = nnls(matrix, np.concatenate(targets), maxiter=50 * matrix.shape[1])
    amplitudes = solution[:n * k].reshape(n, k)
    forces = np.einsum('ne,nec->nc', amplitudes, edges)
    applied = np.einsum('ncm,nc->m', jacobians, forces)
    error = np.where(powered, applied - torques, 0.0)
    force = forces.sum(axis=0) + external[:3]
    torque = np.cross(arms, forces).sum(axis=0) + external[3:]
    excess = np.where(~powered & np.isfinite(limits), np.maximum(np.abs(applied) - limits, 0.0),
                      0.0)
    balanced = bool(np.linalg.norm(force) <= tolerance
                    and np.linalg.norm(torque) <= tolerance * torque_scale
                    and np.max(np.abs(error), initial=0.0) <= tolerance * torque_scale
                    and np.max(excess, initial=0.0) <= tolerance * torque_scale)
    return Equilibrium(balanced, force, torque, forces, applied, error, float(torque_scale))


# -- the Barrett BH8-282 ---------------------------------------------------------------------

#: Stall torques (N m) of the BH8-282's joints, our estimates (docs/hold.md): the distal joint
#: about 1 N m (Barrett: 2 kg at the fingertip is about 20 N at 5 cm = 1 N m, the range of its
#: distal-joint torque sensor); the proximal joint, and the coupled finger referred to it,
#: about 2 N m (the motor's 0.0367 N m continuous torque times 125:1, times a self-locking
#: worm's efficiency below one half; 20 N at the fingertip, 0.11 m out, is 2.2 N m); the
#: spread 2 N m (the URDF's effort).
BH8_282_STALL_TORQUES = {'spread': 2.0, 'proximal': 2.0, 'distal': 1.0}
#: How the fingers press at the end of closing (see :func:`barrett_joint_model`).
CLOSING_MODELS = ('torque_switch', 'coupled', 'independent')
_SPREADS, _PROXIMALS, _DISTALS = (0, 3), (1, 4, 6), (2, 5, 7)


def barrett_joint_model(model: str = 'torque_switch', stall_torques: dict | None = None):
    """The BH8-282's joints at the end of a closing, as generalised coordinates for
    :func:`quasistatic_equilibrium`.

    Parameters
    ----------
    model : str
        * ``'torque_switch'`` (the BH8-282 in a fingertip grasp): the TorqueSwitch has let go
          of every proximal link (the distal contact's torque on the proximal joint passes the
          breakaway torque long before the motor stalls), the proximal joints are held by
          their worm drives (locked), and each distal joint presses with its stall torque
          (powered). The spread is held by its drive (locked).
        * ``'coupled'``: no breakaway: each finger is one DoF, proximal plus distal / 3,
          pressing with the proximal stall torque; proximal against distal is held rigid by
          the two worms (locked), as is the spread.
        * ``'independent'``: every flexion joint presses with its own stall torque and the
          spread is locked: the hold test's ``FingerDrive('independent')``, not the hand.
    stall_torques : dict, optional
        ``{'spread', 'proximal', 'distal'}`` in N m; default :data:`BH8_282_STALL_TORQUES`.

    Returns
    -------
    columns : ndarray, shape (8, c)
        Each coordinate as a combination of the URDF joints (JOINT_NAMES order): a contact's
        Jacobian in the coordinates is its URDF-joint Jacobian times this.
    torques : ndarray, shape (c,)
        N m of the powered coordinates (0 for locked ones).
    powered : ndarray of bool, shape (c,)
    """
    from fingertip_grasp_ros.core.hand.barrett import DISTAL_RATIO

    if model not in CLOSING_MODELS:
        raise ValueError(f'model must be one of {CLOSING_MODELS}, got {model!r}')
    stall = dict(BH8_282_STALL_TORQUES, **(stall_torques or {}))
    eye = np.eye(8)
    if model == 'coupled':
        columns = [eye[s] for s in _SPREADS] + [eye[p] for p in _PROXIMALS]
        columns += [eye[p] + DISTAL_RATIO * eye[d] for p, d in zip(_PROXIMALS, _DISTALS)]
        torques = np.array([0.0] * 5 + [stall['proximal']] * 3)
        powered = np.array([False] * 5 + [True] * 3)
        return np.array(columns).T, torques, powered
    torques, powered = np.zeros(8), np.zeros(8, dtype=bool)
    powered[list(_DISTALS)] = True
    torques[list(_DISTALS)] = stall['distal']
    if model == 'independent':
        powered[list(_PROXIMALS)] = True
        torques[list(_PROXIMALS)] = stall['proximal']
    return eye, torques, powered


def barrett_contact_jacobians(contacts, joint_positions, palm_position, palm_quat_xyzw,
                              kinematics=None) -> np.ndarray:
    """The Jacobians (3, 3, 8) in the URDF joints of three fingertip contacts, one per finger
    on its distal link, in the object frame.

    Parameters
    ----------
    contacts : array-like, shape (3, 3)
        Contact points of fingers 1, 2, 3, object frame.
    joint_positions : array-like, shape (8,)
        The hand's joints when touching (after breakaway the distals need not follow the
        coupling).
    palm_position, palm_quat_xyzw : array-like, shapes (3,) and (4,)
        The palm frame in the object frame.
    kinematics : PadKinematics, optional
        Reused when given (reading the URDF takes a few milliseconds).
    """
    from scipy.spatial.transform import Rotation

    from fingertip_grasp_ros.core.hand.pad_kinematics import PadKinematics

    kinematics = kinematics or PadKinematics()
    rotation = Rotation.from_quat(np.asarray(palm_quat_xyzw, dtype=float)).as_matrix()
    in_hand = (np.asarray(contacts, dtype=float) - np.asarray(palm_position, float)) @ rotation
    _, _, jacobian = kinematics.joint_jacobians(joint_positions, in_hand)
    return np.einsum('ij,fjk->fik', rotation, jacobian)


def barrett_equilibrium(contacts, outward_normals, joint_positions, palm_position,
                        palm_quat_xyzw, centre, friction: float, *,
                        model: str = 'torque_switch', stall_torques: dict | None = None,
                        cone_edges: int = 8, external_wrench=None,
                        torque_scale: float | None = None, tolerance: float = 1e-3,
                        kinematics=None) -> Equilibrium:
    """:func:`quasistatic_equilibrium` of a Barrett fingertip grasp under the torques its
    fingers press with at the end of closing (:func:`barrett_joint_model`).

    Parameters
    ----------
    contacts, outward_normals : array-like, shape (3, 3)
        Fingers 1, 2, 3 on their distal links: the points and the object's outward normals
        there, object frame.
    joint_positions : array-like, shape (8,)
        The hand's joints when touching.
    palm_position, palm_quat_xyzw : array-like
        The palm pose in the object frame.
    centre : array-like, shape (3,)
        The object's centre of mass, object frame.
    friction : float
    model, stall_torques
        See :func:`barrett_joint_model`.

    Other parameters are those of :func:`quasistatic_equilibrium`.
    """
    columns, torques, powered = barrett_joint_model(model, stall_torques)
    jacobians = barrett_contact_jacobians(contacts, joint_positions, palm_position,
                                          palm_quat_xyzw, kinematics) @ columns
    return quasistatic_equilibrium(contacts, outward_normals, jacobians, torques, powered,
                                   centre, friction, cone_edges=cone_edges,
                                   external_wrench=external_wrench,
                                   torque_scale=torque_scale, tolerance=tolerance)
