"""The pictures: each is a PNG of the asked size that shows something."""
import numpy as np
from PIL import Image

from fingertip_grasp_ros.core.space.fingertip_space import build_fingertip_space
from fingertip_grasp_ros.core.space.hierarchy import build_hierarchy
from fingertip_grasp_ros.core.geometry.mesh import make_box
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.scanner import scan_object
from fingertip_grasp_ros.tools.render import render_fingertip_space, render_grasp, render_trace


def test_a_grasp_picture_shows_the_object_and_the_hand(tmp_path, manifold):
    from fingertip_grasp_ros.core.planner import GraspPlanner
    from fingertip_grasp_ros.core.planner_config import PlannerConfig
    mesh = load_object('milk_box')
    with GraspPlanner(PlannerConfig(fingertip_radius=0.026), manifold=manifold) as planner:
        result = planner.plan(scan_object(mesh), rng=np.random.default_rng(3))
    assert result.success, result.reason
    path = tmp_path / 'grasp.png'
    render_grasp(mesh, result.grasp, str(path), title='milk box', size=(160, 120))
    picture = np.asarray(Image.open(path).convert('RGB'))
    assert picture.shape == (120 + 24, 2 * 160, 3)
    view = picture[24:].reshape(-1, 3).astype(int)
    # the object's colour (0.85, 0.7, 0.45) under shading, and the grey hand, are both there
    warm = np.sum((view[:, 0] > view[:, 2] + 40) & (view[:, 0] > 80))
    grey = np.sum((np.ptp(view, axis=1) < 12) & (view[:, 0] < 140))
    assert warm > 200 and grey > 200


def test_fingertip_space_and_trace_pictures_are_written(tmp_path):
    cloud = scan_object(make_box((0.07, 0.07, 0.2)))
    hierarchy = build_hierarchy(build_fingertip_space(cloud, 'r2'))
    space = tmp_path / 'space.png'
    render_fingertip_space(cloud, hierarchy, str(space), title='box')
    trace = tmp_path / 'trace.png'
    rng = np.random.default_rng(0)
    render_trace([(level, *rng.normal(size=3)) for level in (2, 1, 0) for _ in range(10)],
                 str(trace), title='trace')
    for path in (space, trace):
        picture = np.asarray(Image.open(path).convert('RGB'))
        assert picture.shape[0] > 100 and picture.shape[1] > 100
        assert len(np.unique(picture.reshape(-1, 3), axis=0)) > 10  # not a blank canvas
