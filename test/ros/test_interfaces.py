"""The typed interfaces built into the venv: fields and reason codes as documented, every field
commented in its source, and real service and action round trips between two rclpy contexts
(async callbacks awaiting work done on another thread)."""
import math
import re
import threading
import time
from pathlib import Path

import pytest
import rclpy
from rclpy.action import ActionClient, ActionServer, CancelResponse
from rclpy.action.client import GoalStatus
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.task import Future
from geometry_msgs.msg import Point, Vector3
from sensor_msgs.msg import PointCloud2

from fingertip_grasp_interfaces.action import PlanGrasp as PlanGraspAction
from fingertip_grasp_interfaces.msg import Grasp, SceneObject, SceneObjects
from fingertip_grasp_interfaces.srv import PlanGrasp

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / 'interfaces' / 'fingertip_grasp_interfaces'
DOCS = ROOT / 'docs' / 'interfaces.md'
REASONS = {'OK': 0, 'NO_CLOUD': 1, 'CLOUD_REFUSED': 2, 'STALE_CLOUD': 3, 'NO_OBJECT': 4,
           'NO_GRASP': 5, 'TIMEOUT': 6, 'CANCELLED': 7, 'SHUTTING_DOWN': 8,
           'PLANNER_ERROR': 9, 'NO_TRANSFORM': 10, 'BAD_REQUEST': 11}
GRASP_FIELDS = {
    'pose': 'geometry_msgs/PoseStamped', 'pregrasp_pose': 'geometry_msgs/PoseStamped',
    'preshape': 'sensor_msgs/JointState', 'joints': 'sensor_msgs/JointState',
    'quality': 'double', 'reachability_residual': 'double',
    'contacts': 'sequence<geometry_msgs/Point>',
    'contact_normals': 'sequence<geometry_msgs/Vector3>', 'contact_observed': 'sequence<boolean>',
    'unbalanced_wrench': 'double', 'trajectory': 'trajectory_msgs/JointTrajectory',
    'palm_path': 'geometry_msgs/PoseArray'}
GOAL_FIELDS = {'cloud': 'sensor_msgs/PointCloud2', 'max_grasps': 'uint32',
               'target_frame': 'string', 'target_point': 'geometry_msgs/PointStamped',
               'target_roi': 'sensor_msgs/RegionOfInterest', 'target_indices': 'sequence<uint32>',
               'approach_direction': 'geometry_msgs/Vector3Stamped',
               'approach_half_angle': 'double', 'palm_box_frame': 'string',
               'palm_box_min': 'geometry_msgs/Point', 'palm_box_max': 'geometry_msgs/Point',
               'up': 'geometry_msgs/Vector3Stamped'}
RESULT_FIELDS = {'success': 'boolean', 'reason': 'uint8', 'message': 'string',
                 'cloud_header': 'std_msgs/Header',
                 'grasps': 'sequence<fingertip_grasp_interfaces/Grasp>',
                 'scene': 'fingertip_grasp_interfaces/SceneObjects'}
SCENE_FIELDS = {'header': 'std_msgs/Header', 'has_plane': 'boolean',
                'plane_normal': 'geometry_msgs/Vector3', 'plane_offset': 'double',
                'plane_inferred': 'boolean', 'plane_points': 'uint32',
                'objects': 'sequence<fingertip_grasp_interfaces/SceneObject>', 'taken': 'int32',
                'taken_reason': 'string', 'description': 'string',
                'warnings': 'sequence<string>'}
OBJECT_FIELDS = {'centroid': 'geometry_msgs/Point', 'box_min': 'geometry_msgs/Point',
                 'box_max': 'geometry_msgs/Point', 'size_on_plane': 'geometry_msgs/Vector3',
                 'points': 'uint32', 'cut_by_border': 'boolean'}
FEEDBACK_FIELDS = {'stage': 'string', 'rounds': 'uint32', 'best_quality': 'double'}


def constants(message_class) -> dict:
    return {name: getattr(message_class, name) for name in REASONS if hasattr(message_class,
                                                                              name)}


def test_fields_and_types_are_as_documented():
    assert Grasp.get_fields_and_field_types() == GRASP_FIELDS
    assert PlanGrasp.Request.get_fields_and_field_types() == GOAL_FIELDS
    assert PlanGrasp.Response.get_fields_and_field_types() == RESULT_FIELDS
    assert PlanGraspAction.Goal.get_fields_and_field_types() == GOAL_FIELDS
    assert PlanGraspAction.Result.get_fields_and_field_types() == RESULT_FIELDS
    assert PlanGraspAction.Feedback.get_fields_and_field_types() == FEEDBACK_FIELDS
    assert SceneObjects.get_fields_and_field_types() == SCENE_FIELDS
    assert SceneObject.get_fields_and_field_types() == OBJECT_FIELDS


def test_service_and_action_share_the_reason_codes():
    assert constants(PlanGrasp.Response) == REASONS
    assert constants(PlanGraspAction.Result) == REASONS


def field_lines(path: Path):
    """(line number, text) of every field or constant line, and whether a comment is
    directly above it or on it."""
    lines = path.read_text().splitlines()
    for number, line in enumerate(lines):
        text = line.strip()
        if not text or text.startswith('#') or text == '---':
            continue
        above = lines[number - 1].strip() if number else ''
        yield number + 1, text, above.startswith('#') or '#' in text


@pytest.mark.parametrize('source', ['msg/Grasp.msg', 'msg/SceneObjects.msg',
                                    'msg/SceneObject.msg', 'srv/PlanGrasp.srv',
                                    'action/PlanGrasp.action'])
def test_every_field_and_constant_is_commented_in_the_source(source):
    undocumented = [f'{number}: {text}' for number, text, commented
                    in field_lines(PACKAGE / source) if not commented]
    assert not undocumented, undocumented


def test_the_docs_describe_every_field_and_reason():
    text = DOCS.read_text()
    for name in [*GRASP_FIELDS, *GOAL_FIELDS, *RESULT_FIELDS, *FEEDBACK_FIELDS,
                 *SCENE_FIELDS, *OBJECT_FIELDS]:
        assert re.search(rf'`{name}`', text), name
    for name, value in REASONS.items():
        assert f'| `{name}` | {value} |' in text, name


@pytest.fixture
def server_executor(ros_context):
    executor = MultiThreadedExecutor(num_threads=2, context=ros_context)
    thread = threading.Thread(target=executor.spin, daemon=True)
    try:
        yield executor, thread
    finally:
        executor.shutdown(timeout_sec=5)
        thread.join(timeout=5)


@pytest.fixture
def client_context():
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


def wait_for(predicate, executor, timeout=15.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not predicate():
        executor.spin_once(timeout_sec=0.05)
    return predicate()


def a_grasp(frame: str) -> Grasp:
    grasp = Grasp(quality=0.12, reachability_residual=0.03, unbalanced_wrench=math.nan)
    grasp.pose.header.frame_id = grasp.pregrasp_pose.header.frame_id = frame
    grasp.pose.pose.orientation.w = grasp.pregrasp_pose.pose.orientation.w = 1.0
    grasp.pregrasp_pose.pose.position.z = -0.08
    grasp.contacts = [Point(x=0.01 * i) for i in range(3)]
    grasp.contact_normals = [Vector3(z=1.0) for _ in range(3)]
    grasp.contact_observed = [True, False, True]
    return grasp


def worker_result(executor, value, delay):
    """A Future completed from a plain thread after ``delay`` seconds, then the executor woken:
    rclpy 7.1.6 resumes a coroutine awaiting a Future only when its executor wakes, and a
    Future completed from another thread does not wake it by itself."""
    future = Future()

    def work():
        time.sleep(delay)
        future.set_result(value)
        executor.wake()
    threading.Thread(target=work, daemon=True).start()
    return future


def test_service_round_trip_with_an_async_callback(ros_context, server_executor,
                                                   client_context):
    executor, thread = server_executor
    server_node = rclpy.create_node('plan_grasp_server_test', context=ros_context)
    started = []

    async def plan(request, response):
        started.append(time.monotonic())
        response.grasps = await worker_result(executor, [a_grasp(request.cloud.header.frame_id)]
                                              * max(1, request.max_grasps), delay=0.5)
        response.success, response.reason = True, PlanGrasp.Response.OK
        response.cloud_header = request.cloud.header
        response.message = f'{len(response.grasps)} grasps for {request.target_frame!r}'
        return response

    server_node.create_service(PlanGrasp, 'plan_grasp', plan,
                               callback_group=ReentrantCallbackGroup())
    executor.add_node(server_node)
    thread.start()
    client_node = rclpy.create_node('plan_grasp_client_test', context=client_context)
    client_executor = rclpy.executors.SingleThreadedExecutor(context=client_context)
    client_executor.add_node(client_node)
    try:
        client = client_node.create_client(PlanGrasp, 'plan_grasp')
        assert client.wait_for_service(timeout_sec=10.0)
        cloud = PointCloud2()
        cloud.header.frame_id = 'camera_depth_optical'
        cloud.header.stamp.sec = 42
        began = time.monotonic()
        futures = [client.call_async(PlanGrasp.Request(cloud=cloud, max_grasps=count,
                                                       target_frame='world'))
                   for count in (2, 3)]
        assert wait_for(lambda: all(f.done() for f in futures), client_executor)
        # Both awaited their worker at once: the awaiting callback held no executor thread.
        assert time.monotonic() - began < 1.0 + 0.5
        assert len(started) == 2 and abs(started[1] - started[0]) < 0.4
        first, second = (future.result() for future in futures)
        assert first.success and first.reason == PlanGrasp.Response.OK
        assert len(first.grasps) == 2 and len(second.grasps) == 3
        assert first.cloud_header.stamp.sec == 42
        grasp = first.grasps[0]
        assert grasp.pose.header.frame_id == 'camera_depth_optical'
        assert math.isnan(grasp.unbalanced_wrench) and grasp.quality == pytest.approx(0.12)
        assert list(grasp.contact_observed) == [True, False, True]
        assert grasp.pregrasp_pose.pose.position.z == pytest.approx(-0.08)
    finally:  # executors first: nothing is destroyed under a spinning executor
        client_executor.shutdown(timeout_sec=5)
        executor.shutdown(timeout_sec=5)
        client_node.destroy_node()
        server_node.destroy_node()


def test_action_round_trip_with_feedback_and_cancel(ros_context, server_executor,
                                                    client_context):
    executor, thread = server_executor
    server_node = rclpy.create_node('plan_grasp_action_server_test', context=ros_context)

    async def execute(goal_handle):
        goal_handle.publish_feedback(PlanGraspAction.Feedback(
            stage='search', rounds=1, best_quality=math.nan))
        for _ in range(20):  # a worker's rounds, 0.1 s each, until done or cancelled
            rounds = await worker_result(executor, 1, delay=0.1)
            if goal_handle.is_cancel_requested:
                goal_handle.canceled()
                return PlanGraspAction.Result(reason=PlanGraspAction.Result.CANCELLED,
                                              message='cancelled')
            if goal_handle.request.max_grasps == rounds:
                break
        goal_handle.succeed()
        return PlanGraspAction.Result(success=True, reason=PlanGraspAction.Result.OK,
                                      grasps=[a_grasp('world')])

    server = ActionServer(server_node, PlanGraspAction, 'plan_grasp', execute,
                          cancel_callback=lambda _: CancelResponse.ACCEPT,
                          callback_group=ReentrantCallbackGroup())
    executor.add_node(server_node)
    thread.start()
    client_node = rclpy.create_node('plan_grasp_action_client_test', context=client_context)
    client_executor = rclpy.executors.SingleThreadedExecutor(context=client_context)
    client_executor.add_node(client_node)
    try:
        client = ActionClient(client_node, PlanGraspAction, 'plan_grasp')
        assert client.wait_for_server(timeout_sec=10.0)
        feedback = []
        goals = [client.send_goal_async(PlanGraspAction.Goal(max_grasps=count),
                                        feedback_callback=lambda m: feedback.append(m.feedback))
                 for count in (1, 0)]  # 1: done after one round; 0: runs until cancelled
        assert wait_for(lambda: all(g.done() for g in goals), client_executor)
        quick, long = (goal.result() for goal in goals)
        assert quick.accepted and long.accepted
        assert wait_for(lambda: len(feedback) == 2, client_executor)
        assert feedback[0].stage == 'search' and math.isnan(feedback[0].best_quality)
        cancel = long.cancel_goal_async()
        results = [quick.get_result_async(), long.get_result_async()]
        assert wait_for(lambda: cancel.done() and all(r.done() for r in results),
                        client_executor)
        done, cancelled = (result.result() for result in results)
        assert done.status == GoalStatus.STATUS_SUCCEEDED and done.result.success
        assert len(done.result.grasps) == 1
        assert cancelled.status == GoalStatus.STATUS_CANCELED
        assert cancelled.result.reason == PlanGraspAction.Result.CANCELLED
    finally:  # executors first: nothing is destroyed under a spinning executor
        client_executor.shutdown(timeout_sec=5)
        executor.shutdown(timeout_sec=5)
        client.destroy()
        server.destroy()
        client_node.destroy_node()
        server_node.destroy_node()
