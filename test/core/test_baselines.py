"""The evaluation's baselines: they stay within their budget of evaluations, never return an
excluded hypothesis, and find force closure on a box."""
import numpy as np
import pytest

from fingertip_grasp_ros.core.space.baselines import flat_search, random_search
from fingertip_grasp_ros.core.space.fingertip_space import build_fingertip_space
from fingertip_grasp_ros.core.space.hierarchy import build_hierarchy
from fingertip_grasp_ros.core.space.search import GraspObjective, SearchConfig
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.scanner import scan_object


@pytest.fixture(scope='module')
def milk_box(manifold):
    cloud = scan_object(load_object('milk_box'), rng=np.random.default_rng(0))
    return build_hierarchy(build_fingertip_space(cloud, 'r1')), manifold


@pytest.mark.parametrize('search', [flat_search, random_search])
def test_a_baseline_spends_its_budget_and_no_more(milk_box, search):
    hierarchy, manifold = milk_box
    objective = GraspObjective(hierarchy, manifold, SearchConfig())
    result = search(objective, np.random.default_rng(1), budget=150)
    assert objective.evaluations == result.evaluations
    assert 100 <= objective.evaluations <= 151  # one evaluation may finish the last step
    assert len(set(result.cells)) == 3
    assert result.evaluation == objective(0, result.cells)


@pytest.mark.parametrize('search', [flat_search, random_search])
def test_a_baseline_never_returns_an_excluded_hypothesis(milk_box, search):
    hierarchy, manifold = milk_box
    objective = GraspObjective(hierarchy, manifold, SearchConfig())
    first = search(objective, np.random.default_rng(4), budget=200)
    again = search(objective, np.random.default_rng(4), budget=200, exclude={first.cells})
    assert again.cells != first.cells


def test_random_triples_find_force_closure_on_a_box(milk_box):
    """Hill climbing over the units alone (flat) gets stuck on one face of the box; uniform
    triples on the same budget reach force closure (the evaluation compares both)."""
    hierarchy, manifold = milk_box
    found = [random_search(GraspObjective(hierarchy, manifold, SearchConfig()),
                           np.random.default_rng(seed), budget=300).evaluation.quality > 0
             for seed in range(3)]
    assert sum(found) >= 2
