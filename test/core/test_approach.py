"""Approach constraints on real frames of the virtual depth camera: a top-grasp cone is kept
by every grasp answered, or the answer names it; a cone from under the table is never met."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.hand.approach import ApproachConstraint
from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.ros.plan_jobs import NO_GRASP, result_reason
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.tabletop import TabletopScene


def test_the_cone_and_box_measure_what_lies_outside_them():
    top = ApproachConstraint(direction=(0, 0, -2), half_angle=30)
    assert top.direction == (0.0, 0.0, -1.0) and top.active
    down = Rotation.from_rotvec([np.pi, 0, 0]).as_matrix()       # palm z = -z
    tilted = Rotation.from_rotvec([np.pi - np.radians(40), 0, 0]).as_matrix()
    assert top.admits(down, np.zeros(3)) and not top.admits(tilted, np.zeros(3))
    assert top.angle_excess(tilted)[0] == pytest.approx(np.radians(10))
    box = ApproachConstraint(palm_min=(0, 0, 0), palm_max=(1, 1, 1))
    assert box.box_excess([[0.5, 0.5, 1.5], [0.5, 0.5, 0.5]]) == pytest.approx([0.5, 0.0])
    assert 'palm box' in box.describe() and '30 degrees' in top.describe()
    assert not ApproachConstraint().active
    for bad in ({'direction': (0, 0, 0)}, {'half_angle': 200}, {'palm_min': (0, 0, 0)},
                {'palm_min': (1, 0, 0), 'palm_max': (0, 1, 1)}, {'direction': (0, np.nan, 1)}):
        with pytest.raises(ValueError):
            ApproachConstraint(**bad)


@pytest.fixture(scope='module')
def frames():
    """One frame each of the mug and the milk box on the table, and the table's up."""
    out = {}
    for name in ('mug', 'milk_box'):
        view = TabletopScene(load_object(name)).view(rng=np.random.default_rng(5))
        out[name] = (view.optical_cloud(), view.up_optical)
    return out


def approach_angles(result, direction):
    return [np.degrees(np.arccos(np.clip(
        Rotation.from_quat(g.quat_xyzw).as_matrix()[:, 2] @ direction, -1, 1)))
        for g in result.grasps]


@pytest.mark.parametrize('name', ['mug', 'milk_box'])
def test_a_top_grasp_cone_is_kept_by_every_grasp_or_named(manifold, frames, name):
    cloud, up = frames[name]
    cone = ApproachConstraint(direction=tuple(-up), half_angle=30)
    outcomes = []
    for seed in (0, 1):
        with GraspPlanner(PlannerConfig(fingertip_radius=0.026, max_rounds=20, time_budget=60,
                                        grasp_count=2), manifold=manifold) as planner:
            result = planner.plan(cloud, seed=seed, approach=cone)
        if result.success:
            assert max(approach_angles(result, -up)) <= 30.0 + 1e-6
        else:
            assert result_reason(result) == NO_GRASP and 'approach cone of 30' in result.reason
        outcomes.append(result.success)
    print(name, outcomes)


def test_a_cone_from_under_the_table_answers_no_grasp_naming_it(manifold, frames):
    cloud, up = frames['milk_box']
    under = ApproachConstraint(direction=tuple(up), half_angle=20)  # the palm moving up
    with GraspPlanner(PlannerConfig(fingertip_radius=0.026, max_rounds=5, time_budget=60),
                      manifold=manifold) as planner:
        result = planner.plan(cloud, seed=0, approach=under)
    assert not result.success and result_reason(result) == NO_GRASP
    assert 'approach cone of 20 degrees' in result.reason
