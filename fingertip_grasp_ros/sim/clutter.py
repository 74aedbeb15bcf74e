"""Clutter: several objects standing on the table, a few centimetres apart, seen by the depth
camera.

A layout (:func:`clutter_layout`) stands the objects in stable resting poses
(:func:`~fingertip_grasp_ros.sim.tabletop.resting_pose`), each turned by a random angle about
the vertical, one after another: each new object goes beside one already standing, in a random
direction, at a random *gap* between ``min_gap`` and ``max_gap`` (default 3-15 cm) from it, and
at least ``min_gap`` from every other one. The gap between two objects is the distance between
their footprints (the convex hulls of their meshes seen from above, :func:`footprint_gap`). A
seed gives the same layout on every machine up to the last bits of the resting poses.

:class:`ClutterScene` puts the layout under the tabletop camera
(:class:`~fingertip_grasp_ros.sim.scanner.DepthCamera`, 40 degrees down by default), looking
at the middle of the layout from far enough (at least 0.6 m) for the whole layout to fit in
the picture. Each pixel of a frame says which object it saw (:attr:`ClutterView.labels`).

World frame ``table``, as :mod:`~fingertip_grasp_ros.sim.tabletop`: the table top is z = 0.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.geometry.cloud import PointCloud
from fingertip_grasp_ros.core.geometry.mesh import TriangleMesh
from fingertip_grasp_ros.sim.scanner import DepthCamera, SensorHoles, VirtualDepthSensor, \
    view_direction
from fingertip_grasp_ros.sim.tabletop import (
    DEFAULT_AZIMUTH_DEG, DEFAULT_DISTANCE, DEFAULT_ELEVATION_DEG, DEFAULT_NOISE, table_mesh)

#: The gaps (m) between neighbouring footprints a layout draws from.
MIN_GAP, MAX_GAP = 0.03, 0.15
#: Label of a table pixel and of a pixel that saw nothing in :attr:`ClutterView.labels`.
TABLE_LABEL, NOTHING_LABEL = -1, -2

_RESTING = {}  # object name -> its resting pose (a pybullet drop, the same every time)


@dataclass(frozen=True, eq=False)
class PlacedObject:
    """One object of a layout.

    Attributes
    ----------
    name : str
        The object's name (:func:`~fingertip_grasp_ros.sim.objects.object_mesh`).
    rotation : ndarray, shape (3, 3)
    translation : ndarray, shape (3,)
        Its pose on the table: ``x_table = rotation @ x_object + translation``.
    mesh : TriangleMesh
        The mesh in the table frame.
    footprint : ndarray, shape (k, 2)
        The convex hull of the mesh seen from above (x, y), counter-clockwise.
    """

    name: str
    rotation: np.ndarray
    translation: np.ndarray
    mesh: TriangleMesh
    footprint: np.ndarray

    def to_dict(self) -> dict:
        return {'name': self.name, 'rotation': self.rotation.tolist(),
                'translation': self.translation.tolist()}


@dataclass(frozen=True, eq=False)
class ClutterLayout:
    """Objects standing on the table (see the module docstring)."""

    objects: tuple

    def gaps(self) -> np.ndarray:
        """Footprint gaps (m) between every two objects, shape (n, n); inf on the diagonal."""
        n = len(self.objects)
        gaps = np.full((n, n), np.inf)
        for i in range(n):
            for j in range(i + 1, n):
                gaps[i, j] = gaps[j, i] = footprint_gap(self.objects[i].footprint,
                                                        self.objects[j].footprint)
        return gaps

    def others(self, index: int) -> list:
        """The objects other than ``index``."""
        return [o for k, o in enumerate(self.objects) if k != index]

    def nearest_gaps(self) -> list:
        """Each object's gap (m) to its nearest neighbour; empty for a single object."""
        return [] if len(self.objects) < 2 else [float(g) for g in self.gaps().min(axis=1)]

    def to_dict(self) -> dict:
        return {'objects': [o.to_dict() for o in self.objects],
                'nearest_gaps': self.nearest_gaps()}


def footprint_gap(a, b) -> float:
    """The distance (m) between two convex polygons (k, 2), counter-clockwise; where they
    overlap, minus the least shift along an edge normal that would part them."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    separation = -np.inf
    for polygon, other in ((a, b), (b, a)):
        edges = np.roll(polygon, -1, axis=0) - polygon
        normals = np.column_stack([edges[:, 1], -edges[:, 0]])  # outward (counter-clockwise)
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        offsets = np.einsum('kd,kd->k', normals, polygon)
        separation = max(separation, float(np.max((other @ normals.T).min(axis=0) - offsets)))
    if separation <= 0:
        return separation
    return min(_points_to_polygon(a, b), _points_to_polygon(b, a))


def _points_to_polygon(points, polygon) -> float:
    """The least distance from ``points`` (m, 2) to the edges of ``polygon`` (k, 2)."""
    start = polygon
    edge = np.roll(polygon, -1, axis=0) - polygon
    relative = points[:, None, :] - start[None, :, :]
    along = np.clip(np.einsum('mkd,kd->mk', relative, edge) / np.einsum('kd,kd->k', edge, edge),
                    0.0, 1.0)
    nearest = start[None] + along[..., None] * edge[None]
    return float(np.min(np.linalg.norm(points[:, None, :] - nearest, axis=2)))


def _footprint(mesh: TriangleMesh) -> np.ndarray:
    xy = mesh.vertices[:, :2]
    return xy[ConvexHull(xy).vertices]  # scipy gives 2-D hulls counter-clockwise


def _standing(name: str, yaw: float, xy) -> PlacedObject:
    """``name`` in its resting pose, turned by ``yaw`` about the vertical, centred on ``xy``."""
    from fingertip_grasp_ros.sim.objects import object_mesh
    from fingertip_grasp_ros.sim.tabletop import resting_pose

    mesh = object_mesh(name)
    if name not in _RESTING:
        _RESTING[name] = resting_pose(mesh)
    rest_rotation, rest_translation = _RESTING[name]
    turn = Rotation.from_euler('z', yaw).as_matrix()
    rotation = turn @ rest_rotation
    translation = turn @ rest_translation + np.array([xy[0], xy[1], 0.0])
    placed = mesh.transformed(rotation, translation)
    return PlacedObject(name, rotation, translation, placed, _footprint(placed))


def clutter_layout(names, rng: np.random.Generator, min_gap: float = MIN_GAP,
                   max_gap: float = MAX_GAP, attempts: int = 200) -> ClutterLayout:
    """Stand ``names`` (object names, in this order) on the table (see the module docstring).

    Raises
    ------
    ValueError
        For bad gaps, or when ``attempts`` tries do not place an object.
    """
    if not 0 <= min_gap < max_gap:
        raise ValueError(f'gaps must satisfy 0 <= min_gap < max_gap, got {min_gap}, {max_gap}')
    names = list(names)
    if not names:
        raise ValueError('a layout needs at least one object')
    placed = [_standing(names[0], rng.uniform(0, 2 * np.pi), (0.0, 0.0))]
    for name in names[1:]:
        for _ in range(attempts):
            anchor = placed[int(rng.integers(len(placed)))]
            yaw, heading = rng.uniform(0, 2 * np.pi, size=2)
            gap = rng.uniform(min_gap, max_gap)
            candidate = _beside(name, yaw, anchor, heading, gap)
            if all(footprint_gap(candidate.footprint, o.footprint) >= min_gap - 1e-4
                   for o in placed):
                placed.append(candidate)
                break
        else:
            raise ValueError(f'could not place {name} {min_gap}-{max_gap} m beside the others '
                             f'in {attempts} tries')
    return ClutterLayout(tuple(placed))


def _beside(name: str, yaw: float, anchor: PlacedObject, heading: float,
            gap: float) -> PlacedObject:
    """``name`` placed along ``heading`` from ``anchor``'s middle at footprint gap ``gap``
    (bisection on the distance: the gap grows as the object moves out along a ray)."""
    centre = anchor.footprint.mean(axis=0)
    direction = np.array([np.cos(heading), np.sin(heading)])
    footprint = _standing(name, yaw, (0.0, 0.0)).footprint
    near, far = 0.0, 1.0
    for _ in range(30):
        middle = 0.5 * (near + far)
        shifted = footprint + centre + middle * direction
        if footprint_gap(shifted, anchor.footprint) < gap:
            near = middle
        else:
            far = middle
    return _standing(name, yaw, centre + far * direction)


@dataclass(frozen=True, eq=False)
class ClutterView:
    """One depth frame of a layout.

    Attributes
    ----------
    cloud : PointCloud
        The frame as a robot's camera gives it: the optical frame, NaN holes dropped, each
        point's pixel kept.
    labels : ndarray of int, shape (n,)
        Which object each point of ``cloud`` saw (its index in the layout),
        :data:`TABLE_LABEL` for the table.
    camera_pose : (ndarray (3, 3), ndarray (3,))
        The optical frame's rotation and origin in the table frame.
    """

    cloud: PointCloud
    labels: np.ndarray
    camera_pose: tuple

    def object_points(self, index: int) -> np.ndarray:
        """The points (m, 3) of object ``index``, optical frame."""
        return self.cloud.points[self.labels == index]

    def to_optical(self, points) -> np.ndarray:
        """Table-frame points (n, 3) in the optical frame."""
        rotation, origin = self.camera_pose
        return (np.asarray(points, dtype=float) - origin) @ rotation


class ClutterScene:
    """A layout on the table and the depth camera looking at it.

    Parameters
    ----------
    layout : ClutterLayout
    camera : DepthCamera, optional
        Its ``distance`` is the least; farther when the layout needs it to fit.
    holes : SensorHoles
    """

    def __init__(self, layout: ClutterLayout, camera: DepthCamera | None = None,
                 holes: SensorHoles = SensorHoles()):
        self.layout = layout
        self.table = table_mesh()
        corners = np.vstack([o.mesh.vertices for o in layout.objects])
        middle = 0.5 * (corners.min(axis=0) + corners.max(axis=0))
        reach = float(np.max(np.linalg.norm(corners - middle, axis=1)))
        camera = camera or DepthCamera(distance=DEFAULT_DISTANCE)
        vertical = np.arctan(0.5 * camera.height / camera.focal_length_px)
        distance = max(camera.distance, 1.15 * reach / np.sin(vertical))
        self.camera = DepthCamera(camera.width, camera.height, camera.horizontal_fov_deg,
                                  distance)
        first, *rest = [o.mesh for o in layout.objects]
        self._sensor = VirtualDepthSensor(first, self.camera, surroundings=[self.table, *rest],
                                          holes=holes, look_at=middle)

    def view(self, azimuth_deg: float = DEFAULT_AZIMUTH_DEG,
             elevation_deg: float = DEFAULT_ELEVATION_DEG, noise_std: float = DEFAULT_NOISE,
             rng: np.random.Generator | None = None) -> ClutterView:
        """A depth frame from ``azimuth_deg`` around the layout's middle and ``elevation_deg``
        above the table."""
        view = self._sensor.view(view_direction(azimuth_deg, elevation_deg), noise_std, rng)
        cloud = view.optical_cloud()
        hits = view.hits[tuple(cloud.pixels.T)]
        # the sensor's 0 is the first object, 1 the table, k >= 2 object k - 1
        labels = np.where(hits == 0, 0, np.where(hits == 1, TABLE_LABEL, hits - 1))
        labels[hits < 0] = NOTHING_LABEL
        return ClutterView(cloud, labels, (view.camera_rotation, view.camera_position))
