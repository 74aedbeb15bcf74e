import math
from dataclasses import fields
from pathlib import Path

import pytest

from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.ros.parameters import (
    NODE_PARAMETERS, parameter_declarations, validate_node_parameter, validated_config)

PARAMS_FILE = Path(__file__).resolve().parents[2] / 'config' / 'planner.yaml'


def test_every_config_field_and_node_setting_is_a_parameter_with_a_range():
    declared = {name: (default, descriptor) for name, default, descriptor in
                parameter_declarations()}
    expected = {item.name for item in fields(PlannerConfig)} | {p.name for p in NODE_PARAMETERS}
    assert set(declared) == expected
    for name in ('friction', 'fingertip_radius', 'seed', 'plan_timeout', 'auto_plan'):
        assert name in declared
    default, descriptor = declared['friction']
    assert default == 0.5 and descriptor.floating_point_range[0].to_value == 5.0
    assert 'friction' in descriptor.description.lower()
    assert declared['reachability_samples'][1].read_only


def test_the_packaged_params_file_holds_the_defaults():
    import yaml  # PyYAML comes with the ROS wheels (rclpy's launch-free parameter files)
    values = yaml.safe_load(PARAMS_FILE.read_text())['/**']['ros__parameters']
    declared = {name: default for name, default, _ in parameter_declarations()}
    assert values.keys() == declared.keys()
    for name, default in declared.items():
        value = tuple(values[name]) if isinstance(values[name], list) else values[name]
        assert type(value) is type(default), name
        if isinstance(value, tuple):  # NaN (the viewpoint's "none") equals only itself here
            assert [str(v) for v in value] == [str(v) for v in default], name
        else:
            assert value == default, name


@pytest.mark.parametrize('changes, match', [
    ({'friction': math.nan}, 'friction'),
    ({'friction': math.inf}, 'friction'),
    ({'friction': -1.0}, 'friction'),
    ({'max_rounds': 2.5}, 'max_rounds must be a int'),
    ({'friction': 'high'}, 'friction must be a float'),
    ({'temperature': 0.0}, 'temperature'),
    ({'friction': 0.7, 'cone_edges': 1}, 'cone_edges'),
])
def test_bad_values_are_rejected_with_the_field_named(changes, match):
    with pytest.raises(ValueError, match=match):
        validated_config(PlannerConfig(), changes)


def test_integers_are_accepted_for_doubles_and_changes_apply():
    config = validated_config(PlannerConfig(), {'friction': 1, 'max_rounds': 5})
    assert config.friction == 1.0 and isinstance(config.friction, float)
    assert config.max_rounds == 5


def test_node_parameters_are_checked():
    validate_node_parameter('plan_timeout', 5)
    validate_node_parameter('viewpoint', (0.1, 0.0, 0.5))
    validate_node_parameter('viewpoint', (math.nan,) * 3)
    validate_node_parameter('target_frame', 'base_link')
    for name, value in (('plan_timeout', 0.0), ('plan_timeout', math.nan), ('seed', -2),
                        ('max_points', 0), ('auto_plan', 1), ('max_cloud_age', 'old'),
                        ('viewpoint', (0.1, math.nan, 0.5)), ('viewpoint', (0.0, 0.0)),
                        ('viewpoint', (math.inf, 0.0, 0.0)), ('target_frame', '/world'),
                        ('sensor_frame', 'camera link'), ('fuse_clouds', 0),
                        ('pregrasp_distance', -0.1)):
        with pytest.raises(ValueError, match=name):
            validate_node_parameter(name, value)
