"""Resistance to loads along +-x, +-y, +-z, on hand-built contacts whose answers are known.

As in test_equilibrium, each contact is pressed by its own joint along a closing direction at
ARM metres per radian, so a joint torque limit tau bounds that contact's push to tau / ARM
along it.
"""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from fingertip_grasp_ros.core.grasp.disturbance import (
    DIRECTION_NAMES, barrett_disturbance_resistance, disturbance_resistance, hull_mass)
from fingertip_grasp_ros.core.hand.barrett import coupled_joints
from fingertip_grasp_ros.core.hand.pad_kinematics import PadKinematics

ARM = 0.05
LIMIT = 1.0  # N m: each contact pushes with at most LIMIT / ARM = 20 N


def jacobians_along(closing_directions):
    directions = np.asarray(closing_directions, dtype=float)
    jacobians = np.zeros((len(directions), 3, len(directions)))
    for i, direction in enumerate(directions):
        jacobians[i, :, i] = ARM * direction
    return jacobians


def test_a_slippery_pinch_resists_along_its_axis_only():
    positions = np.array([[0.03, 0.0, 0.0], [-0.03, 0.0, 0.0]])
    outward = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    result = disturbance_resistance(positions, outward, jacobians_along(-outward),
                                    [LIMIT, LIMIT], np.zeros(3), 0.05, 5.0)
    assert result.failed == ['+y', '-y', '+z', '-z']
    # across the axis only friction helps: 0.05 x (20 + 20) N = 2 N of the 5 N load
    assert_allclose(result.residual, [0, 0, 0.6, 0.6, 0.6, 0.6], atol=1e-6)
    assert not result.all_resisted


def test_a_box_in_four_walls_on_a_floor_lets_go_only_upwards():
    """Four walls (+-x, +-y) and a floor, nearly frictionless: every load but one pulling the
    box up (+z) meets a wall or the floor."""
    positions = np.array([[0.03, 0, 0], [-0.03, 0, 0], [0, 0.03, 0], [0, -0.03, 0],
                          [0, 0, -0.03]])
    outward = positions / 0.03
    result = disturbance_resistance(positions, outward, jacobians_along(-outward),
                                    np.full(5, LIMIT), np.zeros(3), 0.01, 5.0)
    assert result.failed == ['+z']
    # up, only the walls' friction holds: 0.01 x 4 x 20 N = 0.8 N of 5 N
    assert result.residual[DIRECTION_NAMES.index('+z')] == pytest.approx(1 - 0.8 / 5.0,
                                                                        abs=1e-6)
    assert_allclose(np.delete(result.residual, 4), 0.0, atol=1e-6)


def test_a_load_beyond_the_joint_limits_is_not_resisted_even_along_the_axis():
    positions = np.array([[0.03, 0.0, 0.0], [-0.03, 0.0, 0.0]])
    outward = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    result = disturbance_resistance(positions, outward, jacobians_along(-outward),
                                    [LIMIT, LIMIT], np.zeros(3), 0.5, 30.0,
                                    directions=[[1.0, 0.0, 0.0]])
    assert_allclose(result.residual, [(30.0 - 20.0) / 30.0], atol=1e-6)
    assert result.failed == ['0']


def test_a_bad_load_or_directions_are_refused():
    positions = np.zeros((1, 3))
    with pytest.raises(ValueError, match='load'):
        disturbance_resistance(positions, [[1.0, 0, 0]], np.zeros((1, 3, 1)), [1.0],
                               np.zeros(3), 0.5, 0.0)
    with pytest.raises(ValueError, match='directions'):
        disturbance_resistance(positions, [[1.0, 0, 0]], np.zeros((1, 3, 1)), [1.0],
                               np.zeros(3), 0.5, 1.0, directions=[1.0, 0.0, 0.0])


def test_hull_mass_of_a_cube():
    rng = np.random.default_rng(3)
    corners = np.array([[x, y, z] for x in (0, 0.1) for y in (0, 0.1) for z in (0, 0.1)])
    inside = rng.uniform(0.0, 0.1, (50, 3))
    assert hull_mass(np.vstack([corners, inside]), 400.0) == pytest.approx(0.4)


def test_barrett_pads_across_a_box_hold_a_light_load_not_a_heavy_one():
    kinematics = PadKinematics()
    joints = coupled_joints(0.0, [1.0, 1.0, 1.0])
    pads, _, _ = kinematics.joint_jacobians(joints, np.zeros((3, 3)))
    outward = np.array([[0.0, -1.0, 0.0], [0.0, -1.0, 0.0], [0.0, 1.0, 0.0]])
    centre = np.array([0.0, 0.0, pads[0, 2]])
    palm = (np.zeros(3), [0.0, 0.0, 0.0, 1.0])
    light = barrett_disturbance_resistance(pads, outward, joints, *palm, centre, 0.5, 0.05,
                                           kinematics=kinematics)
    heavy = barrett_disturbance_resistance(pads, outward, joints, *palm, centre, 0.5, 50.0,
                                           kinematics=kinematics)
    assert light.all_resisted
    assert heavy.failed == list(DIRECTION_NAMES)
