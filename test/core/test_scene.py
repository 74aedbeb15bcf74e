"""Scene preparation on real frames of the virtual depth camera: a table, objects on it, holes
and noise; and the object-only clouds that must pass through untouched."""
import numpy as np
import pytest
from dataclasses import replace
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.geometry.mesh import make_box
from fingertip_grasp_ros.core.perception.scene import SceneConfig, prepare_scene
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.scanner import (
    DepthCamera, SensorHoles, VirtualDepthSensor, scan_object, view_direction)
from fingertip_grasp_ros.sim.tabletop import TabletopScene, table_mesh

UPRIGHT = np.eye(3)


def standing(mesh):
    """The pose that stands a z-up mesh on the table as it is (no physics needed for a box)."""
    return UPRIGHT, np.array([0.0, 0.0, -mesh.vertices[:, 2].min()])


def taken(scene, cloud):
    """Which points of ``cloud`` the scene's target holds."""
    chosen = np.zeros(len(cloud), dtype=bool)
    if scene.target is not None:
        rows = {tuple(p) for p in map(tuple, scene.target.pixels)}
        chosen = np.array([tuple(p) in rows for p in map(tuple, cloud.pixels)])
    return chosen


@pytest.fixture(scope='module')
def box_frame():
    box = load_object('milk_box')
    view = TabletopScene(box, pose=standing(box)).view(rng=np.random.default_rng(0))
    return view, view.optical_cloud()


def test_the_table_is_found_and_only_the_object_is_kept(box_frame):
    view, cloud = box_frame
    scene = prepare_scene(cloud)
    rotation, _ = view.camera_pose
    np.testing.assert_allclose(rotation @ scene.plane.normal, [0.0, 0.0, 1.0], atol=0.01)
    assert len(scene.objects) == 1 and scene.target_index == 0
    on_object = view.object_mask()[tuple(cloud.pixels.T)]
    chosen = taken(scene, cloud)
    # everything the camera saw of the box more than the clearance above the table, and no
    # table point
    assert chosen.sum() >= 0.95 * on_object.sum() and not np.any(chosen & ~on_object)
    assert scene.plane.points > 0.8 * np.count_nonzero(~on_object)
    assert scene.target.frame_id == cloud.frame_id and scene.target.viewpoint is not None
    assert 'support plane' in scene.describe() and '1 object above it' in scene.describe()


def test_the_same_frame_gives_the_same_table_to_the_last_bit():
    """open3d's RANSAC may return a slightly different model each call; the refined plane is
    the same, so the same cloud gives the same completion, units and grasp."""
    cloud = TabletopScene(load_object('bunny')).view(rng=np.random.default_rng(6)).optical_cloud()
    planes = {(prepare_scene(cloud).plane.normal.tobytes(), prepare_scene(cloud).plane.offset)
              for _ in range(6)}
    assert len(planes) == 1


@pytest.mark.parametrize('name', ['milk_box', 'spatula', 'bunny'])
def test_object_only_clouds_pass_through_unchanged(name):
    mesh = load_object(name)
    for cloud in (scan_object(mesh), scan_object(mesh, partial=True),
                  scan_object(mesh, partial=True, view=view_direction(0, 80))):
        scene = prepare_scene(cloud)
        assert scene.plane is None and scene.target is cloud
        assert scene.describe().startswith('no support plane')


def test_an_empty_table_says_there_is_no_object():
    sensor = VirtualDepthSensor(table_mesh(), DepthCamera(distance=0.6), holes=SensorHoles())
    cloud = sensor.view(view_direction(-51, 40), 0.001, np.random.default_rng(1)).cloud('table')
    scene = prepare_scene(cloud)
    assert scene.plane is not None and scene.target is None
    assert 'no object above the support plane' in scene.describe()


def test_a_tilted_table_is_still_the_support(box_frame):
    view, cloud = box_frame
    tilt = Rotation.from_euler('xy', [0.3, -0.2])
    tilted = replace(cloud, points=tilt.apply(cloud.points), view_axis=tilt.apply([0, 0, 1.0]))
    scene = prepare_scene(tilted)
    rotation, _ = view.camera_pose
    np.testing.assert_allclose(scene.plane.normal, tilt.apply(rotation.T @ [0, 0, 1.0]),
                               atol=0.01)
    assert len(scene.objects) == 1


def test_the_target_is_the_object_nearest_the_optical_axis_or_the_largest():
    small, large = make_box((0.05, 0.05, 0.1)), make_box((0.08, 0.08, 0.22))
    scene = TabletopScene(small, pose=standing(small), neighbours=[(large, (0.15, 0.12))])
    view = scene.view(rng=np.random.default_rng(2))
    cloud = view.optical_cloud()
    hits = view.view.hits[tuple(cloud.pixels.T)]
    nearest = prepare_scene(cloud)
    assert len(nearest.objects) == 2
    assert np.all(hits[taken(nearest, cloud)] == 0)      # the box the camera looks at
    assert len(nearest.obstacles) > 0                     # the other one is in the way
    largest = prepare_scene(cloud, SceneConfig(target='largest'))
    assert np.all(hits[taken(largest, cloud)] == 2)      # the big neighbour
    # a workspace box around the neighbour only (in the optical frame) leaves it alone
    neighbour = cloud.points[hits == 2]
    boxed = prepare_scene(cloud, SceneConfig(workspace_min=tuple(neighbour.min(axis=0) - 0.02),
                                             workspace_max=tuple(neighbour.max(axis=0) + 0.02)))
    assert len(boxed.objects) == 1 and np.all(hits[taken(boxed, cloud)] == 2)
    assert not any('workspace' in w for w in boxed.warnings)


def test_odd_objects_are_named_in_warnings():
    wide = make_box((0.45, 0.35, 0.1))
    view = TabletopScene(wide, pose=standing(wide)).view(rng=np.random.default_rng(3))
    scene = prepare_scene(view.optical_cloud())
    assert any('wider than the hand can span' in w for w in scene.warnings)
    assert any('image border' in w for w in scene.warnings)  # 45 cm at 0.6 m fills the frame
    box = make_box((0.07, 0.07, 0.2))
    near = TabletopScene(box, pose=standing(box), camera=DepthCamera(distance=0.25))
    close = prepare_scene(near.view(rng=np.random.default_rng(4)).optical_cloud())
    assert any('image border' in w for w in close.warnings)
    assert not any('wider' in w for w in close.warnings)


def test_two_objects_touching_are_one_object():
    first, second = make_box((0.06, 0.06, 0.12)), make_box((0.06, 0.06, 0.12))
    scene = TabletopScene(first, pose=standing(first), neighbours=[(second, (0.06, 0.0))])
    cloud = scene.view(rng=np.random.default_rng(5)).optical_cloud()
    found = prepare_scene(cloud)
    assert len(found.objects) == 1 and found.objects[0].extent[0] > 0.1
