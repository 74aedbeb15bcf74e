"""Executing a planned grasp on the true object, and judging it (paper Sec. V).

The planner saw a (possibly noisy or partial) scan; execution uses the ground-truth mesh: the
hand is placed at the planned pose with the planned pre-shape (every finger opened by the
planner's ``preshape_opening`` from its planned flexion), the fingers close until contact
(with breakaway), and the grasp is *stable* when all three distal links touch and the realised
contacts, with the true surface normals there, are force closure (Q > 0).

The true surface normals come from a dense noise-free scan of the mesh from 26 directions (ray
casting gives each hit the normal facing its camera, i.e. outward): mesh files often carry
inconsistently wound triangles (pybullet's bunny does), so their face normals are not used.

On a table (:class:`TrueObject` with a ``support``), a finger that would go into the table stops
at it, and a hand that is in the table at pre-shape or after closing fails with its own reason
(:attr:`Execution.hand_in_table`).
(We tried averaging the normals over the pad's disc instead of taking the nearest: on curved
and thin parts the disc reaches other faces, and verdicts got worse, not fairer.)
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fingertip_grasp_ros.core.hand.barrett import FINGERTIP_LINKS, preshape_joints
from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
from fingertip_grasp_ros.core.geometry.mesh import TriangleMesh, sample_surface
from fingertip_grasp_ros.core.grasp.quality import l1_quality
from fingertip_grasp_ros.core.grasp.surface_normals import SurfaceNormals, perturbed_force_closure


@dataclass(frozen=True)
class Execution:
    """What happened when a grasp was executed on the true object.

    Attributes
    ----------
    stable : bool
        All three fingertips touch and their contacts are force closure.
    quality : float
        Q of the realised contacts on the true surface (0 when a finger missed).
    contacts : ndarray, shape (3, 3)
        Realised contacts (NaN rows for fingers that missed), object frame.
    other_links : tuple of str
        Links other than the distal ones that touch the true object.
    reason : str
        Why it is not stable ('' when stable).
    hand_in_table : bool
        A link of the hand was in the table (at pre-shape or closed), or a finger hit it.
    """

    stable: bool
    quality: float
    contacts: np.ndarray
    other_links: tuple
    reason: str
    hand_in_table: bool = False


class TrueObject:
    """The ground-truth mesh of an object, loaded into one hand, with its surface normals.

    Parameters
    ----------
    mesh : TriangleMesh
        Object frame.
    hand : BarrettHand
        Loaded with the mesh here; keep it for this object only.
    spacing : float
        Spacing (m) of the dense scan that gives the surface normals.
    support : (ndarray (3,), float), optional
        The table the object stands on, as ``(normal, offset)`` of ``normal . x + offset = 0``
        (normal up), object frame.
    """

    def __init__(self, mesh: TriangleMesh, hand: BarrettHand, spacing: float = 0.001,
                 support=None):
        from fingertip_grasp_ros.sim.scanner import VirtualDepthSensor
        self.mesh, self.hand, self.support = mesh, hand, support
        hand.load_object(mesh)
        if support is not None:
            hand.load_support_plane(support[0], support[1], margin=0.0)
        scan = VirtualDepthSensor(mesh).full_cloud(views=26, voxel=spacing)
        self.surface = SurfaceNormals(scan.points, scan.normals)
        # Centre of mass and size from area-uniform samples (a scan over-samples what faces
        # the cameras).
        samples, _ = sample_surface(mesh, 20000, np.random.default_rng(0))
        self.centroid = samples.mean(axis=0)
        self.torque_scale = float(np.max(np.linalg.norm(samples - self.centroid, axis=1)))

    def normals_at(self, positions: np.ndarray) -> np.ndarray:
        """Outward normals of the nearest dense-scan points, (n, 3)."""
        return self.surface(positions)


def execute_grasp(obj: TrueObject, joint_positions, position, quat_xyzw, *,
                  preshape_positions=None, preshape_opening: float = 0.25,
                  close_step: float = 0.05, friction: float = 0.5,
                  cone_edges: int = 8) -> Execution:
    """Place the hand at the planned pose and pre-shape, close on the true mesh, judge.

    Parameters
    ----------
    obj : TrueObject
    joint_positions : array-like, shape (8,)
        The planned joints (JOINT_NAMES order).
    position, quat_xyzw : array-like, shapes (3,) and (4,)
        The planned palm pose in the object frame.
    preshape_positions : array-like, shape (8,), optional
        The planned pre-shape (:attr:`Grasp.preshape_positions`); without it, the planned
        joints with every finger opened by ``preshape_opening`` radians.
    """
    hand = obj.hand
    hand.set_pose(position, quat_xyzw)
    hand.set_joint_positions(preshape_joints(joint_positions, preshape_opening,
                                             preshape_positions))
    contacts = np.full((3, 3), np.nan)
    in_table = sorted({c.link for c in hand.support_contacts(0.0) if c.distance < 0})
    if in_table:
        return Execution(False, 0.0, contacts, (), 'hand in the table at pre-shape: '
                         + ', '.join(in_table), True)
    touches = hand.close_until_contact(step=close_step)
    for finger, touch in enumerate(touches):
        if touch is not None:
            contacts[finger] = touch.position
    others = tuple(sorted({c.link for c in hand.object_contacts(0.0)} - set(FINGERTIP_LINKS)
                          - {f'{f}_pad_link' for f in ('f1', 'f2', 'f3')}))
    hit = sorted(hand.stopped_at_support)
    if hit:
        return Execution(False, 0.0, contacts, others, 'finger ' + ', '.join(
            str(f + 1) for f in hit) + ' hits the table', True)
    missing = [i + 1 for i, touch in enumerate(touches) if touch is None]
    if missing:
        return Execution(False, 0.0, contacts, others,
                         'finger ' + ', '.join(map(str, missing)) + ' missed the object')
    quality = l1_quality(contacts, -obj.normals_at(contacts), obj.centroid, friction,
                         obj.torque_scale, cone_edges)
    if not quality > 0:
        return Execution(False, quality, contacts, others, 'not force closure on the object')
    return Execution(True, quality, contacts, others, '')


def contact_tolerance(obj: TrueObject, contacts, radius: float, samples: int,
                      rng: np.random.Generator, friction: float = 0.5,
                      cone_edges: int = 8) -> float:
    """Share of perturbed grasps that stay force closure (paper Fig. 9).

    Each of the three contacts is moved to a random surface point within ``radius`` of it
    (true surface, with its normal); returns the fraction of ``samples`` such triples with
    Q > 0, counted by
    :func:`~fingertip_grasp_ros.core.grasp.surface_normals.perturbed_force_closure` as the
    planner's perturbation check counts it on the cloud.
    """
    return perturbed_force_closure(obj.surface, contacts, obj.centroid, friction,
                                   obj.torque_scale, cone_edges, radius, samples, rng) / samples
