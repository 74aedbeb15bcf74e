"""The 95 % Wilson score interval of a success rate, which the evaluation's tables print beside
every percentage.

A rate from n runs is an estimate: another machine, or other seeds, give another figure. The
Wilson interval (Wilson 1927) stays inside [0, 1] and keeps its coverage near 95 % for the
small n and the rates near 0 or 100 % that the evaluation has, where the normal
approximation p +- 1.96 sqrt(p (1 - p) / n) does not. A figure measured elsewhere reproduces a
row when it falls inside the row's interval.
"""
from __future__ import annotations

import math
from typing import NamedTuple

#: The standard normal quantile of a two-sided 95 % interval.
Z_95 = 1.959963984540054


class Interval(NamedTuple):
    """A confidence interval of a proportion, as fractions in [0, 1]."""

    low: float
    high: float

    def percent(self) -> str:
        """``'53–89'``: the bounds in whole percent."""
        return f'{100 * self.low:.0f}–{100 * self.high:.0f}'


def wilson_interval(successes: int, n: int, z: float = Z_95) -> Interval:
    """The Wilson score interval of ``successes`` in ``n`` trials.

    Parameters
    ----------
    successes : int
        0 <= successes <= n.
    n : int
        Trials, >= 1.
    z : float
        Normal quantile of the interval (1.96: 95 %).

    Returns
    -------
    Interval
        (centre -+ half width), where centre = (p + z^2 / 2n) / (1 + z^2 / n) and half width =
        z sqrt(p (1 - p) / n + z^2 / 4n^2) / (1 + z^2 / n), p = successes / n.
    """
    if isinstance(n, bool) or int(n) != n or n < 1:
        raise ValueError(f'n must be a whole number >= 1, got {n!r}')
    if int(successes) != successes or not 0 <= successes <= n:
        raise ValueError(f'successes must be a whole number in [0, n = {n}], got {successes!r}')
    if not z > 0:
        raise ValueError(f'z must be > 0, got {z}')
    p = successes / n
    denominator = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denominator
    # at 0 or n successes the bound is exactly 0 or 1; the formula leaves a rounding error
    low = 0.0 if successes == 0 else centre - half
    high = 1.0 if successes == n else centre + half
    return Interval(low, high)


def percent_with_interval(successes: int, n: int) -> str:
    """``'75 (53–89)'``: the rate in whole percent and its 95 % Wilson interval."""
    return f'{100 * successes / n:.0f} ({wilson_interval(successes, n).percent()})'
