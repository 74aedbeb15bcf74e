"""The shadow hypothesis: completion without a mirror plane, bounded by the camera's free
space. Its hidden part lies behind what was seen and above the support, near the true
surface; it is kept beside the mirror's, and grasps are checked under both."""
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial import cKDTree

from fingertip_grasp_ros.core.perception.shadow_completion import complete_by_shadow
from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.tabletop import TabletopScene


def true_distance(scene, points) -> np.ndarray:
    import open3d as o3d
    raycast = o3d.t.geometry.RaycastingScene()
    raycast.add_triangles(o3d.core.Tensor(scene.mesh.vertices.astype(np.float32)),
                          o3d.core.Tensor(scene.mesh.triangles.astype(np.uint32)))
    return raycast.compute_distance(o3d.core.Tensor(points.astype(np.float32))).numpy()


@pytest.mark.parametrize('name', ['bunny', 'mug'])
def test_the_shadow_hypothesis_lies_behind_the_view_on_the_support_near_the_truth(name):
    scene = TabletopScene(load_object(name))
    frame = scene.view(rng=np.random.default_rng(5))
    cloud = replace(frame.segmented_cloud(), up=frame.up_optical)
    with GraspPlanner(PlannerConfig()) as planner:
        prepared, _ = planner.prepare(cloud)
    seen_part = prepared.cloud.subset(prepared.cloud.observed_mask)
    hypothesis = complete_by_shadow(seen_part, prepared.scene.plane, np.zeros(3))
    assert hypothesis.kind == 'shadow' and hypothesis.depth > 0.03
    shadow = hypothesis.cloud
    inferred = shadow.points[~shadow.observed_mask]
    seen = shadow.points[shadow.observed_mask]
    assert len(inferred) > 0.2 * len(seen)
    assert np.all(prepared.scene.plane.height(inferred) > -1e-3)  # never below the support
    # behind what was seen: along the ray of a seen point, never nearer the camera than it
    directions = seen / np.linalg.norm(seen, axis=1, keepdims=True)
    gap, nearest = cKDTree(directions).query(inferred / np.linalg.norm(
        inferred, axis=1, keepdims=True))
    on_a_seen_ray = gap < 0.002  # about two pixels
    nearer = np.linalg.norm(inferred, axis=1) < np.linalg.norm(seen[nearest], axis=1) - 0.006
    assert np.count_nonzero(on_a_seen_ray) > 0.5 * len(inferred)
    assert np.mean(nearer[on_a_seen_ray]) < 0.02
    assert np.median(true_distance(scene, frame.to_world(inferred))) < 0.01


def test_a_tiny_view_has_no_shadow_or_a_valid_one(rng):
    from fingertip_grasp_ros.core.geometry.cloud import PointCloud
    from fingertip_grasp_ros.core.perception.scene import SupportPlane
    points = rng.random((40, 3)) * [0.02, 0.004, 0.004] + [0, 0, 0.5]
    normals = np.tile([0.0, 0, -1], (40, 1))
    plane = SupportPlane(np.array([0.0, -1, 0]), 0.51, 0, inferred=True)
    hypothesis = complete_by_shadow(PointCloud(points, normals), plane, np.zeros(3))
    assert hypothesis is None or np.all(np.isfinite(hypothesis.cloud.points))
