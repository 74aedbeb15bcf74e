import math

import numpy as np
import pytest

from fingertip_grasp_ros.core.space.fingertip_space import FingertipSpaceConfig
from fingertip_grasp_ros.core.space.hierarchy import HierarchyConfig
from fingertip_grasp_ros.core.hand.reachability import ReachabilityConfig
from fingertip_grasp_ros.core.space.search import SearchConfig
from fingertip_grasp_ros.core.tunables import Range


@pytest.mark.parametrize('make, field, bad', [
    (SearchConfig, 'temperature', 0.0),             # open lower end
    (SearchConfig, 'friction', math.nan),
    (SearchConfig, 'friction', math.inf),
    (SearchConfig, 'cone_edges', 8.5),              # integer field
    (SearchConfig, 'max_iterations', True),         # a bool is not a count
    (HierarchyConfig, 'alpha', 'one'),
    (ReachabilityConfig, 'distance_scale', 2.0),
    (FingertipSpaceConfig, 'max_normal_deviation_deg', 90.0),
])
def test_out_of_range_values_are_rejected_by_name(make, field, bad):
    with pytest.raises(ValueError, match=rf'{make.__name__}\.{field} must be'):
        make(**{field: bad})


def test_numpy_numbers_and_ints_for_floats_are_accepted():
    assert SearchConfig(max_iterations=np.int64(50), friction=1).max_iterations == 50
    assert ReachabilityConfig(seed=np.int32(7)).seed == 7


def test_range_describes_itself_with_its_unit():
    assert Range(0, 1, low_open=True, unit='m').describe() == 'a number in (0, 1] m'
    assert Range(1, 8, integer=True).describe() == 'an integer in [1, 8]'
