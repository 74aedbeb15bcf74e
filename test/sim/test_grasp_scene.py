"""The physics scene's finger drives, the hold test's phases and the disturbance protocol, on a
stored milk-box grasp (planned once, test/fixtures/stored_grasps.json: a fresh plan's grasp
differs between CPUs)."""
import numpy as np
import pytest

from fingertip_grasp_ros.core.hand.barrett import DISTAL_LIMITS
from fingertip_grasp_ros.core.geometry.mesh import make_box
from fingertip_grasp_ros.sim.disturbance_protocol import DIRECTION_NAMES, disturbance_test
from fingertip_grasp_ros.sim.contact_physics import ContactPhysics, mass_properties
from fingertip_grasp_ros.sim.finger_drive import FingerDrive
from fingertip_grasp_ros.sim.grasp_scene import GraspScene
from fingertip_grasp_ros.sim.held import PHASES, held_test
from fingertip_grasp_ros.sim.objects import load_object

TORQUE_SWITCH = FingerDrive(model='torque_switch', proximal_effort=2.0, distal_effort=1.0)


@pytest.fixture(scope='module')
def milk_box():
    return load_object('milk_box')


@pytest.fixture(scope='module')
def grasp(stored_grasps):
    return stored_grasps['milk_box'][0]


def scene_for(mesh, grasp, **kwargs):
    return GraspScene(mesh, grasp.joint_positions, grasp.position, grasp.quat_xyzw,
                      preshape_positions=grasp.preshape_positions, **kwargs)


def test_mass_properties_of_a_box_and_of_an_offset_one():
    mass, centre = mass_properties(make_box((0.1, 0.2, 0.3)), 500.0)
    assert mass == pytest.approx(500 * 0.006)
    np.testing.assert_allclose(centre, 0.0, atol=1e-12)
    shifted = make_box((0.1, 0.1, 0.1))
    shifted = type(shifted)(shifted.vertices + [0.01, -0.02, 0.03], shifted.triangles)
    np.testing.assert_allclose(mass_properties(shifted, 1.0)[1], [0.01, -0.02, 0.03],
                               atol=1e-12)


def test_the_torque_switch_lets_go_of_the_proximal_joints_and_presses_with_the_distal(
        milk_box, grasp):
    with scene_for(milk_box, grasp, drive=TORQUE_SWITCH) as scene:
        scene.start_closing()
        scene.step(1.0)
        assert scene.breakaway == (True, True, True)
        held_at = scene.joint_positions()
        scene.step(0.5)
        after = scene.joint_positions()
        torques = scene.joint_torques()
    proximal, distal = [1, 4, 6], [2, 5, 7]
    np.testing.assert_allclose(after[proximal], held_at[proximal], atol=2e-3)
    # every distal joint presses on the box, none at its limit, with at most its stall torque
    assert np.all(after[distal] < DISTAL_LIMITS[1] - 0.01)
    assert np.all(np.abs(torques[distal]) <= 1.0 + 1e-6)
    assert np.all(np.abs(torques[distal]) > 0.9)


def test_the_non_backdrivable_drive_does_not_open_under_a_load(milk_box, grasp):
    drive = FingerDrive(model='torque_switch', proximal_effort=2.0, distal_effort=1.0,
                        non_backdrivable=True)
    with scene_for(milk_box, grasp, drive=drive, density=4000.0) as scene:
        scene.start_closing()
        scene.step(1.0)
        closed = scene.joint_positions()
        scene.release_support()
        # ten times the box's weight, pulling it out between the fingers
        scene.step(0.5, gravity=lambda t: np.array([0.0, 0.0, -98.1]))
        loaded = scene.joint_positions()
    flexion = [1, 2, 4, 5, 6, 7]
    assert np.all(loaded[flexion] >= closed[flexion] - 3e-3)


def test_the_hold_test_records_every_phase_of_a_held_grasp(milk_box, grasp):
    verdict = held_test(milk_box, grasp.joint_positions, grasp.position, grasp.quat_xyzw,
                        preshape_positions=grasp.preshape_positions, drive=TORQUE_SWITCH)
    assert verdict.held, verdict.reason
    assert verdict.phase == ''
    assert [p.name for p in verdict.phases] == list(PHASES)
    assert verdict.phases[0].fingertips == 3
    assert verdict.phases[-1].drift == pytest.approx(verdict.drift)


def test_a_heavy_box_fails_once_gravity_comes_and_the_phase_says_so(milk_box, grasp):
    verdict = held_test(milk_box, grasp.joint_positions, grasp.position, grasp.quat_xyzw,
                        preshape_positions=grasp.preshape_positions, drive=TORQUE_SWITCH,
                        density=100_000.0)  # 98 kg
    assert not verdict.held
    assert verdict.phase == 'gravity'
    assert verdict.failure_drift > 0.03 or verdict.reason == 'dropped'


def test_a_hand_away_from_the_box_fails_on_closing(milk_box, grasp):
    verdict = held_test(milk_box, grasp.joint_positions, grasp.position + [0.0, 0.0, 0.5],
                        grasp.quat_xyzw, drive=TORQUE_SWITCH)
    assert verdict.phase == 'close'
    assert [p.name for p in verdict.phases] == ['close']


def test_the_disturbance_protocol_holds_a_good_grasp_and_not_a_heavy_box(milk_box, grasp):
    light = disturbance_test(milk_box, grasp.joint_positions, grasp.position,
                             grasp.quat_xyzw, preshape_positions=grasp.preshape_positions,
                             density=100.0)
    assert [o.name for o in light.outcomes] == list(DIRECTION_NAMES)
    assert light.force == pytest.approx(10 * light.mass)
    assert light.held_under_load(), [(o.name, o.load_translation, o.load_rotation)
                                     for o in light.outcomes]
    heavy = disturbance_test(milk_box, grasp.joint_positions, grasp.position,
                             grasp.quat_xyzw, preshape_positions=grasp.preshape_positions,
                             density=100_000.0, directions=[[0.0, 0.0, -1.0]], names=['-z'])
    assert heavy.failed == ['-z']


def test_stopping_a_direction_at_its_first_failure_keeps_the_verdict(milk_box, grasp):
    """``stop_at_failure`` (what evaluate and dataset run) ends a failed direction early: the
    same verdict, failed directions and first failed check as the full run."""
    options = dict(preshape_positions=grasp.preshape_positions, density=100_000.0,
                   directions=[[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]], names=['-z', '+z'])
    full = disturbance_test(milk_box, grasp.joint_positions, grasp.position, grasp.quat_xyzw,
                            **options)
    stopped = disturbance_test(milk_box, grasp.joint_positions, grasp.position,
                               grasp.quat_xyzw, stop_at_failure=True, **options)
    assert '-z' in full.failed
    assert (stopped.held, stopped.failed, stopped.mass) == (full.held, full.failed, full.mass)
    for whole, early in zip(full.outcomes, stopped.outcomes):
        assert (early.passed, early.translation, early.rotation, early.squeeze_translation,
                early.squeeze_rotation) == (whole.passed, whole.translation, whole.rotation,
                                            whole.squeeze_translation, whole.squeeze_rotation)
        assert early.load_translation <= whole.load_translation


def test_contact_physics_refuses_bad_settings():
    with pytest.raises(ValueError, match='time_step'):
        ContactPhysics(time_step=0.0)
    with pytest.raises(ValueError, match='together'):
        ContactPhysics(contact_stiffness=1e4)
    with pytest.raises(ValueError, match='model'):
        FingerDrive(model='fast')
