"""An organised view thinned on its pixel grid: a finer camera gives the object no more points
than the checks need, a 640 x 480 view is left as it is, and the visibility map of the part
around the object is the whole frame's."""
import numpy as np
import pytest

from fingertip_grasp_ros.core.geometry.cloud import PointCloud, estimate_normals, voxel_downsample
from fingertip_grasp_ros.core.geometry.depth_image import clean_depth
from fingertip_grasp_ros.core.geometry.pixel_grid import (
    GRID_SPACING, around_window, frame_stride, grid_stride, pixel_spacing, thin_frame,
    thin_on_grid)
from fingertip_grasp_ros.core.perception.completion import VisibilityMap
from fingertip_grasp_ros.core.perception.one_view import view_evidence
from fingertip_grasp_ros.core.perception.scene import SceneConfig
from fingertip_grasp_ros.core.perception.support import prepare_supported_scene
from fingertip_grasp_ros.core.planner_preparation import WORKING_VOXEL
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.scanner import DepthCamera
from fingertip_grasp_ros.sim.tabletop import DEFAULT_DISTANCE, TabletopScene


def frame_and_scene(width, height):
    camera = DepthCamera(width=width, height=height, distance=DEFAULT_DISTANCE)
    view = TabletopScene(load_object('milk_box'), camera=camera).view(
        rng=np.random.default_rng(0))
    cloud = view.optical_cloud()
    return cloud, prepare_supported_scene(cloud, SceneConfig())


@pytest.fixture(scope='module')
def views():
    return {size: frame_and_scene(*size) for size in ((640, 480), (1280, 720))}


def test_a_640_by_480_view_of_an_object_on_the_table_is_not_thinned(views):
    cloud, scene = views[(640, 480)]
    assert scene.target.pixels is not None
    assert grid_stride(scene.target) == 1
    assert thin_on_grid(scene.target, 1) is scene.target


def test_a_1280_by_720_view_is_thinned_to_about_the_640_by_480_spacing(views):
    coarse = views[(640, 480)][1].target
    fine = views[(1280, 720)][1].target
    stride = grid_stride(fine)
    assert stride == 2
    thinned = thin_on_grid(fine, stride)
    assert len(thinned) < len(fine) / 3
    # Across the rays, at the object: the 640 x 480 spacing, about GRID_SPACING.
    assert stride * pixel_spacing(fine) == pytest.approx(pixel_spacing(coarse), rel=0.2)
    assert pixel_spacing(coarse) == pytest.approx(GRID_SPACING, rel=0.3)
    # What the planner works on: the object at its working voxel, about as many points.
    counts = [len(voxel_downsample(target, WORKING_VOXEL)) for target in (coarse, thinned)]
    assert counts[1] == pytest.approx(counts[0], rel=0.25)


def test_a_1280_by_720_frame_is_taken_as_a_640_by_360_one_and_cleaned_as_such(views):
    assert frame_stride(views[(640, 480)][0]) == 1
    assert thin_frame(views[(640, 480)][0], 1) is views[(640, 480)][0]
    cloud = views[(1280, 720)][0]
    step = frame_stride(cloud)
    assert step == 2
    thinned = thin_frame(cloud, step)
    assert thinned.image_shape == (360, 640)
    assert len(thinned) == pytest.approx(len(cloud) / 4, rel=0.05)
    # each point kept is the frame's point of its pixel, twice as far along both axes
    index = {tuple(p): k for k, p in enumerate(cloud.pixels)}
    rows = [index[tuple(p)] for p in thinned.pixels[::500] * 2]
    np.testing.assert_array_equal(cloud.points[rows], thinned.points[::500])
    # a camera's frame still: its clean-up measures the same noise (1 mm) and runs
    full, coarse = clean_depth(cloud), clean_depth(thinned)
    assert coarse.noise == pytest.approx(full.noise, rel=0.3)
    assert coarse.smoothing_px > 0


def test_the_visibility_map_of_the_window_around_the_object_is_the_whole_frames(views):
    cloud, scene = views[(640, 480)]
    working = estimate_normals(voxel_downsample(scene.target, WORKING_VOXEL), radius=0.01)
    window = around_window(cloud, working)
    assert len(window) < 0.9 * len(cloud)  # the table far from the object left out
    whole = view_evidence(cloud, scene, working.points, 0.005)
    part = view_evidence(window, scene, working.points, 0.005)
    probes = working.points + np.random.default_rng(1).normal(0.0, 0.02, working.points.shape)
    np.testing.assert_array_equal(whole.contradicts(probes, 0.005),
                                  part.contradicts(probes, 0.005))
    assert np.any(whole.contradicts(probes, 0.005))


def test_a_cloud_without_pixels_is_left_as_it_is_and_a_bad_stride_is_refused():
    cloud = PointCloud(np.random.default_rng(0).normal(size=(50, 3)))
    assert grid_stride(cloud) == 1
    assert thin_on_grid(cloud, 3) is cloud
    with pytest.raises(ValueError, match='stride'):
        thin_on_grid(cloud, 0)
    with pytest.raises(ValueError, match='spacing'):
        grid_stride(cloud, 0.0)


def test_a_visibility_map_with_points_added_is_the_map_of_them_all(views):
    cloud, scene = views[(640, 480)]
    around = scene.target.points
    rng = np.random.default_rng(3)
    extra = around + rng.normal(0.0, 0.03, around.shape)
    whole = VisibilityMap(np.vstack([cloud.points, extra]), cloud.viewpoint, cloud.view_axis,
                          around=around)
    added = VisibilityMap(cloud.points, cloud.viewpoint, cloud.view_axis,
                          around=around).with_points(extra)
    probes = around + rng.normal(0.0, 0.02, around.shape)
    np.testing.assert_array_equal(whole.contradicts(probes, 0.005),
                                  added.contradicts(probes, 0.005))
    assert np.any(whole.contradicts(probes, 0.005))
