"""Tunables: configuration fields that carry their unit and valid range.

Every planner setting is a dataclass field made with :func:`tunable`, so one declaration holds
the default, the unit and the range; :func:`validate_tunables` checks an instance against them
(NaN and Inf fail every range), and later layers (the ROS parameters) read the same metadata.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field, fields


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


def tunable(default, low, high, *, low_open=False, high_open=False, unit=''):
    """A dataclass field with ``default`` whose value must lie in the given interval."""
    return field(default=default, metadata={'range': Range(
        low, high, low_open, high_open, isinstance(default, int) and not isinstance(
            default, bool), unit)})


def validate_tunables(instance) -> None:
    """Raise ValueError naming the first field of ``instance`` outside its range."""
    for item in fields(instance):
        valid = item.metadata.get('range')
        value = getattr(instance, item.name)
        if valid is not None and not valid.contains(value):
            raise ValueError(f'{type(instance).__name__}.{item.name} must be '
                             f'{valid.describe()}, got {value!r}')
