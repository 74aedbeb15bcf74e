"""planner_node as its own process, driven from this one over a private ROS domain."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from rclpy.qos import qos_profile_sensor_data
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState, PointCloud2
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from fingertip_grasp_ros.core.hand.barrett import JOINT_NAMES
from fingertip_grasp_ros.ros.planner_node import RESULT_QOS

from node_helpers import PARTIAL_VIEW_PARAMETERS, call, optical_cloud_message, wait_for

NODE = Path(sys.executable).with_name('planner_node')


def start_node(*ros_arguments):
    def ros_value(value):  # ROS parameter syntax writes booleans in lower case
        return str(value).lower() if isinstance(value, bool) else value
    parameters = [item for p in PARTIAL_VIEW_PARAMETERS
                  for item in ('-p', f'{p.name}:={ros_value(p.value)}')]
    return subprocess.Popen([str(NODE), '--ros-args', *parameters, *ros_arguments],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=dict(os.environ))


def stop(process, sig=signal.SIGINT, timeout=10.0):
    process.send_signal(sig)
    try:
        return process.wait(timeout)
    finally:
        if process.poll() is None:
            process.kill()


def assert_clean_exit(process, code, signalled_at):
    """The node, signalled at ``signalled_at`` (monotonic), exited 0 within 8 s, without a
    traceback or an unretrieved exception on its output."""
    output = process.stdout.read()
    assert code == 0, output
    assert time.monotonic() - signalled_at < 8.0
    assert 'Traceback' not in output and 'never retrieved' not in output, output


@pytest.fixture
def node_process(manifold):
    process = start_node('-p', 'auto_plan:=false', '-r', 'points:=/camera/depth/points')
    try:
        yield process
    finally:
        if process.poll() is None:
            stop(process)


def test_separate_process_plans_a_published_partial_view(node_process, ros_context, spin,
                                                         bunny_partial_view):
    client = spin(rclpy.create_node('test_driver', context=ros_context))
    publisher = client.create_publisher(PointCloud2, '/camera/depth/points',
                                        qos_profile_sensor_data)
    received = {}
    for topic, kind in (('/grasp/pose', PoseStamped), ('/grasp/joint_states', JointState),
                        ('/grasp/markers', MarkerArray)):
        client.create_subscription(kind, topic, lambda m, t=topic: received.setdefault(t, m),
                                   RESULT_QOS)
    assert wait_for(lambda: publisher.get_subscription_count() > 0, 60.0), \
        'the node never subscribed to the remapped topic'
    stamp = client.get_clock().now().to_msg()
    # The view's valid points only (27 000, 0.3 MB): a whole 640x480 frame (3.7 MB) exceeds
    # Fast DDS's default shared-memory segment and best-effort UDP fragments get lost between
    # processes (msg_docs/planner_node.md, "Large clouds").
    message = optical_cloud_message(bunny_partial_view, stamp, dense=True)
    service = client.create_client(Trigger, '/plan_grasp')
    for _ in range(20):  # sensor-data QoS is best effort: resend until the node has one
        publisher.publish(message)
        time.sleep(0.5)
        response = call(service, timeout=180.0)
        if not response.message.startswith('NO_CLOUD'):
            break
    if not response.success:
        stop(node_process)
        pytest.fail(f'{response.message}; node output:\n{node_process.stdout.read()}')
    assert wait_for(lambda: len(received) == 3, 20.0), sorted(received)
    pose = received['/grasp/pose']
    assert pose.header.frame_id == 'camera_depth_optical'
    values = [pose.pose.position.x, pose.pose.position.y, pose.pose.position.z]
    assert np.all(np.isfinite(values))
    q = pose.pose.orientation
    assert abs(np.linalg.norm([q.x, q.y, q.z, q.w]) - 1.0) < 1e-6
    joints = received['/grasp/joint_states']
    assert list(joints.name) == list(JOINT_NAMES) and np.all(np.isfinite(joints.position))
    assert joints.header.frame_id == 'camera_depth_optical'
    assert all(m.header.frame_id == 'camera_depth_optical'
               for m in received['/grasp/markers'].markers)
    assert stop(node_process) == 0


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_signal_mid_plan_exits_cleanly_within_seconds(manifold, ros_context, spin,
                                                      bunny_partial_view, sig):
    from rclpy.action import ActionClient
    from fingertip_grasp_interfaces.action import PlanGrasp as PlanGraspAction
    # No grasp passes Q > 0.99: the plan runs until the signal ends it.
    process = start_node('-p', 'auto_plan:=false', '-p', 'min_quality:=0.99',
                         '-p', 'max_rounds:=10000', '-p', 'time_budget:=600.0',
                         '-p', 'plan_timeout:=60.0')
    try:
        client = spin(rclpy.create_node('test_signaller', context=ros_context))
        action = ActionClient(client, PlanGraspAction, 'plan_grasp')
        assert action.wait_for_server(timeout_sec=60.0)
        feedback = []
        goal = action.send_goal_async(
            PlanGraspAction.Goal(cloud=optical_cloud_message(bunny_partial_view, Time(sec=30),
                                                             dense=True)),
            feedback_callback=lambda message: feedback.append(message.feedback))
        assert wait_for(goal.done, 30.0) and goal.result().accepted
        # The signal comes while the worker is inside the search of a plan, as its feedback
        # says, not merely after a guessed delay.
        assert wait_for(lambda: any(f.stage == 'search' and f.rounds >= 1 for f in feedback),
                        120.0), [f.stage for f in feedback]
        started = time.monotonic()
        assert_clean_exit(process, stop(process, sig, timeout=10.0), started)
    finally:
        if process.poll() is None:
            process.kill()


def test_a_signal_answers_a_request_waiting_behind_an_automatic_plan(manifold, ros_context,
                                                                    spin, bunny_partial_view):
    # No grasp passes Q > 0.99: the automatic plan would run for its whole plan_timeout.
    process = start_node('-p', 'auto_plan:=true', '-p', 'min_quality:=0.99',
                         '-p', 'max_rounds:=10000', '-p', 'time_budget:=600.0',
                         '-p', 'plan_timeout:=60.0', '-p', 'max_cloud_age:=0.0')
    try:
        client = spin(rclpy.create_node('test_waiting_caller', context=ros_context))
        publisher = client.create_publisher(PointCloud2, 'points', qos_profile_sensor_data)
        service = client.create_client(Trigger, 'plan_grasp')
        assert wait_for(lambda: publisher.get_subscription_count() > 0, 60.0)
        assert service.wait_for_service(timeout_sec=60.0)
        first = optical_cloud_message(bunny_partial_view, Time(sec=10), dense=True)
        second = optical_cloud_message(bunny_partial_view, Time(sec=20), dense=True)
        for message in (first, first, first, second, second, second):
            publisher.publish(message)  # best effort: a few times each
            time.sleep(0.3)
        future = service.call_async(Trigger.Request())  # waits behind the automatic plan
        time.sleep(1.5)
        assert not future.done()
        started = time.monotonic()
        process.send_signal(signal.SIGINT)
        assert wait_for(future.done, 10.0), 'the waiting caller got no answer'
        assert not future.result().success
        assert 'SHUTTING_DOWN' in future.result().message, future.result().message
        assert_clean_exit(process, process.wait(15.0), started)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()


def test_organised_clouds_played_from_a_bag_reach_the_node_and_are_fresh(
        manifold, ros_context, spin, tmp_path):
    from fingertip_grasp_ros.sim.objects import load_object
    from fingertip_grasp_ros.tools.scan import record_scan
    bag = str(tmp_path / 'organised')
    # Organised 640x480 frames (3.7 MB each), recorded long ago.
    record_scan(load_object('bunny'), bag, 3, organized=True, rng=np.random.default_rng(0),
                start_ns=1_600_000_000 * 10 ** 9)
    # No remap: replay --publish plays on the node's own `points`.
    process = start_node('-p', 'auto_plan:=false', '-p', 'max_cloud_age:=30.0')
    try:
        client = spin(rclpy.create_node('test_bag_caller', context=ros_context))
        service = client.create_client(Trigger, '/plan_grasp')
        assert service.wait_for_service(timeout_sec=60.0)
        player = subprocess.run(
            [str(NODE.with_name('fingertip-grasp')), 'replay', bag, '--publish'],
            capture_output=True, text=True, timeout=120, env=dict(os.environ))
        assert player.returncode == 0, player.stderr
        stamps = [line.split('stamp ')[1].split(')')[0] for line in player.stdout.splitlines()
                  if line.startswith('published message ')]
        assert len(stamps) == 3, player.stdout
        time.sleep(1.0)  # the node takes what is still queued
        response = call(service, timeout=180.0)
        # An organised frame arrived and, restamped, was fresh enough to plan on.
        assert response.message.startswith(('OK', 'NO_GRASP')), response.message
        assert any(stamp in response.message for stamp in stamps), (response.message,
                                                                     player.stdout)
    finally:
        if process.poll() is None:
            stop(process)
