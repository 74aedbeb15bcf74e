"""GraspPlanner.plan's progress callback: each stage as it starts, rounds and best Q."""
import math

import numpy as np

from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.core.planner_results import PREPARATION_STAGES


def test_progress_reports_stages_rounds_and_the_best_quality(manifold, milk_box_cloud):
    calls = []
    config = PlannerConfig(fingertip_radius=0.026, max_rounds=30, time_budget=60, grasp_count=2)
    with GraspPlanner(config, manifold=manifold) as planner:
        result = planner.plan(milk_box_cloud, rng=np.random.default_rng(3),
                              progress=lambda *args: calls.append(args))
        again = []
        planner.plan(milk_box_cloud, rng=np.random.default_rng(3),
                     progress=lambda *args: again.append(args))
    assert result.success, result.reason
    stages = [stage for stage, _, _ in calls]
    # A fresh cloud: every preparation stage once, in order, then rounds of search and
    # realisation.
    prepared = [s for s in stages if s in PREPARATION_STAGES]
    assert prepared == [s for s in PREPARATION_STAGES if s in prepared]
    assert prepared[0] == 'depth' and prepared[-1] == 'collision_object'
    assert {'fingertip_space', 'hierarchy', 'surface'} <= set(prepared)
    searches = [rounds for stage, rounds, _ in calls if stage == 'search']
    assert searches == list(range(result.rounds))
    assert all(math.isnan(q) for stage, _, q in calls if stage in PREPARATION_STAGES)
    qualities = [q for _, _, q in calls if not math.isnan(q)]
    assert qualities == sorted(qualities)  # the best so far only grows
    if len(result.grasps) == 2 and qualities:
        assert max(qualities) <= max(g.quality for g in result.grasps)
    # The cached cloud: no preparation stage but collision_object.
    assert [s for s, _, _ in again if s in PREPARATION_STAGES] == ['collision_object']
