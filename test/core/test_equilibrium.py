"""Quasistatic equilibrium under joint torques, on hand-built contacts with known answers.

Each "finger" below is one joint whose contact moves along a closing direction c at ``ARM``
metres per radian (its Jacobian column is ARM * c), so a torque tau makes the finger press
with tau / ARM along c.
"""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from fingertip_grasp_ros.core.grasp.equilibrium import (
    BH8_282_STALL_TORQUES, barrett_contact_jacobians, barrett_equilibrium, barrett_joint_model,
    cone_edges_matrix, quasistatic_equilibrium)
from fingertip_grasp_ros.core.hand.barrett import coupled_joints
from fingertip_grasp_ros.core.hand.pad_kinematics import PadKinematics

ARM = 0.05
HALF_WIDTH = 0.03


def one_joint_per_contact(closing_directions):
    """Jacobians (n, 3, n): contact i moves along closing_directions[i] with joint i."""
    directions = np.asarray(closing_directions, dtype=float)
    jacobians = np.zeros((len(directions), 3, len(directions)))
    for i, direction in enumerate(directions):
        jacobians[i, :, i] = ARM * direction / np.linalg.norm(direction)
    return jacobians


def pinch(centre_offset=(0.0, 0.0, 0.0)):
    """Two contacts on the x axis, +-HALF_WIDTH, on faces facing out along x."""
    positions = np.array([[HALF_WIDTH, 0.0, 0.0], [-HALF_WIDTH, 0.0, 0.0]])
    outward = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    return positions + centre_offset, outward, one_joint_per_contact(-outward)


def test_a_balanced_pinch_leaves_no_wrench_and_presses_with_torque_over_arm():
    positions, outward, jacobians = pinch()
    result = quasistatic_equilibrium(positions, outward, jacobians, [1.0, 1.0], [True, True],
                                     np.zeros(3), 0.5)
    assert result.balanced
    assert_allclose(result.unbalanced_force, 0.0, atol=1e-9)
    assert_allclose(result.unbalanced_torque, 0.0, atol=1e-9)
    assert_allclose(result.contact_forces, [[-20.0, 0, 0], [20.0, 0, 0]], atol=1e-6)
    assert_allclose(result.joint_torques, [1.0, 1.0], rtol=1e-6)


def test_unequal_torques_on_backdrivable_fingers_push_the_object_out():
    positions, outward, jacobians = pinch()
    result = quasistatic_equilibrium(positions, outward, jacobians, [2.0, 1.0], [True, True],
                                     np.zeros(3), 0.5)
    assert not result.balanced
    # the stronger finger (on +x, pressing along -x) wins by (2 - 1) / ARM
    assert_allclose(result.unbalanced_force, [-(2.0 - 1.0) / ARM, 0.0, 0.0], atol=1e-6)
    assert_allclose(result.unbalanced_torque, 0.0, atol=1e-6)
    assert_allclose(result.joint_torque_error, 0.0, atol=1e-8)
    assert result.unbalanced_share(weight=2.0) == pytest.approx(10.0, rel=1e-8)


def test_a_locked_finger_absorbs_the_stronger_squeeze():
    positions, outward, jacobians = pinch()
    result = quasistatic_equilibrium(positions, outward, jacobians, [2.0, 0.0], [True, False],
                                     np.zeros(3), 0.5)
    assert result.balanced
    assert_allclose(result.joint_torques, [2.0, 2.0], rtol=1e-6)  # the lock holds 2 N m


def test_a_locked_finger_gives_way_beyond_its_limit():
    positions, outward, jacobians = pinch()
    result = quasistatic_equilibrium(positions, outward, jacobians, [2.0, 0.0], [True, False],
                                     np.zeros(3), 0.5, locked_limits=[np.inf, 1.5])
    assert not result.balanced
    assert_allclose(result.unbalanced_force, [-(2.0 - 1.5) / ARM, 0.0, 0.0], atol=1e-6)


def wedge(half_angle_deg):
    """A pinch on a wedge narrowing towards +y: the fingers close along -+x on faces leaning
    by ``half_angle_deg``, so that the squeeze pushes the object out towards -y, its wide end
    first (as a pinched seed squirts)."""
    a = np.radians(half_angle_deg)
    positions, _, jacobians = pinch()
    outward = np.array([[np.cos(a), np.sin(a), 0.0], [-np.cos(a), np.sin(a), 0.0]])
    return positions, outward, jacobians, a


def test_a_wedge_steeper_than_the_friction_angle_squirts_out_by_the_known_force():
    friction = 0.3
    positions, outward, jacobians, a = wedge(30.0)  # atan(0.3) = 16.7 deg
    result = quasistatic_equilibrium(positions, outward, jacobians, [1.0, 1.0], [True, True],
                                     np.zeros(3), friction)
    # Each force sits on its cone's edge leaning against the squirt: normal N, tangential
    # mu N; its part along the closing direction (cos a + mu sin a) N meets the torque, and
    # the two push along -y by 2 N (sin a - mu cos a).
    normal = (1.0 / ARM) / (np.cos(a) + friction * np.sin(a))
    expected = 2 * normal * (np.sin(a) - friction * np.cos(a))
    assert not result.balanced
    assert_allclose(result.unbalanced_force, [0.0, -expected, 0.0], atol=1e-6)
    assert_allclose(result.unbalanced_torque, 0.0, atol=1e-6)


def test_a_wedge_within_the_friction_angle_holds():
    positions, outward, jacobians, _ = wedge(10.0)
    result = quasistatic_equilibrium(positions, outward, jacobians, [1.0, 1.0], [True, True],
                                     np.zeros(3), 0.3)
    assert result.balanced
    assert_allclose(result.unbalanced_force, 0.0, atol=1e-6)


def test_a_pinch_off_the_centre_of_mass_balances_the_squeeze_too():
    # the squeeze is internal: where the centre is does not matter without a load
    positions, outward, jacobians = pinch(centre_offset=(0.0, 0.02, 0.01))
    result = quasistatic_equilibrium(positions, outward, jacobians, [1.0, 1.0], [True, True],
                                     np.zeros(3), 0.5)
    assert result.balanced


def test_the_weight_breaks_the_balance_of_a_frictionless_pinch():
    positions, outward, jacobians = pinch()
    weight = np.array([0.0, 0.0, -3.0, 0.0, 0.0, 0.0])
    result = quasistatic_equilibrium(positions, outward, jacobians, [1.0, 1.0], [True, True],
                                     np.zeros(3), 0.0, external_wrench=weight)
    assert_allclose(result.unbalanced_force, [0.0, 0.0, -3.0], atol=1e-6)
    held = quasistatic_equilibrium(positions, outward, jacobians, [1.0, 1.0], [True, True],
                                   np.zeros(3), 0.5, external_wrench=weight)
    assert held.balanced  # 2 x 0.5 x 20 N of friction carries 3 N


def test_cone_edges_have_unit_normal_part_and_tangential_part_mu():
    rng = np.random.default_rng(7)
    normals = rng.normal(size=(4, 3))
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    edges = cone_edges_matrix(rng.normal(size=(4, 3)), normals, np.zeros(3), 0.4, 8)
    along = np.einsum('nec,nc->ne', edges, normals)
    assert_allclose(along, 1.0)
    tangential = edges - along[..., None] * normals[:, None, :]
    assert_allclose(np.linalg.norm(tangential, axis=2), 0.4)


def test_bad_shapes_and_friction_are_refused():
    positions, outward, jacobians = pinch()
    with pytest.raises(ValueError, match='jacobians'):
        quasistatic_equilibrium(positions, outward, jacobians[:1], [1.0, 1.0], [True, True],
                                np.zeros(3), 0.5)
    with pytest.raises(ValueError, match='friction'):
        quasistatic_equilibrium(positions, outward, jacobians, [1.0, 1.0], [True, True],
                                np.zeros(3), -0.1)


# -- the Barrett ------------------------------------------------------------------------------

def test_the_torque_switch_model_powers_the_distal_joints_only():
    columns, torques, powered = barrett_joint_model('torque_switch')
    assert_allclose(columns, np.eye(8))
    assert list(np.flatnonzero(powered)) == [2, 5, 7]
    assert_allclose(torques[powered], BH8_282_STALL_TORQUES['distal'])


def test_the_coupled_model_powers_proximal_plus_a_third_of_distal():
    columns, torques, powered = barrett_joint_model('coupled', {'proximal': 1.5})
    finger_1 = columns[:, np.flatnonzero(powered)[0]]
    assert_allclose(finger_1, [0, 1.0, 1 / 3, 0, 0, 0, 0, 0])
    assert_allclose(torques[powered], 1.5)
    assert powered.sum() == 3


def test_unknown_model_is_refused():
    with pytest.raises(ValueError, match='model'):
        barrett_joint_model('backdrivable')


def test_barrett_pads_across_a_box_balance_only_when_finger_3_presses_as_hard_as_1_and_2():
    """Spread 0: fingers 1 and 2 side by side against finger 3, all with the same flexion, the
    pads on two parallel faces of a box (normals -+y) at one height. Equal distal torques
    squeeze two against one, which nothing balances; finger 3 at twice the torque does."""
    kinematics = PadKinematics()
    joints = coupled_joints(0.0, [1.0, 1.0, 1.0])
    pads, _, _ = kinematics.joint_jacobians(joints, np.zeros((3, 3)))
    outward = np.array([[0.0, -1.0, 0.0], [0.0, -1.0, 0.0], [0.0, 1.0, 0.0]])
    assert pads[0, 1] < 0 < pads[2, 1] and pads[0, 2] == pytest.approx(pads[2, 2])
    centre = np.array([0.0, 0.0, pads[0, 2]])
    palm = (np.zeros(3), [0.0, 0.0, 0.0, 1.0])
    equal = barrett_equilibrium(pads, outward, joints, *palm, centre, 0.5,
                                stall_torques={'distal': 1.0})
    assert not equal.balanced
    assert abs(equal.unbalanced_force[1]) > 5.0  # 1 and 2 push finger 3's side away

    columns, torques, powered = barrett_joint_model('torque_switch', {'distal': 1.0})
    torques[7] = 2.0
    jacobians = barrett_contact_jacobians(pads, joints, *palm) @ columns
    doubled = quasistatic_equilibrium(pads, outward, jacobians, torques, powered, centre, 0.5)
    assert doubled.balanced
    assert_allclose(doubled.contact_forces[2], -(doubled.contact_forces[0]
                                                 + doubled.contact_forces[1]), atol=1e-6)


def test_contact_jacobians_follow_the_palm_pose():
    """The same grasp turned and moved with its palm: the Jacobians turn with it."""
    from scipy.spatial.transform import Rotation

    kinematics = PadKinematics()
    joints = coupled_joints(0.4, [0.9, 1.1, 1.0])
    pads, _, local = kinematics.joint_jacobians(joints, np.zeros((3, 3)))
    pads, _, local = kinematics.joint_jacobians(joints, pads)
    turn = Rotation.from_rotvec([0.3, -0.5, 1.1])
    shift = np.array([0.1, -0.2, 0.05])
    moved = turn.apply(pads) + shift
    jacobians = barrett_contact_jacobians(moved, joints, shift, turn.as_quat(), kinematics)
    assert_allclose(jacobians, np.einsum('ij,fjk->fik', turn.as_matrix(), local), atol=1e-12)
