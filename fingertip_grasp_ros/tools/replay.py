"""``fingertip-grasp replay``: plan every (n-th) cloud of a rosbag2, offline."""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field, replace

import numpy as np

from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.core.geometry.transform_buffer import TransformBuffer, TransformError
from fingertip_grasp_ros.core.hand.urdf import UrdfModel
from fingertip_grasp_ros.ros import messages
from fingertip_grasp_ros.ros.bag_writer import BagWriter
from fingertip_grasp_ros.ros.bags import (
    BagError, bag_storage, cloud_topic, open_bag, read_clouds, read_transforms)
from fingertip_grasp_ros.ros.cloud_views import CloudToPlan, cloud_to_plan
from fingertip_grasp_ros.ros.parameters import NO_POINT
from fingertip_grasp_ros.ros.plan_jobs import CloudItem, Refusal
from fingertip_grasp_ros.ros.pointcloud2 import to_point_cloud

#: The output bag's topics and their types.
GRASP_TOPICS = {'/grasp/pose': 'geometry_msgs/msg/PoseStamped',
                '/grasp/joint_states': 'sensor_msgs/msg/JointState',
                '/grasp/preshape': 'sensor_msgs/msg/JointState',
                '/grasp/markers': 'visualization_msgs/msg/MarkerArray'}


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
                   config: PlannerConfig = PlannerConfig(), seed: int = 0,
                   storage: str | None = None, fuse: int = 1, progress=None,
                   up=None) -> ReplaySummary:
    """Plan a grasp for every ``every``-th cloud of a bag.

    Writes one JSON line per considered cloud (stamp, success, reason, pose, joints,
    pre-shape, quality, time) and, when ``out_bag`` is given, a bag with ``grasp/pose``,
    ``grasp/joint_states``, ``grasp/preshape`` and ``grasp/markers`` stamped like their input
    clouds, in ``storage`` ('mcap' or 'sqlite3'; default the input bag's); both outputs are
    whole after each cloud, so a run killed midway leaves every record and grasp before it.
    ``up`` (3,), in the clouds' frame, says where up is (a segmented view is then
    planned on a support under it; without it a camera-frame view's up is estimated); each
    record says which up and completion were used. Plan ``i`` uses the generator
    ``default_rng([seed, index])``, so a result does
    not depend on which other clouds ran.

    With ``fuse`` > 1 each plan is on the newest ``fuse`` clouds merged the way the node
    merges them with ``fuse_clouds`` (:class:`ViewFusion`): in the fixed frame of the bag's
    ``/tf`` (the root of the camera's frame tree), each cloud moved there at its stamp with
    its normals, pixels and view axis; a plan of one view alone is in the view's own frame.
    The grasps are in the frame planned in.

    Raises
    ------
    BagError
        When the bag cannot be opened or has no usable cloud topic.
    """
    if every < 1:
        raise ValueError(f'--every must be at least 1, got {every}')
    if fuse < 1:
        raise ValueError(f'--fuse must be at least 1, got {fuse}')
    if up is not None and fuse > 1:
        raise ValueError('--up is in the clouds\' own frame; fused clouds are planned in the '
                         'bag\'s fixed frame: give --up with --fuse 1')
    summary = ReplaySummary()
    reader = open_bag(path)
    writer = records = None
    try:
        topic = cloud_topic(reader, topic)
        fusion = ViewFusion(_bag_transforms(reader), fuse) if fuse > 1 else None
        total = sum(c.msgcount for c in reader.connections if c.topic == topic)
        if jsonl_path:
            os.makedirs(os.path.dirname(os.path.abspath(jsonl_path)), exist_ok=True)
            records = open(jsonl_path, 'w')
        if out_bag:
            writer = BagWriter(out_bag, GRASP_TOPICS, storage or bag_storage(reader))
        hand = UrdfModel()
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
                        if up is not None:
                            cloud = replace(cloud, up=up)
                        if fusion is not None:
                            planned = fusion.add(header, cloud)
                            cloud = planned.cloud
                            record['fused'] = planned.views
                    except (ValueError, TransformError) as error:
                        item.error = f'invalid cloud: {error}'
                    except Refusal as refusal:
                        item.error = f'invalid cloud: {refusal.message}'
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
                                  fingertip_units=result.unit_count,
                                  completion=result.completion,
                                  up=None if result.scene is None or result.scene.up is None
                                  else result.scene.up.to_dict())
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
                            _write_grasp(writer, hand, config, result, _in_frame(
                                item.message.header, cloud.frame_id), item.timestamp_ns)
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


def _write_grasp(writer: BagWriter, hand: UrdfModel, config: PlannerConfig, result, header,
                 timestamp_ns: int) -> None:
    grasp = result.grasp
    markers = messages.grasp_markers(grasp, header, config.friction, hand,
                                     result.unit_positions, result.unit_cells)
    for topic, message in (('/grasp/pose', messages.pose_stamped(grasp, header)),
                           ('/grasp/joint_states', messages.joint_state(grasp, header)),
                           ('/grasp/preshape', messages.joint_state(grasp, header, True)),
                           ('/grasp/markers', markers)):
        writer.write(topic, timestamp_ns, message)
    writer.checkpoint()  # the four messages of a grasp are what a crash must keep whole


def _bag_transforms(reader) -> TransformBuffer:
    """Every transform of the bag's ``/tf`` and ``/tf_static`` in one buffer (the whole bag's
    time: a replay looks transforms up at any stamp of it)."""
    buffer = TransformBuffer(cache_ns=2 ** 62)
    for topic, static in (('/tf', False), ('/tf_static', True)):
        for stamp, parent, child, translation, quat in read_transforms(reader, topic):
            buffer.set_transform(parent, child, stamp, translation, quat, static=static)
    if not buffer.frames():
        raise BagError(f'{reader.path}: no /tf to fuse clouds with')
    return buffer


def _in_frame(header, frame_id: str):
    """A copy of ``header`` naming ``frame_id`` (a fused plan's grasps are in the fixed frame,
    not the camera's)."""
    return type(header)(stamp=header.stamp, frame_id=frame_id)


class ViewFusion:
    """The newest ``count`` clouds of a bag fused as the node fuses them
    (:func:`~fingertip_grasp_ros.ros.cloud_views.cloud_to_plan`), in the root frame of each
    cloud's tree of ``transforms``.

    A cloud in a frame that is not optical and has no normals takes its own frame's origin as
    its viewpoint (the node's ``sensor_frame`` set to the cloud's frame).
    """

    def __init__(self, transforms: TransformBuffer, count: int):
        self.transforms = transforms
        self.count = int(count)
        self.recent: list = []   # CloudItem, newest first

    def add(self, header, cloud) -> CloudToPlan:
        """The cloud to plan on after ``cloud`` (with its message's ``header``) arrived.

        Raises
        ------
        TransformError
            When no transform of the bag brings the cloud's frame into a fixed frame.
        Refusal
            When the newest cloud cannot be moved into that frame at its stamp.
        """
        frame = header.frame_id
        root = self.transforms.root_of(frame)
        if root == frame:
            raise TransformError(f'no transform brings frame "{frame}" into a fixed frame')
        self.recent = [CloudItem(header, None, cloud)] + self.recent[:self.count - 1]
        settings = {'sensor_frame': frame, 'viewpoint': NO_POINT, 'target_frame': root}
        return cloud_to_plan(self.recent, settings, self.transforms.lookup)
