"""What a plan's result keeps: what a node's cache of answers holds for every plan it keeps."""
import dataclasses

import numpy as np

from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.tabletop import TabletopScene


def array_bytes(obj, seen=None) -> int:
    """Bytes of the numpy arrays reachable from ``obj`` through dataclass fields, lists,
    tuples and dicts (each array once)."""
    seen = set() if seen is None else seen
    if id(obj) in seen:
        return 0
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        return obj.nbytes
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return sum(array_bytes(getattr(obj, f.name), seen) for f in dataclasses.fields(obj))
    if isinstance(obj, (list, tuple)):
        return sum(array_bytes(item, seen) for item in obj)
    if isinstance(obj, dict):
        return sum(array_bytes(item, seen) for item in obj.values())
    return 0


def test_a_result_keeps_what_the_depth_clean_up_found_but_not_the_frame(manifold):
    frame = TabletopScene(load_object('mug')).view(rng=np.random.default_rng(0))
    cloud = frame.optical_cloud()
    with GraspPlanner(PlannerConfig(max_rounds=1), manifold=manifold) as planner:
        result = planner.plan(cloud, rng=np.random.default_rng(0))
        prepared, _ = planner.prepare(cloud)
    assert prepared.depth.cloud is not None  # the planner's own cache has the cleaned frame
    assert result.depth is not None and result.depth.cloud is None
    assert result.depth.noise is not None and result.depth.noise > 0
    assert 'depth noise' in result.depth.describe()
    assert array_bytes(result) < array_bytes(cloud) / 4
