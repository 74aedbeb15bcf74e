import numpy as np
import pytest

from fingertip_grasp_ros.core.space.fingertip_space import build_fingertip_space
from fingertip_grasp_ros.core.space.hierarchy import build_hierarchy
from fingertip_grasp_ros.core.hand.reachability import ReachabilityConfig, build_manifold
from fingertip_grasp_ros.core.space.search import GraspObjective, SearchConfig, multilevel_search
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.scanner import scan_object


@pytest.fixture(scope='module')
def milk_box():
    cloud = scan_object(load_object('milk_box'), rng=np.random.default_rng(0))
    hierarchy = build_hierarchy(build_fingertip_space(cloud, 'r1'))
    manifold = build_manifold(ReachabilityConfig(samples=4000, seed=0))
    return hierarchy, manifold


def test_search_finds_force_closure_grasps_of_distinct_units(milk_box):
    hierarchy, manifold = milk_box
    results = []
    for seed in range(4):
        objective = GraspObjective(hierarchy, manifold, SearchConfig(max_iterations=100))
        result = multilevel_search(objective, rng=np.random.default_rng(seed))
        assert len(set(result.cells)) == 3
        assert all(0 <= c < len(hierarchy.space) for c in result.cells)
        assert result.evaluation == objective(0, result.cells)
        levels = [entry[0] for entry in result.trace]
        assert levels == sorted(levels, reverse=True) and levels[-1] == 0
        assert len(result.trace) == 100 * (hierarchy.search_top_level + 1)
        first_fine = next(entry for entry in result.trace if entry[0] == 0)
        assert result.evaluation.psi >= first_fine[1]  # refinement never loses the best
        results.append(result)
    # With this small manifold, Psi trades some quality for reachability: half the runs close.
    assert sum(r.evaluation.quality > 0 for r in results) >= 2


def test_same_seed_same_search(milk_box):
    hierarchy, manifold = milk_box
    runs = [multilevel_search(GraspObjective(hierarchy, manifold, SearchConfig(max_iterations=30)),
                              rng=np.random.default_rng(5)) for _ in range(2)]
    assert runs[0].cells == runs[1].cells and runs[0].trace == runs[1].trace


def test_near_zero_temperature_is_plain_hill_climbing(milk_box):
    hierarchy, manifold = milk_box
    config = SearchConfig(max_iterations=40, temperature=1e-9)
    result = multilevel_search(GraspObjective(hierarchy, manifold, config),
                               rng=np.random.default_rng(2))
    for level in range(hierarchy.search_top_level + 1):
        psi = [entry[1] for entry in result.trace if entry[0] == level]
        assert all(b >= a - 1e-12 for a, b in zip(psi, psi[1:]))


def test_extension_by_bounds_picks_what_scanning_every_combination_picks(milk_box):
    """Extension evaluates its combinations best bound first and stops early; the combination
    it returns is the one of highest Psi over all of them, the first of equals."""
    import itertools

    from fingertip_grasp_ros.core.space.search import _extend
    hierarchy, manifold = milk_box
    rng = np.random.default_rng(3)
    skipped = 0
    for level in range(hierarchy.search_top_level - 1, -1, -1):
        parents = hierarchy.levels[level + 1]
        for _ in range(5):
            coarse = tuple(int(c) for c in rng.choice(len(parents), 3, replace=False))
            children = [parents.children_of(c) for c in coarse]
            if np.prod([len(c) for c in children]) > 512:
                continue
            objective = GraspObjective(hierarchy, manifold, SearchConfig())
            chosen = _extend(objective, level, coarse, rng)
            evaluated = objective.evaluations
            combos = [tuple(int(c) for c in combo) for combo in itertools.product(*children)
                      if len(set(combo)) == 3]
            psi = [objective(level, combo).psi for combo in combos]
            assert chosen == combos[int(np.argmax(psi))]
            skipped += len(combos) - evaluated
    assert skipped > 0


def test_tiny_spaces_are_refused_with_a_reason(milk_box):
    from fingertip_grasp_ros.core.space.fingertip_space import FingertipSpace
    _, manifold = milk_box
    space = FingertipSpace(np.eye(3)[:2] * 0.05, np.eye(3)[:2], 0.0115, 2, np.zeros(3), 0.05, 'o')
    with pytest.raises(ValueError, match='at least 3 fingertip units'):
        multilevel_search(GraspObjective(build_hierarchy(space), manifold))


def test_a_force_closure_hypothesis_beats_a_better_psi_that_is_not():
    from fingertip_grasp_ros.core.space.search import Evaluation, improves
    closure = Evaluation(psi=-0.3, quality=0.01, residual=0.8, sample=0)
    open_grasp = Evaluation(psi=-0.1, quality=-0.05, residual=0.1, sample=1)
    assert improves(closure, None) and improves(closure, open_grasp)
    assert not improves(open_grasp, closure)
    better = Evaluation(psi=-0.2, quality=0.02, residual=0.5, sample=2)
    assert improves(better, closure) and not improves(closure, better)
