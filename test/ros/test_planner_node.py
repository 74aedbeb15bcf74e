"""The node in-process: each test with its own rclpy context and executor thread."""
import time

import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from geometry_msgs.msg import PoseArray, PoseStamped
from sensor_msgs.msg import JointState, PointCloud2
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from fingertip_grasp_ros.core.hand.barrett import JOINT_NAMES
from fingertip_grasp_ros.ros.planner_node import RESULT_QOS, PlannerNode
from fingertip_grasp_ros.ros.pointcloud2 import pack_cloud, to_ros_message

from node_helpers import PARTIAL_VIEW_PARAMETERS, call, optical_cloud_message, wait_for

@pytest.fixture
def node(ros_context, spin, manifold):
    return spin(PlannerNode(context=ros_context, parameter_overrides=[
        Parameter('auto_plan', value=False), *PARTIAL_VIEW_PARAMETERS]))


@pytest.fixture
def client_node(ros_context, spin):
    return spin(rclpy.create_node('test_client', context=ros_context))


def test_service_without_a_cloud_says_so(node, client_node):
    response = call(client_node.create_client(Trigger, 'plan_grasp'))
    assert not response.success
    assert response.message == 'NO_CLOUD: no cloud received on /points yet (no cloud)'


def test_bad_clouds_are_counted_and_the_node_keeps_serving(node, client_node):
    publisher = client_node.create_publisher(PointCloud2, 'points', qos_profile_sensor_data)
    assert wait_for(lambda: publisher.get_subscription_count() > 0)
    broken = PointCloud2(height=1, width=10, point_step=0, row_step=0)
    publisher.publish(broken)
    no_frame = to_ros_message(pack_cloud(np.random.default_rng(0).uniform(size=(100, 3))), '')
    publisher.publish(no_frame)
    assert wait_for(lambda: node.counters['rejected'] >= 2)
    response = call(client_node.create_client(Trigger, 'plan_grasp'))
    # The newest cloud is the answer: refused, with why.
    assert not response.success and response.message.startswith('CLOUD_REFUSED: ')
    assert 'empty frame_id' in response.message


def test_plans_on_request_and_publishes_latched_results(node, client_node,
                                                        bunny_partial_view):
    publisher = client_node.create_publisher(PointCloud2, 'points', qos_profile_sensor_data)
    assert wait_for(lambda: publisher.get_subscription_count() > 0)
    stamp = client_node.get_clock().now().to_msg()
    publisher.publish(optical_cloud_message(bunny_partial_view, stamp))
    assert wait_for(lambda: node.counters['received'] - node.counters['rejected'] >= 1)
    response = call(client_node.create_client(Trigger, 'plan_grasp'))
    assert response.success, response.message
    assert response.message.startswith('OK: 1 grasp of 1 asked; best Q')
    assert f"cloud 'camera_depth_optical' @ {stamp.sec}.{stamp.nanosec:09d}" in response.message

    received = {}
    for topic, kind in (('grasp/pose', PoseStamped), ('grasp/joint_states', JointState),
                        ('grasp/preshape', JointState), ('grasp/candidates', PoseArray),
                        ('grasp/markers', MarkerArray)):
        # Subscribed after the fact: transient-local delivers the last grasp anyway.
        client_node.create_subscription(kind, topic, lambda m, t=topic: received.setdefault(t, m),
                                        RESULT_QOS)
    assert wait_for(lambda: len(received) == 5, 10.0), sorted(received)
    pose = received['grasp/pose']
    assert pose.header.frame_id == 'camera_depth_optical' and pose.header.stamp == stamp
    q = pose.pose.orientation
    assert abs(np.linalg.norm([q.x, q.y, q.z, q.w]) - 1) < 1e-6
    joints = received['grasp/joint_states']
    assert list(joints.name) == list(JOINT_NAMES) and len(joints.position) == len(joints.name)
    assert np.all(np.isfinite(joints.position))
    preshape = received['grasp/preshape']
    assert list(preshape.name) == list(JOINT_NAMES) and preshape.header.stamp == stamp
    flexions = [JOINT_NAMES.index(f'{f}_proximal_joint') for f in ('f1', 'f2', 'f3')]
    # the fingers close from the pre-shape: none ends more open; one that touched the object
    # right where it was opened to has not moved
    opened, closed = np.array(preshape.position)[flexions], np.array(joints.position)[flexions]
    assert np.all(opened <= closed) and np.any(opened < closed)
    markers = received['grasp/markers'].markers
    namespaces = {m.ns for m in markers}
    assert {'contacts', 'friction_cones', 'fingertip_units', 'hand'} <= namespaces
    assert all(m.header.frame_id == 'camera_depth_optical' for m in markers)
    assert len(received['grasp/candidates'].poses) >= 1


def test_bad_parameters_are_rejected_alone_and_in_batches(node):
    for bad in ([Parameter('friction', value=float('nan'))],
                [Parameter('friction', value=-1.0)],
                [Parameter('max_rounds', value='many')],
                [Parameter('friction', value=0.8), Parameter('cone_edges', value=1)]):
        results = node.set_parameters_atomically(bad)
        assert not results.successful and results.reason
    assert node.get_parameter('friction').value == 1.0
    assert not node.set_parameters([Parameter('reachability_samples', value=10)])[0].successful
    assert node.set_parameters_atomically([Parameter('friction', value=0.8)]).successful
    assert node.get_parameter('friction').value == 0.8


def test_clouds_faster_than_planning_latest_wins(ros_context, spin, client_node, manifold,
                                                  bunny_partial_view):
    node = spin(PlannerNode(context=ros_context, parameter_overrides=[
        Parameter('auto_plan', value=True), Parameter('max_rounds', value=3)]))
    publisher = client_node.create_publisher(PointCloud2, 'points', qos_profile_sensor_data)
    assert wait_for(lambda: publisher.get_subscription_count() > 0)
    message = optical_cloud_message(bunny_partial_view, client_node.get_clock().now().to_msg())
    for _ in range(20):
        publisher.publish(message)
        time.sleep(0.02)
    # Sensor-data QoS keeps the last 5: a busy machine may deliver fewer than 20.
    assert wait_for(lambda: node.counters['received'] >= 10)
    assert wait_for(lambda: node.counters['planned'] >= 1, 60.0)
    # Replaced while one plan ran: no backlog, most clouds were never planned.
    assert node.counters['dropped'] >= node.counters['received'] // 2
    assert wait_for(lambda: node.idle, 60.0)
    assert node.counters['planned'] + node.counters['dropped'] == node.counters['received']
