"""The MuJoCo judge beside pybullet: the same hand, drive and convex pieces in the other engine,
on the stored (fixed) grasps of the milk box."""
import numpy as np
import pytest

mujoco = pytest.importorskip('mujoco', reason='mujoco is not installed (pip install -r '
                             'requirements-cluster.txt): the MuJoCo judge is not tested')

from fingertip_grasp_ros.core.hand.barrett import JOINT_NAMES  # noqa: E402
from fingertip_grasp_ros.sim.contact_physics import ContactPhysics  # noqa: E402
from fingertip_grasp_ros.sim.finger_drive import BH8_282_DRIVE
from fingertip_grasp_ros.sim.held import held_test  # noqa: E402
from fingertip_grasp_ros.sim.mujoco_hand import (  # noqa: E402
    MujocoPhysics, convex_pieces, hand_mjcf)
from fingertip_grasp_ros.sim.mujoco_hold import (  # noqa: E402
    mujoco_disturbance_test, mujoco_held_test)
from fingertip_grasp_ros.sim.mujoco_scene import MujocoGraspScene  # noqa: E402
from fingertip_grasp_ros.sim.objects import load_object  # noqa: E402


@pytest.fixture(scope='module')
def milk_box():
    return load_object('milk_box')


def _pose(grasp):
    return grasp.joint_positions, grasp.position, grasp.quat_xyzw


def test_the_hand_is_written_as_mjcf_with_a_motor_on_every_joint():
    mjcf = hand_mjcf()
    model = mujoco.MjModel.from_xml_string(mjcf)
    assert [model.joint(j).name for j in range(model.njnt)] == list(JOINT_NAMES)
    assert model.nu == 8 and model.body('f3_distal_link').id > 0
    assert 'condim="4"' in mjcf and 'friction="0.6 0.02 0"' in mjcf


def test_good_milk_box_grasps_hold_in_mujoco_as_in_pybullet(milk_box, stored_grasps):
    for grasp in stored_grasps['milk_box']:
        options = dict(preshape_positions=grasp.preshape_positions)
        in_mujoco = mujoco_held_test(milk_box, *_pose(grasp), **options)
        in_pybullet = held_test(milk_box, *_pose(grasp), **options)
        assert in_mujoco.held and in_mujoco.drift < 0.03, in_mujoco.reason
        assert in_pybullet.held == in_mujoco.held
        assert in_mujoco.mass == pytest.approx(in_pybullet.mass)
        protocol = mujoco_disturbance_test(milk_box, *_pose(grasp), **options)
        assert protocol.held, protocol.failed
        assert protocol.force == pytest.approx(10 * protocol.mass)
        assert all(o.translation < 0.05 and o.rotation < 15 for o in protocol.outcomes)


def test_the_torque_switch_lets_go_and_the_fingertips_press_with_their_stall_torque(
        milk_box, stored_grasps):
    grasp = stored_grasps['milk_box'][0]
    with MujocoGraspScene(milk_box, *_pose(grasp), drive=BH8_282_DRIVE,
                          preshape_positions=grasp.preshape_positions) as scene:
        scene.start_closing()
        scene.step(1.0)
        assert scene.breakaway == (True, True, True)
        assert scene.fingertips_touching() == 3
        distal = [scene.model.actuator(f'{f}_distal_joint').id for f in ('f1', 'f2', 'f3')]
        pressing = np.abs(scene.data.actuator_force[distal])
        assert np.all(pressing <= 1.0 + 1e-9) and np.all(pressing > 0.9)


def test_a_heavy_box_drops_and_a_hand_away_holds_nothing(milk_box, stored_grasps):
    grasp = stored_grasps['milk_box'][0]
    heavy = mujoco_held_test(milk_box, *_pose(grasp), density=100_000.0)  # 98 kg
    assert not heavy.held
    away = mujoco_held_test(milk_box, grasp.joint_positions, grasp.position + [0, 0, 0.5],
                            grasp.quat_xyzw)
    assert not away.held and away.reason == '0 of 3 fingertips touch after closing'


def test_the_object_is_its_convex_pieces_and_bad_settings_are_refused(milk_box, stored_grasps):
    mug_pieces = convex_pieces(load_object('mug'))
    assert len(convex_pieces(milk_box)) == 1 and len(mug_pieces) > 5
    assert all(piece.shape[1] == 3 and len(piece) >= 4 for piece in mug_pieces)
    grasp = stored_grasps['milk_box'][0]
    with pytest.raises(ValueError, match='MujocoPhysics'):
        MujocoGraspScene(milk_box, *_pose(grasp), physics=ContactPhysics())
    with pytest.raises(ValueError, match='no table'):
        MujocoGraspScene(milk_box, *_pose(grasp), table=(np.array([0, 0, 1.0]), 0.1))
    with pytest.raises(ValueError, match='time_step'):
        MujocoPhysics(time_step=0.0)
