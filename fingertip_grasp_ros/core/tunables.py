"""Tunables: configuration fields that carry their unit and valid range.

Every planner setting is a dataclass field made with :func:`tunable` (a number in a range),
:func:`choice` (one of a few names) or :func:`bounds` (a point whose coordinates may be
infinite), so one declaration holds the default, the unit, the valid values and a one-line
description; :func:`validate_tunables` checks an instance against them (NaN fails every one,
Inf every range). Each stage of the planner keeps its tunables in its own dataclass;
:func:`flat_config` gathers the *public* ones of several stages into one flat config (the
planner's), from which later layers (the ROS parameters, their docs and YAML) are generated.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import MISSING, dataclass, field, fields


@dataclass(frozen=True)
class Range:
    """A closed or open interval, and what the number means."""

    low: float
    high: float
    low_open: bool = False
    high_open: bool = False
    integer: bool = False
    unit: str = ''

    def contains(self, value) -> bool:
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            return False
        if self.integer and not isinstance(value, numbers.Integral):
            return False
        if not math.isfinite(value):
            return False
        above = value > self.low if self.low_open else value >= self.low
        below = value < self.high if self.high_open else value <= self.high
        return above and below

    def describe(self) -> str:
        interval = (f'{"(" if self.low_open else "["}{self.low:g}, {self.high:g}'
                    f'{")" if self.high_open else "]"}')
        kind = 'an integer' if self.integer else 'a number'
        return f'{kind} in {interval}' + (f' {self.unit}' if self.unit else '')


@dataclass(frozen=True)
class Choice:
    """One of a few named options."""

    options: tuple

    def contains(self, value) -> bool:
        return isinstance(value, str) and value in self.options

    def describe(self) -> str:
        return 'one of ' + ', '.join(f"'{option}'" for option in self.options)


@dataclass(frozen=True)
class Bounds:
    """A point (x, y, z) whose coordinates may be infinite (an unbounded side), never NaN."""

    unit: str = ''

    def contains(self, value) -> bool:
        if not isinstance(value, tuple) or len(value) != 3:
            return False
        return all(isinstance(v, numbers.Real) and not isinstance(v, bool)
                   and not math.isnan(v) for v in value)

    def describe(self) -> str:
        return 'three numbers (x, y, z), infinite for an unbounded side' + (
            f', {self.unit}' if self.unit else '')


def _metadata(valid, doc: str, public: bool, public_name: str | None) -> dict:
    return {'range': valid, 'doc': doc, 'public': public, 'public_name': public_name}


def choice(default: str, options, *, doc: str = '', public: bool = True,
           public_name: str | None = None) -> object:
    """A dataclass field holding one of ``options`` (strings), ``default`` first among them.
    ``doc``, ``public`` and ``public_name`` as for :func:`tunable`."""
    return field(default=default, metadata=_metadata(Choice(tuple(options)), doc, public,
                                                     public_name))


def bounds(default: tuple, unit: str = '', *, doc: str = '', public: bool = True,
           public_name: str | None = None) -> object:
    """A dataclass field holding an (x, y, z) tuple whose coordinates may be infinite.
    ``doc``, ``public`` and ``public_name`` as for :func:`tunable`."""
    return field(default=tuple(float(v) for v in default),
                 metadata=_metadata(Bounds(unit), doc, public, public_name))


def tunable(default, low, high, *, low_open=False, high_open=False, unit='', doc: str = '',
            public: bool = True, public_name: str | None = None):
    """A dataclass field with ``default`` whose value must lie in the given interval.

    ``doc`` is its one-line description (the ROS parameter's, the docs table's and the YAML
    comment's). A ``public`` field is gathered into the flat config of :func:`flat_config`
    (a planner setting and a ROS parameter), under ``public_name`` when given; others keep
    their default inside their stage.
    """
    valid = Range(low, high, low_open, high_open,
                  isinstance(default, int) and not isinstance(default, bool), unit)
    return field(default=default, metadata=_metadata(valid, doc, public, public_name))


@dataclass(frozen=True)
class PublicField:
    """One public field of a stage config, as :func:`flat_config` gathers it."""

    name: str           #: its name in the flat config
    stage: type         #: the stage config it comes from
    stage_name: str     #: its name there
    type: object        #: its annotation
    default: object
    metadata: dict


def public_fields(stage: type) -> list[PublicField]:
    """The public fields (:func:`tunable`) of the dataclass ``stage``, in order."""
    gathered = []
    for item in fields(stage):
        if not item.metadata.get('public', False):
            continue
        if item.default is MISSING:
            raise TypeError(f'{stage.__name__}.{item.name}: a public field needs a default')
        gathered.append(PublicField(item.metadata.get('public_name') or item.name, stage,
                                    item.name, item.type, item.default, dict(item.metadata)))
    return gathered


def flat_config(*stages: type):
    """Class decorator (apply it below ``@dataclass``): give the class one field for each public
    field of the ``stages`` dataclasses, in order, with its default, range and description,
    and a ``stage(cls)`` method that builds one stage's config from them.

    A name public in several stages is one field (it feeds each); their defaults and ranges
    must agree. The class's own annotated fields come first.
    """
    def decorate(cls):
        annotations = cls.__dict__.get('__annotations__', {})
        cls.__annotations__ = annotations
        by_name, routes = {}, {stage: {} for stage in stages}
        for stage in stages:
            for public in public_fields(stage):
                routes[stage][public.stage_name] = public.name
                earlier = by_name.get(public.name)
                if earlier is not None:
                    if (earlier.default, earlier.metadata['range']) != (
                            public.default, public.metadata['range']):
                        raise TypeError(f'{public.name} of {earlier.stage.__name__} and '
                                        f'{stage.__name__} differ in default or range')
                    continue
                if public.name in annotations:
                    raise TypeError(f'{cls.__name__}.{public.name} is also public in '
                                    f'{stage.__name__}')
                by_name[public.name] = public
                annotations[public.name] = public.type
                setattr(cls, public.name, field(default=public.default,
                                                metadata=public.metadata))

        def stage(self, stage_class):
            """The configuration of one stage (one of :attr:`STAGES`), from this config's
            fields; the stage's other fields keep their defaults."""
            return stage_class(**{name: getattr(self, public)
                                  for name, public in routes[stage_class].items()})
        cls.stage = stage
        cls.STAGES = tuple(stages)
        return cls
    return decorate


def validate_tunables(instance) -> None:
    """Raise ValueError naming the first field of ``instance`` outside its range."""
    for item in fields(instance):
        valid = item.metadata.get('range')
        value = getattr(instance, item.name)
        if valid is not None and not valid.contains(value):
            raise ValueError(f'{type(instance).__name__}.{item.name} must be '
                             f'{valid.describe()}, got {value!r}')
