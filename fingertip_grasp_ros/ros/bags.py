"""rosbag2 I/O without ros2 bag: write and read bags, and play their clouds onto the graph.

Storage (sqlite3 or mcap, compressed or not, the metadata.yaml that ``ros2 bag info`` reads)
is the ``rosbags`` library's; message bytes are rclpy's own CDR serialisation, so what we write
is what ``ros2 bag record`` would, and type hashes (RIHS01) come from rosbags' Jazzy type
store, as rosbag2 writes them for Jazzy. The workflows that make and use bags (virtual scans,
offline replay) are :mod:`fingertip_grasp_ros.tools.scan` and
:mod:`fingertip_grasp_ros.tools.replay`.

A bad bag never stops the work: each message that does not deserialise or fails validation is
reported with the bag and the message index, and the rest is processed.
"""
from __future__ import annotations

import logging
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
from builtin_interfaces.msg import Time
from sensor_msgs.msg import PointCloud2

from fingertip_grasp_ros.ros.stamps import stamp_ns, stamp_parts, stamp_text

_log = logging.getLogger(__name__)
CLOUD_TYPE = 'sensor_msgs/msg/PointCloud2'
DEFAULT_TOPIC = '/camera/depth/points'
DEFAULT_FRAME = 'camera_depth_optical'


class BagError(ValueError):
    """A bag that cannot be used at all (missing, unreadable, no cloud topic)."""


def _typestore():
    return get_typestore(Stores.ROS2_JAZZY)


def stamp_message(nanoseconds: int) -> Time:
    """A ``builtin_interfaces/Time`` of nanoseconds since the epoch."""
    return Time(**stamp_parts(nanoseconds)._asdict())


# -- reading ---------------------------------------------------------------------------------
@dataclass
class BagCloud:
    """One recorded cloud message, or why it could not be used."""

    index: int          # position among the topic's messages, from 0
    timestamp_ns: int   # the bag's receive time
    message: PointCloud2 | None
    error: str = ''


def _raise_if_interrupted(error: BaseException) -> None:
    """Raise the KeyboardInterrupt that ``error`` carries: Ctrl-C during rclpy's (pybind11)
    deserialisation comes out as a TypeError caused by it, which a skip-the-bad-message
    handler would otherwise swallow and play on."""
    while error is not None:
        if isinstance(error, KeyboardInterrupt):
            raise KeyboardInterrupt from None
        error = error.__cause__ or error.__context__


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


def bag_storage(reader: Reader) -> str:
    """The storage of an opened bag: 'mcap' or 'sqlite3'."""
    files = getattr(reader.storage, 'storages', [reader.storage])  # a folder's, or one file
    suffixes = {Path(item.path).suffix for item in files}
    return 'mcap' if '.mcap' in suffixes else 'sqlite3'


def read_transforms(reader: Reader, topic: str = '/tf'):
    """Yield ``(stamp_ns, parent, child, translation (3,), quat_xyzw (4,))`` of every
    transform on ``topic`` (``tf2_msgs/msg/TFMessage``, deserialised with rosbags' Jazzy types,
    so no tf2_msgs Python package is needed); nothing when the bag has no such topic."""
    connections = [c for c in reader.connections if c.topic == topic]
    if not connections:
        return
    typestore = _typestore()
    for connection, _, raw in reader.messages(connections=connections):
        try:
            message = typestore.deserialize_cdr(raw, connection.msgtype)
        except Exception as error:  # a broken transform message: skip it, keep reading
            _raise_if_interrupted(error)
            _log.warning('%s: a %s message does not deserialise: %s', reader.path, topic, error)
            continue
        for item in message.transforms:
            stamp = item.header.stamp
            moved, turned = item.transform.translation, item.transform.rotation
            yield (stamp_ns(stamp), item.header.frame_id,
                   item.child_frame_id, np.array([moved.x, moved.y, moved.z]),
                   np.array([turned.x, turned.y, turned.z, turned.w]))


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
            _raise_if_interrupted(error)
            yield BagCloud(index, 0, None, f'storage error after message {index}: {error}')
            return
        try:
            if connection.msgtype != CLOUD_TYPE:
                raise ValueError(f'type {connection.msgtype}, not {CLOUD_TYPE}')
            message = deserialize_message(bytes(raw), PointCloud2)
            yield BagCloud(index, timestamp, message)
        except Exception as error:
            _raise_if_interrupted(error)
            yield BagCloud(index, timestamp, None, f'does not deserialise: {error}')
        index += 1


# -- publishing ------------------------------------------------------------------------------
def publish_bag(path: str, *, topic: str | None = None, rate: float = 1.0, loop: bool = False,
                output_topic: str | None = None, clock: bool = False, stop=None,
                report=print) -> int:
    """Play a bag's clouds onto the ROS graph with their recorded timing scaled by ``rate``,
    as ``ros2 bag play`` would (sensor-data QoS). Returns the number of messages published.

    By default each cloud is stamped with the time it is published (the player's clock), so
    a node checking the age of its clouds (``max_cloud_age``) takes them as fresh. With
    ``clock`` the recorded stamps are kept and ``/clock`` carries the bag's time (its receive
    time of each message, at 25 Hz and before each cloud), as ``ros2 bag play --clock`` does,
    for nodes run with ``use_sim_time``.

    ``output_topic`` (default: the recorded topic) is where the clouds go. Messages that do
    not deserialise are reported and skipped; ``stop`` (a threading.Event) ends playback early,
    as does Ctrl-C (a KeyboardInterrupt out of this function, the node and context closed).
    """
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from rclpy.signals import SignalHandlerOptions
    from rosgraph_msgs.msg import Clock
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
    # No rclpy signal handler: Ctrl-C is Python's KeyboardInterrupt, raised in this loop, and
    # never a context shut down under a publish call.
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    published = 0
    node = None
    try:
        node = rclpy.create_node('bag_player', context=context)
        publisher = node.create_publisher(PointCloud2, output_topic or topic,
                                          qos_profile_sensor_data)
        # Reliable, so that best-effort and reliable /clock subscribers both match.
        clock_publisher = node.create_publisher(
            Clock, '/clock', QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        ) if clock else None
        report(f'playing the {len(good)} clouds recorded on {topic} on '
               f'{publisher.topic_name}')
        deadline = time.monotonic() + 5.0  # give subscribers a moment to match
        while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        while True:
            start_wall, start_bag = time.monotonic(), good[0].timestamp_ns
            for item in good:
                due = start_wall + (item.timestamp_ns - start_bag) * 1e-9 / rate
                next_tick = time.monotonic()
                while time.monotonic() < due:
                    if stop is not None and stop.is_set():
                        return published
                    if clock_publisher is not None and time.monotonic() >= next_tick:
                        elapsed = (time.monotonic() - start_wall) * rate
                        clock_publisher.publish(Clock(clock=stamp_message(
                            start_bag + int(elapsed * 1e9))))
                        next_tick += 0.04
                    time.sleep(min(0.01, max(due - time.monotonic(), 0)))
                message = item.message
                if clock_publisher is not None:
                    clock_publisher.publish(Clock(clock=stamp_message(item.timestamp_ns)))
                else:
                    message.header.stamp = node.get_clock().now().to_msg()
                publisher.publish(message)
                published += 1
                stamp = message.header.stamp
                report(f'published message {item.index} ({message.width * message.height} '
                       f'points, frame {message.header.frame_id}, stamp '
                       f'{stamp_text(stamp)}) on {publisher.topic_name}')
            if not loop or (stop is not None and stop.is_set()):
                break
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
    return published
