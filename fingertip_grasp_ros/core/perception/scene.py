"""Scene preparation: the support plane, the objects standing on it, and the one to grasp.

A robot's depth frame shows one side of an object standing on a table, the table filling most of
the picture. Before the fingertip space:

1. *Support plane.* The dominant plane of the cloud (open3d's RANSAC ``segment_plane`` on the
   cloud thinned to ``plane_voxel``), oriented towards the sensor (the viewpoint; without one,
   towards the side most off-plane points are on). It is taken as a support only when it is
   one: it holds at least ``min_plane_share`` of the points and ``min_plane_points``; it
   reaches beyond what stands on it (at least ``min_surround`` of its points lie outside the
   footprint of the points above it); with nothing on it, or without a viewpoint to say which
   side is up, it is wider both ways than ``min_bare_plane_extent`` (a table, not a plate or
   a slab through a thin object); and little lies right behind it (at
   most ``max_behind_share`` as many points below the plane as on it project onto it). A box's
   face fails these tests from either side: the rest of the box covers the face's footprint,
   or lies behind it. An object-only cloud has no support plane and is planned as it is.
2. The plane's inliers and everything lower than ``object_clearance`` above it are dropped.
3. *Objects.* What stands on the plane, within the optional workspace box (``workspace_min``,
   ``workspace_max``, the cloud's frame), is clustered (open3d's DBSCAN on the thinned points,
   ``cluster_distance``); clusters of fewer than ``min_object_points`` are noise.
4. *Target.* The object a request names (a point, point indices or an image region:
   :mod:`~fingertip_grasp_ros.core.perception.target`); without one, ``nearest``: the object
   nearest the sensor's optical axis, or ``largest``: the one with the most points. Its full-resolution points are the cloud the planner works on; the
   other objects' points within ``obstacle_radius`` of it are obstacles for the hand.

The result says what it found: the plane, how many objects, which one was taken, and warnings
(an object cut by the image border or the workspace box, one wider than the hand can span).
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from fingertip_grasp_ros.core.geometry.cloud import PointCloud
from fingertip_grasp_ros.core.geometry.rigid import tangent_basis
from fingertip_grasp_ros.core.perception.clusters import cluster_objects, open3d_cloud, thinned
from fingertip_grasp_ros.core.perception.target import ObjectTarget, choose_object
from fingertip_grasp_ros.core.tunables import bounds, choice, tunable, validate_tunables

_log = logging.getLogger(__name__)

#: The widest an object may be and still fit between the open Barrett's fingertips (m): the
#: thumb and the opposed fingers, spread flat, about 30 cm apart.
HAND_SPAN = 0.30
#: Pixels of an organised image's border within which an object counts as cut by it.
_BORDER_PIXELS = 2


@dataclass(frozen=True)
class SceneConfig:
    """Tunables of scene preparation (see the module docstring).

    Attributes
    ----------
    plane_voxel : float
        The cloud is thinned to this spacing (m) for the plane and the clusters.
        Range (0.001, 0.05] m.
    plane_threshold : float
        RANSAC inlier distance (m): depth noise and the table's own unevenness.
        Range (0, 0.05] m.
    plane_iterations : int
        RANSAC iterations. Range [10, 100000].
    min_plane_share : float
        Share of the (thinned) points the support plane must hold. Range [0, 1].
    min_plane_points : int
        Thinned points the support plane must hold. Range [3, 10**7].
    min_surround : float
        Share of the plane's points that must lie outside the footprint of what stands on it.
        Range [0, 1].
    max_behind_share : float
        Points just below the plane (within ``cluster_distance`` of its footprint) per point
        on it, at most. Range [0, 100].
    min_bare_plane_extent : float
        A plane with nothing on it is a table only when it is at least this wide (m) both
        ways; a smaller one is a flat object (a plate, a book). Range [0, 10] m.
    object_clearance : float
        Points lower than this above the plane belong to it (m). Range [0, 0.05] m.
    cluster_distance : float
        Points closer than this (m) belong to one object (DBSCAN's eps).
        Range (0.002, 0.2] m.
    min_object_points : int
        Thinned points an object must have; smaller clusters are noise. Range [1, 10**6].
    fragment_share, fragment_distance : float
        A cluster with at most ``fragment_share`` of the points of another within
        ``fragment_distance`` (m) of it is a fragment of that object (one view shows an object
        in pieces where its own parts hide what joins them). Ranges [0, 1] and [0, 0.2] m.
    target : str
        Which object to grasp: 'nearest' (to the optical axis) or 'largest'.
    workspace_min, workspace_max : tuple of float
        Corners (m, the cloud's frame) of the box objects are looked for in; infinite sides are
        unbounded.
    obstacle_radius : float
        Other objects' points within this distance (m) of the target's centroid are obstacles
        for the hand. Range [0, 2] m.
    """

    plane_voxel: float = tunable(0.005, 0.001, 0.05, low_open=True, unit='m', public=False)
    plane_threshold: float = tunable(0.005, 0, 0.05, low_open=True, unit='m',
                                     doc='RANSAC inlier distance of the support plane (depth '
                                         'noise)')
    plane_iterations: int = tunable(400, 10, 100000, public=False)
    min_plane_share: float = tunable(0.15, 0, 1, public=False)
    min_plane_points: int = tunable(300, 3, 10 ** 7, public=False)
    min_surround: float = tunable(0.3, 0, 1, public=False)
    max_behind_share: float = tunable(0.25, 0, 100, public=False)
    min_bare_plane_extent: float = tunable(0.3, 0, 10, unit='m', public=False)
    object_clearance: float = tunable(0.005, 0, 0.05, unit='m',
                                      doc='points lower than this above the support plane belong'
                                          ' to it')
    cluster_distance: float = tunable(0.015, 0.002, 0.2, low_open=True, unit='m',
                                      doc='points closer than this belong to one object')
    min_object_points: int = tunable(20, 1, 10 ** 6, public=False)
    fragment_share: float = tunable(0.25, 0, 1, public=False)
    fragment_distance: float = tunable(0.04, 0, 0.2, unit='m', public=False)
    target: str = choice('nearest', ('nearest', 'largest'),
                         doc='which object on the support plane to grasp: the one nearest the '
                             'optical axis, or the largest')
    workspace_min: tuple = bounds((-np.inf, -np.inf, -np.inf), unit='m',
                                  doc='lower corner (cloud frame) of the box objects are looked '
                                      'for in')
    workspace_max: tuple = bounds((np.inf, np.inf, np.inf), unit='m',
                                  doc='upper corner (cloud frame) of the box objects are looked '
                                      'for in')
    obstacle_radius: float = tunable(0.3, 0, 2, unit='m',
                                     doc='other objects within this distance of the target are '
                                         'obstacles')

    def __post_init__(self):
        validate_tunables(self)


@dataclass(frozen=True)
class SupportPlane:
    """The plane objects stand on: ``normal . x + offset = 0``, the unit ``normal`` pointing
    up, away from the table (towards the sensor). Cloud frame.

    Attributes
    ----------
    normal : ndarray, shape (3,)
    offset : float
        Metres.
    points : int
        Cloud points on it (within the RANSAC threshold).
    inferred : bool
        True for a support the cloud does not show, under a segmented object
        (:mod:`~fingertip_grasp_ros.core.perception.support`).
    """

    normal: np.ndarray
    offset: float
    points: int
    inferred: bool = False

    def height(self, points) -> np.ndarray:
        """Signed height (m) of ``points`` (n, 3) above the plane, shape (n,)."""
        return np.asarray(points, dtype=float) @ self.normal + self.offset

    def to_dict(self) -> dict:
        return {'normal': self.normal.tolist(), 'offset': self.offset, 'points': self.points,
                'inferred': self.inferred}


@dataclass(frozen=True)
class SceneObject:
    """One object standing on the support plane.

    Attributes
    ----------
    centroid : ndarray, shape (3,)
    extent : ndarray, shape (3,)
        Its bounding box in the plane's frame: two horizontal sides (largest first), then
        its height above the plane, metres.
    points : int
        Full-resolution points.
    box_min, box_max : ndarray, shape (3,)
        The axis-aligned box of its points in the cloud's frame, metres.
    cut_by_border : bool
        Whether it touches an organised cloud's image border (its far side may be missing).
    """

    centroid: np.ndarray
    extent: np.ndarray
    points: int
    box_min: np.ndarray | None = None
    box_max: np.ndarray | None = None
    cut_by_border: bool = False


@dataclass(frozen=True, eq=False)
class Scene:
    """What scene preparation found.

    Attributes
    ----------
    target : PointCloud or None
        The object to grasp (the whole cloud when there is no support plane); None when
        nothing stands on the plane.
    obstacles : ndarray, shape (m, 3)
        Other objects' points near the target: for collisions only.
    plane : SupportPlane or None
    objects : list of SceneObject
        Every object found on the plane, the target among them.
    target_index : int
        The target's index in ``objects`` (-1 without a plane or without objects).
    warnings : list of str
    up : UpEstimate or None
        Where up was taken to be, and why (:mod:`~fingertip_grasp_ros.core.perception.support`).
    support_note : str
        How the support was had when the cloud shows no table, or why there is none.
    target_note : str
        Why a requested target got no object (:mod:`~fingertip_grasp_ros.core.perception.target`).
    obstacle_labels : ndarray of int, shape (m,), optional
        The index in ``objects`` of the object each obstacle point is of (None: not known).
    """

    target: PointCloud | None
    obstacles: np.ndarray
    plane: SupportPlane | None
    objects: list = field(default_factory=list)
    target_index: int = -1
    warnings: list = field(default_factory=list)
    up: object = None
    support_note: str = ''
    target_note: str = ''
    obstacle_labels: np.ndarray | None = None

    def describe(self) -> str:
        """One line: the plane, the objects, which one was taken."""
        if self.target is None and self.target_note and not self.objects:
            return f'the cloud is taken as one object; {self.target_note}'
        if self.plane is None or self.plane.inferred:
            n = None if self.plane is None else self.plane.normal
            return (('no support plane: ' if n is None else '') + 'the cloud is taken as the '
                    'object' + (f'; {self.support_note}' if self.support_note else '')
                    + ('' if n is None else f' ({n[0]:.2f}, {n[1]:.2f}, {n[2]:.2f})'))
        n = self.plane.normal
        text = (f'support plane with normal ({n[0]:.2f}, {n[1]:.2f}, {n[2]:.2f}), '
                f'{self.plane.points} points; ')
        if not self.objects:
            return text + 'no object above the support plane'
        if self.target_index < 0:
            return text + (f'{len(self.objects)} object{"s" * (len(self.objects) > 1)} above '
                           f'it; {self.target_note}')
        chosen = self.objects[self.target_index]
        size = ' x '.join(f'{100 * v:.0f}' for v in chosen.extent)
        text += (f'{len(self.objects)} object{"s" * (len(self.objects) > 1)} above it; took '
                 f'object {self.target_index + 1} ({size} cm, {chosen.points} points)')
        return text + ''.join(f'; warning: {w}' for w in self.warnings)

    def to_dict(self) -> dict:
        return {'plane': None if self.plane is None else self.plane.to_dict(),
                'objects': len(self.objects), 'target': self.target_index,
                'warnings': list(self.warnings), 'description': self.describe(),
                'target_note': self.target_note,
                'up': None if self.up is None else self.up.to_dict()}


def _refined_plane(points: np.ndarray, normal: np.ndarray, offset: float, threshold: float,
                   rounds: int = 3) -> tuple[np.ndarray, float]:
    """The least-squares plane of the points within ``threshold`` of a RANSAC plane, refitted
    on its own inliers a few times. open3d's parallel RANSAC can return a slightly different
    model for the same cloud from run to run; its refined plane is the same, so the same
    cloud gives the same table (and grasp). Normal and offset as given (normal . x + offset =
    0), the normal's sign kept."""
    for _ in range(rounds):
        near = points[np.abs(points @ normal + offset) <= threshold]
        if len(near) < 3:
            break
        centre = near.mean(axis=0)
        fitted = np.linalg.svd(near - centre, full_matrices=False)[2][2]
        fitted = fitted if fitted @ normal >= 0 else -fitted
        normal, offset = fitted, float(-(fitted @ centre))
    return normal, offset


def find_support_plane(points: np.ndarray, viewpoint, config: SceneConfig = SceneConfig()
                       ) -> SupportPlane | None:
    """The support plane of ``points`` (n, 3), or None when the dominant plane is not one
    (see the module docstring). ``viewpoint`` (3,), the sensor's origin, or None."""
    import open3d as o3d
    thin = thinned(points, config.plane_voxel)
    if len(thin) < max(config.min_plane_points, 3):
        return None
    o3d.utility.random.seed(0)  # RANSAC's draws: the same cloud gives the same plane
    model, inliers = open3d_cloud(thin).segment_plane(
        config.plane_threshold, 3, config.plane_iterations)
    model = np.asarray(model, dtype=float).reshape(-1)
    length = np.linalg.norm(model[:3])
    if len(inliers) < config.min_plane_points or not length > 0:
        return None
    if len(inliers) < config.min_plane_share * len(thin):
        return None
    normal, offset = _refined_plane(thin, model[:3] / length, float(model[3] / length),
                                    config.plane_threshold)
    heights = thin @ normal + offset
    off_plane = np.abs(heights) > config.plane_threshold
    if viewpoint is not None:
        flip = float(np.asarray(viewpoint) @ normal + offset) < 0
    else:
        flip = np.count_nonzero(heights[off_plane] < 0) > np.count_nonzero(
            heights[off_plane] > 0)
    if flip:
        normal, offset, heights = -normal, -offset, -heights
    on = np.zeros(len(thin), dtype=bool)
    on[np.asarray(inliers, dtype=int)] = True
    u, v = tangent_basis(normal)
    flat = np.column_stack([thin @ u, thin @ v])
    above = heights > config.object_clearance
    if np.any(above):
        distance, _ = cKDTree(flat[above]).query(flat[on])
        surround = float(np.mean(distance > 2 * config.plane_voxel))
        if surround < config.min_surround:
            return None
    # Nothing on it, or no sensor to say which side is up (a merged scan, where a plane can
    # cut through a thin object): a table only if it is wider than any object it could be.
    if viewpoint is None or not np.any(above):
        spread = flat[on] - flat[on].mean(axis=0)
        _, _, axes = np.linalg.svd(spread, full_matrices=False)
        if np.ptp(spread @ axes[1]) < config.min_bare_plane_extent:
            return None
    below = heights < -config.plane_threshold
    if np.any(below):
        distance, _ = cKDTree(flat[on]).query(flat[below])
        behind = np.count_nonzero(distance < config.cluster_distance)
        if behind > config.max_behind_share * np.count_nonzero(on):
            return None
    on_full = np.abs(np.asarray(points) @ normal + offset) <= config.plane_threshold
    return SupportPlane(normal, offset, int(np.count_nonzero(on_full)))


def prepare_scene(cloud: PointCloud, config: SceneConfig = SceneConfig(),
                  target: ObjectTarget | None = None) -> Scene:
    """Find the support plane, the objects on it and the target (see the module docstring).

    Parameters
    ----------
    cloud : PointCloud
        A scene or an object, in any frame; with its viewpoint when it is one view.
    config : SceneConfig
    target : ObjectTarget, optional
        The object asked for; ``config.target``'s rule chooses without one.

    Returns
    -------
    Scene
        Without a support plane the target is ``cloud`` itself (if ``target`` names it). A
        ``target`` that names no object gives no target and says why (``target_note``).

    Raises
    ------
    ValueError
        For a target region on a cloud that is not organised.
    """
    plane = find_support_plane(cloud.points, cloud.viewpoint, config)
    if plane is None:
        if target is not None:
            missed = choose_object([None], [np.arange(len(cloud))], cloud, config.target, target)
            if missed.index < 0:
                return Scene(None, np.zeros((0, 3)), None, target_note=missed.note)
        return Scene(cloud, np.zeros((0, 3)), None)
    heights = plane.height(cloud.points)
    standing = heights > config.object_clearance
    low, high = np.asarray(config.workspace_min), np.asarray(config.workspace_max)
    standing &= np.all((cloud.points >= low) & (cloud.points <= high), axis=1)
    index = np.flatnonzero(standing)
    if len(index) == 0:
        return Scene(None, np.zeros((0, 3)), plane)
    labels = cluster_objects(cloud.points[index], config)
    objects, members = [], []
    for label in range(labels.max() + 1 if len(labels) else 0):
        chosen = index[labels == label]
        if len(chosen):
            members.append(chosen)
            objects.append(_summary(cloud.points[chosen], plane,
                                    _cut_by_border(cloud, chosen)))
    if not objects:
        return Scene(None, np.zeros((0, 3)), plane)
    choice = choose_object(objects, members, cloud, config.target, target)
    if choice.index < 0:
        return Scene(None, np.zeros((0, 3)), plane, objects, target_note=choice.note)
    target = choice.index
    warnings = _warnings(cloud, members[target], objects[target], config)
    others = np.concatenate([m for k, m in enumerate(members) if k != target] or
                            [np.zeros(0, dtype=int)])
    owners = np.concatenate([np.full(len(m), k) for k, m in enumerate(members) if k != target]
                            or [np.zeros(0, dtype=int)])
    near = np.linalg.norm(cloud.points[others] - objects[target].centroid, axis=1) \
        <= config.obstacle_radius
    _log.debug('scene: %d objects, target %d', len(objects), target)
    return Scene(cloud.subset(members[target]), cloud.points[others[near]], plane, objects,
                 target, warnings, obstacle_labels=owners[near])


def _summary(points: np.ndarray, plane: SupportPlane, cut: bool) -> SceneObject:
    u, v = tangent_basis(plane.normal)
    flat = np.column_stack([points @ u, points @ v])
    flat -= flat.mean(axis=0)
    _, _, axes = np.linalg.svd(flat, full_matrices=False)
    sides = np.ptp(flat @ axes.T, axis=0)
    return SceneObject(points.mean(axis=0), np.r_[np.sort(sides)[::-1],
                                                  float(np.max(plane.height(points)))],
                       len(points), points.min(axis=0), points.max(axis=0), cut)


def _cut_by_border(cloud: PointCloud, member: np.ndarray) -> bool:
    """Whether the points ``member`` of an organised ``cloud`` reach its image's border."""
    if cloud.pixels is None:
        return False
    rows, columns = cloud.pixels[member].T
    height, width = cloud.image_shape
    return bool(rows.min() < _BORDER_PIXELS or columns.min() < _BORDER_PIXELS
                or rows.max() >= height - _BORDER_PIXELS
                or columns.max() >= width - _BORDER_PIXELS)


def _warnings(cloud: PointCloud, member: np.ndarray, chosen: SceneObject,
              config: SceneConfig) -> list[str]:
    warnings = []
    if chosen.cut_by_border:
        warnings.append('the object is cut by the image border: its far side may be missing')
    low, high = np.asarray(config.workspace_min), np.asarray(config.workspace_max)
    points = cloud.points[member]
    if np.any(np.isfinite(low) & (points.min(axis=0) < low + config.cluster_distance)) or \
            np.any(np.isfinite(high) & (points.max(axis=0) > high - config.cluster_distance)):
        warnings.append('the object reaches the workspace box: it may be cut by it')
    if chosen.extent[1] > HAND_SPAN:
        warnings.append(f'the object is {100 * chosen.extent[1]:.0f} cm across, wider than '
                        f'the hand can span (about {100 * HAND_SPAN:.0f} cm)')
    return warnings
