"""rosbag2 workflows: scan -> replay round trips in both storages, bad bags, live playback."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rclpy
from numpy.testing import assert_allclose
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.rosbag2 import Reader, Writer
from rosbags.typesys import Stores, get_typestore
from geometry_msgs.msg import PoseStamped

from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.ros import bags
from fingertip_grasp_ros.ros.bag_writer import STORAGES, BagWriter
from fingertip_grasp_ros.ros.planner_node import RESULT_QOS
from fingertip_grasp_ros.ros.pointcloud2 import pack_cloud, to_point_cloud, to_ros_message
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.tools.cli import main
from fingertip_grasp_ros.tools.replay import replay_offline
from fingertip_grasp_ros.tools.scan import record_scan

from node_helpers import wait_for

#: Grasps exist on these views with rubber-like friction (see test_planner_node).
CONFIG = PlannerConfig(friction=1.0, max_rounds=60, time_budget=60)
CLI_PLANNER = ['--friction', '1.0', '--max-rounds', '60', '--time-budget', '60']


@pytest.fixture(scope='module')
def bunny():
    return load_object('bunny')


@pytest.mark.parametrize('storage, organized', [('sqlite3', True), ('mcap', False)])
def test_scan_then_replay_matches_planning_directly(tmp_path, bunny, manifold, storage,
                                                    organized):
    bag = str(tmp_path / 'scan')
    record_scan(bunny, bag, 3, storage=storage, organized=organized,
                     rng=np.random.default_rng(1), start_ns=1_700_000_000_000_000_000)
    reader = Reader(bag)
    reader.open()
    topics = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
    assert topics['/camera/depth/points'] == ('sensor_msgs/msg/PointCloud2', 3)
    clouds = list(bags.read_clouds(reader, '/camera/depth/points'))
    reader.close()
    stamps = [c.timestamp_ns for c in clouds]
    assert 1 / 30 <= (stamps[1] - stamps[0]) * 1e-9 <= 1 / 15  # a 15-30 Hz camera
    first = clouds[0].message
    assert first.header.frame_id == 'camera_depth_optical'
    assert (first.height, first.width) == ((480, 640) if organized else (1, first.width))

    jsonl, out_bag = tmp_path / 'replay.jsonl', str(tmp_path / 'grasps')
    summary = replay_offline(bag, every=2, jsonl_path=str(jsonl), out_bag=out_bag,
                                  config=CONFIG, seed=7, storage=storage)
    records = [json.loads(line) for line in jsonl.read_text().splitlines()]
    assert [r['index'] for r in records] == [0, 2] and summary.planned == 2
    assert summary.successes >= 1 and not summary.errors
    with GraspPlanner(CONFIG, manifold=manifold) as planner:
        for record in records:
            cloud = to_point_cloud(clouds[record["index"]].message)
            direct = planner.plan(cloud, rng=np.random.default_rng([7, record['index']]))
            assert record['success'] == direct.success
            if direct.success:
                assert_allclose(record['pose']['position'], direct.grasp.position)
                assert_allclose(record['joint_positions'], direct.grasp.joint_positions)
                assert_allclose(record['preshape_positions'], direct.grasp.preshape_positions)
                assert record['pose']['frame_id'] == 'camera_depth_optical'

    reader = Reader(out_bag)
    reader.open()
    counts = {c.topic: c.msgcount for c in reader.connections}
    assert counts == {topic: summary.successes for topic in (
        '/grasp/pose', '/grasp/joint_states', '/grasp/preshape', '/grasp/markers')}
    poses = [deserialize_message(bytes(raw), PoseStamped) for c, _, raw in
             reader.messages([c for c in reader.connections if c.topic == '/grasp/pose'])]
    reader.close()
    input_stamps = {(c.message.header.stamp.sec, c.message.header.stamp.nanosec) for c in clouds}
    assert all((p.header.stamp.sec, p.header.stamp.nanosec) in input_stamps for p in poses)


def write_bag(path, entries, storage='sqlite3'):
    """entries: (topic, msgtype, bytes) in order."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with Writer(path, version=9, storage_plugin=STORAGES[storage]) as writer:
        connections = {}
        for k, (topic, msgtype, raw) in enumerate(entries):
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=typestore)
            writer.write(connections[topic], 1_000_000_000 + k * 50_000_000, raw)


def small_cloud(frame='camera_depth_optical'):
    grid = np.stack(np.meshgrid(np.linspace(-0.05, 0.05, 40), np.linspace(-0.05, 0.05, 40)),
                    axis=-1).reshape(-1, 2)
    points = np.column_stack([grid, np.full(len(grid), 0.5)])
    return serialize_message(to_ros_message(pack_cloud(points), frame))


def test_bad_messages_are_reported_by_index_and_the_rest_is_processed(tmp_path, capsys):
    bag = str(tmp_path / 'mixed')
    good = small_cloud()
    write_bag(bag, [('/points', 'sensor_msgs/msg/PointCloud2', good),
                    ('/points', 'sensor_msgs/msg/PointCloud2', b'\x00\x01garbage'),
                    ('/points', 'sensor_msgs/msg/PointCloud2', small_cloud(frame='')),
                    ('/points', 'sensor_msgs/msg/PointCloud2', good)])
    code = main(['replay', bag, '--out', str(tmp_path / 'out'), '--max-rounds', '1'])
    captured = capsys.readouterr()
    assert code == 0  # two clouds were read and planned (a flat plate: no grasp, no crash)
    assert f'{bag}: message 1: does not deserialise' in captured.err
    assert f'{bag}: message 2: invalid cloud: empty frame_id' in captured.err
    assert '4 clouds, 2 planned' in captured.out
    records = [json.loads(line) for line in
               (tmp_path / 'out' / 'replay.jsonl').read_text().splitlines()]
    assert [r['success'] for r in records] == [False] * 4 and records[1]['reason']


def test_bags_that_cannot_be_used_exit_non_zero_with_the_reason(tmp_path, capsys):
    assert main(['replay', str(tmp_path / 'missing')]) == 2
    assert 'no such bag' in capsys.readouterr().err

    no_clouds = str(tmp_path / 'no_clouds')
    write_bag(no_clouds, [('/pose', 'geometry_msgs/msg/PoseStamped',
                           serialize_message(PoseStamped()))])
    assert main(['replay', no_clouds]) == 2
    assert 'no sensor_msgs/msg/PointCloud2 topic (topics: /pose)' in capsys.readouterr().err

    two = str(tmp_path / 'two_topics')
    write_bag(two, [('/a', 'sensor_msgs/msg/PointCloud2', small_cloud()),
                    ('/b', 'sensor_msgs/msg/PointCloud2', small_cloud())])
    assert main(['replay', two]) == 2
    assert 'choose one with --topic: /a, /b' in capsys.readouterr().err
    assert main(['replay', two, '--topic', '/b', '--out', str(tmp_path / 'o'),
                 '--max-rounds', '1']) == 0
    capsys.readouterr()

    only_garbage = str(tmp_path / 'garbage')
    write_bag(only_garbage, [('/points', 'sensor_msgs/msg/PointCloud2', b'\x00')])
    assert main(['replay', only_garbage, '--out', str(tmp_path / 'g')]) == 1
    assert 'message 0: does not deserialise' in capsys.readouterr().err


@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
def test_truncated_bag_files_are_reported(tmp_path, capsys, bunny, storage):
    bag = str(tmp_path / 'cut')
    record_scan(bunny, bag, 3, storage=storage, rng=np.random.default_rng(0))
    data = next(p for p in Path(bag).iterdir() if p.suffix in ('.db3', '.mcap'))
    data.write_bytes(data.read_bytes()[:data.stat().st_size // 3])
    code = main(['replay', bag, '--out', str(tmp_path / 'o'), '--max-rounds', '1'])
    err = capsys.readouterr().err
    assert code == 2 and f'{bag}: cannot open the bag' in err  # nothing usable: non-zero


def test_publish_plays_a_bag_into_a_running_node(tmp_path, bunny, manifold, ros_context, spin):
    bag = str(tmp_path / 'live')
    record_scan(bunny, bag, 2, rng=np.random.default_rng(0))
    node = subprocess.Popen(
        [str(Path(sys.executable).with_name('planner_node')), '--ros-args',
         '-p', 'friction:=1.0', '-p', 'max_rounds:=60', '-p', 'time_budget:=60.0'],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=dict(os.environ))
    try:
        client = spin(rclpy.create_node('bag_test', context=ros_context))
        poses = []
        client.create_subscription(PoseStamped, '/grasp/pose', poses.append, RESULT_QOS)
        assert wait_for(lambda: client.count_publishers('/grasp/pose') > 0, 60.0)
        player = subprocess.run(
            [str(Path(sys.executable).with_name('fingertip-grasp')), 'replay', bag,
             '--publish', '--rate', '2'],
            capture_output=True, text=True, timeout=120, env=dict(os.environ))
        assert player.returncode == 0, player.stderr
        # The recorded /camera/depth/points goes to `points`, where the node listens unremapped.
        assert 'recorded on /camera/depth/points on /points' in player.stdout
        assert 'published message 0' in player.stdout and 'published 2 clouds' in player.stdout
        assert wait_for(lambda: poses, 120.0), node.stdout
        assert poses[0].header.frame_id == 'camera_depth_optical'
    finally:
        node.terminate()
        try:
            node.wait(20)
        except subprocess.TimeoutExpired:
            node.kill()
            output, _ = node.communicate(timeout=10)
            raise AssertionError('planner_node did not exit within 20 s of SIGTERM; its '
                                 'last output:\n' + output[-3000:])


def test_replay_fuses_views_with_the_camera_poses_on_tf(tmp_path, manifold):
    """Four frames of the milk box on a table, the camera circling it: fused two at a time in
    the table's frame, with each camera's origin from /tf, the opposite sides meet."""
    bag = str(tmp_path / 'table')
    record_scan(load_object('milk_box'), bag, 4, table=True, rng=np.random.default_rng(3),
                start_ns=1_700_000_000_000_000_000)
    jsonl = tmp_path / 'fused.jsonl'
    summary = replay_offline(bag, every=1, jsonl_path=str(jsonl), out_bag=None, fuse=2,
                             config=PlannerConfig(fingertip_radius=0.026, max_rounds=20,
                                                  time_budget=60))
    records = [json.loads(line) for line in jsonl.read_text().splitlines()]
    assert [r.get('fused') for r in records] == [1, 2, 2, 2]
    assert summary.planned == 4 and not summary.errors
    fused = [r for r in records if r.get('fused') == 2 and r['success']]
    assert fused, [r['reason'] for r in records]
    assert all(r['pose']['frame_id'] == 'table' for r in fused)
    with pytest.raises(ValueError, match='no /tf'):
        bare = str(tmp_path / 'bare')
        with BagWriter(bare, {'/camera/depth/points': bags.CLOUD_TYPE}) as writer:
            writer.write('/camera/depth/points', 1, to_ros_message(
                pack_cloud(np.random.default_rng(0).uniform(size=(200, 3))),
                'camera_depth_optical'))
        replay_offline(bare, fuse=2)


def play_and_receive(bag, ros_context, spin, **options):
    """Play ``bag`` with publish_bag in a thread; return the clouds and /clock messages this
    context received."""
    import threading
    from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import PointCloud2
    listener = spin(rclpy.create_node('bag_listener', context=ros_context))
    clouds, clocks = [], []
    listener.create_subscription(PointCloud2, '/camera/depth/points', clouds.append,
                                 qos_profile_sensor_data)
    listener.create_subscription(Clock, '/clock', clocks.append,
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    done = threading.Event()
    player = threading.Thread(target=lambda: (bags.publish_bag(
        bag, report=lambda _: None, stop=done, loop=True, **options)))
    player.start()
    try:
        assert wait_for(lambda: len(clouds) >= 3 and len(clocks) >= 3 * bool(
            options.get('clock')), 30.0), (len(clouds), len(clocks))
    finally:
        done.set()
        player.join(10.0)
    return clouds, clocks


def test_publish_restamps_clouds_to_now_by_default(tmp_path, bunny, ros_context, spin):
    bag = str(tmp_path / 'old')
    record_scan(bunny, bag, 2, rng=np.random.default_rng(0), start_ns=1_600_000_000 * 10 ** 9)
    import time
    before = time.time()
    clouds, _ = play_and_receive(bag, ros_context, spin)
    stamps = [c.header.stamp.sec + c.header.stamp.nanosec * 1e-9 for c in clouds]
    assert all(before - 1.0 <= s <= time.time() + 1.0 for s in stamps), stamps


def test_publish_with_clock_keeps_the_recorded_stamps_and_publishes_bag_time(
        tmp_path, bunny, ros_context, spin):
    bag = str(tmp_path / 'old')
    start = 1_600_000_000 * 10 ** 9
    record_scan(bunny, bag, 2, rng=np.random.default_rng(0), start_ns=start)
    clouds, clocks = play_and_receive(bag, ros_context, spin, clock=True)
    recorded = {start, start + 50_000_000}  # 20 Hz
    assert {c.header.stamp.sec * 10 ** 9 + c.header.stamp.nanosec for c in clouds} <= recorded
    clock_ns = [c.clock.sec * 10 ** 9 + c.clock.nanosec for c in clocks]
    assert all(start - 10 ** 9 <= t <= start + 2 * 10 ** 9 for t in clock_ns), clock_ns[:5]


def test_ctrl_c_inside_deserialisation_is_not_taken_for_a_bad_message():
    # pybind11 turns a KeyboardInterrupt raised during rclpy's deserialisation into a
    # TypeError caused by it; a reader that skips bad messages must still stop.
    from fingertip_grasp_ros.ros.bags import _raise_if_interrupted
    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as interrupt:
            raise TypeError('Unable to convert function return value') from interrupt
    except TypeError as error:
        with pytest.raises(KeyboardInterrupt):
            _raise_if_interrupted(error)
    _raise_if_interrupted(ValueError('a truly bad message'))  # nothing to raise
