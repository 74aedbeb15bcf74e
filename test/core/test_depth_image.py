"""The depth clean-up on real frames of the virtual sensor (a mug standing on a table, 640 x 480,
its holes and shadows): the noise it measures, the flying pixels it drops, and that smoothing
keeps points, and the fingertip units made of them, on the true surface."""
import numpy as np
import pytest

from fingertip_grasp_ros.core.geometry.cloud import PointCloud
from fingertip_grasp_ros.core.geometry.depth_image import (
    DepthCleanupConfig, clean_depth, estimate_depth_noise, RangeImage)
from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.scanner import FlyingPixels, SensorHoles
from fingertip_grasp_ros.sim.tabletop import TabletopScene


@pytest.fixture(scope='module')
def mug():
    return TabletopScene(load_object('mug'))


def distance_to(meshes, points):
    """Distance (m) of world points (n, 3) to the nearest of ``meshes``' surfaces, (n,)."""
    import open3d as o3d
    scene = o3d.t.geometry.RaycastingScene()
    for mesh in meshes:
        scene.add_triangles(o3d.core.Tensor(mesh.vertices.astype(np.float32)),
                            o3d.core.Tensor(mesh.triangles.astype(np.uint32)))
    return scene.compute_distance(o3d.core.Tensor(points.astype(np.float32))).numpy()


@pytest.mark.parametrize('noise', [0.001, 0.003, 0.005])
def test_the_measured_noise_is_the_frames_own(mug, noise):
    cloud = mug.view(noise_std=noise, rng=np.random.default_rng(3)).optical_cloud()
    measured = estimate_depth_noise(RangeImage.of(cloud).ranges)
    assert measured == pytest.approx(noise, rel=0.15)


def test_smoothing_moves_points_towards_the_true_surface_not_off_it(mug):
    frame = mug.view(noise_std=0.003, rng=np.random.default_rng(4))
    cloud = frame.optical_cloud()
    cleaned = clean_depth(cloud, DepthCleanupConfig(flying_pixel_support=0))
    assert cleaned.smoothing_px > 0 and len(cleaned.cloud) == len(cloud)
    before = distance_to([mug.mesh, mug.table], frame.to_world(cloud.points))
    after = distance_to([mug.mesh, mug.table], frame.to_world(cleaned.cloud.points))
    assert np.median(after) < np.median(before) / 3
    # each point stays on its own pixel's ray
    np.testing.assert_array_equal(cleaned.cloud.pixels, cloud.pixels)
    cosine = np.einsum('ij,ij->i', cloud.points, cleaned.cloud.points) / (
        np.linalg.norm(cloud.points, axis=1) * np.linalg.norm(cleaned.cloud.points, axis=1))
    assert np.all(cosine > 1 - 1e-9)


def test_a_3_mm_frame_has_fingertip_units_on_the_object_on_its_true_surface(mug, manifold):
    frame = mug.view(noise_std=0.003, rng=np.random.default_rng(5))
    with GraspPlanner(PlannerConfig(), manifold=manifold) as planner:
        prepared, _ = planner.prepare(frame.optical_cloud())
    space = prepared.hierarchy.space
    observed = space.positions[space.observed]
    assert len(observed) >= 100
    distance = distance_to([mug.mesh], frame.to_world(observed))
    # the raw frame's points lie 3 mm (one sigma) off; the units within a third of that
    assert np.percentile(distance, 90) < 0.001
    with GraspPlanner(PlannerConfig(depth_smoothing='none', flying_pixel_support=0),
                      manifold=manifold) as planner:
        raw, _ = planner.prepare(frame.optical_cloud())
    assert raw.hierarchy is None or len(raw.hierarchy.space) < len(space) / 5


def test_flying_pixels_lie_between_the_surfaces_at_depth_edges(mug):
    # the same scene seen by a sensor that loses no pixel, to find the depth edges
    whole = TabletopScene(load_object('mug'), holes=SensorHoles(0.0, 90.0, 1e9),
                          pose=mug.object_pose)
    clean = whole.view(noise_std=0.0, rng=np.random.default_rng(6))
    frame = mug.view(noise_std=0.0, rng=np.random.default_rng(6),
                     flying_pixels=FlyingPixels(share=0.5))
    flying = frame.view.flying & frame.view.valid
    assert flying.sum() > 200
    off = distance_to([mug.mesh, mug.table], frame.view.points[flying])
    assert np.median(off) > 0.005  # between the surfaces, not on one
    # only at the object's silhouette: each flying pixel is next to a depth edge of the
    # noise-free frame
    depth = np.linalg.norm(clean.view.points - clean.view.camera_position, axis=-1)
    rows, columns = np.nonzero(flying)
    window = np.stack([depth[np.clip(rows + dr, 0, depth.shape[0] - 1),
                             np.clip(columns + dc, 0, depth.shape[1] - 1)]
                       for dr in (-1, 0, 1) for dc in (-1, 0, 1)], axis=1)
    spread = np.nanmax(window, axis=1) - np.nanmin(window, axis=1)
    assert np.mean(spread > 0.02) > 0.95


@pytest.mark.parametrize('noise', [0.001, 0.005])
def test_the_clean_up_drops_flying_pixels_and_keeps_the_surfaces(mug, noise):
    frame = mug.view(noise_std=noise, rng=np.random.default_rng(7),
                     flying_pixels=FlyingPixels(share=1.0))
    cloud = frame.optical_cloud()
    cleaned = clean_depth(cloud)
    was_flying = frame.view.flying[cloud.pixels[:, 0], cloud.pixels[:, 1]]
    distance = distance_to([mug.mesh, mug.table], frame.to_world(cloud.points))
    # flying pixels further off any surface than the noise explains
    far = was_flying & (distance > 5 * noise + 0.01)
    assert far.sum() > 30
    kept = np.zeros(len(cloud), dtype=bool)
    index = {tuple(p): i for i, p in enumerate(cloud.pixels)}
    kept[[index[tuple(p)] for p in cleaned.cloud.pixels]] = True
    assert kept[far].mean() < 0.1
    assert kept[~was_flying].mean() > 0.98


def test_a_cloud_that_is_no_organised_frame_is_left_as_it_is(rng):
    cloud = PointCloud(rng.normal(size=(500, 3)) * 0.05, viewpoint=np.zeros(3))
    cleaned = clean_depth(cloud)
    assert cleaned.cloud is cloud and cleaned.noise is None
    assert 'not a full-resolution organised frame' in cleaned.describe()


def test_a_frame_thinned_below_its_pixels_is_left_as_it_is(mug):
    from fingertip_grasp_ros.core.geometry.cloud import voxel_downsample
    frame = mug.view(noise_std=0.002, rng=np.random.default_rng(9)).optical_cloud()
    thinned = voxel_downsample(frame, 0.003)
    assert thinned.pixels is not None
    assert clean_depth(thinned).cloud is thinned
    assert clean_depth(frame).noise == pytest.approx(0.002, rel=0.15)


def test_the_clean_up_can_be_turned_off(mug):
    cloud = mug.view(noise_std=0.003, rng=np.random.default_rng(8)).optical_cloud()
    cleaned = clean_depth(cloud, DepthCleanupConfig(depth_smoothing='none',
                                                    flying_pixel_support=0))
    assert cleaned.cloud is cloud and cleaned.noise == pytest.approx(0.003, rel=0.15)
    with pytest.raises(ValueError, match='residual_noise'):
        DepthCleanupConfig(residual_noise=0.0)
