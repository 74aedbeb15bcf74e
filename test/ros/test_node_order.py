"""The node's orders: a cancel right after a goal is accepted ends it CANCELED, and a request
for the newest cloud answers about every cloud delivered before it, even one the executor has
not handed to its callback."""
import threading
import time

import numpy as np
import rclpy
from rclpy.action import ActionClient
from rclpy.action.client import GoalStatus
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.task import Future
from builtin_interfaces.msg import Time
from sensor_msgs.msg import PointCloud2
from std_srvs.srv import Trigger

from fingertip_grasp_interfaces.action import PlanGrasp as PlanGraspAction
from fingertip_grasp_interfaces.srv import PlanGrasp
from fingertip_grasp_ros.ros.plan_jobs import Waiter
from fingertip_grasp_ros.ros.planner_node import PlannerNode

from node_helpers import call_service, cloud_message, wait_for

R = PlanGrasp.Response
FRAME = 'camera_depth_optical'
# max_cloud_age off: the clouds carry made-up stamps.
PARAMETERS = [Parameter('auto_plan', value=False), Parameter('friction', value=1.0),
              Parameter('max_rounds', value=80), Parameter('time_budget', value=60.0),
              Parameter('plan_timeout', value=90.0), Parameter('seed', value=4),
              Parameter('max_cloud_age', value=0.0)]
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def view_message(view, sec, organized=False):
    points = view.points_optical()
    if organized:
        return cloud_message(points.reshape(-1, 3), FRAME, Time(sec=sec),
                             organized_shape=points.shape[:2])
    points = points.reshape(-1, 3)
    return cloud_message(points[np.isfinite(points).all(axis=1)], FRAME, Time(sec=sec))


def three_points(sec):
    """3 points 1 mm apart: a cloud the node refuses."""
    return cloud_message(np.array([[0.0, 0.0, 0.5], [0.001, 0.0, 0.5], [0.0, 0.001, 0.5]]),
                         FRAME, Time(sec=sec))


def test_a_cancel_right_after_the_goal_is_accepted_ends_it_canceled(
        ros_context, spin, manifold, bunny_partial_view):
    node = spin(PlannerNode(context=ros_context, parameter_overrides=PARAMETERS))
    client_node = spin(rclpy.create_node('order_canceller', context=ros_context))
    client = ActionClient(client_node, PlanGraspAction, 'plan_grasp')
    try:
        assert client.wait_for_server(timeout_sec=10.0)
        for sec in (60, 61, 62):  # the cancel meets the goal at whatever step it is
            goal = client.send_goal_async(PlanGraspAction.Goal(
                cloud=view_message(bunny_partial_view, sec, organized=True)))
            cancels = []  # sent the moment the acceptance arrives
            goal.add_done_callback(lambda done: cancels.append(
                done.result().cancel_goal_async()))
            assert wait_for(lambda: cancels, 10.0) and goal.result().accepted
            result = goal.result().get_result_async()
            assert wait_for(lambda: cancels[0].done() and result.done(), 60.0)
            assert result.result().status == GoalStatus.STATUS_CANCELED, result.result()
            assert result.result().result.reason == R.CANCELLED
            assert wait_for(lambda: node.idle, 60.0)
        assert node.counters['published'] == 0
    finally:
        client.destroy()


def run_request(node):
    """The plan_grasp service's coroutine for the newest cloud, run here: this node is not
    spun, so no executor ever hands it a cloud."""
    waiter = Waiter(Future())
    request = node._answer(waiter, None)
    try:
        request.send(None)
    except StopIteration as done:
        return done.value
    assert wait_for(waiter.future.done, 120.0)
    try:
        request.send(None)
    except StopIteration as done:
        return done.value
    raise AssertionError('the request did not end with its answer')


def test_a_request_reads_the_clouds_delivered_before_it_even_when_the_executor_has_not(
        ros_context, spin, manifold, bunny_partial_view):
    node = PlannerNode(context=ros_context, parameter_overrides=PARAMETERS)
    try:
        source = spin(rclpy.create_node('order_source', context=ros_context))
        publisher = source.create_publisher(PointCloud2, 'points', RELIABLE)
        assert wait_for(lambda: publisher.get_subscription_count() > 0)
        node._on_cloud(view_message(bunny_partial_view, 300))  # as the executor would
        first = run_request(node)
        assert first.reason == R.OK and first.header.stamp.sec == 300, first.message
        for _ in range(3):
            publisher.publish(three_points(301))
        # Delivered to the node's subscription, never to its callback: the request takes it.
        answers = []
        assert wait_for(lambda: answers.append(run_request(node)) or
                        answers[-1].header.stamp.sec == 301, 30.0)
        assert answers[-1].reason == R.CLOUD_REFUSED, answers[-1].message
        assert all(a.header.stamp.sec == 300 for a in answers[:-1])
        assert node.counters['received'] >= 2 and node.counters['planned'] == 1
    finally:
        node.stop()
        node.destroy_node()


def test_the_newest_cloud_is_the_answer_while_the_process_is_busy(
        ros_context, spin, manifold, bunny_partial_view):
    """The sequence of a field report: a good cloud and a request; three refused clouds over
    0.9 s and a request, with a thread keeping the interpreter busy."""
    node = spin(PlannerNode(context=ros_context, parameter_overrides=PARAMETERS))
    source = spin(rclpy.create_node('order_busy_source', context=ros_context))
    fast = source.create_publisher(PointCloud2, 'points', qos_profile_sensor_data)
    sure = source.create_publisher(PointCloud2, 'points', RELIABLE)
    trigger = source.create_client(Trigger, 'plan_grasp')
    busy = threading.Event()

    def keep_busy():
        while not busy.is_set():
            sum(i * i for i in range(10_000))
    burner = threading.Thread(target=keep_busy, daemon=True)
    burner.start()
    try:
        assert wait_for(lambda: fast.get_subscription_count() > 0 and
                        sure.get_subscription_count() > 0)
        good = view_message(bunny_partial_view, 400)
        fast.publish(good)
        sure.publish(good)
        assert wait_for(lambda: node.counters['received'] >= 1)
        first = call_service(trigger, Trigger.Request())
        assert first.success and "@ 400.000000000" in first.message, first.message
        for _ in range(3):
            sure.publish(three_points(401))
            time.sleep(0.3)  # the report's pace; nothing waits on it
        second = call_service(trigger, Trigger.Request())
        assert second.message.startswith('CLOUD_REFUSED: ') and \
            "@ 401.000000000" in second.message, second.message
    finally:
        busy.set()
        burner.join(10.0)
