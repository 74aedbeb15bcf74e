"""The Wilson interval the evaluation prints beside each percentage, against known values."""
import pytest
from scipy.stats import binomtest

from fingertip_grasp_ros.tools.intervals import percent_with_interval, wilson_interval


@pytest.mark.parametrize('successes, n, low, high', [
    (15, 20, 0.5313, 0.8881),  # 75 % of 20 runs: 53-89 %
    (13, 20, 0.4329, 0.8188),
    (0, 10, 0.0, 0.2775),
    (10, 10, 0.7225, 1.0),
    (1, 1, 0.2065, 1.0),
    (50, 100, 0.4038, 0.5962),
])
def test_the_interval_has_the_known_bounds(successes, n, low, high):
    interval = wilson_interval(successes, n)
    assert interval == pytest.approx((low, high), abs=1e-4)
    # and scipy's implementation agrees to the last bits
    reference = binomtest(successes, n).proportion_ci(method='wilson')
    assert interval == pytest.approx((reference.low, reference.high), abs=1e-12)


def test_a_figure_reproduces_when_it_falls_in_the_interval():
    """The tabletop mug row: Held 75 % of 20 runs here, 65 % of 20 on another machine."""
    assert percent_with_interval(15, 20) == '75 (53–89)'
    interval = wilson_interval(15, 20)
    assert interval.low <= 13 / 20 <= interval.high
    assert not interval.low <= 5 / 20 <= interval.high


@pytest.mark.parametrize('successes, n, match', [
    (3, 0, 'n must'), (-1, 5, 'successes'), (6, 5, 'successes'), (1.5, 5, 'successes'),
    (1, 2.5, 'n must')])
def test_impossible_counts_are_refused(successes, n, match):
    with pytest.raises(ValueError, match=match):
        wilson_interval(successes, n)
