import numpy as np
import open3d as o3d
import pytest
from numpy.testing import assert_allclose

from fingertip_grasp_ros.core.geometry.cloud import (
    PointCloud, estimate_normals, load_cloud, voxel_downsample)
from fingertip_grasp_ros.core.geometry.mesh import make_box


def sphere_points(rng, count=3000, radius=0.05):
    direction = rng.normal(size=(count, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    return radius * direction, direction


@pytest.mark.parametrize('points, message', [
    (np.zeros((0, 3)), 'empty'),
    (np.zeros((5, 2)), r'shape \(N, 3\)'),
    (np.array([[0, 0, 0], [np.nan, 0, 0], [0.1, 0, 0]]), 'non-finite'),
    (np.array([[0, 0, 0], [np.inf, 0, 0], [0.1, 0, 0]]), 'non-finite'),
    (np.array([[0, 0, 0], [0.005, 0, 0]]), 'extent'),
    (np.array([[0, 0, 0], [30.0, 0, 0]]), 'extent'),
])
def test_bad_clouds_are_rejected_with_a_reason(points, message):
    with pytest.raises(ValueError, match=message):
        PointCloud(points)


def test_normals_are_normalised_and_checked():
    points = np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0]], float)
    cloud = PointCloud(points, normals=[[0, 0, 2], [0, 3, 0], [1, 1, 0]])
    assert_allclose(np.linalg.norm(cloud.normals, axis=1), 1.0)
    with pytest.raises(ValueError, match='zero length'):
        PointCloud(points, normals=[[0, 0, 0], [0, 1, 0], [1, 0, 0]])
    with pytest.raises(ValueError, match='does not match'):
        PointCloud(points, normals=[[0, 0, 1]])


def test_estimated_normals_point_out_of_a_sphere(rng):
    points, truth = sphere_points(rng)
    cloud = estimate_normals(PointCloud(points), radius=0.01)
    cosine = np.einsum('ij,ij->i', cloud.normals, truth)
    assert np.mean(cosine > 0.95) > 0.98


def test_estimated_normals_face_the_viewpoint(rng):
    points, truth = sphere_points(rng)
    seen = points[points[:, 2] > 0.01]
    viewpoint = np.array([0, 0, 0.5])
    cloud = estimate_normals(PointCloud(seen, viewpoint=viewpoint), radius=0.01)
    towards = np.einsum('ij,ij->i', cloud.normals, viewpoint - cloud.points)
    assert np.all(towards > 0)


def test_voxel_downsample_keeps_real_points_one_per_voxel(rng):
    points, normals = sphere_points(rng, 20000)
    cloud = PointCloud(points, normals)
    thin = voxel_downsample(cloud, 0.01)
    assert 100 < len(thin) < len(cloud)
    # Every kept point is one of the input points, with its own normal.
    assert_allclose(np.linalg.norm(thin.points, axis=1), 0.05)
    assert_allclose(thin.normals, thin.points / 0.05, atol=1e-12)
    keys = np.floor((thin.points - points.min(axis=0)) / 0.01).astype(int)
    assert len(np.unique(keys, axis=0)) == len(thin)


@pytest.mark.parametrize('suffix', ['.ply', '.pcd', '.xyz', '.xyzn'])
def test_load_point_cloud_files(tmp_path, rng, suffix):
    points, normals = sphere_points(rng, 500)
    o3d_cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    o3d_cloud.normals = o3d.utility.Vector3dVector(normals)
    path = str(tmp_path / f'cloud{suffix}')
    assert o3d.io.write_point_cloud(path, o3d_cloud, write_ascii=True)
    cloud = load_cloud(path)
    assert_allclose(cloud.points, points, atol=1e-5)
    if suffix in ('.ply', '.pcd', '.xyzn'):
        assert_allclose(cloud.normals, normals, atol=1e-5)


@pytest.mark.parametrize('suffix', ['.obj', '.stl', '.ply'])
def test_load_mesh_files_samples_the_surface(tmp_path, rng, suffix):
    box = make_box((0.04, 0.06, 0.1)).to_open3d()
    box.compute_triangle_normals()
    path = str(tmp_path / f'box{suffix}')
    assert o3d.io.write_triangle_mesh(path, box)
    cloud = load_cloud(path, mesh_samples=4000, rng=rng)
    assert len(cloud) == 4000
    assert_allclose(cloud.extent, [0.04, 0.06, 0.1], atol=2e-3)
    # Outward normals on a box: each normal points away from the centre.
    assert np.all(np.einsum('ij,ij->i', cloud.normals, cloud.points) > 0)


def test_load_errors_name_the_file(tmp_path):
    with pytest.raises(FileNotFoundError, match='nope.ply'):
        load_cloud(tmp_path / 'nope.ply')
    odd = tmp_path / 'cloud.csv'
    odd.write_text('1,2,3\n')
    with pytest.raises(ValueError, match='unknown file type'):
        load_cloud(odd)
    empty = tmp_path / 'empty.xyz'
    empty.write_text('')
    with pytest.raises(ValueError, match='empty.xyz'):
        load_cloud(empty)


def test_a_moved_cloud_keeps_its_normals_pixels_and_view_axis_turned_with_it():
    rng = np.random.default_rng(0)
    points = rng.uniform(-0.05, 0.05, size=(50, 3))
    normals = rng.normal(size=(50, 3))
    pixels = rng.integers(0, 40, size=(50, 2))
    cloud = PointCloud(points, normals, viewpoint=(0.0, 0.0, -0.5), frame_id='camera',
                       view_axis=(0.0, 0.0, 1.0), pixels=pixels, image_shape=(40, 40),
                       observed=np.arange(50) % 2 == 0)
    angle = 0.7
    rotation = np.array([[np.cos(angle), -np.sin(angle), 0.0],
                         [np.sin(angle), np.cos(angle), 0.0], [0.0, 0.0, 1.0]])
    moved = cloud.transformed(rotation, (1.0, 2.0, 3.0), frame_id='table')
    assert moved.frame_id == 'table'
    np.testing.assert_allclose(moved.points, points @ rotation.T + (1.0, 2.0, 3.0))
    np.testing.assert_allclose(moved.normals, cloud.normals @ rotation.T)
    np.testing.assert_allclose(moved.viewpoint, rotation @ (0.0, 0.0, -0.5) + (1.0, 2.0, 3.0))
    np.testing.assert_allclose(moved.view_axis, (0.0, 0.0, 1.0))
    np.testing.assert_array_equal(moved.pixels, pixels)
    np.testing.assert_array_equal(moved.observed, cloud.observed)
    assert moved.image_shape == (40, 40)
    back = moved.transformed(rotation.T, -rotation.T @ (1.0, 2.0, 3.0), frame_id='camera')
    np.testing.assert_allclose(back.points, points, atol=1e-12)
    with pytest.raises(ValueError, match='rotation'):
        cloud.transformed(2 * np.eye(3), (0.0, 0.0, 0.0), frame_id='table')
    with pytest.raises(ValueError, match='translation'):
        cloud.transformed(np.eye(3), (0.0, np.nan, 0.0), frame_id='table')
