"""Whether a grasp planned on one frame still holds on a later frame of the same scene.

For a stream, the tracker (:mod:`~fingertip_grasp_ros.core.planner_tracking`) carries the
current grasp over to each new frame instead of planning again, as long as three checks pass
on the frame's own points:

1. every contact the sensor saw when the grasp was planned lies within ``contact_tolerance``
   of the object's points in the new frame (contacts on the completed, hidden side move with
   the object: the camera cannot see them);
2. the contacts are force closure with the new frame's normals (planning asked for
   Q > ``min_quality``; keeping a grasp asks only for closure, so the noise of one frame's
   normals does not flip a grasp near that bound);
3. no more than ``intrusion_points - 1`` of the frame's points lie inside the hand at the
   grasp (:func:`~fingertip_grasp_ros.core.hand.point_intrusion.points_in_hand`): a hand or an
   object that came into the grasp refuses it.

The grasp handed in is duck-typed: anything with the attributes of the planner's ``Grasp``
(``contacts``, ``contact_normals``, ``contact_observed``, ``joint_positions``, ``position``,
``quat_xyzw``), already moved with the object.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from fingertip_grasp_ros.core.grasp.quality import is_force_closure, l1_quality
from fingertip_grasp_ros.core.hand.point_intrusion import HandIntrusion, points_in_hand
from fingertip_grasp_ros.core.hand.urdf import UrdfModel
from fingertip_grasp_ros.core.tunables import tunable, validate_tunables


@dataclass(frozen=True)
class TrackingConfig:
    """When a grasp is carried over to a new frame.

    Attributes
    ----------
    track_shift : float
        The largest motion (m) of the object's centre a grasp follows; beyond it the object
        is planned again. Range (0, 0.2] m.
    track_angle_deg : float
        The largest turn (degrees) of the object a grasp follows. Range (0, 90].
    still_shift : float
        Below this motion (m) and ``still_angle_deg`` the object counts as still and the grasp
        is kept exactly as it was (noise does not move it). Range [0, 0.05] m.
    still_angle_deg : float
        Degrees. Range [0, 10].
    min_overlap : float
        The share of each view's points (the planned one and the new one) that must find a
        partner within ``match_distance`` in the other for the object to be the same.
        Range [0, 1].
    match_distance : float
        Correspondence distance (m) of the registration and the overlaps. Range (0, 0.05] m.
    contact_tolerance : float
        How far (m) a seen contact may be from the new frame's object points. Range (0, 0.05].
    hand_depth : float
        How deep (m) a frame point may lie inside the palm, knuckles or proximal links
        (depth noise). Range [0, 0.02] m.
    fingertip_depth : float
        The same for the distal links, which lie on the object's surface. Range [0, 0.02] m.
    intrusion_points : int
        Points inside the hand that refuse the grasp (a few stray noisy points do not).
        Range [1, 10000].
    """

    track_shift: float = tunable(0.02, 0, 0.2, low_open=True, unit='m')
    track_angle_deg: float = tunable(10.0, 0, 90, low_open=True, unit='deg')
    still_shift: float = tunable(0.002, 0, 0.05, unit='m')
    still_angle_deg: float = tunable(1.0, 0, 10, unit='deg')
    min_overlap: float = tunable(0.8, 0, 1)
    match_distance: float = tunable(0.01, 0, 0.05, low_open=True, unit='m')
    contact_tolerance: float = tunable(0.004, 0, 0.05, low_open=True, unit='m')
    hand_depth: float = tunable(0.003, 0, 0.02, unit='m')
    fingertip_depth: float = tunable(0.006, 0, 0.02, unit='m')
    intrusion_points: int = tunable(5, 1, 10000)

    def __post_init__(self):
        validate_tunables(self)


@dataclass(frozen=True)
class ClosureSettings:
    """How force closure is judged, as when the grasp was planned.

    Attributes
    ----------
    centre : ndarray, shape (3,)
        Centre of mass (m), in the new frame's coordinates.
    torque_scale : float
        Metres.
    friction : float
    cone_edges : int
    """

    centre: np.ndarray
    torque_scale: float
    friction: float
    cone_edges: int


@dataclass(frozen=True)
class TrackingVerdict:
    """Whether the answer carries a grasp over from an earlier frame, and why (not).

    Attributes
    ----------
    revalidated : bool
        True: the grasp is the earlier one, re-validated on this frame; False: it was
        planned anew (``reason`` says why the earlier one was not kept).
    reason : str
        '' when re-validated.
    shift : float
        How far (m) the object's centre moved since the grasp was planned (NaN when not
        measured).
    angle_deg : float
        How far it turned (degrees; NaN when not measured).
    moved : bool
        Whether the grasp was moved with the object (False: kept exactly as planned).
    quality : float
        Q of the grasp on this frame (NaN when not reached).
    """

    revalidated: bool
    reason: str
    shift: float = float('nan')
    angle_deg: float = float('nan')
    moved: bool = False
    quality: float = float('nan')

    def to_dict(self) -> dict:
        return {'revalidated': self.revalidated, 'reason': self.reason, 'shift': self.shift,
                'angle_deg': self.angle_deg, 'moved': self.moved, 'quality': self.quality}


@dataclass(frozen=True)
class FrameCheck:
    """The checks of one grasp on one frame: why it fails ('' when it holds), its Q there
    (NaN when the contact check failed first) and the points found inside the hand (None
    when not reached)."""

    reason: str
    quality: float
    intrusion: HandIntrusion | None = None


class ObjectView:
    """The object's points in the new frame, for the contact checks.

    Parameters
    ----------
    points : ndarray, shape (m, 3)
        Thinned as the planner thins them (m).
    normal_radius : float
        Radius (m) of the plane fits giving the normals at contacts: the tracker takes the
        fingertip radius, the patch a pad presses on (one frame's normals at half of it, the
        planner's radius, scatter by several degrees).
    """

    def __init__(self, points: np.ndarray, normal_radius: float):
        self.points = np.asarray(points, dtype=float)
        self.tree = cKDTree(self.points)
        self.normal_radius = float(normal_radius)

    def distance(self, positions: np.ndarray) -> np.ndarray:
        """Distance (m) from each of ``positions`` (k, 3) to the nearest point, (k,)."""
        return self.tree.query(positions)[0]

    def normals_at(self, positions: np.ndarray, towards: np.ndarray) -> np.ndarray:
        """Unit normals (k, 3) of plane fits to the points within ``normal_radius`` of each
        of ``positions`` (k, 3), turned to agree with ``towards`` (k, 3), the outward normals
        the grasp was planned with; ``towards`` where fewer than 3 points are near."""
        normals = np.array(towards, dtype=float)
        for row, neighbours in enumerate(self.tree.query_ball_point(positions,
                                                                    self.normal_radius)):
            if len(neighbours) < 3:
                continue
            near = self.points[neighbours]
            _, _, axes = np.linalg.svd(near - near.mean(axis=0), full_matrices=False)
            normal = axes[-1]
            normals[row] = normal if normal @ towards[row] >= 0 else -normal
        return normals


def check_on_frame(grasp, view: ObjectView, frame_points: np.ndarray,
                   closure: ClosureSettings, model: UrdfModel,
                   config: TrackingConfig) -> FrameCheck:
    """Checks 1-3 of the module docstring of ``grasp`` on a new frame.

    Parameters
    ----------
    grasp : Grasp
        Already moved with the object into the new frame's coordinates.
    view : ObjectView
        The object's points in the new frame.
    frame_points : ndarray, shape (n, 3)
        Every point of the new frame (the table and other objects too).
    closure : ClosureSettings
    model : UrdfModel
        The hand's URDF.
    config : TrackingConfig

    Returns
    -------
    FrameCheck
    """
    contacts = np.asarray(grasp.contacts, dtype=float)
    planned = np.asarray(grasp.contact_normals, dtype=float)
    seen = np.asarray(grasp.contact_observed, dtype=bool)
    distance = view.distance(contacts)
    off = np.flatnonzero(seen & (distance > config.contact_tolerance))
    if len(off):
        return FrameCheck(
            f'contact {", ".join(str(f + 1) for f in off)} is {distance[off].max() * 1000:.1f}'
            f' mm from the surface seen (at most {config.contact_tolerance * 1000:g} mm)',
            float('nan'))
    normals = planned.copy()
    if np.any(seen):
        normals[seen] = view.normals_at(contacts[seen], planned[seen])
    inward = -normals
    quality = l1_quality(contacts, inward, closure.centre, closure.friction,
                         closure.torque_scale, closure.cone_edges)
    closed = is_force_closure(contacts, inward, closure.centre, closure.friction,
                              closure.torque_scale, closure.cone_edges)
    if not closed:
        return FrameCheck(f'not force closure on this frame (Q = {quality:.3g})', quality)
    intrusion = points_in_hand(model, grasp.joint_positions, grasp.position, grasp.quat_xyzw,
                               frame_points, config.hand_depth, config.fingertip_depth)
    if intrusion.count >= config.intrusion_points:
        return FrameCheck(f'{intrusion.count} points of this frame are inside the hand '
                          f'({", ".join(intrusion.links)}, up to '
                          f'{intrusion.deepest * 1000:.0f} mm deep)', quality, intrusion)
    return FrameCheck('', quality, intrusion)
