"""sensor_msgs/PointCloud2 <-> numpy, validated (there is no sensor_msgs_py in this install).

Reading never touches the message's buffer: rows are sliced out of a read-only view of
``data`` (so ``row_step`` padding is skipped and bytes past ``height * row_step`` are never
read) and decoded with an explicitly byte-ordered numpy dtype. Every structural defect of
``docs/robustness.md`` is a :class:`CloudFormatError` naming what is wrong, raised before
anything is allocated from the message's claimed sizes.

The functions take any object with the PointCloud2 attributes (``header``, ``height``,
``width``, ``fields``, ``is_bigendian``, ``point_step``, ``row_step``, ``data``,
``is_dense``), so they work on rclpy messages and on ``rosbags`` messages alike; only
:func:`to_ros_message` imports the ROS message types.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fingertip_grasp_ros.core.geometry.cloud import PointCloud
from fingertip_grasp_ros.core.geometry.finite_points import finite_points

#: PointField datatype codes (sensor_msgs/msg/PointField) and their numpy types.
DATATYPES = {1: 'i1', 2: 'u1', 3: 'i2', 4: 'u2', 5: 'i4', 6: 'u4', 7: 'f4', 8: 'f8'}
FLOAT32 = 7
_NORMAL_FIELDS = ('normal_x', 'normal_y', 'normal_z')


class CloudFormatError(ValueError):
    """A PointCloud2 message that cannot be read; the message says why."""


@dataclass(frozen=True)
class CloudArrays:
    """The finite points of a cloud message.

    Attributes
    ----------
    points : ndarray, shape (N, 3)
        Finite x, y, z in the message's frame, float64, row-major order (organised clouds
        are flattened row by row, NaN/Inf points dropped).
    normals : ndarray, shape (N, 3) or None
        From ``normal_x/y/z`` when the message has them (points with a non-finite or zero
        normal are dropped too).
    total : int
        ``height * width``: points in the message before dropping.
    index : ndarray of int, shape (N,)
        Each kept point's position in the message (row-major: ``row * width + column``).
    """

    points: np.ndarray
    normals: np.ndarray | None
    total: int
    index: np.ndarray | None = None

    @property
    def dropped(self) -> int:
        """Points of the message left out for a NaN/Inf value (or a bad normal)."""
        return self.total - len(self.points)


def _field_dtype(fields, point_step: int, big_endian: bool) -> np.dtype:
    names, formats, offsets = [], [], []
    order = '>' if big_endian else '<'
    for field in fields:
        name = str(field.name)
        if name in names:
            raise CloudFormatError(f'duplicate field name {name!r}')
        if int(field.datatype) not in DATATYPES:
            raise CloudFormatError(f'field {name!r} has unknown datatype {field.datatype}')
        count = int(field.count)
        base = np.dtype(order + DATATYPES[int(field.datatype)])
        if count < 1:
            if name in ('x', 'y', 'z') + _NORMAL_FIELDS:
                raise CloudFormatError(f'field {name!r} has count {count}')
            continue  # an empty field we do not read
        end = int(field.offset) + base.itemsize * count
        if int(field.offset) < 0 or end > point_step:
            raise CloudFormatError(f'field {name!r} (offset {field.offset}, {count} x '
                                   f'{base.itemsize} bytes) runs past point_step {point_step}')
        names.append(name)
        formats.append(base if count == 1 else (base, (count,)))
        offsets.append(int(field.offset))
    return np.dtype({'names': names, 'formats': formats, 'offsets': offsets,
                     'itemsize': point_step})


def from_pointcloud2(message, max_points: int = 5_000_000) -> CloudArrays:
    """Decode a PointCloud2 message.

    Parameters
    ----------
    message : sensor_msgs/msg/PointCloud2 (or anything with its attributes)
    max_points : int
        Clouds claiming more points (``height * width``) are rejected before anything is
        allocated.

    Raises
    ------
    CloudFormatError
        For each structural defect (see the module docstring), and for a cloud with fewer
        finite points than
        :data:`~fingertip_grasp_ros.core.geometry.finite_points.MIN_CLOUD_POINTS`
        (:func:`~fingertip_grasp_ros.core.geometry.finite_points.finite_points`, the rule files
        obey too: non-finite points are dropped, not refused).
    """
    height, width = int(message.height), int(message.width)
    point_step, row_step = int(message.point_step), int(message.row_step)
    if height < 0 or width < 0:
        raise CloudFormatError(f'negative size {height} x {width}')
    total = height * width  # Python ints: no overflow, whatever the message claims
    if total == 0:
        raise CloudFormatError('empty cloud (height * width = 0)')
    if total > max_points:
        raise CloudFormatError(f'cloud of {height} x {width} = {total} points exceeds '
                               f'max_points {max_points}')
    if point_step <= 0:
        raise CloudFormatError(f'point_step is {point_step}')
    if row_step < width * point_step:
        raise CloudFormatError(f'row_step {row_step} is less than width * point_step = '
                               f'{width * point_step}')
    data = message.data
    size = len(data)
    if size < height * row_step:
        raise CloudFormatError(f'data has {size} bytes, height * row_step needs '
                               f'{height * row_step}')
    fields = list(message.fields)
    names = [str(f.name) for f in fields]
    missing = [axis for axis in ('x', 'y', 'z') if axis not in names]
    if missing:
        raise CloudFormatError(f'no {"/".join(missing)} field (fields: {names or "none"})')
    dtype = _field_dtype(fields, point_step, bool(message.is_bigendian))

    raw = np.frombuffer(memoryview(data).cast('B') if not isinstance(data, np.ndarray)
                        else data.view(np.uint8).reshape(-1), dtype=np.uint8,
                        count=height * row_step)
    rows = raw.reshape(height, row_step)[:, :width * point_step]
    records = np.ascontiguousarray(rows).view(dtype).reshape(total)

    def column(name):
        values = records[name]
        return (values[:, 0] if values.ndim > 1 else values).astype(np.float64)

    points = np.column_stack([column('x'), column('y'), column('z')])
    normals = None
    if all(name in names for name in _NORMAL_FIELDS):
        normals = np.column_stack([column(name) for name in _NORMAL_FIELDS])
    try:
        finite = finite_points(points, normals)
    except ValueError as error:
        raise CloudFormatError(str(error)) from None
    normals = finite.normals
    if normals is not None:
        normals = normals / np.linalg.norm(normals, axis=1)[:, None]
    return CloudArrays(finite.points, normals, total, finite.index)


def is_optical_frame(frame_id: str) -> bool:
    """Whether ``frame_id`` names a camera's optical frame (REP 103: ``..._optical`` or
    ``..._optical_frame``; z forward, origin at the sensor)."""
    return frame_id.endswith('_optical') or frame_id.endswith('_optical_frame')


def to_point_cloud(message, max_points: int = 5_000_000, viewpoint=None) -> PointCloud:
    """A validated :class:`PointCloud` in the message's frame.

    Normals come from the message's ``normal_x/y/z`` fields when it has them. Otherwise the
    cloud's viewpoint orients the estimated normals: ``viewpoint`` (3,) when given (the
    sensor's origin in the cloud's frame), else the frame's origin for an optical frame (the
    sensor itself, looking along z), else none. An organised cloud keeps each point's pixel.

    Raises
    ------
    ValueError
        A :class:`CloudFormatError` for an empty ``frame_id`` or a structural defect, or the
        PointCloud's own ValueError (extent, non-finite values).
    """
    if not message.header.frame_id:
        raise CloudFormatError('empty frame_id')
    arrays = from_pointcloud2(message, max_points)
    frame = message.header.frame_id
    optical = is_optical_frame(frame)
    if viewpoint is None and optical:
        viewpoint = np.zeros(3)
    width = int(message.width)
    organised = int(message.height) > 1
    return PointCloud(arrays.points, arrays.normals,
                      viewpoint=None if arrays.normals is not None else viewpoint,
                      frame_id=frame, view_axis=(0.0, 0.0, 1.0) if optical else None,
                      pixels=(np.column_stack([arrays.index // width, arrays.index % width])
                              if organised else None),
                      image_shape=(int(message.height), width) if organised else None)


@dataclass(frozen=True)
class PackedCloud:
    """The wire form of a cloud, independent of any message library."""

    height: int
    width: int
    fields: list  # of (name, offset, datatype, count)
    is_bigendian: bool
    point_step: int
    row_step: int
    data: bytes
    is_dense: bool


def pack_cloud(points, normals=None, *, organized_shape=None, big_endian: bool = False,
               row_padding: int = 0) -> PackedCloud:
    """Lay out points (and normals) as PointCloud2 FLOAT32 fields.

    Parameters
    ----------
    points : array-like, shape (N, 3)
        May contain NaN (holes of an organised cloud).
    normals : array-like, shape (N, 3), optional
    organized_shape : (height, width), optional
        ``height * width == N``; default (1, N).
    big_endian : bool
    row_padding : int
        Extra bytes at the end of each row (``row_step > width * point_step``).
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    columns = [points]
    names = ['x', 'y', 'z']
    if normals is not None:
        columns.append(np.asarray(normals, dtype=np.float64).reshape(-1, 3))
        names += list(_NORMAL_FIELDS)
    height, width = organized_shape or (1, len(points))
    if height * width != len(points):
        raise ValueError(f'organized_shape {height} x {width} does not hold {len(points)} '
                         'points')
    values = np.hstack(columns).astype('>f4' if big_endian else '<f4')
    point_step = 4 * len(names)
    rows = values.reshape(height, width * len(names)).view(np.uint8)
    if row_padding:
        rows = np.hstack([rows, np.zeros((height, row_padding), np.uint8)])
    fields = [(name, 4 * i, FLOAT32, 1) for i, name in enumerate(names)]
    return PackedCloud(height, width, fields, big_endian, point_step,
                       width * point_step + row_padding, rows.tobytes(),
                       bool(np.all(np.isfinite(points))))


def to_ros_message(packed: PackedCloud, frame_id: str, stamp=None):
    """A ``sensor_msgs.msg.PointCloud2`` of ``packed`` (rclpy message types)."""
    from sensor_msgs.msg import PointCloud2, PointField
    message = PointCloud2()
    message.header.frame_id = frame_id
    if stamp is not None:
        message.header.stamp = stamp
    message.height, message.width = packed.height, packed.width
    message.fields = [PointField(name=n, offset=o, datatype=d, count=c)
                      for n, o, d, c in packed.fields]
    message.is_bigendian = packed.is_bigendian
    message.point_step, message.row_step = packed.point_step, packed.row_step
    message.data = packed.data
    message.is_dense = packed.is_dense
    return message
