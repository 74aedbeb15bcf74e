"""The physics hold test: good grasps on the milk box hold through lift and shake; the same
grasp drops a far heavier box; a hand that does not reach the object holds nothing. The grasps
are stored (test/fixtures/stored_grasps.json, planned once): a fresh plan's grasp differs
between CPUs."""
import os

import numpy as np
import pytest

from fingertip_grasp_ros.sim.convex_pieces import convex_decomposition
from fingertip_grasp_ros.sim.held import held_test
from fingertip_grasp_ros.sim.objects import load_object


@pytest.fixture(scope='module')
def milk_box():
    return load_object('milk_box')


@pytest.fixture(scope='module')
def milk_box_grasps(stored_grasps):
    return stored_grasps['milk_box']


def test_good_grasps_on_the_milk_box_hold_through_lift_and_shake(milk_box, milk_box_grasps):
    verdicts = [held_test(milk_box, g.joint_positions, g.position, g.quat_xyzw)
                for g in milk_box_grasps]
    assert all(v.held for v in verdicts), [v.reason for v in verdicts]
    assert all(v.reason == '' and v.drift <= 0.03 for v in verdicts)
    assert verdicts[0].mass == pytest.approx(400 * 0.07 * 0.07 * 0.2, rel=0.01)


def test_a_much_heavier_box_is_not_held_by_the_same_grasp(milk_box, milk_box_grasps):
    grasp = milk_box_grasps[0]
    verdict = held_test(milk_box, grasp.joint_positions, grasp.position, grasp.quat_xyzw,
                        density=100_000.0)  # 98 kg: far past the fingers' force limits
    assert not verdict.held
    assert verdict.reason == 'dropped' or verdict.reason.startswith('slipped')


def test_a_hand_away_from_the_object_holds_nothing(milk_box, milk_box_grasps):
    grasp = milk_box_grasps[0]
    verdict = held_test(milk_box, grasp.joint_positions, grasp.position + [0.0, 0.0, 0.5],
                        grasp.quat_xyzw)
    assert not verdict.held
    assert verdict.reason == '0 of 3 fingertips touch after closing'


def test_convex_decomposition_is_cached_by_mesh(milk_box, tmp_path):
    path = convex_decomposition(milk_box, cache_dir=str(tmp_path))
    assert os.path.getsize(path) > 0
    assert convex_decomposition(milk_box, cache_dir=str(tmp_path)) == path
    assert len(os.listdir(tmp_path)) == 1


def test_a_grasp_on_a_table_lifts_the_object_off_it_and_a_hand_in_the_table_fails(
        stored_grasps):
    """The box stands on a table: a grasp planned there closes on it resting there, and the
    lift takes it off; the same hand lowered into the table fails on the table."""
    from scipy.spatial.transform import Rotation
    from fingertip_grasp_ros.sim.tabletop import TabletopScene
    scene = TabletopScene(load_object('milk_box'))
    grasp, = stored_grasps['milk_box_on_table']  # world frame
    position, quat = grasp.position, grasp.quat_xyzw
    table = (np.array([0.0, 0.0, 1.0]), 0.0)
    verdict = held_test(scene.mesh, grasp.joint_positions, position, quat,
                        preshape_positions=grasp.preshape_positions, table=table)
    assert verdict.held, verdict.reason  # the table is not in the way; the lift takes it off
    # lowered until the lowest pad of the pre-shaped hand is 1 cm into the table top
    from fingertip_grasp_ros.core.hand.pad_kinematics import PadKinematics
    pre = grasp.preshape_positions
    pads, _ = PadKinematics().pad_frames(np.array([pre[0], pre[1], pre[4], pre[6]]))
    lowest = float(np.min((Rotation.from_quat(quat).apply(pads) + position)[:, 2]))
    lowered = held_test(scene.mesh, grasp.joint_positions, position - [0, 0, lowest + 0.01],
                        quat, preshape_positions=grasp.preshape_positions, table=table)
    assert not lowered.held and lowered.phase == 'table'
    assert lowered.reason.startswith('the hand hits the table')
