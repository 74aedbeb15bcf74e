"""What the camera saw, as the completion reads it: a point in front of the observed surface,
or where the camera has no reading, contradicts the view; one on it or behind it does not."""
import numpy as np
import pytest

from fingertip_grasp_ros.core.perception.completion import VisibilityMap
from fingertip_grasp_ros.core.perception.scene import SceneConfig
from fingertip_grasp_ros.core.perception.support import prepare_supported_scene
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.tabletop import TabletopScene

TOLERANCE = 0.005


@pytest.fixture(scope='module')
def frame():
    cloud = TabletopScene(load_object('mug')).view(rng=np.random.default_rng(0)).optical_cloud()
    return cloud, prepare_supported_scene(cloud, SceneConfig()).target.points


def along_rays(points, viewpoint, change):
    """``points`` (n, 3) moved along their rays from ``viewpoint`` by ``change`` (n,) m."""
    rays = points - viewpoint
    ranges = np.linalg.norm(rays, axis=1)
    return viewpoint + rays * ((ranges + change) / ranges)[:, None]


@pytest.mark.parametrize('window', [False, True])
def test_points_in_front_of_what_was_seen_contradict_it_and_points_behind_do_not(frame,
                                                                                  window):
    cloud, target = frame
    around = target if window else None
    seen = VisibilityMap(cloud.points, cloud.viewpoint, cloud.view_axis, around=around)
    # Not the frame's outermost pixels: the map's first bin starts at the outermost ray, and
    # a point moved along it can round out of the map.
    rows, columns = cloud.pixels.T
    inner = ((rows > rows.min()) & (rows < rows.max()) & (columns > columns.min())
             & (columns < columns.max()))
    probes = target if window else cloud.points[inner][::7]
    ranges = np.linalg.norm(probes - cloud.viewpoint, axis=1)
    # Halfway to the camera: in front of everything seen along that ray.
    assert np.all(seen.contradicts(along_rays(probes, cloud.viewpoint, -ranges / 2), TOLERANCE))
    # Behind a seen point, or on it: every pixel's depth is its nearest point's.
    for change in (0.0, 2 * TOLERANCE):
        assert not np.any(seen.contradicts(along_rays(probes, cloud.viewpoint, change),
                                           TOLERANCE))
    if window:
        # Beside the window the map has no reading: nothing seen in front, so seen there.
        aside = target + 3 * np.ptp(target, axis=0) * [1.0, 0.0, 0.0]
        assert np.all(seen.contradicts(aside, TOLERANCE))


def test_a_hole_closed_in_by_readings_hides_what_is_behind_it_but_past_an_outline_is_seen():
    # A plate 0.5 m in front of the camera, seen on a 1 mm grid, with a 3 mm hole in it and
    # nothing read beside its right edge, as in a segmented view; a second patch well to the
    # right keeps that empty strip inside the map.
    grid = np.arange(-0.05, 0.05 + 1e-9, 0.001)
    x, y = np.meshgrid(grid, grid)
    plate = np.column_stack([x.ravel(), y.ravel(), np.full(x.size, 0.5)])
    in_hole = np.all(np.abs(plate[:, :2]) < 0.0015, axis=1)
    patch = plate[np.all(np.abs(plate[:, :2]) < 0.01, axis=1)] + [0.1, 0.0, 0.0]
    seen = VisibilityMap(np.vstack([plate[~in_hole], patch]), np.zeros(3),
                         np.array([0.0, 0.0, 1.0]))
    assert not seen.contradicts(np.array([[0.0, 0.0, 0.6]]), TOLERANCE)[0]
    # Two bins (about 4 mm at the plate) past its edge, behind its depth: nothing hid it, so
    # the camera would have seen it there.
    past_edge = np.array([[0.054, 0.0, 0.5]]) * 1.2
    assert seen.contradicts(past_edge, TOLERANCE)[0]
