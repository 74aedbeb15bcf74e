import numpy as np
import pytest
from numpy.testing import assert_allclose

from fingertip_grasp_ros.core.geometry.mesh import make_box
from fingertip_grasp_ros.sim.scanner import (
    DEFAULT_VIEW_DIRECTION, DepthCamera, VirtualDepthSensor, scan_object, view_direction)


@pytest.fixture(scope='module')
def box_sensor():
    return VirtualDepthSensor(make_box((0.06, 0.08, 0.1)))


def test_a_view_is_organised_with_nan_holes(box_sensor):
    view = box_sensor.view(direction=(1, 0, 0))
    assert view.points.shape == (480, 640, 3)
    valid = view.valid
    assert 0.02 < valid.mean() < 0.9  # the box fills part of the image, the rest are holes
    assert np.all(np.isnan(view.points[~valid]))


def test_a_frontal_view_sees_only_the_facing_side(box_sensor):
    cloud = box_sensor.partial_cloud(direction=(1, 0, 0), voxel=None)
    assert_allclose(cloud.points[:, 0], 0.03, atol=1e-6)
    assert_allclose(cloud.normals, np.tile([1.0, 0, 0], (len(cloud), 1)), atol=1e-6)
    assert_allclose(cloud.viewpoint, [DepthCamera().distance, 0, 0])


def test_optical_frame_points_have_positive_depth(box_sensor):
    view = box_sensor.view(direction=(0.3, -0.5, 0.6))
    optical = view.points_optical()[view.valid]
    assert np.all(optical[:, 2] > 0)
    distance = np.linalg.norm(view.points[view.valid] - view.camera_position, axis=1)
    assert_allclose(np.linalg.norm(optical, axis=1), distance)


def test_noise_is_seeded_and_along_the_rays(box_sensor):
    clean = box_sensor.view(direction=(1, 0, 0))
    first = box_sensor.view(direction=(1, 0, 0), noise_std=0.002, rng=np.random.default_rng(7))
    again = box_sensor.view(direction=(1, 0, 0), noise_std=0.002, rng=np.random.default_rng(7))
    assert_allclose(first.points, again.points, equal_nan=True)
    shift = (first.points - clean.points)[clean.valid]
    rays = clean.points[clean.valid] - clean.camera_position
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    along = np.einsum('ij,ij->i', shift, rays)
    assert_allclose(np.linalg.norm(shift, axis=1), np.abs(along), atol=1e-9)
    assert 0.0015 < along.std() < 0.0025


def test_full_cloud_covers_every_face(box_sensor):
    cloud = box_sensor.full_cloud()
    for axis, half in enumerate((0.03, 0.04, 0.05)):
        for sign in (-1, 1):
            on_face = np.abs(cloud.points[:, axis] - sign * half) < 1e-6
            assert on_face.sum() > 50
            assert np.all(cloud.normals[on_face, axis] * sign > 0.99)
    assert cloud.viewpoint is None


def test_view_angles_name_the_camera_direction():
    assert_allclose(view_direction(90, 30), [0, np.cos(np.radians(30)), 0.5], atol=1e-12)
    assert_allclose(view_direction(0, 90), [0, 0, 1], atol=1e-12)
    default = DEFAULT_VIEW_DIRECTION / np.linalg.norm(DEFAULT_VIEW_DIRECTION)
    assert np.degrees(np.arccos(default @ view_direction(-51, 25))) < 1  # as its docstring says


def test_scan_object_takes_the_view_of_a_partial_scan():
    box = make_box((0.06, 0.08, 0.1))
    cloud = scan_object(box, partial=True, view=view_direction(0, 0))
    assert_allclose(cloud.normals.mean(axis=0), [1, 0, 0], atol=1e-6)  # only the +x face
    with pytest.raises(ValueError, match='partial'):
        scan_object(box, view=view_direction(0, 0))
