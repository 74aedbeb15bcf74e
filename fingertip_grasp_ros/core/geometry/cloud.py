"""PointCloud: the planner's input, validated once at the boundary.

Every cloud is in one frame (``frame_id``); points are metres, normals are unit vectors that
point out of the object (towards the sensor for a single view). A cloud may be a whole scene
(a depth frame with the table and other things in it) or one object;
:mod:`~fingertip_grasp_ros.core.perception.scene` finds the object in a scene.
"""
from __future__ import annotations

import logging
import os
from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial import cKDTree

from fingertip_grasp_ros.core.geometry.columns import column_max, column_min
from fingertip_grasp_ros.core.geometry.finite_points import finite_points

_log = logging.getLogger(__name__)

#: An object whose largest bounding-box side is outside this range cannot be one a Barrett
#: hand grasps (metres).
MIN_OBJECT_EXTENT = 0.01
MAX_OBJECT_EXTENT = 2.0
#: A cloud (a scene: a depth frame sees the table and what is behind it) larger than this is
#: no depth camera's view of a workspace: absurd coordinates or the wrong units (metres).
MAX_SCENE_EXTENT = 20.0

POINT_CLOUD_SUFFIXES = ('.ply', '.pcd', '.xyz', '.xyzn', '.xyzrgb', '.pts')
MESH_SUFFIXES = ('.obj', '.stl', '.off', '.gltf', '.glb')
def _as_points(points, name: str) -> np.ndarray:
    array = np.asarray(points, dtype=float)
    if array.ndim != 2 or array.shape[1] != 3:
        raise ValueError(f'{name} must have shape (N, 3), got {array.shape}')
    if array.shape[0] == 0:
        raise ValueError(f'{name} is empty: the cloud has no points')
    if not np.all(np.isfinite(array)):
        bad = int(np.count_nonzero(~np.all(np.isfinite(array), axis=1)))
        raise ValueError(f'{name} has {bad} non-finite rows (NaN or Inf); remove them first')
    return np.ascontiguousarray(array)


@dataclass(frozen=True, eq=False)
class PointCloud:
    """An object's point cloud in one frame.

    Parameters
    ----------
    points : array-like, shape (N, 3)
        Positions in metres, in ``frame_id``.
    normals : array-like, shape (N, 3), optional
        Unit surface normals pointing out of the object. Rows are normalised on construction.
    viewpoint : array-like, shape (3,), optional
        The sensor origin in ``frame_id`` for a single view, used to orient normals.
    frame_id : str
        Name of the frame the coordinates are given in.
    view_axis : array-like, shape (3,), optional
        The sensor's optical axis (unit, in ``frame_id``): z of an optical frame. With the
        viewpoint it says which object the camera looks at.
    pixels : array-like of int, shape (N, 2), optional
        (row, column) of each point in the organised image it came from.
    image_shape : (int, int), optional
        (height, width) of that image.
    observed : array-like of bool, shape (N,), optional
        Whether each point was seen by a sensor (True) or inferred by shape completion
        (False); all observed when absent.
    up : array-like, shape (3,), optional
        Where up is (away from what the object rests on), in ``frame_id``; stored unit. Without
        it and without a table in the cloud, a single view's up is estimated
        (:mod:`~fingertip_grasp_ros.core.perception.support`).

    Raises
    ------
    ValueError
        For an empty cloud, a wrong shape, non-finite values, zero-length normals, or an extent
        below MIN_OBJECT_EXTENT or above MAX_SCENE_EXTENT.
    """

    points: np.ndarray
    normals: np.ndarray | None = None
    viewpoint: np.ndarray | None = None
    frame_id: str = 'object'
    view_axis: np.ndarray | None = None
    pixels: np.ndarray | None = None
    image_shape: tuple | None = None
    observed: np.ndarray | None = None
    up: np.ndarray | None = None

    def __post_init__(self):
        points = _as_points(self.points, 'points')
        extent = float(np.max(column_max(points) - column_min(points)))
        if not MIN_OBJECT_EXTENT <= extent <= MAX_SCENE_EXTENT:
            raise ValueError(
                f'cloud extent {extent:.4g} m is outside [{MIN_OBJECT_EXTENT}, '
                f'{MAX_SCENE_EXTENT}] m: no object or scene a Barrett hand works in '
                '(are the units metres?)')
        object.__setattr__(self, 'points', points)
        if self.normals is not None:
            normals = _as_points(self.normals, 'normals')
            if normals.shape != points.shape:
                raise ValueError(
                    f'normals shape {normals.shape} does not match points shape {points.shape}')
            length = np.linalg.norm(normals, axis=1)
            if np.any(length < 1e-9):
                raise ValueError(f'{int(np.sum(length < 1e-9))} normals have zero length')
            object.__setattr__(self, 'normals', normals / length[:, None])
        if self.viewpoint is not None:
            viewpoint = np.asarray(self.viewpoint, dtype=float).reshape(-1)
            if viewpoint.shape != (3,) or not np.all(np.isfinite(viewpoint)):
                raise ValueError(f'viewpoint must be 3 finite numbers, got {self.viewpoint!r}')
            object.__setattr__(self, 'viewpoint', viewpoint)
        if self.view_axis is not None:
            axis = np.asarray(self.view_axis, dtype=float).reshape(-1)
            length = np.linalg.norm(axis) if axis.shape == (3,) else 0.0
            if not (np.isfinite(length) and length > 1e-9):
                raise ValueError(f'view_axis must be 3 finite numbers, not all zero, got '
                                 f'{self.view_axis!r}')
            object.__setattr__(self, 'view_axis', axis / length)
        if self.up is not None:
            up = np.asarray(self.up, dtype=float).reshape(-1)
            length = np.linalg.norm(up) if up.shape == (3,) else 0.0
            if not (np.isfinite(length) and length > 1e-9):
                raise ValueError(f'up must be 3 finite numbers, not all zero, got {self.up!r}')
            object.__setattr__(self, 'up', up / length)
        if self.pixels is not None:
            pixels = np.asarray(self.pixels)
            if pixels.shape != (points.shape[0], 2) or not np.issubdtype(pixels.dtype,
                                                                          np.integer):
                raise ValueError(f'pixels must be integers of shape ({points.shape[0]}, 2), '
                                 f'got {pixels.dtype} {pixels.shape}')
            if self.image_shape is None or len(self.image_shape) != 2:
                raise ValueError('pixels need the image_shape (height, width) they index')
            height, width = (int(v) for v in self.image_shape)
            if np.any(pixels < 0) or np.any(pixels >= (height, width)):
                raise ValueError(f'pixels outside the {height} x {width} image')
            object.__setattr__(self, 'pixels', pixels)
            object.__setattr__(self, 'image_shape', (height, width))
        if self.observed is not None:
            observed = np.asarray(self.observed)
            if observed.shape != (points.shape[0],) or observed.dtype != bool:
                raise ValueError(f'observed must be booleans of shape ({points.shape[0]},), '
                                 f'got {observed.dtype} {observed.shape}')
            object.__setattr__(self, 'observed', observed)
        if not isinstance(self.frame_id, str):
            raise ValueError(f'frame_id must be a string, got {type(self.frame_id).__name__}')

    def __len__(self) -> int:
        return self.points.shape[0]

    @property
    def has_normals(self) -> bool:
        return self.normals is not None

    @property
    def centroid(self) -> np.ndarray:
        """The centre of mass the method assumes: the mean of the points, shape (3,)."""
        return self.points.mean(axis=0)

    @property
    def extent(self) -> np.ndarray:
        """Axis-aligned bounding-box side lengths in metres, shape (3,)."""
        return column_max(self.points) - column_min(self.points)

    def with_normals(self, normals) -> PointCloud:
        return replace(self, normals=normals)

    def transformed(self, rotation, translation, *, frame_id: str) -> PointCloud:
        """The same cloud seen from ``frame_id``: every point ``rotation @ p + translation``.

        Normals, the view axis and up turn with ``rotation``, the viewpoint moves with the points;
        pixels, the image shape and the observed flags stay as they are (they name where a
        point came from, not where it is).

        Parameters
        ----------
        rotation : array-like, shape (3, 3)
            Rotation from this cloud's frame to ``frame_id``.
        translation : array-like, shape (3,)
            This frame's origin in ``frame_id``, metres.
        frame_id : str
            The frame the new coordinates are in.

        Raises
        ------
        ValueError
            For a rotation that is not a proper rotation matrix or a non-finite translation.
        """
        rotation = np.asarray(rotation, dtype=float)
        translation = np.asarray(translation, dtype=float).reshape(-1)
        if rotation.shape != (3, 3) or not np.all(np.isfinite(rotation)) or not np.allclose(
                rotation @ rotation.T, np.eye(3), atol=1e-6) or np.linalg.det(rotation) < 0:
            raise ValueError(f'rotation must be a proper 3 x 3 rotation matrix, got {rotation}')
        if translation.shape != (3,) or not np.all(np.isfinite(translation)):
            raise ValueError(f'translation must be 3 finite numbers, got {translation}')
        return replace(
            self, points=self.points @ rotation.T + translation,
            normals=None if self.normals is None else self.normals @ rotation.T,
            viewpoint=None if self.viewpoint is None else rotation @ self.viewpoint + translation,
            view_axis=None if self.view_axis is None else rotation @ self.view_axis,
            up=None if self.up is None else rotation @ self.up, frame_id=frame_id)

    def subset(self, index) -> PointCloud:
        """The cloud restricted to ``index`` (boolean mask or integer indices)."""
        normals = None if self.normals is None else self.normals[index]
        pixels = None if self.pixels is None else self.pixels[index]
        observed = None if self.observed is None else self.observed[index]
        return replace(self, points=self.points[index], normals=normals, pixels=pixels,
                       observed=observed)

    @property
    def observed_mask(self) -> np.ndarray:
        """Whether each point was seen, shape (N,) (all True without completion)."""
        return np.ones(len(self), dtype=bool) if self.observed is None else self.observed


def to_open3d(cloud: PointCloud):
    """An ``open3d.geometry.PointCloud`` with the same points (and normals)."""
    import open3d as o3d
    o3d_cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(cloud.points))
    if cloud.normals is not None:
        o3d_cloud.normals = o3d.utility.Vector3dVector(cloud.normals)
    return o3d_cloud


def estimate_normals(cloud: PointCloud, radius: float, max_neighbours: int = 30) -> PointCloud:
    """Estimate unit normals by local plane fits (open3d) and orient them.

    Parameters
    ----------
    cloud : PointCloud
        The cloud; existing normals are replaced.
    radius : float
        Neighbourhood radius in metres; tie it to the fingertip size (the planner uses half the
        fingertip radius) so the normal describes what a pad would touch.
    max_neighbours : int
        Upper bound on the neighbours of one fit.

    Returns
    -------
    PointCloud
        With normals pointing towards ``cloud.viewpoint`` when it is known (a single view),
        otherwise made consistent over the surface (open3d's tangent-plane propagation) and
        turned outward (away from the centroid for the majority of points).
    """
    import open3d as o3d
    if not radius > 0:
        raise ValueError(f'normal estimation radius must be positive, got {radius}')
    o3d_cloud = to_open3d(replace(cloud, normals=None))
    o3d_cloud.estimate_normals(
        o3d.geometry.KDTreeSearchParamHybrid(radius=float(radius), max_nn=int(max_neighbours)))
    if cloud.viewpoint is not None:
        o3d_cloud.orient_normals_towards_camera_location(cloud.viewpoint)
        normals = np.asarray(o3d_cloud.normals)
    else:
        try:
            o3d_cloud.orient_normals_consistent_tangent_plane(min(15, len(cloud) - 1))
        except RuntimeError:
            # qhull cannot triangulate a flat (or otherwise degenerate) cloud: there the
            # cloud's own least-variance axis is the consistent choice.
            _, _, axes = np.linalg.svd(cloud.points - cloud.centroid, full_matrices=False)
            o3d_cloud.orient_normals_to_align_with_direction(axes[-1])
        normals = np.asarray(o3d_cloud.normals)
        outward = np.einsum('ij,ij->i', normals, cloud.points - cloud.centroid)
        if np.count_nonzero(outward > 0) < np.count_nonzero(outward < 0):
            normals = -normals
    # A degenerate neighbourhood (an isolated point) gives a zero normal: fall back to the
    # direction away from the centroid so every row stays a unit vector.
    length = np.linalg.norm(normals, axis=1)
    degenerate = length < 1e-9
    if np.any(degenerate):
        away = cloud.points[degenerate] - cloud.centroid
        away[np.linalg.norm(away, axis=1) < 1e-12] = (0.0, 0.0, 1.0)
        normals[degenerate] = away
    return cloud.with_normals(normals)


def _voxel_keys(points: np.ndarray, voxel: float) -> np.ndarray:
    """One int64 per point naming its voxel, in the lexicographic order of the voxel indices
    (sorting 1-D keys is several times faster than np.unique over rows)."""
    index = np.floor((points - column_min(points)) / voxel).astype(np.int64)
    span = column_max(index) + 1
    if float(span[0]) * float(span[1]) * float(span[2]) >= 2.0 ** 62:
        # too many voxels for one int64 (kilometres at millimetres): rank the rows instead
        return np.unique(index, axis=0, return_inverse=True)[1].reshape(-1)
    return (index[:, 0] * span[1] + index[:, 1]) * span[2] + index[:, 2]


def in_box(points: np.ndarray, low, high) -> np.ndarray:
    """Indices (k,) of the points (n, 3) inside the axis-aligned box [low, high] (3,), (3,):
    one axis at a time on the points still in, cheaper than one mask over the whole array."""
    index = np.arange(len(points))
    for axis in range(3):
        values = points[index, axis]
        index = index[(values >= low[axis]) & (values <= high[axis])]
    return index


def median_spacing(points: np.ndarray, tree: cKDTree | None = None) -> float:
    """Median nearest-neighbour distance of ``points`` (n, 3), metres; 0 for fewer than 2.
    ``tree``, a cKDTree of ``points`` the caller already has, saves building one."""
    if points.shape[0] < 2:
        return 0.0
    distance, _ = (cKDTree(points) if tree is None else tree).query(points, k=2)
    return float(np.median(distance[:, 1]))


def voxel_downsample(cloud: PointCloud, voxel: float) -> PointCloud:
    """One point per occupied voxel (and, with normals, per side of the surface): the point
    closest to the voxel's mean.

    Keeping a real point (not the mean) keeps points on the surface and keeps their normals.
    With normals, a voxel's points whose normals face away from the normal of the voxel's
    first point form a second group, so the two faces of a part thinner than a voxel (a
    plate, a mug's wall) both survive.

    Parameters
    ----------
    cloud : PointCloud
    voxel : float
        Voxel side in metres.
    """
    if not voxel > 0:
        raise ValueError(f'voxel size must be positive, got {voxel}')
    keys = _voxel_keys(cloud.points, voxel)
    if cloud.normals is not None:
        _, first_in_voxel, voxel_of = np.unique(keys, return_index=True, return_inverse=True)
        reference = cloud.normals[first_in_voxel][voxel_of.reshape(-1)]
        back = np.einsum('ij,ij->i', cloud.normals, reference) < 0
        keys = 2 * voxel_of.reshape(-1) + back
    _, inverse, counts = np.unique(keys, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    means = np.column_stack([np.bincount(inverse, weights=cloud.points[:, axis],
                                         minlength=counts.size) for axis in range(3)])
    means /= counts[:, None]
    distance = np.linalg.norm(cloud.points - means[inverse], axis=1)
    order = np.lexsort((distance, inverse))
    first = np.ones(order.size, dtype=bool)
    first[1:] = inverse[order][1:] != inverse[order][:-1]
    return cloud.subset(np.sort(order[first]))


def load_cloud(path, *, mesh_samples: int = 30000, rng: np.random.Generator | None = None,
               frame_id: str = 'object', viewpoint='file') -> PointCloud:
    """Load a point cloud file, or a mesh file sampled to a cloud.

    Parameters
    ----------
    path : str or os.PathLike
        ``.ply`` (points, or a mesh when it has faces), ``.pcd``, ``.xyz``, ``.xyzn``,
        ``.pts``; or a mesh ``.obj``, ``.stl``, ``.off``, ``.gltf``, ``.glb``.
    mesh_samples : int
        Points sampled uniformly over a mesh's surface (with the face normals).
    rng : numpy.random.Generator, optional
        For sampling a mesh; a fresh generator when omitted.
    frame_id : str
        The frame the file's coordinates are in.
    viewpoint : 'file', None or array-like, shape (3,)
        Where the sensor was. 'file': a PCD's ``VIEWPOINT`` (its position, and its rotation's
        z as the optical axis); any other point file is a sensor's frame with the sensor at
        the origin (PCL's convention), unless its points surround the origin (then it is a
        merged scan); a mesh is a complete scan (no viewpoint). None: a merged scan. Three
        numbers: the sensor's position in ``frame_id``.

    Raises
    ------
    FileNotFoundError
        When the file does not exist.
    ValueError
        For an unknown suffix, a file open3d cannot read, or a cloud that fails validation.
    """
    import open3d as o3d

    from fingertip_grasp_ros.core.geometry.mesh import load_mesh, sample_surface

    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f'no such file: {path}')
    suffix = os.path.splitext(path)[1].lower()
    if suffix not in POINT_CLOUD_SUFFIXES + MESH_SUFFIXES:
        raise ValueError(
            f'{path}: unknown file type {suffix!r}; expected one of '
            f'{", ".join(POINT_CLOUD_SUFFIXES + MESH_SUFFIXES)}')
    if suffix in MESH_SUFFIXES or (suffix == '.ply' and _ply_has_faces(path)):
        mesh = load_mesh(path)
        points, normals = sample_surface(mesh, mesh_samples, rng=rng)
        given = None if isinstance(viewpoint, str) else viewpoint
        return PointCloud(points, normals, frame_id=frame_id, viewpoint=given)
    o3d_cloud = o3d.io.read_point_cloud(path, format='xyzn' if suffix == '.xyzn' else 'auto')
    points = np.asarray(o3d_cloud.points)
    if points.shape[0] == 0:
        raise ValueError(f'{path}: no points could be read')
    normals = np.asarray(o3d_cloud.normals) if o3d_cloud.has_normals() else None
    if normals is not None:
        with np.errstate(invalid='ignore'):
            zero = np.linalg.norm(normals, axis=1) < 1e-9
        if np.any(zero & np.all(np.isfinite(points), axis=1)):
            _log.warning('%s: some normals are zero; ignoring the file\'s normals', path)
            normals = None
    try:
        finite = finite_points(points, normals)
        if finite.dropped:
            _log.warning('%s: dropped %d of %d points with NaN or Inf values', path,
                         finite.dropped, points.shape[0])
        points, normals = finite.points, finite.normals
        view_axis = None
        if isinstance(viewpoint, str):
            if viewpoint != 'file':
                raise ValueError(f"viewpoint must be 'file', None or 3 numbers, got {viewpoint!r}")
            viewpoint, view_axis = (_pcd_viewpoint(path) if suffix == '.pcd'
                                    else (np.zeros(3), None))
            if np.all(points.min(axis=0) < viewpoint) and np.all(points.max(axis=0) > viewpoint):
                _log.info('%s: the points surround the sensor origin: taken as a merged scan',
                          path)
                viewpoint, view_axis = None, None
        return PointCloud(points, normals, frame_id=frame_id, viewpoint=viewpoint,
                          view_axis=view_axis)
    except ValueError as error:
        raise ValueError(f'{path}: {error}') from None


def _pcd_viewpoint(path: str) -> tuple[np.ndarray, np.ndarray | None]:
    """A PCD header's ``VIEWPOINT tx ty tz qw qx qy qz``: the sensor's position (3,) and its
    optical axis (the rotation's z, None for the identity); the origin when absent."""
    with open(path, 'rb') as pcd:
        header = pcd.read(4096).split(b'\nDATA')[0]
    for line in header.splitlines():
        fields = line.split()
        if fields[:1] == [b'VIEWPOINT']:
            try:
                values = np.array([float(v) for v in fields[1:8]])
            except ValueError:
                values = np.zeros(0)
            if values.shape != (7,) or not np.all(np.isfinite(values)):
                raise ValueError(f'{path}: VIEWPOINT must be 7 numbers, got '
                                 f'{line.decode(errors="replace")!r}')
            w, x, y, z = values[3:] / max(np.linalg.norm(values[3:]), 1e-12)
            axis = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])
            return values[:3], None if np.allclose(axis, (0, 0, 1)) else axis
    return np.zeros(3), None


def _ply_has_faces(path: str) -> bool:
    with open(path, 'rb') as ply:
        header = ply.read(4096).split(b'end_header')[0]
    for line in header.splitlines():
        fields = line.split()
        if len(fields) == 3 and fields[0] == b'element' and fields[1] == b'face':
            return int(fields[2]) > 0
    return False
