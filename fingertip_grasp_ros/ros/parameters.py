"""ROS parameters derived from :class:`~fingertip_grasp_ros.core.planner_config.PlannerConfig`.

One declaration per config field, with the field's default, unit, range and description (all
from its :func:`~fingertip_grasp_ros.core.tunables.tunable`) in its descriptor, plus the node's
own parameters (:data:`NODE_PARAMETERS`). Validation goes through the same dataclass
(:func:`validated_config`), so the node and the core can never disagree on what is valid;
rclpy's own range check is a first line, ours also rejects NaN/Inf and open bounds. The
parameter table of ``msg_docs/planner_node.md`` and ``config/planner.yaml`` are generated here
(``scripts/generate_interface_files.py``).
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields, replace

from rcl_interfaces.msg import (
    FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType, SetParametersResult)
from rclpy.parameter import Parameter

from fingertip_grasp_ros.core.planner_config import READ_ONLY, PlannerConfig
from fingertip_grasp_ros.core.tunables import Range
from fingertip_grasp_ros.ros.options_in_cloud import approach_settings_problem


@dataclass(frozen=True)
class FrameName:
    """A tf2 frame id (no leading slash, no white space), or empty for none."""

    def contains(self, value) -> bool:
        return isinstance(value, str) and not value.startswith('/') and not any(
            character.isspace() for character in value)

    def describe(self) -> str:
        return "a frame id (no leading '/'), or '' for none"


@dataclass(frozen=True)
class OptionalPoint:
    """Three finite numbers (x, y, z), or three NaN for none."""

    unit: str = ''

    def contains(self, value) -> bool:
        if not isinstance(value, tuple) or len(value) != 3 or not all(
                isinstance(v, numbers.Real) and not isinstance(v, bool) for v in value):
            return False
        return all(math.isfinite(v) for v in value) or all(math.isnan(v) for v in value)

    def describe(self) -> str:
        return 'three finite numbers (x, y, z), or NaN for none' + (
            f', {self.unit}' if self.unit else '')


#: The viewpoint parameter's "none".
NO_POINT = (math.nan, math.nan, math.nan)


@dataclass(frozen=True)
class NodeParameter:
    """A parameter of the node itself (not of the planner)."""

    name: str
    default: object
    valid: Range | None
    description: str


NODE_PARAMETERS = (
    NodeParameter('auto_plan', True, None,
                  'plan every new cloud as it arrives (latest wins)'),
    NodeParameter('plan_timeout', 20.0, Range(0, 3600, low_open=True, unit='s'),
                  'seconds a plan may take before it stops with a timeout'),
    NodeParameter('max_points', 2_000_000, Range(1, 50_000_000, integer=True),
                  'clouds with more points (height x width) are rejected unread'),
    NodeParameter('max_cloud_age', 5.0, Range(0, 1e6, unit='s'),
                  'clouds older (or further in the future) than this by header stamp and the '
                  'node\'s clock are refused, STALE_CLOUD naming their age; 0: off'),
    NodeParameter('seed', -1, Range(-1, 2 ** 31 - 1, integer=True),
                  'seed of the planner\'s random generator, with the cloud\'s digest; -1: '
                  'fresh entropy per plan'),
    NodeParameter('target_frame', '', FrameName(),
                  'frame the grasps are published and answered in (empty: the cloud\'s own), '
                  'at the cloud\'s stamp from /tf'),
    NodeParameter('sensor_frame', '', FrameName(),
                  'the camera\'s frame: its origin, from /tf at the cloud\'s stamp, is the '
                  'viewpoint of clouds in a frame that is not optical'),
    NodeParameter('up_frame', '', FrameName(),
                  'a frame whose +z is up (e.g. base_link), from /tf at the cloud\'s stamp: a '
                  'cloud without a table is planned on a support under the object along it '
                  '(empty: up estimated for a view in its camera\'s optical frame)'),
    NodeParameter('viewpoint', NO_POINT, OptionalPoint('m'),
                  'the camera\'s position in the cloud\'s frame, when neither an optical frame '
                  'nor sensor_frame gives it'),
    NodeParameter('transform_timeout', 0.5, Range(0, 10, unit='s'),
                  'seconds a plan waits for /tf to reach a cloud\'s stamp'),
    NodeParameter('pregrasp_distance', 0.1, Range(0, 0.5, unit='m'),
                  'how far a grasp\'s pregrasp_pose stands back from its palm pose, along the '
                  'approach'),
    NodeParameter('fuse_clouds', 1, Range(1, 16, integer=True),
                  'how many of the newest clouds are merged into the one planned on; 1: no '
                  'fusion'),
    NodeParameter('approach_frame', '', FrameName(),
                  'frame of approach_direction, from /tf at the cloud\'s stamp (empty: the '
                  'cloud\'s own)'),
    NodeParameter('approach_direction', NO_POINT, OptionalPoint(),
                  'default approach cone: the direction the palm moves in towards the object, '
                  'in approach_frame, for requests (and automatic plans) that give none; NaN: '
                  'any approach'),
    NodeParameter('approach_half_angle', 90.0, Range(0, 180, low_open=True, unit='degrees'),
                  'half angle of the default approach cone about approach_direction'),
    NodeParameter('palm_box_frame', '', FrameName(),
                  'frame of the default palm box, from /tf at the cloud\'s stamp (empty: the '
                  'cloud\'s own)'),
    NodeParameter('palm_box_min', NO_POINT, OptionalPoint('m'),
                  'lower corner of the default box (axis-aligned in palm_box_frame) the palm\'s '
                  'origin must stay in, for requests that give none; NaN: no box'),
    NodeParameter('palm_box_max', NO_POINT, OptionalPoint('m'),
                  'upper corner of the default palm box; NaN: no box'),
    NodeParameter('track_grasps', True, None,
                  'an automatic plan first re-validates the current grasp on the new cloud '
                  '(same object in the same place, contacts on its surface, force closure, no '
                  'points inside the hand) and plans anew only when that fails'),
    NodeParameter('publish_moveit_grasps', True, None,
                  'publish each plan\'s grasps as moveit_msgs/msg/Grasp on grasp/moveit '
                  '(offered only where moveit_msgs is importable)'),
)


def _descriptor(name: str, default, valid: Range | None, description: str,
                read_only: bool = False) -> ParameterDescriptor:
    text = description + (f'; {valid.describe()}' if valid is not None else '')
    descriptor = ParameterDescriptor(name=name, description=text, read_only=read_only)
    if isinstance(default, bool):
        descriptor.type = ParameterType.PARAMETER_BOOL
    elif isinstance(default, str):
        descriptor.type = ParameterType.PARAMETER_STRING
    elif isinstance(default, tuple):
        descriptor.type = ParameterType.PARAMETER_DOUBLE_ARRAY
    elif isinstance(default, int):
        descriptor.type = ParameterType.PARAMETER_INTEGER
        if isinstance(valid, Range):
            descriptor.integer_range = [IntegerRange(
                from_value=int(math.ceil(valid.low)), to_value=int(math.floor(valid.high)),
                step=1)]
    else:
        descriptor.type = ParameterType.PARAMETER_DOUBLE
        if isinstance(valid, Range):
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(valid.low), to_value=float(valid.high), step=0.0)]
    return descriptor


def _entries():
    """``(name, default, valid, description, read_only)`` of every planner field (from its
    :func:`~fingertip_grasp_ros.core.tunables.tunable`) and node parameter."""
    for item in fields(PlannerConfig):
        yield (item.name, item.default, item.metadata['range'], item.metadata['doc'],
               item.name in READ_ONLY)
    for parameter in NODE_PARAMETERS:
        yield parameter.name, parameter.default, parameter.valid, parameter.description, False


def parameter_declarations(config: PlannerConfig = PlannerConfig()):
    """``(name, value, ParameterDescriptor)`` for every planner field (its value in ``config``)
    and node parameter."""
    values = {item.name: getattr(config, item.name) for item in fields(PlannerConfig)}
    return [(name, values.get(name, default),
             _descriptor(name, default, valid, description, read_only))
            for name, default, valid, description, read_only in _entries()]


def _coerce(default, value):
    """ROS gives an integer parameter for a double field only if a user typed '1': accept it
    for doubles; a double array arrives as a list or an ``array.array``: a tuple of floats for
    a tuple field. Everything else must match the declared type."""
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if isinstance(default, tuple) and not isinstance(value, (str, bytes)):
        try:
            items = list(value)
        except TypeError:
            return value
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in items):
            return tuple(float(v) for v in items)
    return value


def validated_config(config: PlannerConfig, changes: dict) -> PlannerConfig:
    """``config`` with ``changes`` (name -> value) applied, or ValueError naming the bad one."""
    planner_names = {item.name: item for item in fields(PlannerConfig)}
    updates = {}
    for name, value in changes.items():
        if name not in planner_names:
            continue
        default = planner_names[name].default
        value = _coerce(default, value)
        if type(value) is not type(default):
            raise ValueError(f'{name} must be a {type(default).__name__}, got '
                             f'{type(value).__name__} {value!r}')
        updates[name] = value
    return replace(config, **updates)  # __post_init__ checks every range


def validate_node_parameter(name: str, value) -> None:
    """Raise ValueError when a node parameter's value is of the wrong type or out of range."""
    for parameter in NODE_PARAMETERS:
        if parameter.name != name:
            continue
        value = _coerce(parameter.default, value)
        if type(value) is not type(parameter.default):
            raise ValueError(f'{name} must be a {type(parameter.default).__name__}, got '
                             f'{type(value).__name__} {value!r}')
        if parameter.valid is not None and not parameter.valid.contains(value):
            raise ValueError(f'{name} must be {parameter.valid.describe()}, got {value!r}')


_KINDS = {ParameterType.PARAMETER_BOOL: 'bool', ParameterType.PARAMETER_INTEGER: 'int',
          ParameterType.PARAMETER_DOUBLE: 'double', ParameterType.PARAMETER_STRING: 'string',
          ParameterType.PARAMETER_DOUBLE_ARRAY: 'double[]'}


def coerce_parameter(default, parameter: Parameter) -> Parameter:
    """``parameter`` with an integer (array) turned into the double (array) a double
    parameter's ``default`` asks for: ROS types ``-p friction:=1`` and ``[0, 0, 1]`` as
    integers. Any other parameter is returned as it is."""
    kind = parameter.type_
    if isinstance(default, float) and kind == Parameter.Type.INTEGER:
        return Parameter(parameter.name, Parameter.Type.DOUBLE, float(parameter.value))
    if isinstance(default, tuple) and kind == Parameter.Type.INTEGER_ARRAY:
        return Parameter(parameter.name, Parameter.Type.DOUBLE_ARRAY,
                         [float(v) for v in parameter.value])
    return parameter


def _shown(value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, tuple):
        return '[' + ', '.join(_shown(v) for v in value) + ']'
    return repr(value)


def _in_yaml(value) -> str:
    if isinstance(value, tuple):
        return '[' + ', '.join(_in_yaml(v) for v in value) + ']'
    if isinstance(value, float) and math.isnan(value):
        return '.nan'  # YAML's spelling of NaN
    if isinstance(value, float) and not math.isfinite(value):
        return '.inf' if value > 0 else '-.inf'  # YAML's spelling of infinity
    text = _shown(value)
    if isinstance(value, float) and 'e' in text and '.' not in text:
        text = text.replace('e', '.0e')  # YAML 1.1 reads 1e-11 as a string, 1.0e-11 as a float
    return text


def parameter_table() -> str:
    """The Markdown table of every parameter (name, type, default, valid values, meaning)
    that ``msg_docs/planner_node.md`` holds."""
    rows = ['| name | type | default | valid | meaning |', '|---|---|---|---|---|']
    for name, default, valid, text, read_only in _entries():
        kind = _KINDS[_descriptor(name, default, valid, text).type]
        shown = valid.describe() if valid is not None else 'true / false'
        rows.append(f'| `{name}` | {kind} | `{_shown(default)}` | {shown} | {text}'
                    f'{" (read-only)" if read_only else ""} |')
    return '\n'.join(rows) + '\n'


def parameters_yaml() -> str:
    """The parameters file with every default (``config/planner.yaml``), keyed ``/**`` so it
    applies to the node under any name and namespace."""
    lines = ['# planner_node parameters with their defaults, generated from PlannerConfig by',
             '# scripts/generate_interface_files.py (test/ros/test_interface_docs.py checks it).',
             '# Use: ros2 run fingertip_grasp_ros planner_node --ros-args --params-file '
             '<this file>', '/**:', '  ros__parameters:']
    for name, default, descriptor in parameter_declarations():
        read_only = ' (read-only)' if descriptor.read_only else ''
        lines += [f'    # {descriptor.description}{read_only}',
                  f'    {name}: {_in_yaml(default)}']
    return '\n'.join(lines) + '\n'


def setting_value(default, value):
    """A node parameter's value as the node keeps it: a tuple of floats for a tuple, else the
    type of ``default``."""
    if isinstance(default, tuple):
        return tuple(float(v) for v in value)
    return type(default)(value)


class ParameterBinding:
    """Every planner and node parameter declared on ``node``, validated and kept current.

    Declares the parameters (command-line and parameter-file integers for doubles accepted),
    checks a batch of changes together (one bad value refuses them all, with the reason) and
    calls ``on_change(config, settings)`` after a batch is applied. ``config`` is the
    :class:`PlannerConfig`, ``settings`` a dict of the node parameters (:data:`NODE_PARAMETERS`).

    Raises
    ------
    ValueError
        From the constructor, when a value given at start-up is invalid.
    """

    def __init__(self, node, on_change=None):
        # ROS reads "-p friction:=1" (and "[0, 0, 1]") as integers; a double parameter takes
        # them as doubles. rclpy keeps command-line and parameter-file values here.
        overrides = getattr(node, '_parameter_overrides', None)
        self._node = node
        self._defaults = {}
        for name, default, descriptor in parameter_declarations():
            if isinstance(overrides, dict) and name in overrides:
                overrides[name] = coerce_parameter(default, overrides[name])
            node.declare_parameter(name, default, descriptor)
            self._defaults[name] = default
        self.config = validated_config(PlannerConfig(), {
            item.name: node.get_parameter(item.name).value for item in fields(PlannerConfig)})
        self.settings = {}
        for parameter in NODE_PARAMETERS:
            value = coerce_parameter(parameter.default, node.get_parameter(parameter.name)).value
            validate_node_parameter(parameter.name, value)
            self.settings[parameter.name] = setting_value(parameter.default, value)
        problem = approach_settings_problem(self.settings)
        if problem:
            raise ValueError(problem)
        self._on_change = on_change
        node.add_pre_set_parameters_callback(self._coerce)
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._apply)

    def _coerce(self, parameters: list) -> list:
        return [coerce_parameter(self._defaults[p.name], p) if p.name in self._defaults else p
                for p in parameters]

    def _validate(self, parameters: list) -> SetParametersResult:
        """The parameters of one call together: one bad value refuses them all."""
        changes = {p.name: p.value for p in parameters}
        try:
            validated_config(self.config, changes)
            for name, value in changes.items():
                validate_node_parameter(name, value)
            problem = approach_settings_problem({**self.settings, **{
                name: setting_value(self._defaults[name], value)
                for name, value in changes.items() if name in self.settings}})
            if problem:  # several parameters together: a palm box's two corners
                raise ValueError(problem)
        except (ValueError, TypeError) as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def _apply(self, parameters: list) -> None:
        changes = {p.name: p.value for p in parameters}
        config = validated_config(self.config, changes)
        settings = dict(self.settings)
        for name, value in changes.items():
            if name in settings:
                settings[name] = setting_value(self._defaults[name], value)
        self.config, self.settings = config, settings
        if self._on_change is not None:
            self._on_change(config, dict(settings))
