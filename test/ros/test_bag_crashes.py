"""What a replay leaves when it is stopped: Ctrl-C exits 130 without a traceback, and a run
killed with SIGKILL leaves an output bag that opens with every whole grasp written before the
kill, beside its JSON lines; ``reindex`` mends a bag cut at any byte."""
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import Reader
from geometry_msgs.msg import PoseStamped

from fingertip_grasp_ros.ros.bag_writer import BagWriter, reindex
from fingertip_grasp_ros.ros.bags import CLOUD_TYPE
from fingertip_grasp_ros.ros.pointcloud2 import pack_cloud, to_ros_message
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.tools.cli import main
from fingertip_grasp_ros.tools.replay import GRASP_TOPICS
from fingertip_grasp_ros.tools.scan import record_scan

from node_helpers import wait_for

COMMAND = str(Path(sys.executable).with_name('fingertip-grasp'))
#: Grasps exist on these views with rubber-like friction (see test_bags).
PLANNER = ['--friction', '1.0', '--max-rounds', '60', '--time-budget', '60']


@pytest.fixture(scope='module')
def scan_bag(tmp_path_factory):
    """Six views of the bunny, recorded in mcap (the default)."""
    bag = str(tmp_path_factory.mktemp('scans') / 'bunny')
    record_scan(load_object('bunny'), bag, 6, rng=np.random.default_rng(0))
    return bag


def records_of(path: Path) -> list:
    """The whole JSON lines of ``path`` (a line being written is not one yet)."""
    if not path.exists():
        return []
    lines = path.read_text().split('\n')[:-1]  # whatever follows the last newline is partial
    return [json.loads(line) for line in lines]


def grasp_counts(bag: str) -> dict:
    """Messages per output topic of ``bag``, each deserialised (a cut one would fail)."""
    reader = Reader(bag)
    reader.open()
    try:
        counts = {connection.topic: 0 for connection in reader.connections}
        for connection, _, raw in reader.messages():
            if connection.topic == '/grasp/pose':
                assert deserialize_message(bytes(raw), PoseStamped).header.frame_id
            counts[connection.topic] += 1
    finally:
        reader.close()
    return counts


def start(*arguments) -> subprocess.Popen:
    """``fingertip-grasp`` in a process group of its own (setsid), as a shell runs a foreground
    job."""
    return subprocess.Popen([COMMAND, *arguments], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=dict(os.environ),
                            start_new_session=True)


def ctrl_c(process: subprocess.Popen) -> None:
    """What Ctrl-C in a terminal does: SIGINT to the job's whole process group."""
    os.killpg(process.pid, signal.SIGINT)


def start_replay(scan_bag: str, out: Path, *options) -> subprocess.Popen:
    return start('replay', scan_bag, '--out', str(out), *PLANNER, *options)


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_a_replay_killed_mid_run_leaves_a_bag_that_opens_with_its_whole_grasps(
        tmp_path, scan_bag, manifold, storage):
    out = tmp_path / 'out'
    replay = start_replay(scan_bag, out, '--storage', storage)
    try:
        # Killed once a grasp is recorded and before the last cloud is planned.
        assert wait_for(lambda: any(r['success'] for r in records_of(out / 'replay.jsonl'))
                        or replay.poll() is not None, 600.0)
        assert replay.poll() is None, replay.communicate()[1][-3000:]
        replay.send_signal(signal.SIGKILL)
        replay.wait(60)
    finally:
        if replay.poll() is None:
            replay.kill()
    records = records_of(out / 'replay.jsonl')
    assert 1 <= len(records) < 6
    bag = str(out / 'grasps')
    assert next(Path(bag).glob('*.mcap' if storage == 'mcap' else '*.db3'))
    counts = grasp_counts(bag)
    grasps = sum(record['success'] for record in records)
    # Each grasp's four messages are whole; the bag is written before its JSON line.
    assert set(counts) == set(GRASP_TOPICS)
    assert len(set(counts.values())) == 1, counts
    assert counts['/grasp/pose'] in (grasps, grasps + 1)


def test_ctrl_c_stops_an_offline_replay_with_130_and_keeps_what_was_written(
        tmp_path, scan_bag, manifold):
    out = tmp_path / 'out'
    replay = start_replay(scan_bag, out)
    try:
        assert wait_for(lambda: records_of(out / 'replay.jsonl') or replay.poll() is not None,
                        600.0)
        assert replay.poll() is None, replay.communicate()[1][-3000:]
        ctrl_c(replay)
        _, err = replay.communicate(timeout=120)
    finally:
        if replay.poll() is None:
            replay.kill()
    assert replay.returncode == 130, err[-3000:]
    assert 'Traceback' not in err and 'KeyboardInterrupt' not in err
    assert 'fingertip-grasp replay: interrupted' in err
    assert 1 <= len(records_of(out / 'replay.jsonl')) < 6
    assert len(set(grasp_counts(str(out / 'grasps')).values())) == 1  # closed, whole


def test_ctrl_c_stops_a_looping_publish_with_130_and_no_traceback(scan_bag):
    player = start('replay', scan_bag, '--publish', '--loop', '--rate', '20')
    try:
        published = 0
        while published < 8:  # into the second loop
            line = player.stdout.readline()
            assert line, player.communicate()[1][-3000:]
            published += line.startswith('published message')
        ctrl_c(player)
        _, err = player.communicate(timeout=60)
    finally:
        if player.poll() is None:
            player.kill()
    assert player.returncode == 130, err[-3000:]
    assert 'Traceback' not in err and 'KeyboardInterrupt' not in err


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_reindex_mends_a_bag_cut_inside_a_message(tmp_path, storage, capsys):
    bag = tmp_path / 'cut'
    writer = BagWriter(str(bag), {'/camera/depth/points': CLOUD_TYPE}, storage)
    cloud = to_ros_message(pack_cloud(np.random.default_rng(0).uniform(size=(500, 3))), 'cam')
    data = next(bag.glob('*.mcap' if storage == 'mcap' else '*.db3'))
    ends = []
    for index in range(4):
        writer.write('/camera/depth/points', 1_000_000 + index, cloud)
        writer.checkpoint()
        ends.append(data.stat().st_size)
    # The process dies here: the writer is never closed, and the bag loses its metadata and,
    # for mcap, its bytes from inside the third message on.
    (bag / 'metadata.yaml').unlink()
    expected = 4
    if storage == 'mcap':
        with data.open('r+b') as cut:
            cut.truncate(ends[1] + 30)  # 80 bytes into the third message's chunk
        expected = 2
    with pytest.raises(FileNotFoundError):
        Reader(bag)
    assert main(['reindex', str(bag)]) == 0
    assert f'{expected} messages' in capsys.readouterr().out
    reader = Reader(bag)
    reader.open()
    try:
        stamps = [stamp for _, stamp, _ in reader.messages()]
        assert [c.msgcount for c in reader.connections] == [expected]
    finally:
        reader.close()
    assert stamps == [1_000_000 + index for index in range(expected)]
    assert reindex(str(bag)) == expected  # a whole bag stays as it is
