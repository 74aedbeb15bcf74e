"""Completion by symmetry on one tabletop frame, judged against the true mesh."""
import numpy as np
import pytest
from scipy.spatial import cKDTree

from fingertip_grasp_ros.core.geometry.mesh import sample_surface
from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.tabletop import TabletopScene


@pytest.mark.parametrize('name', ['milk_box', 'mug'])
def test_the_hidden_side_is_completed_on_the_true_surface(manifold, name):
    scene = TabletopScene(load_object(name))
    frame = scene.view(rng=np.random.default_rng(0))
    with GraspPlanner(PlannerConfig(), manifold=manifold) as planner:
        prepared, _ = planner.prepare(frame.optical_cloud())
    completion = prepared.completion
    assert completion.method == 'mirror' and completion.hypotheses
    rotation, origin = frame.camera_pose
    cloud = completion.cloud
    inferred = cloud.points[~cloud.observed_mask] @ rotation.T + origin  # table frame
    truth, _ = sample_surface(scene.mesh, 40000, np.random.default_rng(1))
    gap, _ = cKDTree(truth).query(inferred)
    assert len(inferred) > 0.3 * len(cloud)
    assert np.median(gap) < 0.006, np.median(gap)
    # and it covers the side facing away from the camera, which the frame does not show
    away = truth[(truth - truth.mean(axis=0)) @ (origin - truth.mean(axis=0)) < 0]
    covered, _ = cKDTree(inferred).query(away)
    assert np.mean(covered < 0.01) > 0.5, np.mean(covered < 0.01)

