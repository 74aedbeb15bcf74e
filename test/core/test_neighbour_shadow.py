"""The objects beside the target, on real clutter frames of the virtual depth camera: the
space behind a neighbour's seen surface (from its true mesh) is in its shadow volume and
enclosed by the obstacles the planner keeps the hand off, free space in front of it is not;
bad input is refused."""
import numpy as np
import pytest
from scipy.spatial import cKDTree

from fingertip_grasp_ros.core.geometry.mesh import sample_surface
from fingertip_grasp_ros.core.perception.neighbour_shadow import neighbour_shadows
from fingertip_grasp_ros.core.perception.scene import prepare_scene
from fingertip_grasp_ros.core.perception.target import ObjectTarget
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.core.planner_preparation import PreparationSettings, prepare_cloud
from fingertip_grasp_ros.sim.clutter import ClutterScene, clutter_layout

#: The prism is asked for; the milk box and the bunny stand 3.1 and 3.6 cm from it.
NAMES = ('prism', 'milk_box', 'bunny')


@pytest.fixture(scope='module')
def close_frame():
    layout = clutter_layout(list(NAMES), np.random.default_rng(4), max_gap=0.04)
    view = ClutterScene(layout).view(rng=np.random.default_rng(1))
    target = ObjectTarget(point=tuple(view.object_points(0).mean(axis=0)))
    return layout, view, target


def behind_seen_surface(layout, view, index):
    """Points of object ``index``'s true mesh (the camera's frame) that the camera does not
    see, on the rays through its own seen points: its hidden side behind its seen surface."""
    seen = view.object_points(index)
    true = view.to_optical(sample_surface(layout.objects[index].mesh, 20000,
                                          np.random.default_rng(0))[0])
    hidden = true[cKDTree(seen).query(true)[0] > 0.01]
    rays = seen / np.linalg.norm(seen, axis=1, keepdims=True)
    along = hidden / np.linalg.norm(hidden, axis=1, keepdims=True)
    on_seen_rays = cKDTree(rays).query(along)[0] < 0.002 / np.linalg.norm(seen, axis=1).min()
    assert np.count_nonzero(on_seen_rays) > 1000, layout.objects[index].name
    return hidden[on_seen_rays]


def shadows_of(view, target):
    scene = prepare_scene(view.cloud, target=target)
    assert len(scene.objects) == len(NAMES)
    return scene, neighbour_shadows(scene.obstacles, scene.obstacle_labels, scene.plane,
                                    view.cloud.viewpoint, 0.005)


@pytest.mark.parametrize('index, share', [(1, 0.95), (2, 0.85)])
def test_a_neighbours_hidden_side_is_in_its_shadow(close_frame, index, share):
    """The milk box's hidden faces all, the bunny's hidden side nearly all (its depth bound,
    its seen width, is a little short of its true depth in places)."""
    layout, view, target = close_frame
    _, shadows = shadows_of(view, target)
    assert len(shadows) == 2
    hidden = behind_seen_surface(layout, view, index)
    inside = np.any([s.contains(hidden) for s in shadows], axis=0)
    assert inside.mean() >= share, (layout.objects[index].name, inside.mean())


def test_free_space_in_front_of_the_neighbours_and_the_target_is_not_in_a_shadow(close_frame):
    layout, view, target = close_frame
    _, shadows = shadows_of(view, target)
    for index in range(len(NAMES)):
        seen = view.object_points(index)
        towards_camera = seen * (1 - 0.02 / np.linalg.norm(seen, axis=1, keepdims=True))
        inside = np.any([s.contains(towards_camera) for s in shadows], axis=0)
        assert inside.mean() < 0.01, (layout.objects[index].name, inside.mean())
    target_points = view.object_points(0)  # the target itself is seen: nobody's shadow
    assert np.any([s.contains(target_points, 0.001) for s in shadows], axis=0).mean() < 0.01


def test_the_planners_obstacles_enclose_the_neighbours_hidden_side(close_frame):
    """Along the camera's ray through each hidden point of a neighbour, the obstacle points
    the palm keeps off and the collision surface is made of lie beyond it too (the shadow's
    back or bottom), not only in front of it (the seen surface)."""
    layout, view, target = close_frame
    config = PlannerConfig(parallel_stages='serial')
    prepared = prepare_cloud(view.cloud, PreparationSettings.of(config, target), 'test')
    obstacles = prepared.obstacle_points
    ranges = np.linalg.norm(obstacles, axis=1)
    tree = cKDTree(obstacles / ranges[:, None])
    for index in (1, 2):
        hidden = behind_seen_surface(layout, view, index)[::10]
        hidden_ranges = np.linalg.norm(hidden, axis=1)
        reach = 0.006 / hidden_ranges.min()
        beyond = [np.any(ranges[near] >= r - 0.002) for near, r in zip(
            tree.query_ball_point(hidden / hidden_ranges[:, None], reach), hidden_ranges)]
        assert np.mean(beyond) >= 0.9, (layout.objects[index].name, np.mean(beyond))


def test_bad_neighbour_input_is_refused(close_frame):
    _, view, target = close_frame
    scene = prepare_scene(view.cloud, target=target)
    args = (scene.plane, view.cloud.viewpoint, 0.005)
    with pytest.raises(ValueError, match=r'\(m, 3\)'):
        neighbour_shadows(scene.obstacles[:, :2], scene.obstacle_labels, *args)
    with pytest.raises(ValueError, match='labels'):
        neighbour_shadows(scene.obstacles, scene.obstacle_labels[:-1], *args)
    with pytest.raises(ValueError, match='viewpoint'):
        neighbour_shadows(scene.obstacles, scene.obstacle_labels, scene.plane, [0, 0], 0.005)


def test_a_sliver_of_a_neighbour_keeps_its_seen_points_facing_the_camera(close_frame):
    """A neighbour less than 1 cm across (the edge of one mostly hidden behind the target)
    has no shadow, its points stay obstacles with normals towards the camera, and the
    collision cloud of a scene whose only obstacle is such a sliver is the target's."""
    from dataclasses import replace

    from fingertip_grasp_ros.core.planner_preparation import _with_obstacles
    _, view, target = close_frame
    scene = prepare_scene(view.cloud, target=target)
    corner = scene.obstacles[0]
    sliver = corner + np.random.default_rng(0).uniform(-0.003, 0.003, (12, 3))
    points = np.vstack([scene.obstacles, sliver])
    labels = np.r_[scene.obstacle_labels, np.full(len(sliver), 99)]
    shadows = neighbour_shadows(points, labels, scene.plane, view.cloud.viewpoint, 0.005)
    assert len(shadows) == 3
    small = [s for s in shadows if len(s.seen) == len(sliver)]
    assert len(small) == 1 and small[0].back is None
    np.testing.assert_allclose(small[0].boundary.points, sliver)
    towards = view.cloud.viewpoint - sliver
    assert np.all(np.einsum('ij,ij->i', small[0].boundary.normals, towards) > 0)
    working = scene.target
    from fingertip_grasp_ros.core.geometry.cloud import estimate_normals
    working = estimate_normals(working, radius=0.005)
    alone = _with_obstacles(working, replace(scene, obstacles=sliver,
                                             obstacle_labels=np.zeros(len(sliver), int)),
                            0.01)
    assert len(alone) == len(working)


def test_a_neighbour_whose_lowest_band_is_under_a_centimetre_still_gives_a_plan_its_cloud():
    """The cylinder asked for among a mug and a prism (the evaluation's 3-object layout 6):
    one neighbour's seen points are over a centimetre across, its lowest band is not; its
    shadow is closed on the table from that band as it is, and the cloud is prepared, the
    neighbours' obstacles in it."""
    layout = clutter_layout(['cylinder', 'mug', 'prism'], np.random.default_rng([0, 6]))
    view = ClutterScene(layout).view(noise_std=0.001, rng=np.random.default_rng([0, 6, 1]))
    target = ObjectTarget(point=tuple(view.object_points(0).mean(axis=0)))
    config = PlannerConfig(parallel_stages='serial')
    prepared = prepare_cloud(view.cloud, PreparationSettings.of(config, target), 'test')
    assert prepared.scene.target is not None
    scene = prepared.scene
    assert len(prepared.obstacle_points) > 0
    assert cKDTree(prepared.obstacle_points).query(scene.obstacles)[0].max() < 0.02
