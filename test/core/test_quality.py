import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.quality import contact_wrenches, l1_quality


def equator_grasp(radius=0.05):
    angles = np.radians([0, 120, 240])
    outward = np.column_stack([np.cos(angles), np.sin(angles), np.zeros(3)])
    return radius * outward, -outward  # positions, inward normals


def test_three_contacts_120_degrees_apart_on_a_sphere_are_force_closure():
    positions, inward = equator_grasp()
    assert l1_quality(positions, inward, np.zeros(3), friction=0.5, torque_scale=0.05) > 0


def test_no_friction_three_point_contacts_cannot_close():
    positions, inward = equator_grasp()
    assert l1_quality(positions, inward, np.zeros(3), friction=0.0, torque_scale=0.05) <= 0


def test_three_contacts_on_one_face_of_a_box_are_not_force_closure():
    positions = np.array([[0.03, -0.02, 0.05], [-0.02, 0.0, 0.05], [0.01, 0.03, 0.05]])
    inward = np.tile([0, 0, -1.0], (3, 1))
    assert l1_quality(positions, inward, np.zeros(3), friction=0.5, torque_scale=0.1) <= 0


def test_opposing_faces_of_a_box_are_force_closure():
    positions = np.array([[-0.035, -0.02, 0.0], [-0.035, 0.02, 0.0], [0.035, 0.0, 0.0]])
    inward = np.array([[1.0, 0, 0], [1.0, 0, 0], [-1.0, 0, 0]])
    assert l1_quality(positions, inward, np.zeros(3), friction=0.5, torque_scale=0.1) > 0


def test_quality_is_invariant_under_rigid_motion(rng):
    positions, inward = equator_grasp()
    positions = positions + rng.normal(0, 0.005, positions.shape)
    centre = np.array([0.002, -0.001, 0.003])
    base = l1_quality(positions, inward, centre, 0.5, 0.05)
    for _ in range(5):
        rotation = Rotation.random(random_state=rng).as_matrix()
        shift = rng.normal(size=3)
        moved = l1_quality(positions @ rotation.T + shift, inward @ rotation.T,
                           rotation @ centre + shift, 0.5, 0.05)
        assert moved == pytest.approx(base, rel=1e-6, abs=1e-9)


def test_more_friction_never_lowers_quality(rng):
    for _ in range(20):
        positions = rng.normal(0, 0.05, (3, 3))
        inward = -positions / np.linalg.norm(positions, axis=1, keepdims=True)
        inward += rng.normal(0, 0.3, (3, 3))
        values = [l1_quality(positions, inward, np.zeros(3), mu, 0.05)
                  for mu in (0.1, 0.3, 0.5, 0.8, 1.2)]
        assert all(b >= a - 1e-12 for a, b in zip(values, values[1:]))


def test_wrenches_have_unit_normal_force_and_scaled_torque():
    positions, inward = equator_grasp()
    wrenches = contact_wrenches(positions, inward, np.zeros(3), 0.5, 0.05, cone_edges=8)
    assert wrenches.shape == (24, 6)
    normal_part = np.einsum('ij,ij->i', wrenches[:8, :3], np.tile(inward[0], (8, 1)))
    assert np.allclose(normal_part, 1.0)
    torque = np.cross(positions[0], wrenches[0, :3]) / 0.05
    assert np.allclose(wrenches[0, 3:], torque)


def test_bad_parameters_are_rejected():
    positions, inward = equator_grasp()
    with pytest.raises(ValueError, match='friction'):
        l1_quality(positions, inward, np.zeros(3), friction=-0.1)
    with pytest.raises(ValueError, match='torque_scale'):
        l1_quality(positions, inward, np.zeros(3), torque_scale=0.0)
    with pytest.raises(ValueError, match='cone_edges'):
        l1_quality(positions, inward, np.zeros(3), cone_edges=2)
