"""View fusion: two frames of an object on a table, in the table's frame, become one cloud the
planner finds the table and the whole front and back of the object in."""
import numpy as np
import pytest

from fingertip_grasp_ros.core.perception.fusion import fuse_views
from fingertip_grasp_ros.core.perception.scene import prepare_scene
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.tabletop import DEFAULT_AZIMUTH_DEG, TabletopScene


@pytest.fixture(scope='module')
def box_views():
    scene = TabletopScene(load_object('milk_box'))
    frames = [scene.view(DEFAULT_AZIMUTH_DEG + turn, rng=np.random.default_rng(turn))
              for turn in (0, 180)]
    return scene, [f.view.cloud('table') for f in frames]


def test_two_opposite_views_fuse_into_the_whole_box(box_views):
    scene, views = box_views
    clouds = [type(v)(v.points, viewpoint=v.viewpoint, frame_id=v.frame_id) for v in views]
    fused = fuse_views(clouds)
    assert fused.viewpoint is None and fused.has_normals and fused.frame_id == 'table'
    found = prepare_scene(fused)
    np.testing.assert_allclose(found.plane.normal, [0, 0, 1.0], atol=0.01)
    box = found.target
    # the box's four sides, seen from two opposite corners: its footprint is the whole box
    assert np.allclose(np.ptp(box.points[:, :2], axis=0), [0.07, 0.07], atol=0.006)
    # normals point out of the box on every side (away from its axis)
    outward = np.einsum('ij,ij->i', box.normals[:, :2], box.points[:, :2]
                        - box.points[:, :2].mean(axis=0))
    sides = np.abs(box.normals[:, 2]) < 0.5
    assert np.mean(outward[sides] > 0) > 0.97


def test_views_in_different_frames_or_without_viewpoints_are_refused(box_views):
    _, views = box_views
    moved = type(views[1])(views[1].points, viewpoint=views[1].viewpoint, frame_id='base')
    with pytest.raises(ValueError, match='different frames'):
        fuse_views([views[0], moved])
    bare = type(views[1])(views[1].points, frame_id='table')
    with pytest.raises(ValueError, match='neither normals nor a viewpoint'):
        fuse_views([views[0], bare])
    with pytest.raises(ValueError, match='no views'):
        fuse_views([])
