"""The rigid motion between two views of one object (ICP) and how well they overlap."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.geometry.cloud import voxel_downsample
from fingertip_grasp_ros.core.geometry.registration import RigidMotion, register


@pytest.fixture(scope='module')
def object_points(milk_box_cloud):
    return voxel_downsample(milk_box_cloud, 0.004).points


def test_a_small_motion_is_found(object_points, rng):
    turn = Rotation.from_rotvec(np.radians([2.0, -3.0, 4.0]))
    shift = np.array([0.008, -0.005, 0.003])
    centre = object_points.mean(axis=0)
    moved = turn.apply(object_points - centre) + centre + shift
    moved += rng.normal(0, 0.0005, size=moved.shape)
    motion = register(object_points, moved, 0.01)
    truth = RigidMotion(turn.as_matrix(), centre + shift - turn.apply(centre))
    assert motion.shift_of(centre) == pytest.approx(truth.shift_of(centre), abs=0.001)
    assert motion.angle_deg == pytest.approx(truth.angle_deg, abs=0.5)
    np.testing.assert_allclose(motion.apply(object_points), truth.apply(object_points),
                               atol=0.002)
    assert motion.overlap_old > 0.95 and motion.overlap_new > 0.95


def test_a_different_object_overlaps_little(object_points):
    other = object_points * [0.5, 1.0, 1.6]
    motion = register(object_points, other, 0.01)
    assert min(motion.overlap_old, motion.overlap_new) < 0.7


def test_the_identity_moves_nothing():
    still = RigidMotion.identity()
    assert still.angle_deg == 0.0 and still.shift_of([1.0, 2.0, 3.0]) == 0.0


def test_too_few_points_are_refused():
    with pytest.raises(ValueError, match='at least 3 points'):
        register(np.zeros((2, 3)), np.zeros((10, 3)), 0.01)
    with pytest.raises(ValueError, match='max_distance'):
        register(np.eye(3), np.eye(3), 0.0)
