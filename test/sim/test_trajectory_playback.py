"""The hand trajectory played as a controller plays it: the interpolation passes through every
point at its time and holds the last; played in the hold test on stored grasps, it holds
where the finger drive's own closing holds."""
import numpy as np
import pytest

from fingertip_grasp_ros.core.hand.trajectory import hand_trajectory
from fingertip_grasp_ros.sim.held import held_test
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.trajectory_playback import (
    play_trajectory, sample_trajectory, trajectory_duration)


def test_the_interpolation_passes_every_point_at_its_time_and_then_holds_the_last(
        stored_grasps):
    grasp = stored_grasps['milk_box'][0]
    trajectory = hand_trajectory(grasp.preshape_positions, grasp.joint_positions, 0.1)
    start = np.where(np.arange(8) == 0, grasp.preshape_positions, 0.0)  # an open hand
    np.testing.assert_allclose(sample_trajectory(trajectory, start, 0.0), start)
    for point in trajectory.points:
        np.testing.assert_allclose(sample_trajectory(trajectory, start, point.time_from_start),
                                   point.positions, atol=1e-12)
    last = trajectory.points[-1].positions
    np.testing.assert_allclose(sample_trajectory(trajectory, start, 10.0), last)
    # between two points every joint stays within their span (no overshoot)
    a, b = trajectory.points[0], trajectory.points[1]
    middle = sample_trajectory(trajectory, start, 0.5 * (a.time_from_start + b.time_from_start))
    assert np.all(middle >= np.minimum(a.positions, b.positions) - 1e-9)
    assert np.all(middle <= np.maximum(a.positions, b.positions) + 1e-9)


@pytest.mark.parametrize('scene', ['milk_box', 'milk_box_on_table'])
def test_a_played_trajectory_holds_where_the_joint_state_grasp_holds(stored_grasps, scene):
    from fingertip_grasp_ros.sim.tabletop import TabletopScene
    box = load_object('milk_box')
    table = None
    if scene == 'milk_box_on_table':
        box, table = TabletopScene(box).mesh, (np.array([0.0, 0.0, 1.0]), 0.0)
    for grasp in stored_grasps[scene]:
        trajectory = hand_trajectory(grasp.preshape_positions, grasp.joint_positions, 0.1)
        joints = held_test(box, grasp.joint_positions, grasp.position, grasp.quat_xyzw,
                           preshape_positions=grasp.preshape_positions, table=table)
        played = held_test(box, grasp.joint_positions, grasp.position, grasp.quat_xyzw,
                           preshape_positions=grasp.preshape_positions, table=table,
                           trajectory=trajectory)
        assert joints.held, joints.reason  # the stored grasps hold
        assert played.held, played.reason
        assert played.drift <= 0.03


def test_a_trajectory_played_beside_the_object_holds_nothing(stored_grasps):
    grasp = stored_grasps['milk_box'][0]
    trajectory = hand_trajectory(grasp.preshape_positions, grasp.joint_positions, 0.1)
    verdict = held_test(load_object('milk_box'), grasp.joint_positions,
                        grasp.position + [0.0, 0.0, 0.5], grasp.quat_xyzw,
                        preshape_positions=grasp.preshape_positions, trajectory=trajectory)
    assert not verdict.held and verdict.phase == 'close'


def test_the_played_fingers_end_at_the_squeezed_point_when_nothing_stops_them():
    """In free space the fingers follow the commands: at the end they stand at the last point
    (the closed joints plus the squeeze)."""
    from fingertip_grasp_ros.sim.grasp_scene import GraspScene
    closed = np.array([0.2, 0.8, 0.27, 0.2, 0.8, 0.27, 0.8, 0.27])
    preshape = np.where(np.arange(8) % 3 == 0, closed, closed - 0.2)
    preshape[[0, 3]] = closed[[0, 3]]
    trajectory = hand_trajectory(preshape, closed, 0.1)
    with GraspScene(load_object('milk_box'), closed, [0.0, 0.0, 1.0], [0, 0, 0, 1],
                    preshape_positions=preshape) as scene:
        play_trajectory(scene, trajectory, hold=0.3)
        assert scene.time == pytest.approx(trajectory_duration(trajectory) + 0.3, abs=0.02)
        np.testing.assert_allclose(scene.joint_positions(), trajectory.points[-1].positions,
                                   atol=0.02)
    with pytest.raises(ValueError, match='rate'):
        play_trajectory(None, trajectory, rate=0)
