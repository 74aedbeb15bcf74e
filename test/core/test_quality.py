import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from scipy.spatial import ConvexHull

from fingertip_grasp_ros.core.grasp.quality import (
    contact_wrenches, distance_to_hull, is_force_closure, l1_quality, quality_upper_bound)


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


def test_distance_to_hull_of_a_box_beside_the_origin_is_the_gap():
    corners = np.array(np.meshgrid(*[[-1.0, 1.0]] * 6)).reshape(6, -1).T
    box = corners + [3.0, 0, 0, 0, 0, 0]           # x in [2, 4]: 2 from the origin
    assert distance_to_hull(box) == pytest.approx(2.0, abs=1e-6)
    assert distance_to_hull(corners) < 1e-9  # the origin is inside


def test_positive_quality_is_the_exact_hulls_facet_distance(rng):
    """The fast path (NNLS, joggled qhull) gives what the exact hull gives, and the sign agrees
    on random triples, inside and outside; the qhull-free upper bound a search skips
    hypotheses by holds on both sides."""
    signs = set()
    for _ in range(200):
        positions = rng.normal(0, 0.05, (3, 3))
        inward = -positions / np.linalg.norm(positions, axis=1, keepdims=True)
        inward += rng.normal(0, 0.4, (3, 3))
        quality = l1_quality(positions, inward, np.zeros(3), 0.5, 0.05, cone_edges=4)
        wrenches = contact_wrenches(positions, inward, np.zeros(3), 0.5, 0.05, cone_edges=4)
        exact = float(np.min(-ConvexHull(wrenches).equations[:, -1]))
        assert (quality > 0) == (exact > 1e-9)
        assert quality_upper_bound(wrenches) >= quality - 1e-9
        if quality > 0:
            assert quality == pytest.approx(exact, abs=1e-8)
        else:  # outside: minus the distance to the hull, at least the violated facet offset
            assert quality <= exact + 1e-9
        signs.add(quality > 0)
    assert signs == {True, False}


def test_collinear_contacts_are_degenerate_and_give_zero():
    positions = np.array([[0.0, 0, 0], [0.01, 0, 0], [0.02, 0, 0]])
    inward = np.array([[0.0, 1, 0], [0.0, -1, 0], [0.0, 1, 0]])
    assert l1_quality(positions, inward, np.array([0.01, 0, 0]), 0.5, 0.05) == 0.0
    assert not is_force_closure(positions, inward, np.array([0.01, 0, 0]), 0.5, 0.05)


def test_the_force_closure_test_agrees_with_the_quality_s_sign(rng):
    """Random grasps, nearly collinear ones and plate pinches (the hard cases: tiny Q), at
    three frictions: is_force_closure is Q > 0 wherever |Q| is not round-off."""
    verdicts = []
    for trial in range(900):
        positions = rng.normal(0, 0.03, (3, 3))
        if trial % 3 == 1:
            positions[:, 1:] *= 0.01
        inward = rng.normal(size=(3, 3))
        if trial % 3 == 2:  # two faces of an 8 mm plate, normals within a few degrees
            positions[:, 1] *= 0.1
            positions[:, 2] = np.sign(rng.normal(size=3)) * 0.004
            inward = np.column_stack([rng.normal(0, 0.1, (3, 2)), -np.sign(positions[:, 2])])
        inward /= np.linalg.norm(inward, axis=1)[:, None]
        centre = positions.mean(axis=0) + rng.normal(0, 0.005, 3)
        friction = (0.3, 0.5, 1.0)[trial % 5 % 3]
        quality = l1_quality(positions, inward, centre, friction, 0.05)
        if abs(quality) > 1e-6:
            closed = is_force_closure(positions, inward, centre, friction, 0.05)
            assert closed == (quality > 0), (trial, quality)
            verdicts.append(closed)
    assert len(verdicts) > 850 and 40 < sum(verdicts) < len(verdicts) - 40

