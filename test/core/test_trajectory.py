"""The execution-ready answer: each planned grasp's hand trajectory ends on its joints plus
the squeeze, in strictly increasing time, within the joint speeds; its palm path goes
pre-grasp -> grasp -> lift along up."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.hand.barrett import JOINT_NAMES
from fingertip_grasp_ros.core.hand.trajectory import (
    FLEXION, JOINT_SPEEDS, PREGRASP_DISTANCE, hand_trajectory, squeezed)
from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.tabletop import TabletopScene


def assert_playable(trajectory, preshape, closed, squeeze):
    points = trajectory.points
    assert trajectory.joint_names == JOINT_NAMES
    np.testing.assert_allclose(points[0].positions, preshape)
    np.testing.assert_allclose(points[-1].positions, squeezed(closed, squeeze))
    times = [0.0] + [p.time_from_start for p in points]
    assert np.all(np.diff(times) > 0)
    starts = [np.where(FLEXION, 0.0, preshape)] + [p.positions for p in points[:-1]]
    for start, point, begun, ended in zip(starts, points, times[:-1], times[1:]):
        assert np.all(np.abs(point.velocities) <= JOINT_SPEEDS + 1e-12)
        # each segment is at most as fast as the joint speeds allow
        assert np.all(np.abs(point.positions - start) <= JOINT_SPEEDS * (ended - begun) + 1e-9)
    np.testing.assert_array_equal(points[-1].velocities, 0.0)


def test_a_trajectory_opens_to_the_preshape_closes_and_squeezes():
    preshape = np.array([0.3, 0.4, 0.13, 0.3, 0.4, 0.13, 0.5, 0.17])
    closed = preshape + 0.5 * FLEXION
    trajectory = hand_trajectory(preshape, closed, 0.1)
    assert_playable(trajectory, preshape, closed, 0.1)
    np.testing.assert_allclose(trajectory.points[-1].positions - closed, 0.1 * FLEXION)
    assert trajectory.points[1].time_from_start - trajectory.points[0].time_from_start == \
        pytest.approx(0.5)  # 0.5 rad at 1 rad/s
    at_limit = squeezed(np.r_[0, 2.4, 0.8, 0, 2.4, 0.8, 2.4, 0.8], 0.1)
    assert at_limit[1] == pytest.approx(2.44) and at_limit[2] == pytest.approx(0.84)
    with pytest.raises(ValueError):
        hand_trajectory(preshape, closed, -0.1)
    with pytest.raises(ValueError):
        hand_trajectory(preshape[:7], closed, 0.1)


def test_planned_grasps_carry_a_playable_trajectory_and_a_lift_along_up(manifold):
    view = TabletopScene(load_object('milk_box')).view(rng=np.random.default_rng(0))
    config = PlannerConfig(fingertip_radius=0.026, max_rounds=40, time_budget=60,
                           grasp_count=2, trajectory_squeeze=0.15, lift_distance=0.2)
    with GraspPlanner(config, manifold=manifold) as planner:
        result = planner.plan(view.optical_cloud(), seed=0)
    assert result.success, result.reason
    up = view.up_optical
    for grasp in result.grasps:
        assert_playable(grasp.trajectory, grasp.preshape_positions, grasp.joint_positions, 0.15)
        path = grasp.palm_path
        np.testing.assert_allclose(path.positions[1], grasp.position)
        approach = Rotation.from_quat(grasp.quat_xyzw).as_matrix()[:, 2]
        np.testing.assert_allclose(path.positions[1] - path.positions[0],
                                   PREGRASP_DISTANCE * approach, atol=1e-12)
        lift = path.positions[2] - path.positions[1]
        assert np.linalg.norm(lift) == pytest.approx(0.2)
        assert lift @ up / 0.2 > np.cos(np.radians(3))  # the table's up, as estimated
        record = grasp.to_dict()
        assert len(record['trajectory']['points']) == 3 and 'lift' in record['palm_path']
