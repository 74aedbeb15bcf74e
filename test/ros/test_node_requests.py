"""What a task executive asks the real node for, on real clutter frames of the virtual sensor:
which object (a target point in the table's frame), from which side (an approach cone, in the
request or the node's parameters), where up is; and what it gets back: a grasp of that object,
its hand trajectory and palm path, and the scene, latched on scene/objects."""
import math

import numpy as np
import pytest
import rclpy
from numpy.testing import assert_allclose
from rclpy.action import ActionClient
from rclpy.action.client import GoalStatus
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from scipy.spatial.transform import Rotation
from builtin_interfaces.msg import Time
from geometry_msgs.msg import TransformStamped
from sensor_msgs.msg import PointCloud2
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

from fingertip_grasp_interfaces.action import PlanGrasp as PlanGraspAction
from fingertip_grasp_interfaces.msg import SceneObjects
from fingertip_grasp_interfaces.srv import PlanGrasp
from fingertip_grasp_ros.core.geometry.mesh import make_box
from fingertip_grasp_ros.core.hand.barrett import JOINT_NAMES
from fingertip_grasp_ros.core.hand.trajectory import squeezed
from fingertip_grasp_ros.ros.planner_node import PlannerNode
from fingertip_grasp_ros.ros.pointcloud2 import pack_cloud, to_ros_message
from fingertip_grasp_ros.ros.tf_listener import TF_STATIC_QOS
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.tabletop import TabletopScene

from node_helpers import (
    PARTIAL_VIEW_PARAMETERS, call_service, optical_cloud_message, publish_until_received,
    wait_for)

R = PlanGrasp.Response
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: The second object: a 6 x 6 x 12 cm box 16 cm beside the milk box the camera looks at.
SECOND_AT = (0.0, 0.16)
SECOND_SIZE = (0.06, 0.06, 0.12)


@pytest.fixture(scope='module')
def clutter():
    """One 640x480 frame of the milk box with a second box beside it on the table."""
    scene = TabletopScene(load_object('milk_box'),
                          neighbours=[(make_box(SECOND_SIZE), SECOND_AT)])
    return scene, scene.view(rng=np.random.default_rng(0))


def table_tf(view):
    """/tf_static: the camera's optical frame in the table's ('table', z up)."""
    rotation, origin = view.camera_pose
    message = TransformStamped()
    message.header.frame_id, message.child_frame_id = 'table', 'camera_depth_optical'
    t, r = message.transform.translation, message.transform.rotation
    t.x, t.y, t.z = (float(v) for v in origin)
    r.x, r.y, r.z, r.w = (float(v) for v in Rotation.from_matrix(rotation).as_quat())
    return TFMessage(transforms=[message])


@pytest.fixture
def node_and_driver(ros_context, spin, clutter):
    node = spin(PlannerNode(context=ros_context, parameter_overrides=[
        Parameter('auto_plan', value=False), *PARTIAL_VIEW_PARAMETERS]))
    driver = spin(rclpy.create_node('request_driver', context=ros_context))
    driver.typed = driver.create_client(PlanGrasp, 'plan_grasp_typed')
    driver.static_tf = driver.create_publisher(TFMessage, '/tf_static', TF_STATIC_QOS)
    driver.static_tf.publish(table_tf(clutter[1]))
    assert wait_for(lambda: node._tf.buffer.can_transform('table', 'camera_depth_optical'))
    return node, driver


def in_box(points, low, high, margin):
    points = np.atleast_2d(points)
    return np.all((points >= np.asarray(low) - margin) & (points <= np.asarray(high) + margin),
                  axis=1)


def xyz(value):
    return np.array([value.x, value.y, value.z])


def approach_of(grasp):
    q = grasp.pose.pose.orientation
    return Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()[:, 2]


def test_a_point_on_the_second_object_gets_a_grasp_of_it_and_the_scene_says_so(
        ros_context, node_and_driver, clutter, manifold):
    node, driver = node_and_driver
    scene, view = clutter
    cloud = optical_cloud_message(view.view, Time(sec=30))
    second = scene.neighbours[0]
    low, high = second.vertices.min(axis=0), second.vertices.max(axis=0)
    request = PlanGrasp.Request(cloud=cloud, target_frame='table')
    request.target_point.header.frame_id = 'table'  # a detector's box centre, table frame
    (request.target_point.point.x, request.target_point.point.y,
     request.target_point.point.z) = (float(v) for v in 0.5 * (low + high))
    answer = call_service(driver.typed, request)
    assert answer.success and answer.reason == R.OK, answer.message
    first = scene.mesh.vertices
    for grasp in answer.grasps:
        assert grasp.pose.header.frame_id == 'table'
        contacts = np.array([xyz(c) for c in grasp.contacts])  # in the table frame
        assert np.all(in_box(contacts, low, high, 0.015)), contacts
        assert not np.any(in_box(contacts, first.min(axis=0), first.max(axis=0), 0.005))

    # The scene: two objects, the second taken because the point names it.
    found = answer.scene
    assert found.header.frame_id == 'table' and found.header.stamp == cloud.header.stamp
    assert found.has_plane and not found.plane_inferred
    assert_allclose(xyz(found.plane_normal), [0, 0, 1], atol=0.02)
    assert abs(found.plane_offset) < 0.01  # the table's top is z = 0
    assert len(found.objects) == 2 and 0 <= found.taken < 2
    taken = found.objects[found.taken]
    assert in_box(xyz(taken.centroid), low, high, 0.0)[0]
    # its box holds what the camera saw of it (more than 1 cm above the table)
    hits = view.view.hits.reshape(-1)
    seen = view.view.points.reshape(-1, 3)[hits == 2]  # the world's frame is the table's
    seen = seen[np.isfinite(seen).all(axis=1) & (seen[:, 2] > 0.01)]
    assert np.all(in_box(seen, xyz(taken.box_min), xyz(taken.box_max), 1e-6))
    assert "target_point" in found.taken_reason and 'names' in found.taken_reason
    assert not taken.cut_by_border and 0 < taken.points

    # Execution-ready: the hand trajectory ends at the grasp's joints plus the squeeze, the
    # palm path runs pre-grasp, grasp, lift (10 cm up).
    grasp = answer.grasps[0]
    trajectory = grasp.trajectory
    assert list(trajectory.joint_names) == list(JOINT_NAMES) == list(grasp.joints.name)
    assert_allclose(trajectory.points[-1].positions, squeezed(grasp.joints.position, 0.1),
                    atol=1e-12)
    flexion = ['spread' not in name for name in JOINT_NAMES]
    assert np.all(np.array(trajectory.points[-1].positions)[flexion] >=
                  np.array(grasp.joints.position)[flexion])
    assert_allclose(trajectory.points[0].positions, grasp.preshape.position, atol=1e-12)
    times = [p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec
             for p in trajectory.points]
    assert np.all(np.diff(times) > 0) and times[0] > 0
    path = grasp.palm_path
    assert path.header.frame_id == 'table' and len(path.poses) == 3
    assert_allclose(xyz(path.poses[0].position), xyz(grasp.pregrasp_pose.pose.position))
    assert_allclose(xyz(path.poses[1].position), xyz(grasp.pose.pose.position))
    assert_allclose(xyz(path.poses[2].position) - xyz(path.poses[1].position), [0, 0, 0.1],
                    atol=0.003)

    # Latched: a subscriber that comes after the plan still gets the scene and its markers.
    late = rclpy.create_node('late_scene_listener', context=ros_context)
    got, markers = [], []
    late.create_subscription(SceneObjects, 'scene/objects', got.append, LATCHED)
    late.create_subscription(MarkerArray, 'scene/markers', markers.append, LATCHED)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(late)
    try:
        assert wait_for(lambda: executor.spin_once(timeout_sec=0.05) or (got and markers))
    finally:
        executor.shutdown()
        late.destroy_node()
    assert got[-1].taken == found.taken and len(got[-1].objects) == 2
    assert got[-1].header.frame_id == 'camera_depth_optical'  # the target_frame parameter's
    labels = {m.text for m in markers[-1].markers if m.ns == 'object_labels'}
    other = 2 - found.taken  # the number of the object not taken
    assert labels == {f'object {found.taken + 1} (taken)', f'object {other}'}
    assert any(m.ns == 'support_plane' for m in markers[-1].markers)


def test_a_point_beside_everything_names_no_object_and_bad_targets_are_refused(
        node_and_driver, clutter, manifold):
    node, driver = node_and_driver
    cloud = optical_cloud_message(clutter[1].view, Time(sec=31))
    request = PlanGrasp.Request(cloud=cloud)
    request.target_point.header.frame_id = 'table'
    request.target_point.point.x, request.target_point.point.y = 0.4, -0.3
    missed = call_service(driver.typed, request)
    assert missed.reason == R.NO_OBJECT and not missed.grasps
    assert 'names no object' in missed.message and 'nearest of the 2 found' in missed.message
    assert missed.scene.taken == -1 and len(missed.scene.objects) == 2
    request.target_point.header.frame_id = 'nowhere'
    unknown = call_service(driver.typed, request)
    assert unknown.reason == R.NO_TRANSFORM and "'nowhere'" in unknown.message
    assert 'target_point' in unknown.message
    request.target_indices = [1, 2, 3]
    both = call_service(driver.typed, request)
    assert both.reason == R.BAD_REQUEST and 'at most one target' in both.message
    assert node.counters['planned'] == 1  # only the first was planned


def test_an_approach_cone_is_respected_or_named(node_and_driver, clutter, manifold):
    node, driver = node_and_driver
    cloud = optical_cloud_message(clutter[1].view, Time(sec=32))
    request = PlanGrasp.Request(cloud=cloud, target_frame='table', max_grasps=2)
    request.approach_direction.header.frame_id = 'table'
    request.approach_direction.vector.z = -1.0  # top grasps: the palm moves down
    request.approach_half_angle = 45.0
    top = call_service(driver.typed, request)
    assert top.reason in (R.OK, R.NO_GRASP), top.message
    if top.success:
        for grasp in top.grasps:
            assert approach_of(grasp) @ [0, 0, -1] >= math.cos(math.radians(45)) - 1e-9
    else:
        assert 'approach cone of 45 degrees' in top.message
    assert "the request's approach_direction" in top.message

    # From below the table nothing can grasp: NO_GRASP, naming the cone and where it came from.
    node.set_parameters([Parameter('max_rounds', value=4)])
    request.approach_direction.vector.z = 1.0
    request.approach_half_angle = 10.0
    below = call_service(driver.typed, request)
    assert below.reason == R.NO_GRASP and not below.grasps
    assert 'every grasp had to be within the approach cone of 10 degrees' in below.message
    assert "the request's approach_direction (0.000, 0.000, 1.000) in 'table'" in below.message
    assert len(below.scene.objects) == 2  # the scene is answered all the same

    # The same cone as the node's default: a request without one gets it.
    node.set_parameters([Parameter('approach_frame', value='table'),
                         Parameter('approach_direction', value=[0.0, 0.0, 1.0]),
                         Parameter('approach_half_angle', value=10.0)])
    default = call_service(driver.typed, PlanGrasp.Request(cloud=cloud))
    assert default.reason == R.NO_GRASP
    assert "the node's approach_direction (0.000, 0.000, 1.000) in 'table'" in default.message
    refused = node.set_parameters([Parameter('palm_box_min', value=[0.0, 0.0, 0.0])])
    assert not refused[0].successful and 'both set or both NaN' in refused[0].reason


def test_up_in_the_request_is_used(node_and_driver, clutter, manifold):
    """A segmented view (the box's pixels only, no table) is planned on a support under the
    box along the request's up (given in the table frame); the palm path lifts along it."""
    node, driver = node_and_driver
    node.set_parameters([Parameter('max_rounds', value=10)])  # the scene is what is checked
    view = clutter[1]
    cloud = to_ros_message(pack_cloud(view.segmented_cloud().points), 'camera_depth_optical')
    cloud.header.stamp = Time(sec=33)
    request = PlanGrasp.Request(cloud=cloud)
    request.up.header.frame_id = 'table'
    request.up.vector.z = 2.0
    answer = call_service(driver.typed, request)
    assert answer.reason in (R.OK, R.NO_GRASP), answer.message
    found = answer.scene
    assert found.has_plane and found.plane_inferred
    up_optical = view.up_optical
    assert_allclose(xyz(found.plane_normal), up_optical, atol=1e-9)
    assert "up: the request's (0.000, 0.000, 2.000) in 'table'" in answer.message
    assert 'along up (given)' in found.description
    for grasp in answer.grasps:
        lift = xyz(grasp.palm_path.poses[2].position) - xyz(grasp.palm_path.poses[1].position)
        assert_allclose(lift, 0.1 * up_optical, atol=1e-9)
    # The same view with up given the wrong way: a support above the box, another plan.
    request.up.vector.z = -2.0
    flipped = call_service(driver.typed, request)
    assert_allclose(xyz(flipped.scene.plane_normal), -up_optical, atol=1e-9)


def test_the_action_takes_the_same_target_and_answers_the_scene(node_and_driver, clutter,
                                                               manifold):
    node, driver = node_and_driver
    scene, view = clutter
    low, high = scene.neighbours[0].vertices.min(axis=0), scene.neighbours[0].vertices.max(axis=0)
    client = ActionClient(driver, PlanGraspAction, 'plan_grasp')
    try:
        assert client.wait_for_server(timeout_sec=10.0)

        def result_of(goal_message):
            goal = client.send_goal_async(goal_message)
            assert wait_for(goal.done, 10.0) and goal.result().accepted
            result = goal.result().get_result_async()
            assert wait_for(result.done, 120.0)
            return result.result()
        goal = PlanGraspAction.Goal(cloud=optical_cloud_message(view.view, Time(sec=34)),
                                    target_frame='table')
        goal.target_point.header.frame_id = 'table'
        goal.target_point.point.x, goal.target_point.point.y, goal.target_point.point.z = (
            float(v) for v in 0.5 * (low + high))
        done = result_of(goal)
        assert done.status == GoalStatus.STATUS_SUCCEEDED, done.result.message
        answer = done.result
        assert answer.scene.header.frame_id == 'table' and len(answer.scene.objects) == 2
        assert in_box(xyz(answer.scene.objects[answer.scene.taken].centroid), low, high, 0.0)[0]
        contacts = np.array([xyz(c) for c in answer.grasps[0].contacts])
        assert np.all(in_box(contacts, low, high, 0.015))
        assert len(answer.grasps[0].trajectory.points) == 3

        goal.target_roi.width = goal.target_roi.height = 10  # two targets
        refused = result_of(goal)
        assert refused.status == GoalStatus.STATUS_ABORTED
        assert refused.result.reason == R.BAD_REQUEST and refused.result.scene.taken == -1
    finally:
        client.destroy()


def test_an_image_region_or_point_indices_name_the_second_object(node_and_driver, clutter,
                                                                manifold):
    """What a detector gives besides a point: the second object's box in the image, or its
    pixels (every seventh, row-major); either way the scene takes it."""
    node, driver = node_and_driver
    node.set_parameters([Parameter('max_rounds', value=10)])  # which object is checked
    scene, view = clutter
    low, high = scene.neighbours[0].vertices.min(axis=0), scene.neighbours[0].vertices.max(axis=0)
    rows, columns = np.nonzero(view.view.hits == 2)
    width = view.view.hits.shape[1]
    cloud = optical_cloud_message(view.view, Time(sec=35))
    region = PlanGrasp.Request(cloud=cloud, target_frame='table')
    region.target_roi.x_offset, region.target_roi.y_offset = int(columns.min()), int(rows.min())
    region.target_roi.width = int(columns.max() - columns.min() + 1)
    region.target_roi.height = int(rows.max() - rows.min() + 1)
    pixels = PlanGrasp.Request(cloud=cloud, target_frame='table')
    pixels.target_indices = [int(i) for i in (rows * width + columns)[::7]]
    for request in (region, pixels):
        answer = call_service(driver.typed, request)
        assert answer.reason in (R.OK, R.NO_GRASP), answer.message
        found = answer.scene
        assert len(found.objects) == 2
        assert in_box(xyz(found.objects[found.taken].centroid), low, high, 0.0)[0]
        assert ('target_roi' if request is region else 'target_indices') in found.taken_reason


def test_automatic_plans_keep_to_the_default_constraint(ros_context, spin, clutter, manifold):
    """An automatic plan has no request: the node's approach parameters are its constraint.
    From below the table nothing grasps, so the scene is published and no grasp is."""
    scene, view = clutter
    node = spin(PlannerNode(context=ros_context, parameter_overrides=[
        *PARTIAL_VIEW_PARAMETERS, Parameter('max_rounds', value=3),
        Parameter('approach_frame', value='table'),
        Parameter('approach_direction', value=[0.0, 0.0, 1.0]),
        Parameter('approach_half_angle', value=10.0)]))
    driver = spin(rclpy.create_node('auto_driver', context=ros_context))
    got = []
    driver.create_subscription(SceneObjects, 'scene/objects', got.append, LATCHED)
    static_tf = driver.create_publisher(TFMessage, '/tf_static', TF_STATIC_QOS)
    static_tf.publish(table_tf(view))
    assert wait_for(lambda: node._tf.buffer.can_transform('table', 'camera_depth_optical'))
    points = driver.create_publisher(PointCloud2, 'points', qos_profile_sensor_data)
    publish_until_received(node, points, optical_cloud_message(view.view, Time(sec=36)))
    assert wait_for(lambda: got and node.idle, 120.0)
    assert len(got[-1].objects) == 2 and got[-1].header.stamp.sec == 36
    assert node.counters['planned'] == 1 and node.counters['published'] == 0
