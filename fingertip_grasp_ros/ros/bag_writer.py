"""A rosbag2 writer whose bag survives a crash, and ``reindex`` for a bag cut short.

rosbags' own Writer keeps what a reader needs until ``close()``: its mcap file gets its
footer, its sqlite3 database its commit, and the folder its ``metadata.yaml`` only then, so a
process killed on the way leaves a bag no reader opens. :class:`BagWriter` makes the bag whole
after each :meth:`BagWriter.checkpoint` instead: the mcap's pending chunk is written and
followed by a summary-less footer (a valid MCAP file, read by scanning, which the next chunk
overwrites), the sqlite3 transaction is committed, and ``metadata.yaml`` is replaced by one
with the counts so far. A bag killed mid-run therefore opens with every message written up to
its last checkpoint; :func:`reindex` rebuilds ``metadata.yaml`` (and the mcap footer) from the
storage file of a bag cut at any other point, as ``ros2 bag reindex`` does.
"""
from __future__ import annotations

import os
import sqlite3
from io import StringIO
from pathlib import Path

from rclpy.serialization import serialize_message
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.metadata import dump_qos_v9
from rosbags.rosbag2.storage_mcap import McapReader
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader
from rosbags.typesys import Stores, get_typestore
from ruamel.yaml import YAML

from fingertip_grasp_ros.ros.stamps import stamp_parts

STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
#: What ``ros2 bag record`` writes on Jazzy.
DEFAULT_STORAGE = 'mcap'
_SUFFIXES = {'mcap': '.mcap', 'sqlite3': '.db3'}
_MCAP_MAGIC = b'\x89MCAP0\r\n'
# A DataEnd record (no CRC) and a Footer that points to no summary: readers scan the records.
_MCAP_END = (b'\x0f' + (4).to_bytes(8, 'little') + bytes(4) +
             b'\x02' + (20).to_bytes(8, 'little') + bytes(20) + _MCAP_MAGIC)


class BagWriter:
    """A new rosbag2 folder to write rclpy messages into (a context manager).

    Parameters
    ----------
    path : str
        The bag folder; it must not exist.
    topics : dict of str to str
        Topic name -> message type (``'sensor_msgs/msg/PointCloud2'``).
    storage : str
        'mcap' (the default, as ``ros2 bag record`` on Jazzy) or 'sqlite3'.
    """

    def __init__(self, path: str, topics: dict, storage: str = DEFAULT_STORAGE):
        if storage not in STORAGES:
            raise ValueError(f'storage must be one of {sorted(STORAGES)}, got {storage!r}')
        if os.path.exists(path):
            raise ValueError(f'{path} exists: rosbag2 writes a new folder')
        self.path, self.storage = path, storage
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        self._writer = Writer(path, version=9, storage_plugin=STORAGES[storage])
        self._writer.open()
        self._connections = {topic: self._writer.add_connection(topic, kind,
                                                                 typestore=self._typestore)
                             for topic, kind in topics.items()}
        self.checkpoint()  # an empty bag that opens, before any message

    def write(self, topic: str, timestamp_ns: int, message) -> None:
        """Write an rclpy message received at ``timestamp_ns``."""
        self.write_raw(topic, timestamp_ns, serialize_message(message))

    def write_raw(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        """Write a message already serialised (CDR)."""
        self._writer.write(self._connections[topic], int(timestamp_ns), data)

    def write_transform(self, topic: str, timestamp_ns: int, parent: str, child: str,
                        position, rotation) -> None:
        """Write a ``tf2_msgs/msg/TFMessage`` with one transform: ``child``'s pose in
        ``parent``, ``position`` (3,) and rotation matrix (3, 3), stamped ``timestamp_ns``."""
        self.write_raw(topic, timestamp_ns, _camera_tf(
            self._typestore, int(timestamp_ns), parent, child, position, rotation))

    def checkpoint(self) -> None:
        """Make what was written so far a bag any reader opens (call it after each whole
        group of messages: a crash keeps everything up to the last checkpoint)."""
        storage = self._writer.storage
        if self.storage == 'mcap':
            if storage.chunk.bio.tell():
                storage.close_chunk()
            end = storage.bio.tell()
            storage.bio.write(_MCAP_END)
            storage.bio.flush()
            storage.bio.seek(end)  # the next chunk (or the real summary) overwrites the end
        else:
            storage.conn.commit()
        writer = self._writer
        _write_metadata(Path(self.path), self.storage, [
            (connection, writer.counts[connection.id]) for connection in writer.connections],
            writer.min_timestamp, writer.max_timestamp)

    def close(self) -> None:
        if self.storage == 'mcap':
            self._writer.storage.bio.truncate()  # drop the provisional end
        self._writer.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _camera_tf(typestore, stamp_ns: int, parent: str, child: str, position, rotation) -> bytes:
    """A serialised tf2_msgs/TFMessage with one transform, built with rosbags' Jazzy types
    (so writing a bag needs no tf2_msgs Python package)."""
    from scipy.spatial.transform import Rotation
    types = typestore.types
    quat = Rotation.from_matrix(rotation).as_quat()
    stamp = types['builtin_interfaces/msg/Time'](*stamp_parts(stamp_ns))
    transform = types['geometry_msgs/msg/TransformStamped'](
        header=types['std_msgs/msg/Header'](stamp=stamp, frame_id=parent),
        child_frame_id=child,
        transform=types['geometry_msgs/msg/Transform'](
            translation=types['geometry_msgs/msg/Vector3'](*(float(v) for v in position)),
            rotation=types['geometry_msgs/msg/Quaternion'](*(float(v) for v in quat))))
    message = types['tf2_msgs/msg/TFMessage'](transforms=[transform])
    return bytes(typestore.serialize_cdr(message, 'tf2_msgs/msg/TFMessage'))



def _write_metadata(folder: Path, storage: str, counted: list, start_ns: int,
                    end_ns: int) -> None:
    """Replace ``folder/metadata.yaml`` (version 9, as rosbags' Writer and rosbag2 write it)
    with ``counted``: (rosbags Connection, message count) pairs."""
    count = sum(number for _, number in counted)
    start = start_ns if count else 0
    duration = max(0, end_ns - start_ns) if count else 0
    name = folder.name + _SUFFIXES[storage]
    information = {
        'version': 9, 'storage_identifier': storage, 'relative_file_paths': [name],
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start}, 'message_count': count,
        'topics_with_message_count': [{
            'topic_metadata': {
                'name': connection.topic, 'type': connection.msgtype,
                'serialization_format': connection.ext.serialization_format,
                'offered_qos_profiles': dump_qos_v9(connection.ext.offered_qos_profiles),
                'type_description_hash': connection.digest},
            'message_count': number} for connection, number in counted],
        'compression_format': '', 'compression_mode': '',
        'files': [{'path': name, 'starting_time': {'nanoseconds_since_epoch': start},
                   'duration': {'nanoseconds': duration}, 'message_count': count}],
        'custom_data': None, 'ros_distro': 'rosbags'}
    yaml = YAML(typ='safe')
    yaml.default_flow_style = False
    text = StringIO()
    yaml.dump({'rosbag2_bagfile_information': information}, text)
    temporary = folder / 'metadata.yaml.tmp'
    temporary.write_text(text.getvalue(), 'utf8')
    temporary.replace(folder / 'metadata.yaml')


def _last_whole_mcap_record(path: Path) -> int:
    """The offset just past the last whole data record (header, schema, channel, message,
    chunk, message index) of an mcap file, read from its start."""
    with path.open('rb') as bio:
        if bio.read(8) != _MCAP_MAGIC:
            raise ValueError(f'{path}: not an MCAP file')
        size = path.stat().st_size
        good = bio.tell()
        while good + 9 <= size:
            head = bio.read(9)
            opcode, length = head[0], int.from_bytes(head[1:9], 'little')
            if opcode in (0x0F, 0x02) or good + 9 + length > size:
                break  # DataEnd or Footer: the data ends here; or a record cut short
            bio.seek(length, 1)
            good += 9 + length
    return good


def reindex(path: str) -> int:
    """Make a bag cut short by a crash whole again, as ``ros2 bag reindex`` does: an mcap file
    gets an end after its last whole record, a sqlite3 database rolls back what was not
    committed, and ``metadata.yaml`` is written from what the storage file holds. Returns the
    number of messages the bag then has.

    Raises
    ------
    ValueError
        When ``path`` is no bag folder with one ``.mcap`` or ``.db3`` file.
    """
    folder = Path(path)
    files = sorted(folder.glob('*.mcap')) + sorted(folder.glob('*.db3')) if folder.is_dir() \
        else []
    if len(files) != 1:
        raise ValueError(f'{path}: expected a bag folder with one .mcap or .db3 file, found '
                         f'{len(files)}')
    storage_file = files[0]
    storage = 'mcap' if storage_file.suffix == '.mcap' else 'sqlite3'
    if storage == 'mcap':
        end = _last_whole_mcap_record(storage_file)
        with storage_file.open('r+b') as bio:
            bio.truncate(end)
            bio.seek(end)
            bio.write(_MCAP_END)
        reader = McapReader(storage_file)
    else:
        sqlite3.connect(storage_file).close()  # a read-write open rolls back a hot journal
        reader = Sqlite3Reader(storage_file)
    reader.open()
    try:
        counted = [(connection, connection.msgcount) for connection in reader.connections]
        start, end_ns = reader.metadata.start_time, max(reader.metadata.end_time - 1, 0)
    finally:
        reader.close()
    if storage_file.stem != folder.name:  # rosbag2 names the file after the folder
        storage_file = storage_file.rename(folder / (folder.name + storage_file.suffix))
    _write_metadata(folder, storage, counted, start, end_ns)
    return sum(number for _, number in counted)
