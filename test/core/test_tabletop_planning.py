"""Planning on what a robot's depth camera sees: one 640x480 frame of an object standing on a
table, in the camera's optical frame, with noise and holes; the grasps are executed and judged
on the true mesh standing on the table."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.core.perception.scene import SupportPlane
from fingertip_grasp_ros.sim.execute import TrueObject, execute_grasp
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.tabletop import TabletopScene

UP = np.array([0.0, 0.0, 1.0])


@pytest.fixture(scope='module')
def frames():
    """One frame each of the milk box and the toy cylinder on the table."""
    return {name: TabletopScene(load_object(name)) for name in ('milk_box', 'cylinder')}


def in_table_frame(grasp, camera_pose):
    rotation, origin = camera_pose
    turn = Rotation.from_matrix(rotation) * Rotation.from_quat(grasp.quat_xyzw)
    return rotation @ grasp.position + origin, turn.as_quat()


@pytest.mark.parametrize('name, seeds', [('milk_box', (0, 10)), ('cylinder', (1, 11))])
def test_one_frame_of_an_object_on_a_table_gives_a_grasp_that_is_stable_on_it(
        frames, manifold, name, seeds):
    """Two frames and seeds each: every grasp found is a checked one, and at least one is
    stable on the true object (20 of 20 runs of each at r2 in docs/results.md; which seed
    finds which grasp differs between CPUs)."""
    scene = frames[name]
    stable = []
    for seed in seeds:
        frame = scene.view(rng=np.random.default_rng(seed))
        with GraspPlanner(PlannerConfig(fingertip_radius=0.026, max_rounds=40, time_budget=60),
                          manifold=manifold) as planner:
            result = planner.plan(frame.optical_cloud(), rng=np.random.default_rng(seed))
        assert result.scene.plane is not None and len(result.scene.objects) == 1
        assert result.completion == 'mirror'
        if not result.success:
            stable.append(result.reason)
            continue
        grasp = result.grasp
        assert grasp.frame_id == 'camera_depth_optical'
        assert 1 <= grasp.observed_contacts <= 3
        position, quat = in_table_frame(grasp, frame.camera_pose)
        with BarrettHand() as hand:
            truth = TrueObject(scene.mesh, hand, support=(UP, 0.0))
            execution = execute_grasp(truth, grasp.joint_positions, position, quat,
                                      preshape_positions=grasp.preshape_positions)
            lowest = min(c.distance for c in hand.support_contacts(0.2))
        assert not execution.hand_in_table and lowest > 0.0  # above the table, always
        stable.append(True if execution.stable else execution.reason)
    assert stable.count(True) >= 1, stable  # at least one stable grasp on the true mesh


def test_without_completion_one_frame_says_which_side_is_missing(frames, manifold):
    scene = frames['milk_box']
    frame = scene.view(rng=np.random.default_rng(2))
    cloud = frame.optical_cloud()
    config = PlannerConfig(completion='none', max_rounds=6, time_budget=20)
    with GraspPlanner(config, manifold=manifold) as planner:
        result = planner.plan(cloud, rng=np.random.default_rng(0))
    assert not result.success
    assert 'far side' in result.reason and 'was not seen' in result.reason
    # the unseen side faces away from the camera, across the table
    rotation, _ = frame.camera_pose
    away = rotation @ result.unseen_side
    camera_to_box = -frame.view.camera_position[:2] / np.linalg.norm(
        frame.view.camera_position[:2])
    assert abs(away[2]) < 0.01 and away[:2] @ camera_to_box > 0.9  # the plane is fitted


def test_hands_from_below_the_table_are_refused_before_realisation(milk_box_cloud, manifold):
    """With a 'table' above the whole box every hand is below it: each round is refused at
    once, and realisation never runs."""
    from dataclasses import replace
    config = PlannerConfig(fingertip_radius=0.026, max_rounds=5)
    with GraspPlanner(config, manifold=manifold) as planner:
        prepared, _ = planner.prepare(milk_box_cloud)
        ceiling = SupportPlane(UP, -1.0, 1000)  # z = 1 m, everything below it
        planner._prepared = replace(prepared, scene=replace(prepared.scene, plane=ceiling))
        result = planner.plan(milk_box_cloud, rng=np.random.default_rng(0))
    assert not result.success and result.rounds == 5
    assert all('would reach below the table' in reason for reason in result.round_reasons)
    assert result.times['realization'] == 0.0
