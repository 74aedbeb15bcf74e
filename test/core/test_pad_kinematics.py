import numpy as np
import pytest
from numpy.testing import assert_allclose

from fingertip_grasp_ros.core.hand.barrett import PROXIMAL_LIMITS, SPREAD_LIMITS
from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
from fingertip_grasp_ros.core.hand.pad_kinematics import PadKinematics


@pytest.fixture(scope='module')
def kinematics():
    return PadKinematics()


def random_configurations(count, seed=0):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(*SPREAD_LIMITS, count),
                            rng.uniform(*PROXIMAL_LIMITS, (count, 3))])


def test_pads_match_pybullet(kinematics):
    with BarrettHand() as hand:
        for actuated in random_configurations(50):
            hand.set_configuration(actuated[0], actuated[1:])
            expected_positions, expected_normals = hand.pad_frames(in_hand_frame=True)
            positions, normals = kinematics.pad_frames(actuated)
            # pybullet keeps link frames to about 1e-7
            assert_allclose(positions, expected_positions, atol=1e-6)
            assert_allclose(normals, expected_normals, atol=1e-6)


#: A tip contact of fingers 1 and 3: 3 mm ahead of the pad centre, the normal turned 45 deg
#: towards the finger's direction (pad-link frames); finger 2 on its pad.
TIP_POINTS = np.array([[0.003, 0.0, 0.0], [0.0, 0.0, 0.0], [0.003, 0.0, 0.0]])
TIP_DIRECTIONS = np.array([[0.5 ** 0.5, 0.0, 0.5 ** 0.5], [0.0, 0.0, 1.0],
                           [0.5 ** 0.5, 0.0, 0.5 ** 0.5]])


def test_points_fixed_to_the_pads_match_pybullet(kinematics):
    with BarrettHand() as hand:
        for actuated in random_configurations(20, seed=2):
            hand.set_configuration(actuated[0], actuated[1:])
            frames = [hand.link_frame(f'{f}_pad_link') for f in ('f1', 'f2', 'f3')]
            positions, normals = kinematics.pad_frames(actuated, points=TIP_POINTS,
                                                       directions=TIP_DIRECTIONS)
            for finger, (origin, rotation) in enumerate(frames):
                assert_allclose(positions[finger], origin + rotation @ TIP_POINTS[finger],
                                atol=1e-6)
                assert_allclose(normals[finger], rotation @ TIP_DIRECTIONS[finger], atol=1e-6)


@pytest.mark.parametrize('touching', [(None, None), (TIP_POINTS, TIP_DIRECTIONS)],
                         ids=['pads', 'tips'])
def test_jacobian_matches_central_differences(kinematics, touching):
    step = 1e-6
    for actuated in random_configurations(20, seed=1):
        _, _, position_jacobian, normal_jacobian = kinematics.pad_frames(actuated, True,
                                                                         *touching)
        for dof in range(4):
            delta = np.zeros(4)
            delta[dof] = step
            ahead_positions, ahead_normals = kinematics.pad_frames(actuated + delta, False,
                                                                   *touching)
            behind_positions, behind_normals = kinematics.pad_frames(actuated - delta, False,
                                                                     *touching)
            assert_allclose(position_jacobian[:, :, dof],
                            (ahead_positions - behind_positions) / (2 * step), atol=1e-7)
            assert_allclose(normal_jacobian[:, :, dof],
                            (ahead_normals - behind_normals) / (2 * step), atol=1e-7)


def test_the_thumb_does_not_spread(kinematics):
    _, _, position_jacobian, normal_jacobian = kinematics.pad_frames([1.0, 0.5, 0.5, 0.5], True)
    assert np.all(position_jacobian[2, :, 0] == 0) and np.all(normal_jacobian[2, :, 0] == 0)
    assert np.linalg.norm(position_jacobian[0, :, 0]) > 0.05  # f1 swings with the spread


def test_unsupported_joint_is_refused(tmp_path):
    from fingertip_grasp_ros.core.hand.urdf import default_urdf_path
    text = open(default_urdf_path()).read().replace(
        '<joint name="f3_proximal_joint" type="revolute">',
        '<joint name="f3_proximal_joint" type="prismatic">')
    path = tmp_path / 'hand.urdf'
    path.write_text(text)
    with pytest.raises(ValueError, match='f3_proximal_joint: joint type .prismatic.'):
        PadKinematics(str(path))
