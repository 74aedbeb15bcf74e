"""Grasps that follow the scene, on real 640x480 tabletop frames of the virtual sensor: a frame
of the same static scene with fresh depth noise keeps the grasp, a point inside the hand
refuses it, an object moved a little carries it along, one moved 5 cm is planned again.

The grasp is whatever the first plan finds (it differs between CPUs): the tests assert what
holds for any grasp the planner accepts."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.geometry.cloud import PointCloud
from fingertip_grasp_ros.core.grasp.tracking import TrackingConfig
from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.core.planner_tracking import GraspTracker
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.tabletop import TabletopScene

OBJECT = 'cylinder'


@pytest.fixture(scope='module')
def scene():
    return TabletopScene(load_object(OBJECT))


@pytest.fixture(scope='module')
def first_frame(scene):
    return scene.view(rng=np.random.default_rng(0))


@pytest.fixture(scope='module')
def planner(manifold):
    with GraspPlanner(PlannerConfig(max_rounds=40, time_budget=60),
                      manifold=manifold) as planner:
        yield planner


@pytest.fixture(scope='module')
def planned(planner, first_frame):
    result = GraspTracker(planner).update(first_frame.optical_cloud(),
                                          rng=np.random.default_rng(0))
    assert result.success, result.reason
    return result


@pytest.fixture
def tracker(planner, first_frame, planned):
    tracker = GraspTracker(planner)
    tracker.adopt(first_frame.optical_cloud(), planned)
    return tracker


def moved_frame(scene, first_frame, offset, seed):
    """A frame of the object shifted by ``offset`` (m, along the table) seen from the first
    frame's camera."""
    rotation, translation = scene.object_pose
    moved = TabletopScene(load_object(OBJECT), pose=(rotation, translation + offset))
    return moved.view(rng=np.random.default_rng(seed)).cloud_in(first_frame.camera_pose)


def test_the_first_plan_is_new(planned):
    assert planned.tracking is not None and not planned.tracking.revalidated
    assert planned.rounds >= 1
    assert planned.to_dict()['tracking']['revalidated'] is False


def test_a_static_scene_with_fresh_noise_keeps_the_same_grasp(tracker, scene, planned):
    for seed in (1, 2, 3):
        result = tracker.update(scene.view(rng=np.random.default_rng(seed)).optical_cloud())
        assert result.success, result.reason
        assert result.tracking.revalidated, result.tracking.reason
        assert result.rounds == 0  # not planned again
        assert result.tracking.shift < 0.002 and not result.tracking.moved
        grasp = result.grasp
        np.testing.assert_array_equal(grasp.contacts, planned.grasp.contacts)
        np.testing.assert_array_equal(grasp.position, planned.grasp.position)
        np.testing.assert_array_equal(grasp.joint_positions, planned.grasp.joint_positions)
        assert result.tracking.quality > 0  # still force closure on this frame
        assert result.to_dict()['tracking']['revalidated'] is True


def test_points_inside_the_hand_refuse_the_grasp(tracker, scene, planned):
    frame = scene.view(rng=np.random.default_rng(4)).optical_cloud()
    assert tracker.revalidate(frame).success
    # a block of points in the closed hand's palm plate (76 x 46 x 12 mm about z = 72 mm)
    grid = np.stack(np.meshgrid(np.linspace(-0.02, 0.02, 5), np.linspace(-0.012, 0.012, 4),
                                [0.070, 0.072, 0.074]), axis=-1).reshape(-1, 3)
    grasp = planned.grasp
    inside = Rotation.from_quat(grasp.quat_xyzw).apply(grid) + grasp.position
    crowded = PointCloud(np.vstack([frame.points, inside]), viewpoint=frame.viewpoint,
                         view_axis=frame.view_axis, frame_id=frame.frame_id)
    refused = tracker.revalidate(crowded)
    assert not refused.success and not refused.grasps
    assert not refused.tracking.revalidated
    assert 'inside the hand' in refused.tracking.reason and 'palm_link' in refused.reason


def test_a_few_stray_points_in_the_hand_do_not_refuse_it(tracker, scene, planned):
    frame = scene.view(rng=np.random.default_rng(5)).optical_cloud()
    grasp = planned.grasp
    stray = Rotation.from_quat(grasp.quat_xyzw).apply([[0, 0, 0.072], [0.01, 0, 0.072]])
    noisy = PointCloud(np.vstack([frame.points, stray + grasp.position]),
                       viewpoint=frame.viewpoint, frame_id=frame.frame_id)
    assert TrackingConfig().intrusion_points > 2
    assert tracker.revalidate(noisy).tracking.revalidated


def test_an_object_moved_a_little_carries_the_grasp_along(tracker, scene, first_frame,
                                                           planned):
    offset = np.array([0.008, 0.0, 0.0])
    result = tracker.revalidate(moved_frame(scene, first_frame, offset, 6))
    assert result.success, result.reason
    assert result.tracking.revalidated and result.tracking.moved
    # the world's shift in the first camera's optical frame
    rotation, _ = first_frame.camera_pose
    expected = rotation.T @ offset
    grasp, before = result.grasp, planned.grasp
    np.testing.assert_allclose(grasp.position - before.position, expected, atol=0.003)
    np.testing.assert_allclose(grasp.contacts - before.contacts, np.tile(expected, (3, 1)),
                               atol=0.003)
    np.testing.assert_array_equal(grasp.joint_positions, before.joint_positions)


def test_an_object_moved_5_cm_is_planned_again(tracker, scene, first_frame, planned):
    frame = moved_frame(scene, first_frame, np.array([0.05, 0.0, 0.0]), 7)
    refused = tracker.revalidate(frame)
    assert not refused.success and 'moved' in refused.tracking.reason
    assert refused.tracking.shift > 0.03
    result = tracker.update(frame, rng=np.random.default_rng(7))
    assert not result.tracking.revalidated and 'moved' in result.tracking.reason
    assert result.rounds >= 1
    assert result.success, result.reason
    # the new grasp is on the object where it is now, and it is the one tracked from here on
    seen = result.grasp.contacts[result.grasp.contact_observed]
    target = result.scene.target.points
    assert np.all(np.min(np.linalg.norm(target[None] - seen[:, None], axis=2), axis=1) < 0.005)
    assert tracker.tracked.result is result
    again = tracker.update(moved_frame(scene, first_frame, np.array([0.05, 0.0, 0.0]), 8))
    assert again.tracking.revalidated, again.tracking.reason


def test_another_frame_id_is_not_tracked(tracker, first_frame):
    cloud = first_frame.optical_cloud(frame_id='elsewhere')
    refused = tracker.revalidate(cloud)
    assert not refused.success and 'elsewhere' in refused.tracking.reason


def test_changed_planner_settings_plan_again(tracker, planner, first_frame):
    from dataclasses import replace
    config = planner.config
    try:
        planner.config = replace(config, friction=config.friction / 2)
        refused = tracker.revalidate(first_frame.optical_cloud())
    finally:
        planner.config = config
    assert not refused.success and 'settings changed' in refused.tracking.reason


def test_nothing_tracked_is_said(planner, first_frame):
    refused = GraspTracker(planner).revalidate(first_frame.optical_cloud())
    assert not refused.success and refused.tracking.reason == 'no grasp was being tracked'
