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
