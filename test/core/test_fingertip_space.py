import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.spatial import cKDTree

from shapes import grid_plate
from fingertip_grasp_ros.core.geometry.cloud import PointCloud
from fingertip_grasp_ros.core.space.fingertip_space import (
    BARRETT_FINGERTIP_RADII, FingertipSpaceConfig, build_fingertip_space, fingertip_radius)

R1 = BARRETT_FINGERTIP_RADII['r1']


def test_radius_names_and_numbers():
    assert fingertip_radius('r1') == pytest.approx(0.0115)
    assert fingertip_radius('R2') == pytest.approx(0.026)
    assert fingertip_radius('0.02') == pytest.approx(0.02)
    for bad in ('r3', 'big', -0.01, 0.5, None):
        with pytest.raises(ValueError, match='radius'):
            fingertip_radius(bad)


def test_flat_plate_has_units_everywhere_but_within_r_of_the_border():
    points, normals = grid_plate(size=0.2, spacing=0.001)
    space = build_fingertip_space(PointCloud(points, normals), R1)
    border_distance = 0.1 - np.max(np.abs(space.positions[:, :2]), axis=1)
    assert border_distance.min() > 0.85 * R1
    # Units everywhere inside: each interior point has a unit within a candidate voxel's
    # diagonal (candidates are one per r/2 voxel, so 0.71 r apart at most in the plane).
    interior = points[np.max(np.abs(points[:, :2]), axis=1) < 0.1 - 1.5 * R1]
    distance, _ = cKDTree(space.positions).query(interior)
    assert distance.max() < 0.75 * R1
    assert_allclose(space.normals, np.tile([0, 0, 1.0], (len(space), 1)), atol=1e-9)


def test_partial_border_of_a_plate_is_not_a_unit():
    points, normals = grid_plate(size=0.2, spacing=0.001)
    keep = points[:, 0] < 0.0  # a view that only saw half the plate
    space = build_fingertip_space(PointCloud(points[keep], normals[keep]), R1)
    assert np.all(space.positions[:, 0] < -0.85 * R1)


def l_shaped_edge(spacing=0.001):
    """A convex 90-degree edge along y: top face z = 0 (x < 0), side face x = 0 (z < 0)."""
    t = np.arange(-0.1, spacing / 2, spacing)
    y = np.arange(-0.1, 0.1, spacing)
    a, b = np.meshgrid(t, y)
    top = np.column_stack([a.ravel(), b.ravel(), np.zeros(a.size)])
    side = np.column_stack([np.zeros(a.size), b.ravel(), a.ravel()])
    normals = np.vstack([np.tile([0, 0, 1.0], (a.size, 1)), np.tile([1.0, 0, 0], (a.size, 1))])
    return np.vstack([top, side]), normals


def test_sharp_edge_has_no_units_near_it():
    points, normals = l_shaped_edge()
    space = build_fingertip_space(PointCloud(points, normals), R1)
    assert len(space) > 100  # both faces away from the edge are graspable
    distance_to_edge = np.hypot(space.positions[:, 0], space.positions[:, 2])
    assert distance_to_edge.min() > 0.75 * R1


def test_thin_rod_has_no_units():
    angle = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    a, z = np.meshgrid(angle, np.arange(-0.075, 0.075, 0.001))
    normals = np.column_stack([np.cos(a.ravel()), np.sin(a.ravel()), np.zeros(a.size)])
    points = 0.005 * normals + np.column_stack([np.zeros((a.size, 2)), z.ravel()])
    assert len(build_fingertip_space(PointCloud(points, normals), R1)) == 0


def test_thin_plate_keeps_units_on_both_faces():
    """The back face (normals opposite) is not part of N_r, so a 3 mm plate is graspable."""
    points, normals = grid_plate(size=0.1, spacing=0.001)
    back = points - [0, 0, 0.003]
    cloud = PointCloud(np.vstack([points, back]), np.vstack([normals, -normals]))
    space = build_fingertip_space(cloud, R1)
    assert np.count_nonzero(space.normals[:, 2] > 0.99) > 20
    assert np.count_nonzero(space.normals[:, 2] < -0.99) > 20


def test_larger_fingertip_gives_a_sparser_space():
    points, normals = grid_plate(size=0.2, spacing=0.001)
    cloud = PointCloud(points, normals)
    assert len(build_fingertip_space(cloud, 'r2')) < len(build_fingertip_space(cloud, 'r1'))


def test_clouds_without_normals_get_them_estimated():
    points, _ = grid_plate(size=0.2, spacing=0.002)
    space = build_fingertip_space(PointCloud(points), R1)
    assert len(space) > 50
    assert np.all(np.abs(space.normals[:, 2]) > 0.99)


def test_large_cloud_is_thinned_not_squared(rng):
    """300 000 points on a plate: the filter works on a thinned copy and stays fast."""
    points = np.column_stack([rng.uniform(-0.1, 0.1, (300_000, 2)), np.zeros(300_000)])
    normals = np.tile([0, 0, 1.0], (300_000, 1))
    space = build_fingertip_space(PointCloud(points, normals), R1)
    assert 500 < len(space) < space.candidate_count


def test_config_is_validated():
    with pytest.raises(ValueError, match='max_planarity'):
        FingertipSpaceConfig(max_planarity=2.0)
    with pytest.raises(ValueError, match='support_sectors'):
        FingertipSpaceConfig(support_sectors=2)
