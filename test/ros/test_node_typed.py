"""The typed interfaces served by the node: plan_grasp_typed and the plan_grasp action, their
reason codes, grasps in a target frame from TF, viewpoints from TF, and view fusion."""
import math
import time

import numpy as np
import pytest
import rclpy
from numpy.testing import assert_allclose
from rclpy.action import ActionClient
from rclpy.action.client import GoalStatus
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from scipy.spatial.transform import Rotation
from builtin_interfaces.msg import Time
from geometry_msgs.msg import TransformStamped
from sensor_msgs.msg import PointCloud2
from std_srvs.srv import Trigger
from tf2_msgs.msg import TFMessage

from fingertip_grasp_interfaces.action import PlanGrasp as PlanGraspAction
from fingertip_grasp_interfaces.srv import PlanGrasp
from fingertip_grasp_ros.core.hand.barrett import JOINT_NAMES
from fingertip_grasp_ros.ros.planner_node import PlannerNode
from fingertip_grasp_ros.ros.tf_listener import TF_QOS, TF_STATIC_QOS

from node_helpers import (
    PARTIAL_VIEW_PARAMETERS, call_service, cloud_message, no_z_message, optical_cloud_message,
    publish_until_received, wait_for)

R = PlanGrasp.Response


def make_node(ros_context, spin, *overrides):
    return spin(PlannerNode(context=ros_context, parameter_overrides=[
        Parameter('auto_plan', value=False), *PARTIAL_VIEW_PARAMETERS, *overrides]))


def transform(parent, child, rotation, translation, stamp=Time()):
    message = TransformStamped()
    message.header.frame_id, message.child_frame_id = parent, child
    message.header.stamp = stamp
    t = message.transform.translation
    t.x, t.y, t.z = (float(v) for v in translation)
    q = Rotation.from_matrix(rotation).as_quat()
    r = message.transform.rotation
    r.x, r.y, r.z, r.w = (float(v) for v in q)
    return message


@pytest.fixture
def driver(ros_context, spin):
    node = spin(rclpy.create_node('typed_driver', context=ros_context))
    node.cloud_publisher = node.create_publisher(PointCloud2, 'points', qos_profile_sensor_data)
    node.typed = node.create_client(PlanGrasp, 'plan_grasp_typed')
    node.static_tf = node.create_publisher(TFMessage, '/tf_static', TF_STATIC_QOS)
    node.tf = node.create_publisher(TFMessage, '/tf', TF_QOS)
    return node


def ask(driver, cloud=None, max_grasps=0, target_frame='', timeout=120.0):
    request = PlanGrasp.Request(max_grasps=max_grasps, target_frame=target_frame)
    if cloud is not None:
        request.cloud = cloud
    return call_service(driver.typed, request, timeout)


def palm(grasp_message):
    p, q = grasp_message.pose.pose.position, grasp_message.pose.pose.orientation
    return np.array([p.x, p.y, p.z]), np.array([q.x, q.y, q.z, q.w])


def test_a_cloud_in_the_request_is_planned_once_and_answered_in_any_frame(
        ros_context, spin, driver, manifold, bunny_partial_view):
    node = make_node(ros_context, spin, Parameter('pregrasp_distance', value=0.08))
    cloud = optical_cloud_message(bunny_partial_view, Time(sec=42, nanosec=7), dense=True)
    response = ask(driver, cloud, max_grasps=2)
    assert response.success and response.reason == R.OK, response.message
    assert response.cloud_header.stamp == cloud.header.stamp
    assert response.cloud_header.frame_id == 'camera_depth_optical'
    assert 1 <= len(response.grasps) <= 2
    assert response.message.startswith(f'{len(response.grasps)} grasp')
    assert 'of 2 asked' in response.message and 'times (s):' in response.message
    grasp = response.grasps[0]
    assert grasp.pose.header.frame_id == 'camera_depth_optical'
    assert grasp.pose.header.stamp == cloud.header.stamp
    position, quat = palm(grasp)
    approach = Rotation.from_quat(quat).as_matrix()[:, 2]
    p = grasp.pregrasp_pose.pose.position
    assert_allclose([p.x, p.y, p.z], position - 0.08 * approach, atol=1e-9)
    centre = np.mean([[c.x, c.y, c.z] for c in grasp.contacts], axis=0)
    assert (centre - position) @ approach > 0  # the approach points at the object
    assert list(grasp.joints.name) == list(JOINT_NAMES) == list(grasp.preshape.name)
    assert len(grasp.contacts) == len(grasp.contact_normals) == len(grasp.contact_observed) == 3
    assert all(abs(math.hypot(n.x, n.y, n.z) - 1) < 1e-6 for n in grasp.contact_normals)
    assert grasp.quality > 0 and grasp.reachability_residual >= 0
    # The planner's equilibrium check: its share of the object's weight, in newtons here.
    assert math.isnan(grasp.unbalanced_wrench) or grasp.unbalanced_wrench >= 0
    assert node.counters['planned'] == 1

    # The same cloud again, in another frame: that plan's answer, moved by TF.
    rotation = Rotation.from_euler('xyz', [0.3, -0.2, 1.0]).as_matrix()
    offset = np.array([0.5, -0.2, 1.1])
    driver.static_tf.publish(TFMessage(transforms=[
        transform('world', 'camera_depth_optical', rotation, offset)]))
    assert wait_for(lambda: node._tf.buffer.can_transform('world', 'camera_depth_optical'))
    moved = ask(driver, cloud, max_grasps=2, target_frame='world')
    assert moved.success, moved.message
    assert node.counters['planned'] == 1  # not planned again
    assert moved.cloud_header.frame_id == 'camera_depth_optical'
    first = moved.grasps[0]
    assert first.pose.header.frame_id == 'world' and first.pose.header.stamp.sec == 42
    moved_position, moved_quat = palm(first)
    assert_allclose(moved_position, rotation @ position + offset, atol=1e-9)
    assert_allclose(Rotation.from_quat(moved_quat).as_matrix(),
                    rotation @ Rotation.from_quat(quat).as_matrix(), atol=1e-9)
    c, m = grasp.contacts[0], first.contacts[0]
    assert_allclose([m.x, m.y, m.z], rotation @ [c.x, c.y, c.z] + offset, atol=1e-9)

    nowhere = ask(driver, cloud, target_frame='nowhere')
    assert not nowhere.success and nowhere.reason == R.NO_TRANSFORM
    assert "'nowhere'" in nowhere.message and nowhere.grasps == []
    assert nowhere.cloud_header.stamp == cloud.header.stamp


def test_each_reason_code_with_its_cloud(ros_context, spin, driver, manifold,
                                         tabletop_view):
    node = make_node(ros_context, spin, Parameter('max_cloud_age', value=3600.0))
    answer = ask(driver)
    assert answer.reason == R.NO_CLOUD and not answer.success
    assert answer.cloud_header.frame_id == '' and answer.cloud_header.stamp.sec == 0

    now = driver.get_clock().now().to_msg()
    refused = ask(driver, no_z_message('camera_depth_optical', now))
    assert refused.reason == R.CLOUD_REFUSED and 'no z field' in refused.message
    assert refused.cloud_header.stamp == now

    old = Time(sec=now.sec - 7200, nanosec=now.nanosec)
    points = tabletop_view.view.points_optical()
    stale = ask(driver, cloud_message(points.reshape(-1, 3), 'camera_depth_optical', old,
                                      organized_shape=points.shape[:2]))
    assert stale.reason == R.STALE_CLOUD and 'max_cloud_age' in stale.message

    # The table alone: a support plane with nothing on it.
    table = np.where((tabletop_view.view.hits == 1)[..., None], points, np.nan)
    bare = ask(driver, cloud_message(table.reshape(-1, 3), 'camera_depth_optical', now,
                                     organized_shape=points.shape[:2]))
    assert bare.reason == R.NO_OBJECT, bare.message

    # No grasp passes Q > 0.99: the single view's answer says which side it did not see.
    assert node.set_parameters([Parameter('min_quality', value=0.99),
                                Parameter('max_rounds', value=2)])[1].successful
    frame = cloud_message(points.reshape(-1, 3), 'camera_depth_optical', now,
                          organized_shape=points.shape[:2])
    none = ask(driver, frame)
    assert none.reason == R.NO_GRASP and not none.grasps, none.message
    assert 'was not seen; a camera near' in none.message

    node.begin_shutdown()
    late = ask(driver, frame)
    assert late.reason == R.SHUTTING_DOWN and not late.success


def test_the_action_reports_progress_and_can_be_cancelled(ros_context, spin, driver,
                                                          manifold, bunny_partial_view):
    node = make_node(ros_context, spin)
    client = ActionClient(driver, PlanGraspAction, 'plan_grasp')
    try:
        assert client.wait_for_server(timeout_sec=10.0)
        cloud = optical_cloud_message(bunny_partial_view, Time(sec=77), dense=True)
        feedback = []
        goal = client.send_goal_async(PlanGraspAction.Goal(cloud=cloud, max_grasps=1),
                                      feedback_callback=lambda m: feedback.append(m.feedback))
        assert wait_for(goal.done, 10.0) and goal.result().accepted
        result = goal.result().get_result_async()
        assert wait_for(result.done, 120.0)
        assert result.result().status == GoalStatus.STATUS_SUCCEEDED
        assert result.result().result.success and result.result().result.reason == R.OK
        assert len(result.result().result.grasps) == 1
        stages = [f.stage for f in feedback]
        assert 'scene' in stages and 'fingertip_space' in stages and 'search' in stages
        assert all(math.isnan(f.best_quality) for f in feedback if f.stage != 'search')

        # A plan that runs until cancelled: no grasp passes Q > 0.99.
        assert node.set_parameters_atomically([
            Parameter('min_quality', value=0.99), Parameter('max_rounds', value=10000),
            Parameter('time_budget', value=600.0), Parameter('plan_timeout', value=60.0)
        ]).successful
        feedback.clear()
        goal = client.send_goal_async(PlanGraspAction.Goal(cloud=cloud),
                                      feedback_callback=lambda m: feedback.append(m.feedback))
        assert wait_for(goal.done, 10.0) and goal.result().accepted
        assert wait_for(lambda: any(f.stage == 'search' and f.rounds >= 1 for f in feedback),
                        60.0)
        started = time.monotonic()
        cancel = goal.result().cancel_goal_async()
        result = goal.result().get_result_async()
        assert wait_for(lambda: cancel.done() and result.done(), 20.0)
        assert time.monotonic() - started < 10.0
        assert result.result().status == GoalStatus.STATUS_CANCELED
        assert result.result().result.reason == R.CANCELLED
        assert result.result().result.cloud_header.stamp.sec == 77
        assert wait_for(lambda: node.idle, 10.0)  # the plan stopped: nobody else wanted it
    finally:
        client.destroy()


def test_a_base_frame_cloud_takes_its_viewpoint_from_tf_or_the_parameter(
        ros_context, spin, driver, manifold, tabletop_view):
    node = make_node(ros_context, spin, Parameter('friction', value=0.5),
                     Parameter('sensor_frame', value='camera_depth_optical'))
    rotation, origin = tabletop_view.camera_pose
    driver.static_tf.publish(TFMessage(transforms=[
        transform('table', 'camera_depth_optical', rotation, origin)]))
    assert wait_for(lambda: node._tf.buffer.can_transform('table', 'camera_depth_optical'))
    view = tabletop_view.view
    in_table = cloud_message(view.points[view.valid], 'table', Time(sec=90))
    centre = view.points[view.hits == 0].mean(axis=0)
    for settings in ([], [Parameter('sensor_frame', value=''),
                          Parameter('viewpoint', value=[float(v) for v in origin])]):
        if settings:
            assert all(r.successful for r in node.set_parameters(settings))
        response = ask(driver, in_table)
        assert response.success, response.message
        grasp = response.grasps[0]
        for contact, normal in zip(grasp.contacts, grasp.contact_normals):
            outward = np.array([contact.x, contact.y, contact.z]) - centre
            assert outward @ [normal.x, normal.y, normal.z] > 0  # out of the box
    assert node.set_parameters([Parameter('sensor_frame', value='no_camera'),
                                Parameter('viewpoint', value=[math.nan] * 3)])[0].successful
    unplaced = ask(driver, cloud_message(view.points[view.valid], 'table', Time(sec=91)))
    assert unplaced.reason == R.NO_TRANSFORM and "'no_camera'" in unplaced.message


def test_fusion_merges_the_newest_views_in_the_target_frame_and_reset_forgets_them(
        ros_context, spin, driver, manifold, tabletop_scene, tabletop_view):
    node = make_node(ros_context, spin, Parameter('friction', value=0.5),
                     Parameter('fuse_clouds', value=2), Parameter('target_frame', value='table'))
    other = tabletop_scene.view(azimuth_deg=-135.0, rng=np.random.default_rng(1))
    assert wait_for(lambda: driver.cloud_publisher.get_subscription_count() > 0)
    assert wait_for(lambda: driver.tf.get_subscription_count() > 0)
    stamps = (Time(sec=100), Time(sec=101))
    for view, stamp in zip((tabletop_view, other), stamps):  # the camera moved between them
        rotation, origin = view.camera_pose
        driver.tf.publish(TFMessage(transforms=[
            transform('table', 'camera_depth_optical', rotation, origin, stamp)]))
    assert wait_for(lambda: node._tf.buffer.can_transform('table', 'camera_depth_optical',
                                                           101 * 10 ** 9))
    for view, stamp in zip((tabletop_view, other), stamps):
        points = view.view.points_optical()
        publish_until_received(node, driver.cloud_publisher, cloud_message(
            points.reshape(-1, 3), 'camera_depth_optical', stamp,
            organized_shape=points.shape[:2]))
    response = ask(driver)
    assert "2 of 2 views fused in 'table'" in response.message, response.message
    assert response.cloud_header.stamp == stamps[1]
    assert response.success, response.message
    assert response.grasps[0].pose.header.frame_id == 'table'
    reset = call_service(driver.create_client(Trigger, 'reset_fusion'), Trigger.Request())
    assert reset.success and reset.message == '2 stored clouds forgotten'
    after = ask(driver)
    assert after.reason == R.NO_CLOUD and 'since reset_fusion' in after.message
