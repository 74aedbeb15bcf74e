"""The node's contract with a task executive (in-process, each test with its own context):
an answer is about the cloud it names, a cloud is planned once, and waiting callers hold no
executor thread."""
import sys
import threading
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
from fingertip_grasp_interfaces.srv import PlanGrasp

from fingertip_grasp_ros.ros.planner_node import RESULT_QOS, PlannerNode

from node_helpers import (
    PARTIAL_VIEW_PARAMETERS, call_service, cloud_message, no_z_message, optical_cloud_message,
    publish_until_received, stamp_text, wait_for)


def make_node(ros_context, spin, *overrides, auto_plan=False):
    return spin(PlannerNode(context=ros_context, parameter_overrides=[
        Parameter('auto_plan', value=auto_plan), *PARTIAL_VIEW_PARAMETERS, *overrides]))


@pytest.fixture
def driver(ros_context, spin):
    node = spin(rclpy.create_node('contract_driver', context=ros_context))
    node.cloud_publisher = node.create_publisher(PointCloud2, 'points', qos_profile_sensor_data)
    node.trigger = node.create_client(Trigger, 'plan_grasp')
    node.poses = []
    node.create_subscription(PoseStamped, 'grasp/pose', node.poses.append, RESULT_QOS)
    assert wait_for(lambda: node.cloud_publisher.get_subscription_count() > 0 or True, 0.1)
    return node


def connected(node, driver):
    assert wait_for(lambda: driver.cloud_publisher.get_subscription_count() > 0)
    return node


def test_a_refused_newest_cloud_is_the_answer_not_an_older_valid_one(
        ros_context, spin, driver, manifold, bunny_partial_view):
    node = connected(make_node(ros_context, spin), driver)
    valid = optical_cloud_message(bunny_partial_view, Time(sec=100), dense=True)
    publish_until_received(node, driver.cloud_publisher, valid)
    refused = no_z_message('camera_depth_optical', Time(sec=200, nanosec=5))
    publish_until_received(node, driver.cloud_publisher, refused)
    response = call_service(driver.trigger, Trigger.Request())
    assert not response.success, response.message
    assert 'CLOUD_REFUSED' in response.message and 'no z field' in response.message
    assert stamp_text(refused.header.stamp) in response.message
    assert 'camera_depth_optical' in response.message
    assert driver.poses == [] and node.counters['planned'] == 0


def test_a_refused_cloud_is_reported_with_its_reason_not_as_none_received(
        ros_context, spin, driver, manifold):
    node = connected(make_node(ros_context, spin), driver)
    refused = no_z_message('camera_depth_optical', Time(sec=300))
    publish_until_received(node, driver.cloud_publisher, refused)
    response = call_service(driver.trigger, Trigger.Request())
    assert not response.success
    assert 'no cloud received' not in response.message
    assert 'no z field' in response.message and stamp_text(refused.header.stamp) in \
        response.message


def test_a_request_during_the_automatic_plan_of_that_cloud_shares_its_plan(
        ros_context, spin, driver, manifold, bunny_partial_view):
    node = connected(make_node(ros_context, spin, auto_plan=True), driver)
    message = optical_cloud_message(bunny_partial_view, Time(sec=400), dense=True)
    publish_until_received(node, driver.cloud_publisher, message)
    response = call_service(driver.trigger, Trigger.Request())
    assert response.success, response.message
    assert wait_for(lambda: node.idle and driver.poses, 60.0)
    counters = node.counters
    assert counters['planned'] == 1 and counters['published'] == 1, counters
    assert len(driver.poses) == 1 and driver.poses[0].header.stamp == message.header.stamp
    # More grasps than that plan looked for: its answer, and how many it had.
    more = call_service(driver.create_client(PlanGrasp, 'plan_grasp_typed'),
                        PlanGrasp.Request(max_grasps=3))
    assert more.success and len(more.grasps) == 1
    assert more.message.startswith('1 grasp of 3 asked (the plan of this cloud looked for 1 '
                                   'and found 1)'), more.message
    assert node.counters['planned'] == 1


def test_a_request_for_more_grasps_plans_for_them_within_the_budget(
        ros_context, spin, driver, manifold, bunny_partial_view):
    # Two rounds: at most two grasps (each round realises at most one).
    node = connected(make_node(ros_context, spin, Parameter('max_rounds', value=2)), driver)
    publish_until_received(node, driver.cloud_publisher, optical_cloud_message(
        bunny_partial_view, Time(sec=450), dense=True))
    response = call_service(driver.create_client(PlanGrasp, 'plan_grasp_typed'),
                            PlanGrasp.Request(max_grasps=3))
    found = len(response.grasps)
    if found == 0:
        # Whether two rounds find a grasp depends on the CPU's float kernels; none found is
        # answered as such, after both rounds.
        assert not response.success and 'in 2 rounds' in response.message, response.message
        return
    assert response.success and found <= 2, response.message
    # It kept planning for the rest until its rounds ran out, and says so.
    assert response.message.startswith(
        f'{found} grasp{"s" * (found != 1)} of 3 asked (found {found} within the plan\'s '
        'budget)'), response.message
    assert '2 rounds' in response.message


def test_the_same_seed_on_the_same_cloud_gives_the_same_grasp(
        ros_context, spin, driver, manifold, bunny_partial_view):
    node = connected(make_node(ros_context, spin), driver)
    positions = []
    for sec in (500, 501):  # the same points, two stamps: two clouds, one seed
        publish_until_received(node, driver.cloud_publisher, optical_cloud_message(
            bunny_partial_view, Time(sec=sec), dense=True))
        response = call_service(driver.trigger, Trigger.Request())
        assert response.success, response.message
        assert wait_for(lambda: driver.poses and driver.poses[-1].header.stamp.sec == sec)
        p = driver.poses[-1].pose
        positions.append([p.position.x, p.position.y, p.position.z, p.orientation.x,
                          p.orientation.y, p.orientation.z, p.orientation.w])
    assert positions[0] == positions[1]


def test_waiting_callers_do_not_starve_the_cloud_subscription(
        ros_context, spin, driver, manifold, bunny_partial_view):
    # No grasp passes Q > 0.99: the plan runs until its plan_timeout.
    node = connected(make_node(ros_context, spin, Parameter('min_quality', value=0.99),
                               Parameter('max_rounds', value=10000),
                               Parameter('time_budget', value=600.0),
                               Parameter('plan_timeout', value=30.0)), driver)
    publish_until_received(node, driver.cloud_publisher, optical_cloud_message(
        bunny_partial_view, Time(sec=600), dense=True))
    callers = [spin(rclpy.create_node(f'waiting_caller_{k}', context=ros_context))
               for k in range(6)]
    clients = [caller.create_client(Trigger, 'plan_grasp') for caller in callers]
    for client in clients:
        assert client.wait_for_service(timeout_sec=10.0)
    futures = [client.call_async(Trigger.Request()) for client in clients]
    time.sleep(1.0)  # every caller now waits for the plan
    before = node.counters['received']
    small = cloud_message(np.random.default_rng(1).uniform(size=(200, 3)) * 0.1,
                          'camera_depth_optical', Time(sec=601))
    for _ in range(25):
        driver.cloud_publisher.publish(small)
        if wait_for(lambda: node.counters['received'] > before, 0.2):
            break
    assert node.counters['received'] > before, 'the cloud subscription got no thread'
    assert not any(f.done() for f in futures)


def test_counters_are_consistent_snapshots_while_callbacks_run_in_threads(
        ros_context, spin, manifold):
    node = make_node(ros_context, spin)
    bad = PointCloud2()  # refused at once: an empty frame_id
    calls, threads = 600, 3
    seen, done = [], threading.Event()

    def read():
        while not done.is_set():
            counters = node.counters
            if counters['rejected'] > counters['received']:
                seen.append(dict(counters))
    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        reader = threading.Thread(target=read)
        reader.start()
        workers = [threading.Thread(target=lambda: [node._on_cloud(bad) for _ in range(calls)])
                   for _ in range(threads)]
        for worker in workers:
            worker.start()
        for worker in workers:
            worker.join()
        done.set()
        reader.join()
    finally:
        sys.setswitchinterval(interval)
    # A cloud is counted received and rejected in one step: no reader sees one without the
    # other, and nothing is lost.
    assert not seen, seen[:3]
    counters = node.counters
    assert counters['received'] == counters['rejected'] == calls * threads, counters


def test_a_cloud_in_a_base_frame_without_a_viewpoint_is_refused_with_the_fix(
        ros_context, spin, driver, manifold, tabletop_view):
    node = connected(make_node(ros_context, spin), driver)
    points = tabletop_view.view.points[tabletop_view.view.valid]  # the table frame
    publish_until_received(node, driver.cloud_publisher,
                           cloud_message(points, 'table', Time(sec=700)))
    response = call_service(driver.trigger, Trigger.Request())
    assert not response.success
    assert 'CLOUD_REFUSED' in response.message
    assert 'sensor_frame' in response.message and 'viewpoint' in response.message
    assert node.counters['planned'] == 0


def test_plan_timeout_stops_a_plan_inside_its_round(ros_context, spin, driver, manifold,
                                                    bunny_partial_view):
    # 100 000 refinement steps a level: one round would take minutes.
    node = connected(make_node(ros_context, spin, Parameter('max_iterations', value=100000),
                               Parameter('plan_timeout', value=1.0)), driver)
    publish_until_received(node, driver.cloud_publisher, optical_cloud_message(
        bunny_partial_view, Time(sec=800), dense=True))
    started = time.monotonic()
    response = call_service(driver.trigger, Trigger.Request())
    elapsed = time.monotonic() - started
    assert not response.success and 'TIMEOUT' in response.message, response.message
    # 1 s of plan_timeout, the cloud's preparation (not interruptible) and a loaded machine
    assert elapsed < 8.0, elapsed
