"""A grasp as moveit_msgs/Grasp's fields, with no ROS: moving along its approach from the
pre-grasp pose reaches the grasp, its retreat reaches the lift, its postures are the hand
trajectory cut at the pre-shape, and its layout is the message's (test/ros compares it with
the real message)."""
from dataclasses import replace

import numpy as np
import pytest
import yaml
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros import Grasp, MoveItGrasp, moveit_grasp, moveit_grasps
from fingertip_grasp_ros.core.hand.barrett import JOINT_NAMES, coupled_joints
from fingertip_grasp_ros.core.hand.moveit_grasp import MAX_CONTACT_FORCE, duration_parts
from fingertip_grasp_ros.core.hand.trajectory import hand_trajectory, palm_path

GRASP_FIELDS = ['id', 'pre_grasp_posture', 'grasp_posture', 'grasp_pose', 'grasp_quality',
                'pre_grasp_approach', 'post_grasp_retreat', 'post_place_retreat',
                'max_contact_force', 'allowed_touch_objects']


def a_grasp(lift=0.12, up=(0.0, 0.0, 1.0)):
    quat = Rotation.from_euler('xyz', [0.3, -0.2, 1.1]).as_quat()
    joints, preshape = coupled_joints(0.2, [1.2, 1.1, 1.3]), coupled_joints(0.2, [0.9, 0.8, 1.0])
    position = np.array([0.1, -0.05, 0.4])
    contacts = np.array([[0.03, 0.01, 0.1], [0.03, -0.01, 0.1], [-0.03, 0.0, 0.1]])
    return Grasp(JOINT_NAMES, joints, preshape, position, quat, contacts, contacts, contacts,
                 0.04, 0.1, -0.01, 0.002, 'table',
                 trajectory=hand_trajectory(preshape, joints, 0.1),
                 palm_path=palm_path(position, quat, np.asarray(up), 0.08, lift))


def moved(translation) -> np.ndarray:
    assert_allclose(np.linalg.norm(translation.direction), 1.0)
    assert translation.min_distance == pytest.approx(translation.desired_distance / 2)
    return translation.desired_distance * translation.direction


def test_the_approach_and_retreats_follow_the_palm_path():
    grasp = a_grasp()
    fields = moveit_grasp(grasp, 'g', allowed_touch_objects=['mug'])
    assert isinstance(fields, MoveItGrasp) and fields.frame_id == 'table'
    pregrasp, at, lifted = grasp.palm_path.positions
    assert_allclose(pregrasp + moved(fields.pre_grasp_approach), at, atol=1e-12)
    assert_allclose(at + moved(fields.post_grasp_retreat), lifted, atol=1e-12)
    assert_allclose(at + moved(fields.post_place_retreat), pregrasp, atol=1e-12)
    # the approach is the palm's +z
    assert_allclose(fields.pre_grasp_approach.direction,
                    Rotation.from_quat(grasp.quat_xyzw).as_matrix()[:, 2], atol=1e-12)
    assert fields.grasp_quality == grasp.quality and fields.max_contact_force == MAX_CONTACT_FORCE
    assert fields.allowed_touch_objects == ('mug',)
    longer = moveit_grasp(grasp, approach_distance=0.2).pre_grasp_approach
    assert longer.desired_distance == 0.2
    # without a lift it retreats the way it came
    flat = moveit_grasp(a_grasp(lift=0.0)).post_grasp_retreat
    assert flat.desired_distance == 0.0
    assert_allclose(flat.direction, -fields.pre_grasp_approach.direction)


def test_the_postures_are_the_hand_trajectory_cut_at_the_preshape():
    grasp = a_grasp()
    fields = moveit_grasp(grasp)
    whole = grasp.trajectory.points
    (before,), after = fields.pre_grasp_posture.points, fields.grasp_posture.points
    assert_allclose(before.positions, grasp.preshape_positions)
    assert_allclose(before.velocities, 0.0)  # at rest while the arm approaches
    assert before.time_from_start == whole[0].time_from_start
    assert [p.positions.tolist() for p in after] == [p.positions.tolist() for p in whole[1:]]
    assert_allclose([p.time_from_start for p in after],
                    [p.time_from_start - whole[0].time_from_start for p in whole[1:]])


def test_the_layout_is_the_messages_and_reads_back_from_yaml():
    grasps = [a_grasp(), a_grasp(lift=0.05)]
    records = [g.to_dict((7, 5)) for g in moveit_grasps(grasps, (7, 5))]
    assert [r['id'] for r in records] == ['7.000000005:1/2', '7.000000005:2/2']
    record = records[0]
    assert list(record) == GRASP_FIELDS
    assert list(record['grasp_posture']['points'][0]) == [
        'positions', 'velocities', 'accelerations', 'effort', 'time_from_start']
    header = record['grasp_pose']['header']
    assert header == {'stamp': {'sec': 7, 'nanosec': 5}, 'frame_id': 'table'}
    assert record['pre_grasp_approach']['direction']['header'] == header
    assert record['grasp_posture']['header']['stamp'] == {'sec': 0, 'nanosec': 0}
    seconds = record['pre_grasp_posture']['points'][0]['time_from_start']
    assert seconds['sec'] + 1e-9 * seconds['nanosec'] == pytest.approx(
        grasps[0].trajectory.points[0].time_from_start, abs=1e-9)
    assert yaml.safe_load(yaml.safe_dump(record, sort_keys=False)) == record


def test_durations_split_into_whole_seconds_and_nanoseconds():
    assert duration_parts(1.5) == (1, 500000000)
    assert duration_parts(0.0) == (0, 0)
    assert duration_parts(2.9999999999) == (2, 999999999)  # never a nanosec of 10**9


def test_a_grasp_that_cannot_be_a_moveit_grasp_is_refused():
    grasp = a_grasp()
    with pytest.raises(ValueError, match='no hand trajectory or palm path'):
        moveit_grasp(replace(grasp, palm_path=None))
    with pytest.raises(ValueError, match='non-finite position'):
        moveit_grasp(replace(grasp, position=np.array([0.0, np.nan, 0.0])))
    with pytest.raises(ValueError, match='min_share'):
        moveit_grasp(grasp, min_share=-0.1)
    with pytest.raises(ValueError, match='approach_distance'):
        moveit_grasp(grasp, approach_distance=np.inf)
