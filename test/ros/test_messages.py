"""Grasps as ROS messages: frames, stamps, joint order, and markers that show the grasp."""
import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation
from builtin_interfaces.msg import Time
from std_msgs.msg import Header
from visualization_msgs.msg import Marker

from fingertip_grasp_ros.core.hand.barrett import JOINT_NAMES, coupled_joints
from fingertip_grasp_ros.core.planner_results import Grasp
from fingertip_grasp_ros.core.hand.urdf import UrdfModel
from fingertip_grasp_ros.ros import messages

HEADER = Header(frame_id='camera_depth_optical', stamp=Time(sec=12, nanosec=345))


@pytest.fixture
def grasp():
    turn = Rotation.from_euler('xyz', [0.3, -0.2, 1.1])
    contacts = np.array([[0.03, 0.01, 0.1], [0.03, -0.01, 0.1], [-0.03, 0.0, 0.1]])
    normals = np.array([[1.0, 0, 0], [1.0, 0, 0], [-1.0, 0, 0]])
    return Grasp(JOINT_NAMES, coupled_joints(0.2, [1.2, 1.1, 1.3]),
                 coupled_joints(0.2, [0.9, 0.8, 1.0]), np.array([0.1, -0.05, 0.4]),
                 turn.as_quat(), contacts, normals, contacts, 0.04, 0.1, -0.01, 0.002,
                 'camera_depth_optical')


def test_pose_and_joint_states_carry_the_clouds_header_and_every_joint(grasp):
    pose = messages.pose_stamped(grasp, HEADER)
    assert pose.header == HEADER
    assert_allclose([pose.pose.position.x, pose.pose.position.y, pose.pose.position.z],
                    grasp.position)
    q = pose.pose.orientation
    assert_allclose([q.x, q.y, q.z, q.w], grasp.quat_xyzw)
    closed, preshape = (messages.joint_state(grasp, HEADER, preshape=flag)
                        for flag in (False, True))
    assert list(closed.name) == list(JOINT_NAMES) == list(preshape.name)
    assert_allclose(closed.position, grasp.joint_positions)
    assert_allclose(preshape.position, grasp.preshape_positions)
    array = messages.pose_array([grasp, grasp], HEADER)
    assert len(array.poses) == 2 and array.header == HEADER


def test_markers_show_the_contacts_and_the_hand_at_the_grasp(grasp):
    hand = UrdfModel()
    units = np.random.default_rng(0).uniform(-0.05, 0.05, (30, 3))
    markers = messages.grasp_markers(grasp, HEADER, 0.5, hand, units, np.arange(30) % 4)
    by_namespace = {}
    for marker in markers.markers:
        by_namespace.setdefault(marker.ns, []).append(marker)
    assert by_namespace[''][0].action == Marker.DELETEALL
    contacts = by_namespace['contacts'][0]
    assert_allclose([[p.x, p.y, p.z] for p in contacts.points], grasp.contacts)
    cones = by_namespace['friction_cones'][0]
    assert len(cones.points) == 3 * 8 * 3  # 8 triangles a cone, 3 cones
    assert len(by_namespace['fingertip_units'][0].points) == 30
    assert len(by_namespace['hand']) == len(hand.shapes)
    # the palm's wrist cylinder sits 21 mm up the approach axis from the palm origin
    wrist = next(m for m in by_namespace['hand'] if m.text == 'palm_link'
                 and m.type == Marker.CYLINDER)
    expected = grasp.position + Rotation.from_quat(grasp.quat_xyzw).apply([0, 0, 0.021])
    assert_allclose([wrist.pose.position.x, wrist.pose.position.y, wrist.pose.position.z],
                    expected, atol=1e-9)
    assert all(m.header == HEADER for m in markers.markers)


def test_a_grasp_with_a_non_finite_value_is_never_turned_into_messages(grasp):
    from dataclasses import replace
    messages.check_finite_grasp(grasp)
    with pytest.raises(ValueError, match='non-finite contacts'):
        messages.check_finite_grasp(replace(grasp, contacts=np.full((3, 3), np.nan)))


def test_the_typed_grasp_carries_the_unbalanced_wrench_in_newtons_or_nan():
    import math
    from dataclasses import replace
    grasp_message = messages.grasp_message
    grasp = Grasp(JOINT_NAMES, np.zeros(8), np.zeros(8), np.zeros(3), np.array([0, 0, 0, 1.0]),
                  np.eye(3), np.eye(3), np.eye(3), 0.1, 0.1, 0.0, 0.0, 'f')
    header = Header(frame_id='f')
    assert math.isnan(grasp_message(grasp, header, 0.1).unbalanced_wrench)
    weighed = replace(grasp, unbalanced=0.5, mass=0.2)
    assert grasp_message(weighed, header, 0.1).unbalanced_wrench == pytest.approx(0.981)
    message = grasp_message(weighed, header, 0.1)
    assert message.pregrasp_pose.pose.position.z == pytest.approx(-0.1)  # back along z


def test_a_hand_trajectory_becomes_a_joint_trajectory_a_controller_plays():
    from rclpy.serialization import deserialize_message, serialize_message
    from trajectory_msgs.msg import JointTrajectory
    from fingertip_grasp_ros.core.hand.trajectory import FLEXION, hand_trajectory
    preshape = np.array([0.3, 0.4, 0.13, 0.3, 0.4, 0.13, 0.5, 0.17])
    trajectory = hand_trajectory(preshape, preshape + 0.5 * FLEXION, 0.1)
    message = messages.joint_trajectory_message(trajectory, Header(frame_id='camera'))
    again = deserialize_message(serialize_message(message), JointTrajectory)
    assert list(again.joint_names) == list(JOINT_NAMES) and again.header.frame_id == 'camera'
    assert len(again.points) == len(trajectory.points)
    for point, source in zip(again.points, trajectory.points):
        assert_allclose(point.positions, source.positions)
        assert_allclose(point.velocities, source.velocities)
        seconds = point.time_from_start.sec + point.time_from_start.nanosec * 1e-9
        assert seconds == pytest.approx(source.time_from_start, abs=1e-9)


def test_a_grasp_moved_to_another_frame_takes_its_palm_path_along(grasp):
    from dataclasses import replace
    from fingertip_grasp_ros.core.geometry.transform_buffer import RigidTransform
    from fingertip_grasp_ros.core.hand.trajectory import palm_path
    from fingertip_grasp_ros.ros.grasp_frames import transformed_grasp
    up = np.array([0.0, 0.0, 1.0])
    planned = replace(grasp, palm_path=palm_path(grasp.position, grasp.quat_xyzw, up, 0.1, 0.1))
    turn = Rotation.from_euler('z', 90, degrees=True).as_matrix()
    moved = transformed_grasp(planned, RigidTransform(turn, np.array([1.0, 0.0, 0.0])), 'base')
    assert_allclose(moved.palm_path.positions[1], moved.position)
    assert_allclose(moved.palm_path.quat_xyzw, moved.quat_xyzw)
    assert_allclose(moved.palm_path.positions[2] - moved.palm_path.positions[1],
                    0.1 * (turn @ up), atol=1e-12)
