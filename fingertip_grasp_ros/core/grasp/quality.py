"""The L1 force-closure quality Q (Ferrari–Canny with the sum of normal forces bounded by 1).

Each contact's Coulomb cone is linearised by ``cone_edges`` forces ``n + mu (cos a t1 + sin a
t2)`` (normal component 1, so the hull is the L1 grasp wrench space). A force f at contact p
makes the wrench ``(f, (p - c) x f / torque_scale)`` about the centre of mass c; the torque
scale (metres) makes torques comparable to forces (GraspIt uses the largest distance from the
centre of mass to the object, which the planner passes in). Q is the smallest distance from the
origin to a facet of the wrenches' convex hull: positive exactly when the origin is inside,
i.e. force closure. Outside, Q is minus the distance from the origin to the hull, which still
tells a search how far it is from closure; a degenerate hull (wrenches spanning fewer than six
dimensions, e.g. all contacts on one line) gives 0.

Most hypotheses a search meets are not force closure, so the outside case is decided first
and without qhull: the nearest point of the hull to the origin is a small non-negative least
squares problem (scipy's NNLS, tens of microseconds). Only inside does qhull run, with
joggled input (``QJ``), which perturbs the wrenches by about 1e-11 instead of merging facets
exactly and is several times faster on these small 6-D hulls (``Pp``: without its precision
notes, a tenth faster again).
"""
from __future__ import annotations

import functools

import numpy as np
from scipy.optimize import nnls
from scipy.spatial import ConvexHull, QhullError

from fingertip_grasp_ros.core.geometry.rigid import cross, perpendicular

#: |Q| below this is reported as 0 (far above the joggle and the NNLS round-off, far below any
#: grasp's quality).
DEGENERATE_TOLERANCE = 1e-9
#: Weight of the sum-to-one row in the NNLS for the hull's nearest point.
_SIMPLEX_WEIGHT = 1e4


def _bound_directions(count: int = 64) -> np.ndarray:
    """Unit directions in wrench space for :func:`quality_upper_bound`, (6, 12 + count): the
    12 signed axes and ``count`` fixed pseudo-random ones."""
    axes = np.vstack([np.eye(6), -np.eye(6)])
    spread = np.random.default_rng(0).normal(size=(count, 6))
    spread /= np.sqrt((spread * spread).sum(axis=1))[:, None]
    return np.vstack([axes, spread]).T.copy()


_BOUND_DIRECTIONS = _bound_directions()


def lever_tangent_bases(normals: np.ndarray, arms: np.ndarray):
    """Per-contact tangent axes (t1, t2), each (n, 3). t1 follows the lever arm's part in the
    tangent plane, so the linearised cones turn with the grasp and Q is exactly invariant
    under a rigid motion of contacts and centre together."""
    t1 = arms - (arms * normals).sum(axis=1)[:, None] * normals
    length = np.sqrt((t1 * t1).sum(axis=1))
    degenerate = length < 1e-9  # lever arm along the normal: any tangent will do
    if np.any(degenerate):
        t1[degenerate] = perpendicular(normals[degenerate])
        length[degenerate] = 1.0
    t1 /= length[:, None]
    return t1, cross(normals, t1)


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
    normals = normals / np.sqrt((normals * normals).sum(axis=1))[:, None]
    arms = positions - np.asarray(centre, dtype=float)
    t1, t2 = lever_tangent_bases(normals, arms)
    # every edge force is n + mu (cos a t1 + sin a t2): mix the per-contact basis wrenches
    # (force, torque / scale) of n, t1 and t2 with one matrix product
    basis = np.stack([normals, t1, t2], axis=1)                       # (n, 3, 3)
    basis_wrenches = np.concatenate(
        [basis, cross(arms[:, None, :], basis) / torque_scale], axis=-1)  # (n, 3, 6)
    return (cone_edge_mix(int(cone_edges), float(friction)) @ basis_wrenches).reshape(-1, 6)


@functools.lru_cache(maxsize=64)
def cone_edge_mix(cone_edges: int, friction: float) -> np.ndarray:
    """Coefficients (1, mu cos a, mu sin a) of the cone edges, shape (cone_edges, 3); cached
    (a search asks for the same few thousands of times), so read-only."""
    angles = 2 * np.pi * np.arange(cone_edges) / cone_edges
    mix = np.stack([np.ones(cone_edges), friction * np.cos(angles),
                    friction * np.sin(angles)], axis=1)
    mix.flags.writeable = False
    return mix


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
    return quality_of_wrenches(contact_wrenches(positions, inward_normals, centre, friction,
                                                torque_scale, cone_edges))


def quality_of_wrenches(wrenches: np.ndarray) -> float:
    """Q of the primitive wrenches ``wrenches`` (m, 6) of :func:`contact_wrenches`."""
    outside = distance_to_hull(wrenches)
    if outside > DEGENERATE_TOLERANCE:
        return -outside
    try:
        hull = ConvexHull(wrenches, qhull_options='QJ Pp')
    except QhullError:
        return 0.0
    # equations: unit facet normal a and offset b with a.x + b <= 0 inside; the origin's
    # distance to facet k is -b_k.
    quality = float(np.min(-hull.equations[:, -1]))
    return quality if quality > DEGENERATE_TOLERANCE else 0.0


def quality_upper_bound(wrenches: np.ndarray) -> float:
    """An upper bound of :func:`quality_of_wrenches`, without qhull.

    A ball of radius Q about the origin inside the hull reaches, along every unit direction u,
    no further than the hull's support max_i w_i . u; outside, the hull's support along the
    direction towards its nearest point is minus the distance. So the smallest support over a
    fixed set of directions bounds Q from above in both cases (a search skips hypotheses that
    could not beat its best even at this bound)."""
    return float(np.min(np.max(wrenches @ _BOUND_DIRECTIONS, axis=0)))


def is_force_closure(positions, inward_normals, centre, friction: float = 0.5,
                     torque_scale: float = 0.1, cone_edges: int = 8) -> bool:
    """Whether a grasp is force closure, ``l1_quality(...) > 0``, without qhull.

    The origin is inside the wrenches' hull exactly when they span the six dimensions and some
    strictly positive combination of them is zero; the latter holds exactly when minus their
    sum is a non-negative combination of them (add 1 to every weight), one small NNLS problem.
    An order of magnitude cheaper than :func:`l1_quality`; it agrees with ``l1_quality > 0``
    but for |Q| within round-off of 0. Parameters are those of
    :func:`l1_quality` (not checked here).
    """
    wrenches = contact_wrenches(positions, inward_normals, centre, friction, torque_scale,
                                cone_edges)
    singular = np.linalg.svd(wrenches, compute_uv=False)
    if singular[-1] <= DEGENERATE_TOLERANCE * singular[0]:
        return False
    total = wrenches.sum(axis=0)
    _, residual = nnls(wrenches.T, -total)
    return bool(residual <= DEGENERATE_TOLERANCE * np.sqrt(total @ total))


def distance_to_hull(points: np.ndarray) -> float:
    """Distance from the origin to the convex hull of ``points`` (m, d); 0 when inside.

    The nearest point is ``points.T @ w`` with weights ``w >= 0`` summing to 1; a heavily
    weighted row of ones makes that a non-negative least squares problem.
    """
    system = np.vstack([points.T, np.full(len(points), _SIMPLEX_WEIGHT)])
    target = np.zeros(len(system))
    target[-1] = _SIMPLEX_WEIGHT
    weights, _ = nnls(system, target)
    total = weights.sum()
    if total <= 0:
        return float(np.sqrt((points * points).sum(axis=1).min()))
    nearest = points.T @ (weights / total)
    return float(np.sqrt(nearest @ nearest))
