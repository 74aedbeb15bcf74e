"""rosbag2 recordings without ros2 bag: record virtual scans, plan or publish recorded clouds.

Storage (sqlite3 or mcap, compressed or not, the metadata.yaml that ``ros2 bag info`` reads)
is the ``rosbags`` library's; message bytes are rclpy's own CDR serialisation, so what we write
is what ``ros2 bag record`` would, and type hashes (RIHS01) come from rosbags' Jazzy type
store, as rosbag2 writes them for Jazzy.

A bad bag never stops the work: each message that does not deserialise or fails validation is
reported with the bag and the message index, and the rest is processed.
"""
from __future__ import annotations

import json
import logging
import os
import time
from dataclasses import dataclass, field

import numpy as np
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from builtin_interfaces.msg import Time
from sensor_msgs.msg import PointCloud2

from fingertip_grasp_ros.core.planner import GraspPlanner, PlannerConfig
from fingertip_grasp_ros.ros import messages
from fingertip_grasp_ros.ros.pointcloud2 import pack_cloud, to_point_cloud, to_ros_message

_log = logging.getLogger(__name__)
CLOUD_TYPE = 'sensor_msgs/msg/PointCloud2'
DEFAULT_TOPIC = '/camera/depth/points'
DEFAULT_FRAME = 'camera_depth_optical'
STORAGES = {'sqlite3': StoragePlugin.SQLITE3, 'mcap': StoragePlugin.MCAP}


class BagError(ValueError):
    """A bag that cannot be used at all (missing, unreadable, no cloud topic)."""


def _typestore():
    return get_typestore(Stores.ROS2_JAZZY)


def _stamp(nanoseconds: int) -> Time:
    return Time(sec=int(nanoseconds // 1_000_000_000), nanosec=int(nanoseconds % 1_000_000_000))


def _camera_tf(typestore, stamp_ns: int, parent: str, child: str, position, rotation) -> bytes:
    """A serialised tf2_msgs/TFMessage with the camera pose (no tf2_msgs wheel for rclpy
    here, so this one message is built with rosbags' Jazzy types)."""
    from scipy.spatial.transform import Rotation
    types = typestore.types
    quat = Rotation.from_matrix(rotation).as_quat()
    stamp = types['builtin_interfaces/msg/Time'](sec=int(stamp_ns // 1_000_000_000),
                                                 nanosec=int(stamp_ns % 1_000_000_000))
    transform = types['geometry_msgs/msg/TransformStamped'](
        header=types['std_msgs/msg/Header'](stamp=stamp, frame_id=parent),
        child_frame_id=child,
        transform=types['geometry_msgs/msg/Transform'](
            translation=types['geometry_msgs/msg/Vector3'](*(float(v) for v in position)),
            rotation=types['geometry_msgs/msg/Quaternion'](*(float(v) for v in quat))))
    message = types['tf2_msgs/msg/TFMessage'](transforms=[transform])
    return bytes(typestore.serialize_cdr(message, 'tf2_msgs/msg/TFMessage'))


# -- recording -------------------------------------------------------------------------------
@dataclass
class ScanSummary:
    path: str
    views: int
    points: list = field(default_factory=list)  # valid points per view


def circling_directions(views: int, elevation_deg: float = 30.0) -> np.ndarray:
    """``views`` unit directions (object towards camera) around the vertical axis."""
    from fingertip_grasp_ros.sim.scanner import view_direction
    return np.array([view_direction(360.0 * k / max(views, 1), elevation_deg)
                     for k in range(views)]).reshape(-1, 3)


def record_scan(mesh, path: str, views: int, *, noise_std: float = 0.0,
                storage: str = 'sqlite3', organized: bool = False, rate_hz: float = 20.0,
                start_ns: int | None = None, topic: str = DEFAULT_TOPIC,
                frame_id: str = DEFAULT_FRAME, object_frame: str = 'object',
                rng: np.random.Generator | None = None, progress=None) -> ScanSummary:
    """Record ``views`` single-view clouds of ``mesh`` from a camera circling it.

    Each view is a ``sensor_msgs/msg/PointCloud2`` on ``topic`` in the camera's optical frame
    (``frame_id``: x right, y down, z forward), organised 640x480 with NaN holes when
    ``organized``, else its valid points only; stamps ``1 / rate_hz`` apart. ``/tf`` carries
    the camera pose in ``object_frame`` at each stamp, so RViz or Foxglove can show the views
    together.

    Raises
    ------
    ValueError
        For a bad argument or an existing output path.
    """
    from fingertip_grasp_ros.sim.scanner import VirtualDepthSensor
    if storage not in STORAGES:
        raise ValueError(f'storage must be one of {sorted(STORAGES)}, got {storage!r}')
    if not 1 <= views <= 100000:
        raise ValueError(f'views must be at least 1, got {views}')
    if not (noise_std >= 0 and np.isfinite(noise_std)):
        raise ValueError(f'noise must be a non-negative number of metres, got {noise_std}')
    if os.path.exists(path):
        raise ValueError(f'{path} exists: rosbag2 writes a new folder')
    rng = np.random.default_rng() if rng is None else rng
    start_ns = time.time_ns() if start_ns is None else int(start_ns)
    step_ns = int(round(1e9 / rate_hz))
    sensor = VirtualDepthSensor(mesh)
    typestore = _typestore()
    summary = ScanSummary(path, views)
    with Writer(path, version=9, storage_plugin=STORAGES[storage]) as writer:
        clouds = writer.add_connection(topic, CLOUD_TYPE, typestore=typestore)
        tf = writer.add_connection('/tf', 'tf2_msgs/msg/TFMessage', typestore=typestore)
        for index, direction in enumerate(circling_directions(views)):
            view = sensor.view(direction, noise_std, rng)
            stamp_ns = start_ns + index * step_ns
            points = view.points_optical().reshape(-1, 3)
            valid = np.isfinite(points).all(axis=1)
            summary.points.append(int(valid.sum()))
            packed = (pack_cloud(points, organized_shape=view.points.shape[:2]) if organized
                      else pack_cloud(points[valid]))
            message = to_ros_message(packed, frame_id, _stamp(stamp_ns))
            writer.write(clouds, stamp_ns, serialize_message(message))
            writer.write(tf, stamp_ns, _camera_tf(typestore, stamp_ns, object_frame, frame_id,
                                                  view.camera_position, view.camera_rotation))
            if progress:
                progress(index + 1, views)
    return summary


# -- reading ---------------------------------------------------------------------------------
@dataclass
class BagCloud:
    """One recorded cloud message, or why it could not be used."""

    index: int          # position among the topic's messages, from 0
    timestamp_ns: int   # the bag's receive time
    message: PointCloud2 | None
    error: str = ''


def cloud_topic(reader: Reader, topic: str | None) -> str:
    """The PointCloud2 topic to use: ``topic``, or the only one in the bag."""
    clouds = sorted({c.topic for c in reader.connections if c.msgtype == CLOUD_TYPE})
    if topic is not None:
        if topic not in {c.topic for c in reader.connections}:
            raise BagError(f'{reader.path}: no topic {topic!r} (PointCloud2 topics: '
                           f'{", ".join(clouds) or "none"})')
        return topic
    if len(clouds) == 1:
        return clouds[0]
    if not clouds:
        raise BagError(f'{reader.path}: no sensor_msgs/msg/PointCloud2 topic (topics: '
                       f'{", ".join(sorted({c.topic for c in reader.connections})) or "none"})')
    raise BagError(f'{reader.path}: {len(clouds)} PointCloud2 topics, choose one with --topic: '
                   + ', '.join(clouds))


def open_bag(path: str) -> Reader:
    """An opened Reader, or BagError naming the bag and what is wrong with it."""
    if not os.path.exists(path):
        raise BagError(f'{path}: no such bag')
    reader = Reader(path)
    try:
        reader.open()
    except Exception as error:  # rosbags raises its own errors and sqlite/mcap ones
        raise BagError(f'{path}: cannot open the bag: {error}') from None
    return reader


def read_clouds(reader: Reader, topic: str):
    """Yield every message of ``topic`` as a :class:`BagCloud` (errors included)."""
    connections = [c for c in reader.connections if c.topic == topic]
    index = 0
    iterator = reader.messages(connections=connections)
    while True:
        try:
            connection, timestamp, raw = next(iterator)
        except StopIteration:
            return
        except Exception as error:  # a truncated file: report and stop reading
            yield BagCloud(index, 0, None, f'storage error after message {index}: {error}')
            return
        try:
            if connection.msgtype != CLOUD_TYPE:
                raise ValueError(f'type {connection.msgtype}, not {CLOUD_TYPE}')
            message = deserialize_message(bytes(raw), PointCloud2)
            yield BagCloud(index, timestamp, message)
        except Exception as error:
            yield BagCloud(index, timestamp, None, f'does not deserialise: {error}')
        index += 1


# -- offline replay --------------------------------------------------------------------------
@dataclass
class ReplaySummary:
    clouds: int = 0          # cloud messages considered (after --every)
    planned: int = 0
    successes: int = 0
    errors: list = field(default_factory=list)   # 'bag: message i: why'
    times: list = field(default_factory=list)    # planning seconds per planned cloud

    @property
    def median_time(self) -> float:
        return float(np.median(self.times)) if self.times else float('nan')


def replay_offline(path: str, *, topic: str | None = None, every: int = 1,
                   jsonl_path: str | None = None, out_bag: str | None = None,
                   config: PlannerConfig = PlannerConfig(), seed: int = 0, storage: str = 'sqlite3',
                   progress=None) -> ReplaySummary:
    """Plan a grasp for every ``every``-th cloud of a bag.

    Writes one JSON line per considered cloud (stamp, success, reason, pose, joints,
    pre-shape, quality, time) and, when ``out_bag`` is given, a bag with ``grasp/pose``,
    ``grasp/joint_states``, ``grasp/preshape`` and ``grasp/markers`` stamped like their input
    clouds. Plan ``i`` uses the generator ``default_rng([seed, index])``, so a result does
    not depend on which other clouds ran.

    Raises
    ------
    BagError
        When the bag cannot be opened or has no usable cloud topic.
    """
    if every < 1:
        raise ValueError(f'--every must be at least 1, got {every}')
    summary = ReplaySummary()
    reader = open_bag(path)
    writer = records = None
    try:
        topic = cloud_topic(reader, topic)
        total = sum(c.msgcount for c in reader.connections if c.topic == topic)
        if jsonl_path:
            os.makedirs(os.path.dirname(os.path.abspath(jsonl_path)), exist_ok=True)
            records = open(jsonl_path, 'w')
        if out_bag:
            if os.path.exists(out_bag):
                raise ValueError(f'{out_bag} exists: rosbag2 writes a new folder')
            writer = Writer(out_bag, version=9, storage_plugin=STORAGES[storage])
            writer.open()
            typestore = _typestore()
            outputs = {name: writer.add_connection(name, kind, typestore=typestore) for name, kind
                       in (('/grasp/pose', 'geometry_msgs/msg/PoseStamped'),
                           ('/grasp/joint_states', 'sensor_msgs/msg/JointState'),
                           ('/grasp/preshape', 'sensor_msgs/msg/JointState'),
                           ('/grasp/markers', 'visualization_msgs/msg/MarkerArray'))}
        with GraspPlanner(config) as planner:
            for item in read_clouds(reader, topic):
                if progress:
                    progress(item.index + 1, total)
                if item.index % every:
                    continue
                summary.clouds += 1
                record = {'index': item.index, 'bag_time_ns': item.timestamp_ns}
                cloud = None
                if item.message is not None:
                    header = item.message.header
                    record['stamp'] = {'sec': header.stamp.sec, 'nanosec': header.stamp.nanosec}
                    record['frame_id'] = header.frame_id
                    try:
                        cloud = to_point_cloud(item.message)
                    except ValueError as error:
                        item.error = f'invalid cloud: {error}'
                if cloud is None:
                    summary.errors.append(f'{path}: message {item.index}: {item.error}')
                    record.update(success=False, reason=item.error)
                else:
                    result = planner.plan(cloud, rng=np.random.default_rng([seed, item.index]))
                    summary.planned += 1
                    summary.times.append(result.times['total'])
                    summary.successes += result.success
                    record.update(success=result.success, reason=result.reason,
                                  rounds=result.rounds, time=result.times['total'],
                                  fingertip_units=result.unit_count)
                    if result.success:
                        grasp = result.grasp
                        grasp_record = grasp.to_dict()
                        record.update(pose=grasp_record['pose'],
                                      joint_names=grasp_record['joint_names'],
                                      joint_positions=grasp_record['joint_positions'],
                                      preshape_positions=grasp_record['preshape_positions'],
                                      quality=grasp.quality,
                                      reachability_residual=grasp.residual)
                        if writer is not None:
                            _write_grasp(writer, outputs, planner, cloud, result,
                                         item.message.header, item.timestamp_ns)
                if records is not None:
                    records.write(json.dumps(record) + '\n')
                    records.flush()
    finally:
        if records is not None:
            records.close()
        if writer is not None:
            writer.close()
        reader.close()
    return summary


def _write_grasp(writer, outputs, planner, cloud, result, header, timestamp_ns) -> None:
    grasp = result.grasp
    markers = messages.grasp_markers(planner, cloud, grasp, header)
    for name, message in (('/grasp/pose', messages.pose_stamped(grasp, header)),
                          ('/grasp/joint_states', messages.joint_state(grasp, header)),
                          ('/grasp/preshape', messages.joint_state(grasp, header, True)),
                          ('/grasp/markers', markers)):
        writer.write(outputs[name], timestamp_ns, serialize_message(message))


# -- publishing ------------------------------------------------------------------------------
def publish_bag(path: str, *, topic: str | None = None, rate: float = 1.0, loop: bool = False,
                output_topic: str | None = None, stop=None, report=print) -> int:
    """Play a bag's clouds onto the ROS graph with their recorded timing scaled by ``rate``,
    as ``ros2 bag play`` would (sensor-data QoS). Returns the number of messages published.

    Messages that do not deserialise are reported and skipped; ``stop`` (a threading.Event)
    ends playback early.
    """
    import rclpy
    from rclpy.qos import qos_profile_sensor_data
    if not (rate > 0 and np.isfinite(rate)):
        raise ValueError(f'--rate must be a positive number, got {rate}')
    reader = open_bag(path)
    try:
        topic = cloud_topic(reader, topic)
        items = list(read_clouds(reader, topic))
    finally:
        reader.close()
    good = [item for item in items if item.message is not None]
    for item in items:
        if item.message is None:
            report(f'{path}: message {item.index}: {item.error}')
    if not good:
        raise BagError(f'{path}: no readable cloud on {topic}')
    context = rclpy.Context()
    rclpy.init(context=context)
    published = 0
    try:
        node = rclpy.create_node('bag_player', context=context)
        publisher = node.create_publisher(PointCloud2, output_topic or topic,
                                          qos_profile_sensor_data)
        deadline = time.monotonic() + 5.0  # give subscribers a moment to match
        while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        while True:
            start_wall, start_bag = time.monotonic(), good[0].timestamp_ns
            for item in good:
                due = start_wall + (item.timestamp_ns - start_bag) * 1e-9 / rate
                while time.monotonic() < due:
                    if stop is not None and stop.is_set():
                        return published
                    time.sleep(min(0.01, max(due - time.monotonic(), 0)))
                publisher.publish(item.message)
                published += 1
                report(f'published message {item.index} ({item.message.width * item.message.height}'
                       f' points, frame {item.message.header.frame_id}) on '
                       f'{publisher.topic_name}')
            if not loop or (stop is not None and stop.is_set()):
                break
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    return published
