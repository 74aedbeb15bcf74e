"""The L1 force-closure quality Q (Ferrari–Canny with the sum of normal forces bounded by 1).

Each contact's Coulomb cone is linearised by ``cone_edges`` forces ``n + mu (cos a t1 + sin a
t2)`` (normal component 1, so the hull is the L1 grasp wrench space). A force f at contact p
makes the wrench ``(f, (p - c) x f / torque_scale)`` about the centre of mass c; the torque
scale (metres) makes torques comparable to forces (GraspIt uses the largest distance from the
centre of mass to the object, which the planner passes in). Q is the smallest distance from the
origin to a facet of the wrenches' convex hull (qhull): positive exactly when the origin is
inside, i.e. force closure. Outside, the value is negative (minus the largest violated facet
offset), which still tells a search how far it is from closure; a degenerate hull (wrenches
spanning fewer than six dimensions, e.g. all contacts on one line) gives 0.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError


def _tangent_bases(normals: np.ndarray, arms: np.ndarray):
    """Per-contact tangent axes (t1, t2), each (n, 3). t1 follows the lever arm's part in the
    tangent plane, so the linearised cones turn with the grasp and Q is exactly invariant
    under a rigid motion of contacts and centre together."""
    t1 = arms - np.einsum('ij,ij->i', arms, normals)[:, None] * normals
    length = np.linalg.norm(t1, axis=1)
    degenerate = length < 1e-9  # lever arm along the normal: any tangent will do
    if np.any(degenerate):
        helper = np.where(np.abs(normals[degenerate, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
        t1[degenerate] = np.cross(normals[degenerate], helper)
        length[degenerate] = np.linalg.norm(t1[degenerate], axis=1)
    t1 /= length[:, None]
    return t1, np.cross(normals, t1)


def contact_wrenches(positions, inward_normals, centre, friction: float, torque_scale: float,
                     cone_edges: int = 8) -> np.ndarray:
    """The primitive wrenches of all contacts, shape (n_contacts * cone_edges, 6).

    Parameters
    ----------
    positions : array-like, shape (n, 3)
        Contact points, object frame.
    inward_normals : array-like, shape (n, 3)
        Unit normals pointing into the object (the direction a fingertip pushes).
    centre : array-like, shape (3,)
        Centre of mass.
    friction : float
        Coulomb coefficient mu >= 0.
    torque_scale : float
        Metres; torques are divided by it.
    cone_edges : int
        Edges of each linearised cone (>= 3).
    """
    positions = np.asarray(positions, dtype=float)
    normals = np.asarray(inward_normals, dtype=float)
    normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    arms = positions - np.asarray(centre, dtype=float)
    t1, t2 = _tangent_bases(normals, arms)
    angles = 2 * np.pi * np.arange(cone_edges) / cone_edges
    forces = (normals[:, None, :]
              + friction * (np.cos(angles)[None, :, None] * t1[:, None, :]
                            + np.sin(angles)[None, :, None] * t2[:, None, :]))
    torques = np.cross(arms[:, None, :], forces) / torque_scale
    return np.concatenate([forces, torques], axis=-1).reshape(-1, 6)


def l1_quality(positions, inward_normals, centre, friction: float = 0.5,
               torque_scale: float = 0.1, cone_edges: int = 8) -> float:
    """Q of a grasp (see the module docstring); ``Q > 0`` iff force closure.

    Parameters are those of :func:`contact_wrenches`.

    Raises
    ------
    ValueError
        For a negative friction, a non-positive torque scale or fewer than 3 cone edges.
    """
    if not friction >= 0:
        raise ValueError(f'friction must be >= 0, got {friction}')
    if not torque_scale > 0:
        raise ValueError(f'torque_scale must be > 0, got {torque_scale}')
    if cone_edges < 3:
        raise ValueError(f'cone_edges must be at least 3, got {cone_edges}')
    wrenches = contact_wrenches(positions, inward_normals, centre, friction, torque_scale,
                                cone_edges)
    try:
        hull = ConvexHull(wrenches)
    except QhullError:
        return 0.0
    # equations: unit facet normal a and offset b with a.x + b <= 0 inside; the origin's
    # distance to facet k is -b_k.
    return float(np.min(-hull.equations[:, -1]))
