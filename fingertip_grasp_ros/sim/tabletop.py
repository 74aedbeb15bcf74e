"""The simulated world with a table: an object resting on a table top, seen by a depth camera.

World frame ``table``: the table top is the plane z = 0 (x, y on it), the object stands on it
in a stable resting pose near the origin. The camera is a 640 x 480 depth camera with a 58
degree field of view (:class:`~fingertip_grasp_ros.sim.scanner.DepthCamera`), about 0.6 m
from the object, looking down at it from 30-45 degrees; it sees the table too, loses pixels
where real depth cameras do (:class:`~fingertip_grasp_ros.sim.scanner.SensorHoles`: dropout,
grazing rays, the shadow beside foreground edges) and has Gaussian noise along its rays.

A robot gets the cloud in the camera's optical frame; :meth:`TabletopView.optical_cloud` gives
it so, and :attr:`TabletopView.camera_pose` says where the camera was.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.geometry.cloud import PointCloud
from fingertip_grasp_ros.core.geometry.mesh import TriangleMesh, make_box, sample_surface
from fingertip_grasp_ros.core.grasp.disturbance import GRAVITY
from fingertip_grasp_ros.sim.scanner import (
    DEFAULT_VIEW_DIRECTION, DepthCamera, DepthView, FlyingPixels, SensorHoles,
    VirtualDepthSensor, view_direction)

#: The table top's size (m): x, y, and its thickness below z = 0.
TABLE_SIZE = (1.2, 0.8, 0.04)
#: The default camera: the single view's azimuth (front right), looking down 40 degrees.
DEFAULT_AZIMUTH_DEG = float(np.degrees(np.arctan2(DEFAULT_VIEW_DIRECTION[1],
                                                   DEFAULT_VIEW_DIRECTION[0])))
DEFAULT_ELEVATION_DEG = 40.0
DEFAULT_DISTANCE = 0.6
#: Depth noise (m, along the rays) of a tabletop frame unless told otherwise.
DEFAULT_NOISE = 0.001
#: The table's frame name in bags and records.
TABLE_FRAME = 'table'


def table_mesh(size=TABLE_SIZE) -> TriangleMesh:
    """The table top as a box, its upper face at z = 0."""
    return make_box(size).transformed(translation=(0.0, 0.0, -size[2] / 2))


def resting_pose(mesh: TriangleMesh, settle_seconds: float = 2.0) -> tuple[np.ndarray,
                                                                          np.ndarray]:
    """A stable resting pose of ``mesh`` on the plane z = 0: dropped from its own orientation
    onto a plane in pybullet (its V-HACD convex pieces, the centre of mass at the surface's
    area centroid) and left to settle.

    Returns
    -------
    rotation : ndarray, shape (3, 3)
    translation : ndarray, shape (3,)
        The object frame's pose in the world: ``x_world = rotation @ x_object + translation``,
        with the lowest vertex on z = 0 and the object's centre above the origin.
    """
    from fingertip_grasp_ros.core.hand.bullet import pybullet

    from fingertip_grasp_ros.sim.convex_pieces import convex_decomposition, quiet_stdout

    pieces = convex_decomposition(mesh)
    samples, _ = sample_surface(mesh, 20000, np.random.default_rng(0))
    centre = samples.mean(axis=0)
    client = pybullet.connect(pybullet.DIRECT)
    try:
        pybullet.setGravity(0, 0, -GRAVITY, physicsClientId=client)
        floor = pybullet.createCollisionShape(pybullet.GEOM_PLANE, physicsClientId=client)
        pybullet.createMultiBody(0, floor, physicsClientId=client)
        with quiet_stdout():
            shape = pybullet.createCollisionShape(pybullet.GEOM_MESH, fileName=pieces,
                                                  physicsClientId=client)
        start = (0.0, 0.0, 0.002 - float(mesh.vertices[:, 2].min()))
        body = pybullet.createMultiBody(0.3, shape, basePosition=start,
                                        baseInertialFramePosition=centre.tolist(),
                                        physicsClientId=client)
        pybullet.changeDynamics(body, -1, lateralFriction=0.8, rollingFriction=0.001,
                                spinningFriction=0.001, physicsClientId=client)
        for _ in range(int(settle_seconds * 240)):
            pybullet.stepSimulation(physicsClientId=client)
        _, quat = pybullet.getBasePositionAndOrientation(body, physicsClientId=client)
    finally:
        pybullet.disconnect(physicsClientId=client)
    rotation = Rotation.from_quat(quat).as_matrix()
    turned = mesh.vertices @ rotation.T
    middle = 0.5 * (turned.min(axis=0) + turned.max(axis=0))
    return rotation, np.array([-middle[0], -middle[1], -turned[:, 2].min()])


@dataclass(frozen=True, eq=False)
class TabletopView:
    """One depth frame of a tabletop scene.

    Attributes
    ----------
    view : DepthView
        In the world (table) frame; ``view.hits`` is 0 on the object, 1 on the table.
    camera_pose : (ndarray (3, 3), ndarray (3,))
        The optical frame's rotation and origin in the world frame.
    """

    view: DepthView
    camera_pose: tuple

    def optical_cloud(self, frame_id: str = 'camera_depth_optical') -> PointCloud:
        """The frame as a robot's camera gives it: the optical frame, no normals, NaN holes
        dropped, each point's pixel kept."""
        return self.view.optical_cloud(frame_id)

    def segmented_cloud(self, frame_id: str = 'camera_depth_optical') -> PointCloud:
        """The frame with only the object's pixels kept, as a perception pipeline's cluster
        gives it: the optical frame, no normals, no table, each point's pixel kept."""
        cloud = self.optical_cloud(frame_id)
        rows, columns = cloud.pixels.T
        return cloud.subset(self.object_mask()[rows, columns])

    @property
    def up_optical(self) -> np.ndarray:
        """The table's up (its +z), in the camera's optical frame, shape (3,)."""
        return self.camera_pose[0].T @ np.array([0.0, 0.0, 1.0])

    def object_mask(self) -> np.ndarray:
        """Pixels (height, width) that saw the object."""
        return self.view.hits == 0

    def to_world(self, points) -> np.ndarray:
        """Optical-frame points (n, 3) in the world frame."""
        rotation, origin = self.camera_pose
        return np.asarray(points, dtype=float) @ rotation.T + origin

    def cloud_in(self, camera_pose, frame_id: str = 'camera_depth_optical') -> PointCloud:
        """The frame in the optical frame of another camera pose (rotation (3, 3), origin
        (3,) in the world): what a camera that stayed there while the object moved sees, to
        within the few centimetres this camera followed the object by (it looks at the
        object's centre)."""
        rotation, origin = (np.asarray(v, dtype=float) for v in camera_pose)
        cloud = self.optical_cloud(frame_id)
        points = (self.to_world(cloud.points) - origin) @ rotation
        own_rotation, own_origin = self.camera_pose
        return PointCloud(points, viewpoint=(own_origin - origin) @ rotation,
                          view_axis=rotation.T @ own_rotation[:, 2], frame_id=frame_id)


class TabletopScene:
    """An object resting on a table, and a depth camera to look at it with.

    Parameters
    ----------
    mesh : TriangleMesh
        The object in its own frame (z up as the built-in objects are).
    camera : DepthCamera
    holes : SensorHoles
    pose : (rotation (3, 3), translation (3,)), optional
        The object's pose on the table; a stable resting pose (:func:`resting_pose`) by
        default.
    neighbours : sequence of (TriangleMesh, (x, y))
        Other objects standing on the table (in their resting poses) with their centres at
        (x, y); the sensor sees them too (``view.hits`` 2, 3, ...).
    table_size : (float, float, float)
    """

    def __init__(self, mesh: TriangleMesh, camera: DepthCamera = DepthCamera(
            distance=DEFAULT_DISTANCE), holes: SensorHoles = SensorHoles(), pose=None,
            neighbours=(), table_size=TABLE_SIZE):
        rotation, translation = resting_pose(mesh) if pose is None else pose
        self.object_pose = (np.asarray(rotation, float), np.asarray(translation, float))
        self.mesh = mesh.transformed(self.object_pose[0], self.object_pose[1])
        self.table = table_mesh(table_size)
        self.neighbours = []
        for other, (x, y) in neighbours:
            turn, shift = resting_pose(other)
            self.neighbours.append(other.transformed(turn, shift + [x, y, 0.0]))
        self._sensor = VirtualDepthSensor(self.mesh, camera,
                                          surroundings=[self.table, *self.neighbours],
                                          holes=holes)

    def view(self, azimuth_deg: float = DEFAULT_AZIMUTH_DEG,
             elevation_deg: float = DEFAULT_ELEVATION_DEG, noise_std: float = DEFAULT_NOISE,
             rng: np.random.Generator | None = None,
             flying_pixels: FlyingPixels | None = None) -> TabletopView:
        """A depth frame from a camera at ``azimuth_deg`` around the object (from +x towards
        +y) and ``elevation_deg`` above the table, looking at the object's centre, with
        ``flying_pixels`` at its depth edges when given."""
        view = self._sensor.view(view_direction(azimuth_deg, elevation_deg), noise_std, rng,
                                 flying_pixels)
        return TabletopView(view, (view.camera_rotation, view.camera_position))
