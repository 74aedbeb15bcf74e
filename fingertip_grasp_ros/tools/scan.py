"""``fingertip-grasp scan``: record virtual single-view scans of an object into a rosbag2."""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from fingertip_grasp_ros.ros.bag_writer import BagWriter
from fingertip_grasp_ros.ros.bags import CLOUD_TYPE, DEFAULT_FRAME, DEFAULT_TOPIC, stamp_message
from fingertip_grasp_ros.ros.pointcloud2 import pack_cloud, to_ros_message
from fingertip_grasp_ros.sim.scanner import VirtualDepthSensor, circling_directions


@dataclass
class ScanSummary:
    path: str
    views: int
    points: list = field(default_factory=list)  # valid points per view


def record_scan(mesh, path: str, views: int, *, noise_std: float = 0.0,
                storage: str = 'mcap', organized: bool = False, rate_hz: float = 20.0,
                start_ns: int | None = None, topic: str = DEFAULT_TOPIC,
                frame_id: str = DEFAULT_FRAME, object_frame: str | None = None,
                table: bool = False, rng: np.random.Generator | None = None,
                progress=None) -> ScanSummary:
    """Record ``views`` single-view clouds of ``mesh`` from a camera circling it.

    Each view is a ``sensor_msgs/msg/PointCloud2`` on ``topic`` in the camera's optical frame
    (``frame_id``: x right, y down, z forward), organised 640x480 with NaN holes when
    ``organized``, else its valid points only; stamps ``1 / rate_hz`` apart. ``/tf`` carries
    the camera pose in ``object_frame`` (``object``, or ``table`` on a table) at each stamp,
    so RViz or Foxglove can show the views together. With ``table`` the object stands on a
    table (:mod:`~fingertip_grasp_ros.sim.tabletop`) and the camera, 0.6 m away and 40
    degrees down, sees the table too, with the holes a real depth camera has.

    Raises
    ------
    ValueError
        For a bad argument or an existing output path.
    """
    if not 1 <= views <= 100000:
        raise ValueError(f'views must be at least 1, got {views}')
    if not (noise_std >= 0 and np.isfinite(noise_std)):
        raise ValueError(f'noise must be a non-negative number of metres, got {noise_std}')
    rng = np.random.default_rng() if rng is None else rng
    start_ns = time.time_ns() if start_ns is None else int(start_ns)
    step_ns = int(round(1e9 / rate_hz))
    if table:
        from fingertip_grasp_ros.sim.tabletop import (
            DEFAULT_AZIMUTH_DEG, DEFAULT_ELEVATION_DEG, TABLE_FRAME, TabletopScene)
        scene = TabletopScene(mesh)
        object_frame = object_frame or TABLE_FRAME

        def take(index):
            azimuth = DEFAULT_AZIMUTH_DEG + 360.0 * index / views
            return scene.view(azimuth, DEFAULT_ELEVATION_DEG, noise_std, rng).view
    else:
        sensor = VirtualDepthSensor(mesh)
        object_frame = object_frame or 'object'
        directions = circling_directions(views)

        def take(index):
            return sensor.view(directions[index], noise_std, rng)
    summary = ScanSummary(path, views)
    with BagWriter(path, {topic: CLOUD_TYPE, '/tf': 'tf2_msgs/msg/TFMessage'},
                   storage) as writer:
        for index in range(views):
            view = take(index)
            stamp_ns = start_ns + index * step_ns
            points = view.points_optical().reshape(-1, 3)
            valid = np.isfinite(points).all(axis=1)
            summary.points.append(int(valid.sum()))
            packed = (pack_cloud(points, organized_shape=view.points.shape[:2]) if organized
                      else pack_cloud(points[valid]))
            writer.write(topic, stamp_ns, to_ros_message(packed, frame_id,
                                                         stamp_message(stamp_ns)))
            writer.write_transform('/tf', stamp_ns, object_frame, frame_id,
                                   view.camera_position, view.camera_rotation)
            writer.checkpoint()
            if progress:
                progress(index + 1, views)
    return summary
