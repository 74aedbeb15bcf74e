"""moveit_msgs/msg/Grasp: the type hashes of upstream's own builds, a grasp converted field by
field, and the node's grasp/moveit topic heard by a real subscriber."""
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import rclpy
from numpy.testing import assert_allclose
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message
from scipy.spatial.transform import Rotation
from builtin_interfaces.msg import Time
from std_msgs.msg import Header

moveit_msgs = pytest.importorskip(
    'moveit_msgs.msg', reason='moveit_msgs is not importable: build it into the venv with '
    'scripts/build_interfaces.py --packages moveit_msgs, or source a workspace that has it')

from fingertip_grasp_interfaces.srv import PlanGrasp  # noqa: E402
from fingertip_grasp_ros.core.hand.barrett import JOINT_NAMES  # noqa: E402
from fingertip_grasp_ros.core.hand.trajectory import (  # noqa: E402
    FLEXION, PREGRASP_DISTANCE, palm_path, squeezed)
from fingertip_grasp_ros.ros.moveit_grasp import (  # noqa: E402
    MAX_CONTACT_FORCE, grasp_id, moveit_grasp, moveit_msgs_available)
from fingertip_grasp_ros.ros.moveit_topic import QOS, TOPIC, MoveItGraspTopic  # noqa: E402
from fingertip_grasp_ros.ros.planner_node import PlannerNode  # noqa: E402

from node_helpers import (  # noqa: E402
    PARTIAL_VIEW_PARAMETERS, call_service, fixed_grasp, optical_cloud_message, wait_for)

#: The type hashes of upstream moveit_msgs 2.x (moveit/moveit_msgs, msg/Grasp.msg and
#: msg/GripperTranslation.msg) as rosidl itself generated them: read from the generated
#: install/moveit_msgs/include/moveit_msgs/moveit_msgs/msg/detail/grasp__description.c (and
#: gripper_translation__description.c) of two public ROS 2 workspaces that built upstream's
#: package, github.com/lhddw02/ws_moveit2 at 58e75b04 and github.com/orka375/moveit2 at
#: 5d41409f; both agree, and the nested types' hashes they list are this venv's Jazzy ones.
GRASP_TYPE_HASH = 'RIHS01_5369669de88fe85f7bca5dc948d70fe6e86fe93c531d590ecbcd9c21385aa593'
GRIPPER_TRANSLATION_TYPE_HASH = (
    'RIHS01_54e14721386de9ac9e09dc6a56dc9e8ae9d5327e99cebaeba443e7f8806d1790')
HEADER = Header(frame_id='world', stamp=Time(sec=12, nanosec=345))
SQUEEZE = 0.1
UP = np.array([0.0, 0.0, 1.0])
LIFT = 0.12


def installed_type_hash(name: str) -> str:
    """The hash in the installed type description (share/moveit_msgs/msg/<name>.json)."""
    # <prefix>/lib/python3.X/site-packages/moveit_msgs/msg/__init__.py
    prefix = Path(moveit_msgs.__file__).resolve().parents[5]
    description = json.loads((prefix / 'share' / 'moveit_msgs' / 'msg' / f'{name}.json')
                             .read_text())
    return next(entry['hash_string'] for entry in description['type_hashes']
                if entry['type_name'] == f'moveit_msgs/msg/{name}')


@pytest.fixture
def grasp():
    return fixed_grasp(SQUEEZE, UP, LIFT)


def seconds(duration) -> float:
    return duration.sec + duration.nanosec * 1e-9


def test_the_installed_moveit_msgs_have_upstreams_type_hashes():
    assert moveit_msgs_available()
    assert installed_type_hash('Grasp') == GRASP_TYPE_HASH
    assert installed_type_hash('GripperTranslation') == GRIPPER_TRANSLATION_TYPE_HASH


def test_a_grasp_becomes_a_moveit_grasp_an_arm_and_hand_can_run(grasp):
    message = moveit_grasp(grasp, HEADER, 'g1', allowed_touch_objects=['mug'])
    message = deserialize_message(serialize_message(message), moveit_msgs.Grasp)
    assert message.id == 'g1' and list(message.allowed_touch_objects) == ['mug']
    pre, closing = message.pre_grasp_posture, message.grasp_posture
    assert list(pre.joint_names) == list(closing.joint_names) == list(JOINT_NAMES)
    # Open hand to the pre-shape, at rest there; then the grasp's joints and the squeeze.
    assert len(pre.points) == 1 and len(closing.points) == 2
    assert_allclose(pre.points[0].positions, grasp.preshape_positions)
    assert_allclose(pre.points[0].velocities, 0.0)
    assert_allclose(closing.points[0].positions, grasp.joint_positions)
    assert_allclose(closing.points[-1].positions, grasp.joint_positions + SQUEEZE * FLEXION)
    assert_allclose(closing.points[-1].velocities, 0.0)
    times = [seconds(p.time_from_start) for p in closing.points]
    assert 0 < times[0] < times[1]
    # Re-timed from the pre-shape: the same durations as the hand trajectory.
    whole = [p.time_from_start for p in grasp.trajectory.points]
    assert_allclose(seconds(pre.points[0].time_from_start), whole[0], atol=1e-9)
    assert_allclose(times, np.subtract(whole[1:], whole[0]), atol=1e-9)

    pose = message.grasp_pose
    assert pose.header == HEADER
    assert_allclose([pose.pose.position.x, pose.pose.position.y, pose.pose.position.z],
                    grasp.position)
    q = pose.pose.orientation
    assert_allclose(np.abs(np.dot([q.x, q.y, q.z, q.w], grasp.quat_xyzw)), 1.0, atol=1e-12)
    assert message.grasp_quality == pytest.approx(grasp.quality)
    assert message.max_contact_force == pytest.approx(MAX_CONTACT_FORCE)

    def move(translation):
        v = translation.direction.vector
        assert translation.direction.header == HEADER
        assert translation.min_distance == pytest.approx(translation.desired_distance / 2)
        return np.array([v.x, v.y, v.z]) * translation.desired_distance

    pregrasp, at, lifted = grasp.palm_path.positions
    # Following the approach from the pre-grasp pose reaches the grasp; the retreat the lift.
    assert_allclose(pregrasp + move(message.pre_grasp_approach), at, atol=1e-6)
    assert_allclose(at + move(message.post_grasp_retreat), lifted, atol=1e-6)
    assert_allclose(at + move(message.post_place_retreat), pregrasp, atol=1e-6)
    assert message.pre_grasp_approach.desired_distance == pytest.approx(PREGRASP_DISTANCE)
    assert message.post_grasp_retreat.desired_distance == pytest.approx(LIFT)


def test_a_grasp_without_its_execution_parts_or_with_nan_is_refused(grasp):
    with pytest.raises(ValueError, match='no hand trajectory or palm path'):
        moveit_grasp(replace(grasp, trajectory=None), HEADER)
    with pytest.raises(ValueError, match='non-finite joint_positions'):
        moveit_grasp(replace(grasp, joint_positions=np.full(8, np.nan)), HEADER)
    with pytest.raises(ValueError, match='min_share'):
        moveit_grasp(grasp, HEADER, min_share=1.5)


def test_no_lift_retreats_the_way_the_palm_came(grasp):
    flat = replace(grasp, palm_path=palm_path(grasp.position, grasp.quat_xyzw, UP,
                                              PREGRASP_DISTANCE, 0.0))
    retreat = moveit_grasp(flat, HEADER).post_grasp_retreat
    v = retreat.direction.vector
    approach = Rotation.from_quat(grasp.quat_xyzw).as_matrix()[:, 2]
    assert retreat.desired_distance == 0.0
    assert_allclose([v.x, v.y, v.z], -approach, atol=1e-12)


def test_the_topic_keeps_a_whole_plan_for_late_subscribers_and_can_be_off(
        ros_context, spin, grasp):
    node = spin(rclpy.create_node('moveit_topic_test', context=ros_context))
    topic = MoveItGraspTopic(node)
    assert topic.available
    info = node.get_publishers_info_by_topic(TOPIC)
    assert len(info) == 1 and info[0].topic_type == 'moveit_msgs/msg/Grasp'
    assert str(info[0].topic_type_hash) == GRASP_TYPE_HASH  # what DDS peers compare
    off = Header(frame_id='world', stamp=Time(sec=1))
    on = Header(frame_id='world', stamp=Time(sec=2))
    assert topic.publish([grasp, grasp], off, enabled=False) == 0
    assert topic.publish([grasp, replace(grasp, trajectory=None), grasp], on) == 2
    received = []
    node.create_subscription(moveit_msgs.Grasp, TOPIC, received.append, QOS)  # late
    assert wait_for(lambda: len(received) == 2, 10.0), [m.id for m in received]
    assert [m.id for m in received] == [grasp_id(on, 1, 3), grasp_id(on, 3, 3)]
    assert received[0].id == '2.000000000:1/3'


def test_the_node_publishes_each_planned_grasp_for_moveit(ros_context, spin, manifold,
                                                          bunny_partial_view):
    node = spin(PlannerNode(context=ros_context, parameter_overrides=[
        Parameter('auto_plan', value=False), *PARTIAL_VIEW_PARAMETERS,
        Parameter('publish_moveit_grasps', value=False),
        Parameter('pregrasp_distance', value=0.07)]))
    client = spin(rclpy.create_node('moveit_client', context=ros_context))
    received = []
    client.create_subscription(moveit_msgs.Grasp, TOPIC, received.append, QOS)
    typed = client.create_client(PlanGrasp, 'plan_grasp_typed')
    squeeze = node.get_parameter('trajectory_squeeze').value

    def plan(stamp):
        cloud = optical_cloud_message(bunny_partial_view, stamp, dense=True)
        response = call_service(typed, PlanGrasp.Request(cloud=cloud, max_grasps=2))
        assert response.success, response.message
        return response

    plan(Time(sec=50))  # publish_moveit_grasps off: nothing on grasp/moveit
    assert node.set_parameters([Parameter('publish_moveit_grasps', value=True)])[0].successful
    answer = plan(Time(sec=51))
    count = len(answer.grasps)
    assert wait_for(lambda: len(received) == count, 10.0), [m.id for m in received]
    # Reliable and in order: had the first plan published, its grasps would have come first.
    assert [m.id for m in received] == [f'51.000000000:{k}/{count}' for k in
                                        range(1, count + 1)]
    for message, typed_grasp in zip(received, answer.grasps):
        assert message.grasp_pose == typed_grasp.pose
        assert list(message.grasp_posture.joint_names) == list(typed_grasp.joints.name)
        joints = np.array(typed_grasp.joints.position)
        last = message.grasp_posture.points[-1].positions
        # The trajectory ends at the grasp's joints plus the squeeze on every flexion joint
        # (within its limit); the spread stays.
        assert_allclose(last, squeezed(joints, squeeze), atol=1e-12)
        assert_allclose(np.asarray(last)[~FLEXION], joints[~FLEXION], atol=1e-12)
        assert_allclose(message.pre_grasp_posture.points[-1].positions,
                        typed_grasp.preshape.position)
        assert message.grasp_quality == pytest.approx(typed_grasp.quality)
        # The approach starts where the typed answer's pre-grasp pose stands.
        approach = message.pre_grasp_approach
        assert approach.desired_distance == pytest.approx(0.07)
        direction = approach.direction.vector
        start = (np.array([getattr(message.grasp_pose.pose.position, a) for a in 'xyz'])
                 - 0.07 * np.array([direction.x, direction.y, direction.z]))
        assert_allclose(start, [getattr(typed_grasp.pregrasp_pose.pose.position, a)
                                for a in 'xyz'], atol=1e-9)
