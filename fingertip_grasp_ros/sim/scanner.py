"""A virtual depth sensor: open3d ray casting against an object mesh.

A view is a pinhole camera looking at the object's centre; its pixels that hit nothing are NaN
(as a real organised depth cloud has holes). Full clouds merge several views around the object;
a partial cloud is one view. Noise is Gaussian along each pixel's viewing ray. The sensor may
see other meshes beside the object (a table, :mod:`~fingertip_grasp_ros.sim.tabletop`), may
lose pixels as real depth cameras do (:class:`SensorHoles`), and may return flying pixels
between foreground and background at depth edges (:class:`FlyingPixels`).

Frames: ``object`` is the mesh's frame; the camera's optical frame has z forward, x right and
y down (REP 103's ``_optical`` convention).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fingertip_grasp_ros.core.geometry.cloud import PointCloud, voxel_downsample
from fingertip_grasp_ros.core.geometry.mesh import TriangleMesh

#: Default single-view direction (object frame, from the object towards the camera): in front,
#: to the side and a little above, so the view sees two sides and the top of a box.
DEFAULT_VIEW_DIRECTION = np.array([0.6, -0.75, 0.45])


@dataclass(frozen=True)
class DepthCamera:
    """Pinhole intrinsics of a 640 x 480 depth camera with a 58 degree horizontal field of view
    (the PrimeSense/Kinect class the paper's era used)."""

    width: int = 640
    height: int = 480
    horizontal_fov_deg: float = 58.0
    distance: float = 0.45

    @property
    def focal_length_px(self) -> float:
        return 0.5 * self.width / np.tan(np.radians(self.horizontal_fov_deg) / 2)

    @property
    def principal_point_px(self):
        return (self.width - 1) / 2.0, (self.height - 1) / 2.0

    def ray_directions_optical(self) -> np.ndarray:
        """Unit ray directions in the optical frame, shape (height, width, 3), row-major."""
        cx, cy = self.principal_point_px
        f = self.focal_length_px
        u, v = np.meshgrid(np.arange(self.width), np.arange(self.height))
        rays = np.stack([(u - cx) / f, (v - cy) / f, np.ones_like(u, dtype=float)], axis=-1)
        return rays / np.linalg.norm(rays, axis=-1, keepdims=True)


@dataclass(frozen=True)
class SensorHoles:
    """Where a real depth camera returns no depth: NaN pixels.

    Attributes
    ----------
    dropout : float
        Share of pixels lost at random (speckle, low reflectance).
    grazing_deg : float
        Pixels whose ray meets the surface more than this far from its normal are lost.
    shadow : float
        A pixel whose 4-neighbour is nearer by more than this (m) is lost: the shadow a
        projector-camera pair leaves beside a foreground edge (:class:`FlyingPixels` returns
        some of them between the two surfaces instead).
    """

    dropout: float = 0.01
    grazing_deg: float = 80.0
    shadow: float = 0.02

    def lost(self, depth: np.ndarray, facing: np.ndarray, rng: np.random.Generator
             ) -> np.ndarray:
        """Pixels (height, width) lost, given each pixel's depth (inf where nothing is hit)
        and the cosine between its ray and the surface normal."""
        lost = rng.random(depth.shape) < self.dropout
        lost |= np.abs(facing) < np.cos(np.radians(self.grazing_deg))
        finite = np.where(np.isfinite(depth), depth, np.inf)
        nearer = np.zeros(depth.shape, dtype=bool)
        for axis in (0, 1):
            for shift in (1, -1):
                neighbour = np.roll(finite, shift, axis=axis)
                nearer |= neighbour < finite - self.shadow
        return lost | nearer


def _shifted(image: np.ndarray, rows: int, columns: int, fill) -> np.ndarray:
    """``image`` moved so that entry (i, j) holds image[i + rows, j + columns]; ``fill``
    outside."""
    height, width = image.shape[:2]
    out = np.full_like(image, fill)
    out[max(-rows, 0):height - max(rows, 0), max(-columns, 0):width - max(columns, 0)] = \
        image[max(rows, 0):height + min(rows, 0), max(columns, 0):width + min(columns, 0)]
    return out


@dataclass(frozen=True)
class FlyingPixels:
    """Points a depth camera returns between foreground and background at a depth edge: a
    pixel whose footprint straddles the edge mixes both depths (time-of-flight), or its
    stereo match or structured-light code slides off the edge.

    A pixel beside a depth edge (a 4-neighbour nearer or farther by more than ``jump``) flies
    with probability ``share``: its depth is moved a uniform fraction of the way towards that
    neighbour's (the one across the largest jump), and it is returned even where
    :class:`SensorHoles` would lose it in the edge's shadow.

    Attributes
    ----------
    share : float
        Probability that a pixel beside a depth edge flies. Range [0, 1].
    jump : float
        Depth step (m) between 4-neighbours that makes a depth edge.
    """

    share: float = 0.5
    jump: float = 0.02

    def __post_init__(self):
        if not 0.0 <= self.share <= 1.0:
            raise ValueError(f'flying-pixel share must be in [0, 1], got {self.share}')
        if not self.jump > 0:
            raise ValueError(f'flying-pixel jump must be positive, got {self.jump}')

    def fly(self, depth: np.ndarray, rng: np.random.Generator):
        """Flying pixels of a depth image (height, width; inf where nothing is hit).

        Returns
        -------
        depth : ndarray, shape (height, width)
            The depths with the flying pixels moved.
        flying : ndarray of bool, shape (height, width)
        across : ndarray of int, shape (height, width, 2)
            (row, column) of the neighbour across each pixel's largest jump.
        """
        height, width = depth.shape
        rows, columns = np.meshgrid(np.arange(height), np.arange(width), indexing='ij')
        largest = np.zeros(depth.shape)
        across = np.stack([rows, columns], axis=-1)
        for step in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            neighbour = _shifted(depth, *step, np.inf)
            with np.errstate(invalid='ignore'):  # inf - inf where both rays miss
                jump = np.abs(neighbour - depth)
            jump = np.where(np.isfinite(jump), jump, 0.0)
            wider = jump > largest
            largest = np.where(wider, jump, largest)
            across[wider] = np.stack([rows, columns], axis=-1)[wider] + step
        flying = (largest > self.jump) & (rng.random(depth.shape) < self.share)
        other = np.where(flying, depth[across[..., 0], across[..., 1]], depth)
        with np.errstate(invalid='ignore'):  # inf - inf where the ray missed
            moved = depth + rng.random(depth.shape) * np.where(flying, other - depth, 0.0)
        return moved, flying, across


@dataclass(frozen=True, eq=False)
class DepthView:
    """One organised depth image turned into points.

    Attributes
    ----------
    points : ndarray, shape (height, width, 3)
        Hit points in the object frame; NaN where the ray missed.
    normals : ndarray, shape (height, width, 3)
        Unit surface normals facing the camera, object frame; NaN where the ray missed.
    camera_position : ndarray, shape (3,)
        Optical centre in the object frame.
    camera_rotation : ndarray, shape (3, 3)
        Columns are the optical frame's x, y, z axes in the object frame.
    hits : ndarray of int, shape (height, width), optional
        Which mesh each pixel saw: 0 the object, k the k-th of the sensor's surroundings, -1
        nothing (or lost). A flying pixel counts as the nearer of the two surfaces it lies
        between (a segmentation of the image keeps it with that object).
    flying : ndarray of bool, shape (height, width), optional
        Pixels that are flying pixels (:class:`FlyingPixels`), not on any surface.
    """

    points: np.ndarray
    normals: np.ndarray
    camera_position: np.ndarray
    camera_rotation: np.ndarray
    hits: np.ndarray | None = None
    flying: np.ndarray | None = None

    @property
    def valid(self) -> np.ndarray:
        """Pixels that hit the object, shape (height, width)."""
        return np.all(np.isfinite(self.points), axis=-1)

    def points_optical(self) -> np.ndarray:
        """The organised points in the camera's optical frame, shape (height, width, 3)."""
        return (self.points - self.camera_position) @ self.camera_rotation

    def cloud(self, frame_id: str = 'object') -> PointCloud:
        """The valid pixels as a cloud in the object frame, the camera as its viewpoint."""
        mask = self.valid
        return PointCloud(self.points[mask], self.normals[mask], viewpoint=self.camera_position,
                          frame_id=frame_id, view_axis=self.camera_rotation[:, 2],
                          pixels=np.argwhere(mask), image_shape=mask.shape)

    def optical_cloud(self, frame_id: str = 'camera_depth_optical') -> PointCloud:
        """The valid pixels as a robot's camera gives them: in the optical frame (origin at the
        sensor, z forward), without normals, with their pixels."""
        mask = self.valid
        return PointCloud(self.points_optical()[mask], viewpoint=np.zeros(3),
                          frame_id=frame_id, view_axis=np.array([0.0, 0.0, 1.0]),
                          pixels=np.argwhere(mask), image_shape=mask.shape)


def look_at_rotation(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """Optical-frame axes (columns x right, y down, z forward) of a camera at ``eye`` looking at
    ``target``, shape (3, 3)."""
    forward = np.asarray(target, float) - np.asarray(eye, float)
    forward /= np.linalg.norm(forward)
    up = np.asarray(up, float)
    if abs(forward @ up) > 0.99:  # looking straight up or down: any other up will do
        up = np.array([0.0, 1.0, 0.0])
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    return np.column_stack([right, down, forward])


def view_direction(azimuth_deg: float, elevation_deg: float) -> np.ndarray:
    """Unit direction (3,), object frame, from the object towards a camera at ``azimuth_deg``
    (from +x towards +y about the vertical z) and ``elevation_deg`` above the horizontal.
    :data:`DEFAULT_VIEW_DIRECTION` is about (-51, 25)."""
    azimuth, elevation = np.radians(azimuth_deg), np.radians(elevation_deg)
    return np.array([np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth),
                     np.sin(elevation)])


def circling_directions(views: int, elevation_deg: float = 30.0) -> np.ndarray:
    """``views`` unit directions (object towards camera), shape (views, 3), evenly around the
    vertical axis at ``elevation_deg``, the first at azimuth 0."""
    return np.array([view_direction(360.0 * k / max(views, 1), elevation_deg)
                     for k in range(views)]).reshape(-1, 3)


def view_directions(count: int) -> np.ndarray:
    """``count`` unit directions spread evenly over the sphere (Fibonacci lattice), (count, 3)."""
    k = np.arange(count) + 0.5
    z = 1 - 2 * k / count
    azimuth = np.pi * (1 + 5 ** 0.5) * k
    r = np.sqrt(1 - z ** 2)
    return np.column_stack([r * np.cos(azimuth), r * np.sin(azimuth), z])


class VirtualDepthSensor:
    """Ray-cast depth views of one mesh.

    Parameters
    ----------
    mesh : TriangleMesh
        The object, in its own frame.
    camera : DepthCamera
        Intrinsics and the distance from the object's centre.
    surroundings : sequence of TriangleMesh
        Other meshes the sensor sees (a table), in the object's frame.
    holes : SensorHoles, optional
        Pixels lost as a real sensor loses them; none by default.
    look_at : array-like, shape (3,), optional
        The point the camera looks at (object frame); the middle of the object's bounding box
        by default (a scene of several objects looks at their middle).
    """

    def __init__(self, mesh: TriangleMesh, camera: DepthCamera = DepthCamera(),
                 surroundings=(), holes: SensorHoles | None = None, look_at=None):
        import open3d as o3d
        self.mesh = mesh
        self.camera = camera
        self.holes = holes
        self._scene = o3d.t.geometry.RaycastingScene()
        self._geometry = {}
        for index, part in enumerate([mesh, *surroundings]):
            identifier = self._scene.add_triangles(
                o3d.core.Tensor(part.vertices.astype(np.float32)),
                o3d.core.Tensor(part.triangles.astype(np.uint32)))
            self._geometry[int(identifier)] = index
        self._target = (0.5 * (mesh.vertices.min(axis=0) + mesh.vertices.max(axis=0))
                        if look_at is None else np.asarray(look_at, dtype=float))
        self._rays_optical = camera.ray_directions_optical()

    def view(self, direction=DEFAULT_VIEW_DIRECTION, noise_std: float = 0.0,
             rng: np.random.Generator | None = None,
             flying_pixels: FlyingPixels | None = None) -> DepthView:
        """One view from ``direction`` (object frame, object towards camera), looking at the
        object's centre from ``camera.distance``.

        Parameters
        ----------
        direction : array-like, shape (3,)
        noise_std : float
            Standard deviation in metres of Gaussian noise along each viewing ray.
        rng : numpy.random.Generator, optional
            Needed for reproducible noise.
        flying_pixels : FlyingPixels, optional
            Flying pixels at depth edges; none by default.
        """
        import open3d as o3d
        if noise_std < 0 or not np.isfinite(noise_std):
            raise ValueError(f'noise_std must be a non-negative number, got {noise_std}')
        direction = np.asarray(direction, float)
        direction = direction / np.linalg.norm(direction)
        eye = self._target + self.camera.distance * direction
        rotation = look_at_rotation(eye, self._target)
        rays_world = self._rays_optical @ rotation.T
        origins = np.broadcast_to(eye, rays_world.shape)
        ray_tensor = o3d.core.Tensor(np.concatenate([origins, rays_world], axis=-1)
                                     .astype(np.float32))
        hits = self._scene.cast_rays(ray_tensor)
        depth = hits['t_hit'].numpy().astype(float)
        normals = hits['primitive_normals'].numpy().astype(float)
        missed = ~np.isfinite(depth)
        rng = np.random.default_rng() if rng is None else rng
        facing = np.einsum('hwk,hwk->hw', normals, rays_world)
        if self.holes is not None:
            missed |= self.holes.lost(depth, facing, rng)
        flying = np.zeros(depth.shape, dtype=bool)
        geometry = hits['geometry_ids'].numpy().astype(np.int64)
        if flying_pixels is not None:
            true_depth = depth
            depth, flying, across = flying_pixels.fly(depth, rng)
            missed &= ~flying
            nearer = flying & (true_depth[across[..., 0], across[..., 1]] < true_depth)
            geometry[nearer] = geometry[across[..., 0], across[..., 1]][nearer]
        if noise_std > 0:
            depth = depth + rng.normal(0.0, noise_std, size=depth.shape)
        points = eye + depth[..., None] * rays_world
        normals = np.where((facing > 0)[..., None], -normals, normals)
        normals[flying] = -rays_world[flying]  # on no surface: facing the camera
        points[missed] = np.nan
        normals[missed] = np.nan
        which = np.full(max(self._geometry) + 2, -1)
        which[list(self._geometry)] = list(self._geometry.values())
        seen = which[np.clip(geometry, 0, len(which) - 1)]  # a miss is open3d's invalid id
        seen[missed] = -1
        return DepthView(points, normals, eye, rotation, seen, flying)

    def partial_cloud(self, direction=DEFAULT_VIEW_DIRECTION, noise_std: float = 0.0,
                      rng: np.random.Generator | None = None, voxel: float | None = 0.002,
                      frame_id: str = 'object') -> PointCloud:
        """A single-view cloud, thinned to one point per ``voxel`` (None keeps every pixel)."""
        cloud = self.view(direction, noise_std, rng).cloud(frame_id)
        return cloud if voxel is None else voxel_downsample(cloud, voxel)

    def full_cloud(self, views: int = 14, noise_std: float = 0.0,
                   rng: np.random.Generator | None = None, voxel: float = 0.002,
                   frame_id: str = 'object') -> PointCloud:
        """Views from ``views`` directions around the object merged into one cloud, thinned to
        one point per ``voxel`` metres; it has no viewpoint (the normals come from the mesh)."""
        parts = [self.view(d, noise_std, rng).cloud(frame_id) for d in view_directions(views)]
        merged = PointCloud(np.vstack([p.points for p in parts]),
                            np.vstack([p.normals for p in parts]), frame_id=frame_id)
        return voxel_downsample(merged, voxel)


def scan_object(mesh: TriangleMesh, partial: bool = False, noise_std: float = 0.0,
                rng: np.random.Generator | None = None, frame_id: str = 'object',
                view=None) -> PointCloud:
    """The cloud the planner sees of ``mesh``: a merged full scan, or one view from ``view``
    (direction (3,), object towards camera; default :data:`DEFAULT_VIEW_DIRECTION`) when
    ``partial``, with optional noise (metres, along the rays)."""
    sensor = VirtualDepthSensor(mesh)
    if partial:
        direction = DEFAULT_VIEW_DIRECTION if view is None else view
        return sensor.partial_cloud(direction, noise_std=noise_std, rng=rng,
                                    frame_id=frame_id)
    if view is not None:
        raise ValueError('a view direction applies to a partial (single-view) scan')
    return sensor.full_cloud(noise_std=noise_std, rng=rng, frame_id=frame_id)
