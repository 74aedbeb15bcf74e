"""One source per tunable: the planner's config is generated from the stages' fields, and the
cache of the once-per-cloud work follows every setting that work reads."""
from dataclasses import dataclass, fields, replace

import numpy as np
import pytest

from fingertip_grasp_ros import PlannerConfig as PublicPlannerConfig
from fingertip_grasp_ros.core.hand.reachability import ReachabilityConfig
from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import READ_ONLY, PlannerConfig
from fingertip_grasp_ros.core.planner_preparation import PreparationSettings
from fingertip_grasp_ros.core.space.search import SearchConfig
from fingertip_grasp_ros.core.tunables import flat_config, tunable, validate_tunables
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.tabletop import TabletopScene


def test_every_planner_field_has_a_range_and_a_one_line_description():
    assert PublicPlannerConfig is PlannerConfig
    for item in fields(PlannerConfig):
        assert item.metadata['range'] is not None, item.name
        doc = item.metadata['doc']
        assert doc and '\n' not in doc, item.name


def test_the_flat_keywords_feed_the_stages():
    config = PlannerConfig(fingertip_radius=0.026, grasp_count=3, friction=0.8,
                           reachability_samples=500, normal_weight=0.05)
    assert (config.fingertip_radius, config.grasp_count) == (0.026, 3)
    assert config.stage(SearchConfig).friction == 0.8
    assert config.reachability_config() == ReachabilityConfig(samples=500)
    assert READ_ONLY == {'reachability_samples', 'tip_angle_deg', 'tip_reach'}
    # a name public in two stages is one field that feeds both
    from fingertip_grasp_ros.core.grasp.realization_config import RealizationConfig
    assert config.stage(RealizationConfig).normal_weight == 0.05
    assert config.stage(SearchConfig).normal_weight == 0.05
    with pytest.raises(ValueError, match='friction'):
        PlannerConfig(friction=float('nan'))
    with pytest.raises(TypeError):
        PlannerConfig(plane_voxel=0.01)  # internal to the scene stage: not a planner setting


def test_a_new_public_tunable_is_one_field_in_one_stage():
    @dataclass(frozen=True)
    class Stage:
        shown: float = tunable(0.5, 0, 1, unit='m', doc='a setting')
        hidden: int = tunable(3, 1, 9, public=False)
        renamed: int = tunable(2, 1, 9, doc='another', public_name='stage_renamed')

    @dataclass(frozen=True)
    @flat_config(Stage)
    class Flat:
        own: int = tunable(1, 0, 5, doc='its own')

        def __post_init__(self):
            validate_tunables(self)

    assert [item.name for item in fields(Flat)] == ['own', 'shown', 'stage_renamed']
    assert fields(Flat)[1].metadata['doc'] == 'a setting'
    assert Flat(shown=0.25, stage_renamed=7).stage(Stage) == Stage(shown=0.25, renamed=7)
    with pytest.raises(ValueError, match='shown'):
        Flat(shown=2.0)


@pytest.fixture(scope='module')
def mug_view():
    frame = TabletopScene(load_object('mug')).view(rng=np.random.default_rng(0))
    return frame.optical_cloud()


def test_a_changed_config_is_never_served_stale_preparation(manifold, mug_view):
    with GraspPlanner(PlannerConfig(), manifold=manifold) as planner:
        prepared, fresh = planner.prepare(mug_view)
        assert fresh and prepared.completion.method == 'mirror'
        assert planner.prepare(mug_view) == (prepared, False)
        planner.config = replace(planner.config, friction=0.7)  # read by the rounds only
        assert planner.prepare(mug_view) == (prepared, False)
        planner.config = replace(planner.config, completion='none')
        result = planner.plan(mug_view, seed=0)
        assert result.completion == 'none'
        units = result.unit_count
        planner.config = replace(planner.config, table_margin=0.03)
        prepared, fresh = planner.prepare(mug_view)
        assert fresh and len(prepared.hierarchy.space) < units  # fewer units high enough


def test_every_setting_preparation_reads_is_in_its_key(manifold, mug_view):
    """Each field of each stage config preparation reads, changed alone, changes the key;
    so does the object a request names."""
    from fingertip_grasp_ros.core.perception.target import ObjectTarget
    base = PreparationSettings.of(PlannerConfig())
    from fingertip_grasp_ros.core.planner_preparation import preparation_key
    keys = {preparation_key('d', base)}
    stages = [stage for stage in base if stage is not None]  # the target: None by default
    for index, stage in enumerate(base):
        if stage is None:
            continue
        for item in fields(stage):
            value = getattr(stage, item.name)
            if isinstance(value, str):
                other = next(o for o in item.metadata['range'].options if o != value)
            elif isinstance(value, tuple):
                other = (0.0, 0.0, 0.0)
            else:
                valid = item.metadata['range']
                other = next(v for v in (type(value)(c) for c in (
                    (valid.low + valid.high) / 2, valid.low, valid.high, value * 0.9 + 1e-3))
                    if v != value and valid.contains(v))
            changed = base._replace(**{base._fields[index]: replace(stage,
                                                                    **{item.name: other})})
            keys.add(preparation_key('d', changed))
    assert len(keys) == 1 + sum(len(fields(stage)) for stage in stages)
    for target in (ObjectTarget(point=(0, 0, 1)), ObjectTarget(point=(0, 0, 1.01)),
                   ObjectTarget(indices=(1, 2)), ObjectTarget(roi=(0, 0, 4, 4))):
        keys.add(preparation_key('d', PreparationSettings.of(PlannerConfig(), target)))
    assert len(keys) == 5 + sum(len(fields(stage)) for stage in stages)


def test_one_seed_on_one_cloud_gives_one_plan(manifold, milk_box_cloud):
    config = PlannerConfig(max_rounds=3, time_budget=3600)  # rounds, not the clock, end it
    with GraspPlanner(config, manifold=manifold) as planner:
        first = planner.plan(milk_box_cloud, seed=7)
        again = planner.plan(milk_box_cloud, seed=7)
        assert first.rounds == again.rounds and first.success == again.success
        if first.success:
            np.testing.assert_array_equal(first.grasp.position, again.grasp.position)
        with pytest.raises(ValueError, match='rng or a seed'):
            planner.plan(milk_box_cloud, rng=np.random.default_rng(0), seed=1)
        with pytest.raises(ValueError, match='seed'):
            planner.plan(milk_box_cloud, seed=-1)
