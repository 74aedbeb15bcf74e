"""The rigid-body helpers against scipy and their defining identities."""
import numpy as np
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.geometry.rigid import (
    cross, perpendicular, rotvec_left_jacobian, rotvec_matrix, skew_matrices,
    tangent_basis)


def test_rotation_vector_matrix_matches_scipy(rng):
    """Rodrigues' formula against scipy, near zero too."""
    for rotvec in list(rng.normal(0, 1.5, (10, 3))) + [np.zeros(3), np.array([1e-14, 0, 0])]:
        assert_allclose(rotvec_matrix(rotvec), Rotation.from_rotvec(rotvec).as_matrix(),
                        atol=1e-12)


def test_left_jacobian_is_the_first_order_change_of_the_rotation(rng):
    for rotvec in list(rng.normal(0, 1.0, (5, 3))) + [np.full(3, 1e-8)]:
        step = rng.normal(0, 1e-6, 3)
        moved = rotvec_matrix(rotvec + step)
        predicted = rotvec_matrix(rotvec_left_jacobian(rotvec) @ step) @ rotvec_matrix(rotvec)
        assert_allclose(moved, predicted, atol=1e-10)


def test_skew_and_cross_agree_with_numpy(rng):
    a, b = rng.normal(size=(2, 7, 3))
    assert_allclose(cross(a, b), np.cross(a, b), atol=1e-15)
    assert_allclose(np.einsum('nij,nj->ni', skew_matrices(a), b), np.cross(a, b), atol=1e-15)


def test_tangent_bases_are_right_handed_frames(rng):
    normals = rng.normal(size=(50, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    normals[0] = [1.0, 0.0, 0.0]  # the helper switches to y here
    u, v = tangent_basis(normals)
    frames = np.stack([u, v, normals], axis=-1)
    assert_allclose(np.einsum('nji,njk->nik', frames, frames), np.broadcast_to(np.eye(3),
                    (50, 3, 3)), atol=1e-12)
    assert_allclose(np.linalg.det(frames), 1.0, atol=1e-12)
    assert_allclose(perpendicular(np.zeros((2, 3))), 0.0)  # no NaN for a zero vector
