"""One rule for NaN/Inf in a cloud, whether it comes from a file or a PointCloud2 message:
drop the non-finite points, refuse only when too few are left, and say how many went."""
import logging

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fingertip_grasp_ros.core.geometry.cloud import load_cloud
from fingertip_grasp_ros.core.geometry.finite_points import MIN_CLOUD_POINTS, finite_points
from fingertip_grasp_ros.ros.pointcloud2 import (
    CloudFormatError, from_pointcloud2, pack_cloud, to_point_cloud, to_ros_message)


def cloud_with_holes(rng, count=200, holes=(3, 17, 99)):
    points = rng.uniform(-0.05, 0.05, size=(count, 3))
    points[holes[0]] = np.nan
    points[holes[1], 2] = np.inf
    points[holes[2], 0] = -np.inf
    return points


def write_ply(path, points):
    """A binary .ply as open3d writes it (NaN/Inf rows kept, as a depth camera's file has)."""
    import open3d as o3d
    o3d.io.write_point_cloud(str(path), o3d.geometry.PointCloud(
        o3d.utility.Vector3dVector(points)))
    return str(path)


def test_a_file_and_a_message_with_nan_rows_give_the_same_cloud(tmp_path, rng, caplog):
    points = cloud_with_holes(rng)
    with caplog.at_level(logging.WARNING):
        from_file = load_cloud(write_ply(tmp_path / 'holes.ply', points))
    assert 'dropped 3 of 200 points' in caplog.text
    message = to_ros_message(pack_cloud(points), 'object')
    arrays = from_pointcloud2(message)
    assert arrays.dropped == 3 and arrays.total == 200
    from_message = to_point_cloud(message)
    assert len(from_file) == len(from_message) == 197
    assert_allclose(from_message.points, from_file.points, atol=1e-7)  # float32 on the wire


@pytest.mark.parametrize('finite', [0, 1, MIN_CLOUD_POINTS - 1])
def test_too_few_finite_points_are_refused_alike_by_file_and_message(tmp_path, finite):
    points = np.full((10, 3), np.nan)
    points[:finite] = np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0], [0.0, 0.05, 0.0]])[:finite]
    expected = 'no finite point among 10' if finite == 0 else f'only {finite} of 10 points'
    with pytest.raises(ValueError, match=expected):
        load_cloud(write_ply(tmp_path / 'few.ply', points))
    with pytest.raises(CloudFormatError, match=expected):
        from_pointcloud2(to_ros_message(pack_cloud(points), 'object'))


def test_the_fewest_finite_points_are_accepted():
    points = np.full((10, 3), np.nan)
    points[:MIN_CLOUD_POINTS] = [[0.0, 0.0, 0.0], [0.05, 0.0, 0.0], [0.0, 0.05, 0.0]]
    kept = finite_points(points)
    assert kept.dropped == 10 - MIN_CLOUD_POINTS
    assert kept.index.tolist() == list(range(MIN_CLOUD_POINTS))


def test_rows_with_a_bad_normal_are_dropped_with_their_point(rng):
    points = rng.uniform(size=(6, 3))
    normals = np.tile([0.0, 0.0, 1.0], (6, 1))
    normals[1] = np.nan
    normals[4] = 0.0
    kept = finite_points(points, normals)
    assert kept.index.tolist() == [0, 2, 3, 5] and kept.dropped == 2
    assert_allclose(kept.normals, normals[[0, 2, 3, 5]])
