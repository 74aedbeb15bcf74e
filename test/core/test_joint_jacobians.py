"""PadKinematics.joint_jacobians: points on the distal links and their Jacobian in each of the
8 URDF joints, at joint values off the coupling (as after breakaway)."""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from fingertip_grasp_ros.core.hand.barrett import (
    DISTAL_LIMITS, DISTAL_RATIO, JOINT_NAMES, PROXIMAL_LIMITS, SPREAD_LIMITS)
from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
from fingertip_grasp_ros.core.hand.pad_kinematics import PadKinematics


@pytest.fixture(scope='module')
def kinematics():
    return PadKinematics()


def random_joints(count, seed):
    """Joint values (count, 8) with the distal joints drawn on their own, off the coupling."""
    rng = np.random.default_rng(seed)
    spread = rng.uniform(*SPREAD_LIMITS, count)
    proximal = rng.uniform(*PROXIMAL_LIMITS, (count, 3))
    distal = rng.uniform(*DISTAL_LIMITS, (count, 3))
    return np.column_stack([spread, proximal[:, 0], distal[:, 0], spread, proximal[:, 1],
                            distal[:, 1], proximal[:, 2], distal[:, 2]])


def test_pad_frames_match_pybullet_off_the_coupling(kinematics):
    with BarrettHand() as hand:
        for joints in random_joints(20, seed=4):
            hand.set_joint_positions(joints)
            expected_positions, expected_normals = hand.pad_frames(in_hand_frame=True)
            positions, normals, _ = kinematics.joint_jacobians(joints, np.zeros((3, 3)))
            assert_allclose(positions, expected_positions, atol=1e-6)
            assert_allclose(normals, expected_normals, atol=1e-6)


def test_jacobian_of_points_on_the_distal_links_matches_central_differences(kinematics):
    """A point 2 cm along each pad's normal, carried by its distal link."""
    step = 1e-6

    def points_at(values):
        pads, normals, _ = kinematics.joint_jacobians(values, np.zeros((3, 3)))
        return pads + 0.02 * normals

    for joints in random_joints(20, seed=5):
        _, _, jacobian = kinematics.joint_jacobians(joints, points_at(joints))
        for joint in range(len(JOINT_NAMES)):
            delta = np.zeros(len(JOINT_NAMES))
            delta[joint] = step
            expected = (points_at(joints + delta) - points_at(joints - delta)) / (2 * step)
            assert_allclose(jacobian[:, :, joint], expected, atol=1e-8)


def test_the_coupled_sum_of_joint_columns_is_the_actuated_jacobian(kinematics):
    rng = np.random.default_rng(6)
    for _ in range(10):
        actuated = np.concatenate([rng.uniform(*SPREAD_LIMITS, 1),
                                   rng.uniform(0.0, 2.0, 3)])  # distal below its limit
        positions, _, actuated_jacobian, _ = kinematics.pad_frames(actuated, True)
        joints = np.array([actuated[0], actuated[1], actuated[1] * DISTAL_RATIO, actuated[0],
                           actuated[2], actuated[2] * DISTAL_RATIO, actuated[3],
                           actuated[3] * DISTAL_RATIO])
        _, _, jacobian = kinematics.joint_jacobians(joints, positions)
        coupling = np.zeros((8, 4))
        coupling[[0, 3], 0] = 1.0
        for finger, (proximal, distal) in enumerate([(1, 2), (4, 5), (6, 7)]):
            coupling[proximal, finger + 1] = 1.0
            coupling[distal, finger + 1] = DISTAL_RATIO
        assert_allclose(jacobian @ coupling, actuated_jacobian, atol=1e-12)


def test_each_finger_moves_only_with_its_own_joints(kinematics):
    joints = random_joints(1, seed=7)[0]
    _, _, jacobian = kinematics.joint_jacobians(joints, np.zeros((3, 3)))
    own = {0: [0, 1, 2], 1: [3, 4, 5], 2: [6, 7]}
    for finger, columns in own.items():
        others = [j for j in range(8) if j not in columns]
        assert np.all(jacobian[finger][:, others] == 0)
        assert np.all(np.linalg.norm(jacobian[finger][:, columns], axis=0) > 0)


def test_bad_shapes_are_refused(kinematics):
    with pytest.raises(ValueError, match='8 joint values'):
        kinematics.joint_jacobians(np.zeros(4), np.zeros((3, 3)))
