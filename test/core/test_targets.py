"""Targets on real frames of the virtual depth camera: two objects on a table, each asked for
by a point, by its pixels' row-major indices and by an image region; a target beside both
names neither."""
import numpy as np
import pytest
from scipy.spatial import cKDTree

from fingertip_grasp_ros.core.geometry.cloud import PointCloud
from fingertip_grasp_ros.core.geometry.mesh import make_box
from fingertip_grasp_ros.core.geometry.pixel_grid import frame_stride, thin_frame
from fingertip_grasp_ros.core.perception.scene import prepare_scene
from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.core.perception.target import ObjectTarget
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.scanner import DepthCamera
from fingertip_grasp_ros.sim.tabletop import DEFAULT_DISTANCE, TabletopScene


def standing(mesh):
    return np.eye(3), np.array([0.0, 0.0, -mesh.vertices[:, 2].min()])


@pytest.fixture(scope='module')
def two_boxes():
    small, large = make_box((0.05, 0.05, 0.1)), make_box((0.08, 0.08, 0.22))
    view = TabletopScene(small, pose=standing(small),
                         neighbours=[(large, (0.15, 0.12))]).view(rng=np.random.default_rng(2))
    cloud = view.optical_cloud()
    return cloud, view.view.hits[tuple(cloud.pixels.T)]


def taken_hits(scene, cloud, hits):
    """The sensor's labels (0: the object, 2: the neighbour) of the target's points."""
    chosen = {tuple(p) for p in map(tuple, scene.target.pixels)}
    return np.unique(hits[[tuple(p) in chosen for p in map(tuple, cloud.pixels)]])


@pytest.mark.parametrize('label', [0, 2])
def test_a_point_on_either_object_gets_that_object(two_boxes, label):
    cloud, hits = two_boxes
    centre = cloud.points[hits == label].mean(axis=0)  # inside the box, off its surface
    scene = prepare_scene(cloud, target=ObjectTarget(point=tuple(centre)))
    assert len(scene.objects) == 2
    assert list(taken_hits(scene, cloud, hits)) == [label]


def test_the_second_object_by_its_row_major_indices_and_by_an_image_box(two_boxes):
    cloud, hits = two_boxes
    width = cloud.image_shape[1]
    pixels = cloud.pixels[hits == 2]
    indices = tuple(int(i) for i in pixels[:, 0] * width + pixels[:, 1])
    by_indices = prepare_scene(cloud, target=ObjectTarget(indices=indices[::7]))
    assert list(taken_hits(by_indices, cloud, hits)) == [2]
    (top, left), (bottom, right) = pixels.min(axis=0), pixels.max(axis=0)
    roi = (int(left), int(top), int(right - left + 1), int(bottom - top + 1))
    by_region = prepare_scene(cloud, target=ObjectTarget(roi=roi))
    assert list(taken_hits(by_region, cloud, hits)) == [2]


def test_indices_and_a_region_of_a_fine_frame_name_their_object_once_it_is_thinned():
    small, large = make_box((0.05, 0.05, 0.1)), make_box((0.08, 0.08, 0.22))
    view = TabletopScene(small, pose=standing(small), neighbours=[(large, (0.15, 0.12))],
                         camera=DepthCamera(width=1280, height=720, distance=DEFAULT_DISTANCE)
                         ).view(rng=np.random.default_rng(2))
    cloud = view.optical_cloud()
    hits = view.view.hits[tuple(cloud.pixels.T)]
    step, width = frame_stride(cloud), cloud.image_shape[1]
    assert step == 2
    thinned = thin_frame(cloud, step)
    thinned_hits = view.view.hits[tuple((thinned.pixels * step).T)]
    pixels = cloud.pixels[hits == 2]  # the frame as it came: what a request names
    indices = tuple(int(i) for i in pixels[:, 0] * width + pixels[:, 1])
    (top, left), (bottom, right) = pixels.min(axis=0), pixels.max(axis=0)
    roi = (int(left), int(top), int(right - left + 1), int(bottom - top + 1))
    for target in (ObjectTarget(indices=indices[::7]), ObjectTarget(roi=roi)):
        scene = prepare_scene(thinned, target=target.on_grid(step, width))
        assert list(taken_hits(scene, thinned, thinned_hits)) == [2]


def test_a_point_beside_every_object_names_none_and_says_how_far_the_nearest_is(two_boxes):
    cloud, hits = two_boxes
    table = cloud.points[hits == 1]
    far = table[np.argmax(np.linalg.norm(table - cloud.points[hits == 0].mean(axis=0), axis=1))]
    scene = prepare_scene(cloud, target=ObjectTarget(point=tuple(far)))
    assert scene.target is None and len(scene.objects) == 2
    assert 'names no object' in scene.target_note and ' m from it' in scene.target_note
    assert scene.target_note in scene.describe()


def test_a_region_of_table_only_names_no_object(two_boxes):
    cloud, hits = two_boxes
    table = np.flatnonzero(hits == 1)
    far = table[np.argmax(np.linalg.norm(cloud.points[table] - cloud.points[hits == 0].mean(
        axis=0), axis=1))]
    row, column = cloud.pixels[far]
    scene = prepare_scene(cloud, target=ObjectTarget(roi=(int(column), int(row), 1, 1)))
    assert scene.target is None and 'holds no point of an object' in scene.target_note


def test_bad_targets_are_refused():
    for bad in ({}, {'point': (0, 0, 0), 'roi': (0, 0, 1, 1)}, {'point': (0, 0)},
                {'indices': ()}, {'indices': (-1,)}, {'roi': (0, 0, 0, 5)},
                {'point': (0, 0, np.nan)}):
        with pytest.raises(ValueError):
            ObjectTarget(**bad)
    cloud = PointCloud(np.random.default_rng(0).normal(size=(200, 3)) * 0.03)
    with pytest.raises(ValueError, match='organised'):  # a region needs pixels
        prepare_scene(cloud, target=ObjectTarget(roi=(0, 0, 4, 4)))


@pytest.fixture(scope='module')
def mug_and_box():
    """One frame of the mug with the milk box 13 cm beside it; the box's and the mug's
    points."""
    mug, box = load_object('mug'), load_object('milk_box')
    view = TabletopScene(mug, neighbours=[(box, (0.0, 0.13))]).view(
        rng=np.random.default_rng(4))
    cloud = view.optical_cloud()
    hits = view.view.hits[tuple(cloud.pixels.T)]
    return cloud, cloud.points[hits == 2], cloud.points[hits == 0]


def test_a_plan_asked_for_the_second_object_grasps_the_second_object(manifold, mug_and_box):
    """Over two seeds: every grasp found touches the milk box the point names (each contact
    nearer the box than the mug in the middle of the picture; a contact on the box's unseen
    side lies centimetres from its seen points), and at least one is found."""
    cloud, box, mug = mug_and_box
    tree, mug_tree = cKDTree(box), cKDTree(mug)
    target = ObjectTarget(point=tuple(box.mean(axis=0)))
    found = []
    for seed in (0, 1):
        with GraspPlanner(PlannerConfig(fingertip_radius=0.026, max_rounds=30, time_budget=60),
                          manifold=manifold) as planner:
            result = planner.plan(cloud, seed=seed, target=target)
        assert len(result.scene.objects) == 2
        taken = result.scene.objects[result.scene.target_index]
        assert tree.query(taken.centroid)[0] < 0.05
        for grasp in result.grasps:
            on_box, on_mug = tree.query(grasp.contacts)[0], mug_tree.query(grasp.contacts)[0]
            assert np.all(on_box < on_mug) and np.all(on_box < 0.1), (on_box, on_mug)
        found.append(result.success or result.reason)
    assert found.count(True) >= 1, found  # at least one seed plans a grasp of the box


def test_a_plan_asked_for_nothing_answers_no_object(manifold, mug_and_box):
    cloud = mug_and_box[0]
    beside = tuple(cloud.points[np.argmax(cloud.points[:, 0])])  # the picture's edge: table
    with GraspPlanner(PlannerConfig(max_rounds=2), manifold=manifold) as planner:
        result = planner.plan(cloud, seed=0, target=ObjectTarget(point=beside))
    assert not result.success and result.reason.startswith('no object: ')
    assert 'nearest of the 2 found' in result.reason and ' m from it' in result.reason
