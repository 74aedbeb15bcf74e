"""A segmented view (only the object's pixels of a tabletop frame, camera frame, no table): the
support is inferred under it along up, given or estimated, and it is completed on that support
as a frame with its table is."""
from dataclasses import replace

import numpy as np
import pytest

from fingertip_grasp_ros.core.geometry.cloud import PointCloud
from fingertip_grasp_ros.core.perception.support import estimate_up
from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.tabletop import DEFAULT_AZIMUTH_DEG, TabletopScene


@pytest.fixture(scope='module')
def scenes():
    return {name: TabletopScene(load_object(name)) for name in ('mug', 'milk_box')}


def angle_deg(a, b) -> float:
    return float(np.degrees(np.arccos(np.clip(np.dot(a, b), -1.0, 1.0))))


@pytest.mark.parametrize('name', ['mug', 'milk_box'])
@pytest.mark.parametrize('tilt', [20.0, 35.0, 50.0])
def test_estimated_up_is_within_10_degrees_for_a_camera_tilted_down(scenes, name, tilt):
    frame = scenes[name].view(DEFAULT_AZIMUTH_DEG + 30.0, tilt,
                              rng=np.random.default_rng(int(tilt)))
    estimate = estimate_up(frame.segmented_cloud().points)
    assert estimate.source == 'estimated' and 'not rolled' in estimate.note
    assert angle_deg(estimate.direction, frame.up_optical) < 10.0


def true_distance(scene, points) -> np.ndarray:
    import open3d as o3d
    raycast = o3d.t.geometry.RaycastingScene()
    raycast.add_triangles(o3d.core.Tensor(scene.mesh.vertices.astype(np.float32)),
                          o3d.core.Tensor(scene.mesh.triangles.astype(np.uint32)))
    return raycast.compute_distance(o3d.core.Tensor(points.astype(np.float32))).numpy()


@pytest.mark.parametrize('given', [True, False])
def test_a_segmented_view_is_completed_on_the_true_meshs_side(scenes, given):
    scene = scenes['milk_box']
    frame = scene.view(rng=np.random.default_rng(3))
    cloud = frame.segmented_cloud()
    assert len(cloud) < 0.2 * len(frame.optical_cloud())  # the table is gone
    if given:
        cloud = replace(cloud, up=frame.up_optical)
    with GraspPlanner(PlannerConfig()) as planner:
        prepared, _ = planner.prepare(cloud)
    plane, up = prepared.scene.plane, prepared.scene.up
    assert plane is not None and plane.inferred
    assert up.source == ('given' if given else 'estimated')
    assert 'support under the object' in prepared.scene.describe()
    # the inferred support is the true table top (z = 0 in the world), within a few mm
    table = frame.to_world(np.zeros((1, 3)))  # the camera, in the world
    camera_height = float(table[0, 2])
    assert abs(plane.height(np.zeros(3)) - camera_height) < 0.01
    completion = prepared.completion
    assert completion.method == 'mirror', completion.describe()
    inferred = prepared.cloud.points[~prepared.cloud.observed_mask]
    assert len(inferred) > 0.2 * len(prepared.cloud)
    world = frame.to_world(inferred)
    assert np.median(true_distance(scene, world)) < 0.01
    # on the far side: farther from the camera than the seen points, on average
    seen = prepared.cloud.points[prepared.cloud.observed_mask]
    assert np.mean(np.linalg.norm(inferred, axis=1)) > np.mean(np.linalg.norm(seen, axis=1))


def test_without_up_outside_the_camera_frame_completion_says_how_to_have_it(scenes):
    frame = scenes['mug'].view(rng=np.random.default_rng(4))
    cloud = frame.segmented_cloud()
    moved = cloud.transformed(*frame.camera_pose, frame_id='table')
    with GraspPlanner(PlannerConfig()) as planner:
        prepared, _ = planner.prepare(moved)
        assert prepared.scene.plane is None and prepared.completion.method == 'none'
        assert '--up' in prepared.completion.describe()
        # with up given in that frame, the same view is completed
        prepared, _ = planner.prepare(replace(moved, up=(0.0, 0.0, 1.0)))
    assert prepared.scene.plane.inferred and prepared.completion.method == 'mirror'


def test_up_is_validated_and_turns_with_the_cloud():
    with pytest.raises(ValueError, match='up must be'):
        PointCloud(np.random.default_rng(0).random((10, 3)), up=(0.0, 0.0, 0.0))
    cloud = PointCloud(np.random.default_rng(0).random((10, 3)), up=(0.0, 0.0, 2.0))
    np.testing.assert_allclose(cloud.up, [0, 0, 1])
    turn = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
    np.testing.assert_allclose(cloud.transformed(turn, np.zeros(3), frame_id='a').up,
                               [0, -1, 0], atol=1e-12)
