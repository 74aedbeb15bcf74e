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



def test_a_lone_low_point_under_an_object_still_closes_it_on_the_support():
    # A box's walls from 2 cm up, and one stray point (a noise spike) 1.5 cm below them: the
    # lowest band is that point alone, under a centimetre across, and it is extended to the
    # support as it is instead of failing as a cloud too small to use.
    from fingertip_grasp_ros.core.perception.completion import close_on_support
    from fingertip_grasp_ros.core.perception.scene import SupportPlane
    rng = np.random.default_rng(0)
    walls = rng.uniform([0.0, 0.0, 0.035], [0.06, 0.06, 0.1], (400, 3))
    walls[:, 0] = np.where(rng.random(400) < 0.5, 0.0, 0.06)
    normals = np.zeros_like(walls)
    normals[:, 0] = np.where(walls[:, 0] > 0.03, 1.0, -1.0)
    points = np.vstack([walls, [[0.0, 0.03, 0.02]]])
    normals = np.vstack([normals, [[-1.0, 0.0, 0.0]]])
    plane = SupportPlane(np.array([0.0, 0.0, 1.0]), 0.0, 1000)
    closing, closing_normals = close_on_support(points, normals, plane, 0.004)
    assert closing.shape == closing_normals.shape and len(closing) > 0
    sides = closing[closing[:, 2] > 1e-6]
    # the stray point's column, down to the support, with the point's own normal
    assert len(sides) > 0 and np.allclose(sides[:, :2], [0.0, 0.03])
    assert sides[:, 2].min() < 0.005 and sides[:, 2].max() < 0.02
