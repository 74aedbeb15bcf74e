"""Faults and hostile input against the node (docs/robustness.md), each with what a user sees."""
import logging
import time

import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import PointCloud2
from std_srvs.srv import Trigger

from fingertip_grasp_ros.core import planner as planner_module
from fingertip_grasp_ros.core.hand.reachability import ReachabilityConfig, cache_key
from fingertip_grasp_ros.core.hand.urdf import default_urdf_path
from fingertip_grasp_ros.ros.messages import check_finite_grasp
from fingertip_grasp_ros.ros.planner_node import RESULT_QOS, PlannerNode
from fingertip_grasp_ros.ros.pointcloud2 import pack_cloud, to_ros_message

import node_helpers
from node_helpers import PARTIAL_VIEW_PARAMETERS, call, optical_cloud_message, wait_for


def make_node(ros_context, spin, *overrides):
    return spin(PlannerNode(context=ros_context, parameter_overrides=[
        Parameter('auto_plan', value=False), *PARTIAL_VIEW_PARAMETERS, *overrides]))


def publish_until_received(node, publisher, message, count=1):
    return node_helpers.publish_until_received(node, publisher, message, count,
                                               attempts=50, wait=0.2)


@pytest.fixture
def driver(ros_context, spin):
    node = spin(rclpy.create_node('fault_driver', context=ros_context))
    node.cloud_publisher = node.create_publisher(PointCloud2, 'points', qos_profile_sensor_data)
    node.plan = node.create_client(Trigger, 'plan_grasp')
    return node


def test_an_exception_in_the_planner_is_reported_and_the_worker_lives_on(
        ros_context, spin, driver, manifold, bunny_partial_view, monkeypatch):
    node = make_node(ros_context, spin)
    real_plan = planner_module.GraspPlanner.plan
    calls = []

    def failing_once(self, *args, **kwargs):  # a fault injected into the real planner
        calls.append(1)
        if len(calls) == 1:
            raise RuntimeError('injected fault')
        return real_plan(self, *args, **kwargs)
    monkeypatch.setattr(planner_module.GraspPlanner, 'plan', failing_once)
    assert wait_for(lambda: driver.cloud_publisher.get_subscription_count() > 0)
    publish_until_received(node, driver.cloud_publisher,
                           optical_cloud_message(bunny_partial_view, driver.get_clock().now()
                                                 .to_msg()))
    response = call(driver.plan)
    assert not response.success
    assert response.message.startswith(
        'PLANNER_ERROR: planner error: RuntimeError: injected fault'), response.message
    assert node.counters['failed'] == 1 and node._worker.is_alive()
    response = call(driver.plan)
    assert response.success, response.message


def test_a_plan_over_its_timeout_stops_and_publishes_nothing(ros_context, spin, driver,
                                                            manifold, bunny_partial_view):
    # No grasp can pass Q > 0.99, so the planner would run all its rounds.
    node = make_node(ros_context, spin, Parameter('min_quality', value=0.99),
                     Parameter('max_rounds', value=10000), Parameter('time_budget', value=600.0),
                     Parameter('plan_timeout', value=1.0))
    poses = []
    driver.create_subscription(PoseStamped, 'grasp/pose', poses.append, RESULT_QOS)
    assert wait_for(lambda: driver.cloud_publisher.get_subscription_count() > 0)
    publish_until_received(node, driver.cloud_publisher,
                           optical_cloud_message(bunny_partial_view, driver.get_clock().now()
                                                 .to_msg()))
    started = time.monotonic()
    response = call(driver.plan)
    assert not response.success and response.message.startswith('TIMEOUT'), response.message
    assert time.monotonic() - started < 10.0
    time.sleep(1.0)
    assert poses == [] and node.counters['published'] == 0


def test_stamps_and_frames_are_checked(ros_context, spin, driver, manifold, bunny_partial_view):
    node = make_node(ros_context, spin, Parameter('max_cloud_age', value=5.0))
    assert wait_for(lambda: driver.cloud_publisher.get_subscription_count() > 0)
    now = driver.get_clock().now().to_msg()
    for stamp in (Time(sec=now.sec - 60, nanosec=0), Time(sec=now.sec + 60, nanosec=0),
                  Time(sec=now.sec, nanosec=1_500_000_000)):
        message = optical_cloud_message(bunny_partial_view, stamp, dense=True)
        publish_until_received(node, driver.cloud_publisher, message)
    assert node.counters['rejected'] == node.counters['received']
    response = call(driver.plan)
    assert not response.success  # the newest cloud's stamp is the answer
    assert response.message.startswith('CLOUD_REFUSED: the newest cloud was refused: stamp '
                                       'nanosec 1500000000'), response.message


def test_absurd_and_tiny_clouds_are_rejected_and_the_next_valid_cloud_plans(
        ros_context, spin, driver, manifold, bunny_partial_view):
    node = make_node(ros_context, spin)
    assert wait_for(lambda: driver.cloud_publisher.get_subscription_count() > 0)
    rng = np.random.default_rng(0)
    for points in (rng.uniform(size=(500, 3)) * 1e30, rng.uniform(size=(500, 3)) * 1e-40,
                   np.full((100, 3), np.inf)):
        publish_until_received(node, driver.cloud_publisher,
                               to_ros_message(pack_cloud(points), 'camera_depth_optical'))
    assert node.counters['rejected'] == 3
    publish_until_received(node, driver.cloud_publisher,
                           optical_cloud_message(bunny_partial_view, driver.get_clock().now()
                                                 .to_msg()))
    response = call(driver.plan)
    assert response.success, response.message


def test_concurrent_service_calls_are_all_answered(ros_context, spin, driver, manifold,
                                                   bunny_partial_view):
    node = make_node(ros_context, spin)
    assert wait_for(lambda: driver.cloud_publisher.get_subscription_count() > 0)
    publish_until_received(node, driver.cloud_publisher,
                           optical_cloud_message(bunny_partial_view, driver.get_clock().now()
                                                 .to_msg()))
    clients = [spin(rclpy.create_node(f'caller_{k}', context=ros_context)) for k in range(6)]
    services = [c.create_client(Trigger, 'plan_grasp') for c in clients]
    for service in services:
        assert service.wait_for_service(timeout_sec=10)
    futures = [service.call_async(Trigger.Request()) for service in services]
    assert wait_for(lambda: all(f.done() for f in futures), 180.0)
    answers = [f.result() for f in futures]
    assert all(a.success for a in answers), [a.message for a in answers]


def test_a_corrupted_reachability_cache_is_rebuilt_on_start(ros_context, spin, driver,
                                                          tmp_path, monkeypatch, caplog,
                                                          bunny_partial_view):
    monkeypatch.setenv('FINGERTIP_GRASP_CACHE', str(tmp_path))
    config = ReachabilityConfig(samples=2000)
    cached = tmp_path / f'reachability-{cache_key(config, default_urdf_path())}.npz'
    cached.write_bytes(b'PK\x03\x04 this is not an npz file')
    node = make_node(ros_context, spin, Parameter('reachability_samples', value=2000))
    assert wait_for(lambda: driver.cloud_publisher.get_subscription_count() > 0)
    publish_until_received(node, driver.cloud_publisher,
                           optical_cloud_message(bunny_partial_view, driver.get_clock().now()
                                                 .to_msg()))
    with caplog.at_level(logging.WARNING, logger='fingertip_grasp_ros.core.hand.reachability'):
        response = call(driver.plan)
    assert 'planner error' not in response.message, response.message
    assert any('unreadable' in r.getMessage() for r in caplog.records)
    assert np.load(cached)['actuated'].shape == (2000, 4)  # rebuilt and valid


def test_nothing_non_finite_is_ever_published():
    from fingertip_grasp_ros.core.planner_results import Grasp
    from fingertip_grasp_ros.core.hand.barrett import JOINT_NAMES
    good = dict(joint_names=JOINT_NAMES, joint_positions=np.zeros(8),
                preshape_positions=np.zeros(8), position=np.zeros(3),
                quat_xyzw=np.array([0, 0, 0, 1.0]), contacts=np.zeros((3, 3)),
                contact_normals=np.eye(3), target_contacts=np.zeros((3, 3)), quality=0.1,
                residual=0.1, psi=0.0, contact_error=0.0, frame_id='f')
    check_finite_grasp(Grasp(**good))
    for name, value in (('joint_positions', np.full(8, np.nan)),
                        ('position', np.array([0, np.inf, 0])),
                        ('quat_xyzw', np.array([0, 0, 0, 2.0]))):
        with pytest.raises(ValueError, match='non-finite|unit quaternion'):
            check_finite_grasp(Grasp(**{**good, name: value}))


def test_stamps_that_jump_back_like_a_looping_bag_are_accepted(ros_context, spin, driver,
                                                             manifold, bunny_partial_view):
    # A bag replayed with --loop (or simulated time reset) sends stamps that go backwards; with
    # max_cloud_age off (the default) every cloud is accepted and the latest one is planned.
    node = make_node(ros_context, spin)
    assert wait_for(lambda: driver.cloud_publisher.get_subscription_count() > 0)
    now = driver.get_clock().now().to_msg()
    for stamp in (now, Time(sec=now.sec - 3600, nanosec=now.nanosec), Time(sec=1, nanosec=0)):
        publish_until_received(node, driver.cloud_publisher,
                               optical_cloud_message(bunny_partial_view, stamp, dense=True))
    assert node.counters['rejected'] == 0
    poses = []
    driver.create_subscription(PoseStamped, 'grasp/pose', poses.append, RESULT_QOS)
    response = call(driver.plan)
    assert response.success, response.message
    assert wait_for(lambda: poses, 10.0)
    assert (poses[-1].header.stamp.sec, poses[-1].header.stamp.nanosec) == (1, 0)
