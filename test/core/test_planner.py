import threading
import time

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fingertip_grasp_ros.core.geometry.cloud import PointCloud
from fingertip_grasp_ros.core.hand.barrett import (
    FINGERTIP_LINKS, JOINT_LOWER, JOINT_NAMES, JOINT_UPPER)
from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.core.planner_results import PREPARATION_STAGES
from fingertip_grasp_ros.core.grasp.quality import l1_quality
from fingertip_grasp_ros.core.space.search import SearchConfig


@pytest.fixture(scope='module')
def planner(manifold):
    with GraspPlanner(PlannerConfig(fingertip_radius=0.026, max_rounds=30, time_budget=60),
                      manifold=manifold) as planner:
        yield planner


@pytest.fixture(scope='module')
def milk_box_results(planner, milk_box_cloud):
    """Three seeds: which grasp a seed finds differs between CPUs, what any grasp must be
    does not."""
    return [planner.plan(milk_box_cloud, rng=np.random.default_rng(seed)) for seed in (3, 4, 5)]


@pytest.fixture(scope='module')
def milk_box_result(milk_box_results):
    return milk_box_results[0]


def test_plans_checked_grasps_on_the_milk_box(milk_box_results, milk_box_cloud, planner):
    # 100 of 100 complete-scan plans of the box find one (docs/results.md): two of three here
    planned = [r for r in milk_box_results if r.success]
    assert len(planned) >= 2, [r.reason for r in milk_box_results]
    for result in planned:
        check_a_planned_grasp(result, milk_box_cloud, planner)


def check_a_planned_grasp(result, milk_box_cloud, planner):
    """What every grasp the planner answers must be, whichever it found."""
    grasp = result.grasp
    assert grasp.joint_names == JOINT_NAMES and grasp.joint_positions.shape == (8,)
    assert np.all(np.isfinite(grasp.joint_positions))
    for joints in (grasp.joint_positions, grasp.preshape_positions):
        assert np.all((JOINT_LOWER - 1e-9 <= joints) & (joints <= JOINT_UPPER + 1e-9)), joints
    assert_allclose(np.linalg.norm(grasp.quat_xyzw), 1.0, atol=1e-9)
    assert grasp.frame_id == milk_box_cloud.frame_id
    assert 1 <= result.rounds <= 30 and result.unit_count > 3
    assert set(result.times) >= {'fingertip_space', 'hierarchy', 'surface', 'search',
                                 'realization', 'total'}
    # Re-check what the planner claims on a fresh hand on the reconstructed surface.
    surface = planner.prepare(milk_box_cloud)[0].surface
    with BarrettHand() as hand:
        hand.load_object(surface)
        hand.set_joint_positions(grasp.joint_positions)
        hand.set_pose(grasp.position, grasp.quat_xyzw)
        touching = {c.link for c in hand.object_contacts(0.5e-3)}
        assert touching <= set(FINGERTIP_LINKS) and len(touching) == 3
        # The pre-shape is clear of the object, and closing from it lands on the contacts.
        hand.set_joint_positions(grasp.preshape_positions)
        assert not hand.object_contacts(0.0)
        assert np.all(grasp.preshape_positions[[1, 4, 6]] < grasp.joint_positions[[1, 4, 6]])
        landed = hand.close_until_contact(step=planner.config.close_step)
        assert_allclose([touch.position for touch in landed], grasp.contacts, atol=1e-3)
    centre = milk_box_cloud.centroid
    scale = float(np.max(np.linalg.norm(milk_box_cloud.points - centre, axis=1)))
    # Q about the full cloud's centroid (the planner uses the thinned cloud's: a hair apart).
    assert l1_quality(grasp.contacts, -grasp.contact_normals, centre, 0.5, scale) > 0
    assert grasp.quality > 0


def test_same_seed_same_grasp_and_cached_preparation(planner, milk_box_cloud, milk_box_result):
    again = planner.plan(milk_box_cloud, rng=np.random.default_rng(3))
    assert again.times['fingertip_space'] == 0 and again.times['surface'] == 0  # cached
    assert again.preparation_time == 0 < milk_box_result.preparation_time
    assert again.times['collision_object'] == 0  # the surface pybullet has is this cloud's
    assert set(planner.prepare(milk_box_cloud)[0].times) | {'collision_object'} == set(
        PREPARATION_STAGES)
    assert_allclose(again.grasp.joint_positions, milk_box_result.grasp.joint_positions)
    assert_allclose(again.grasp.position, milk_box_result.grasp.position)


def test_k_best_grasps_are_distinct_and_ranked(manifold, milk_box_cloud):
    config = PlannerConfig(fingertip_radius=0.026, grasp_count=3, max_rounds=60,
                           time_budget=120)
    with GraspPlanner(config, manifold=manifold) as planner:
        result = planner.plan(milk_box_cloud, rng=np.random.default_rng(0))
    assert result.success and 2 <= len(result.grasps) <= 3
    # ranked by observed contacts (all observed on a full scan), then the balance under the
    # hand's torques (to a tenth of a weight), then Psi
    keys = [(-g.observed_contacts, round(g.unbalanced, 1), -g.psi) for g in result.grasps]
    assert keys == sorted(keys)
    assert all(np.isfinite(g.unbalanced) and g.load_residual <= 0.01 for g in result.grasps)
    targets = {tuple(np.round(g.target_contacts, 6).ravel()) for g in result.grasps}
    assert len(targets) == len(result.grasps)


def test_failures_are_results_with_reasons(planner, milk_box_cloud):
    tiny = PointCloud(np.random.default_rng(0).normal(size=(500, 3)) * 0.004)
    result = planner.plan(tiny, rng=np.random.default_rng(0))
    assert not result.success and 'no fingertip units' in result.reason and not result.grasps
    cancel = threading.Event()
    cancel.set()
    result = planner.plan(milk_box_cloud, cancel=cancel)
    assert not result.success and result.reason == 'cancelled' and result.rounds == 0
    result = planner.plan(milk_box_cloud, deadline=time.monotonic() - 1)
    assert not result.success and result.reason == 'timeout'


def test_round_limit_reports_why_rounds_failed(manifold, milk_box_cloud):
    config = PlannerConfig(fingertip_radius=0.026, max_rounds=2, min_quality=0.99)
    with GraspPlanner(config, manifold=manifold) as planner:
        result = planner.plan(milk_box_cloud, rng=np.random.default_rng(0))
    assert not result.success and result.rounds == 2
    assert result.reason.startswith('no stable grasp in 2 rounds')
    assert len(result.round_reasons) == 2


def test_config_is_one_source_with_ranges():
    config = PlannerConfig(friction=0.8, max_iterations=7)
    search = config.stage(SearchConfig)
    assert search.friction == 0.8 and search.max_iterations == 7
    for bad in ({'friction': float('nan')}, {'fingertip_radius': 0.5},
                {'max_rounds': 0}, {'time_budget': float('inf')}, {'cone_edges': 2.5}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            PlannerConfig(**bad)


def test_a_deadline_stops_a_plan_inside_its_round(milk_box_cloud, manifold):
    """No grasp can pass Q > 0.99, so without the deadline the planner would run 100 rounds;
    with it, the plan stops mid-round: the round it was in ends with no verdict of its own.
    A search of 100 000 iterations outlasts the deadline on any machine, so the deadline falls
    inside a round, not between two. (How soon after the deadline is a time: bench/.)"""
    import time
    config = PlannerConfig(min_quality=0.99, max_rounds=100, time_budget=600,
                           max_iterations=100000)
    with GraspPlanner(config, manifold=manifold) as planner:
        planner.prepare(milk_box_cloud)  # the once-per-cloud work is not what is timed
        result = planner.plan(milk_box_cloud, rng=np.random.default_rng(0),
                              deadline=time.monotonic() + 0.3)
    assert not result.success and result.reason == 'timeout' and result.stopped == 'timeout'
    assert 1 <= result.rounds < 100
    assert len(result.round_reasons) == result.rounds - 1  # the cut round gave no verdict
