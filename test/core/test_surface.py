import numpy as np
import open3d as o3d
import pytest

from fingertip_grasp_ros.core.geometry.mesh import make_box
from fingertip_grasp_ros.core.geometry.surface import reconstruct_surface
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.scanner import VirtualDepthSensor, scan_object


def distances_to(mesh, points):
    """Unsigned distances (m) of points (N, 3) to a TriangleMesh."""
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(mesh.vertices.astype(np.float32)),
                        o3d.core.Tensor(mesh.triangles.astype(np.uint32)))
    return scene.compute_distance(o3d.core.Tensor(points.astype(np.float32))).numpy()


@pytest.fixture(scope='module')
def bunny_scan():
    mesh = load_object('bunny')
    return mesh, scan_object(mesh, rng=np.random.default_rng(0))


def test_the_collision_surface_is_simplified_and_stays_on_the_object(bunny_scan):
    mesh, cloud = bunny_scan
    pivoted = reconstruct_surface(cloud, decimation=0)
    simplified = reconstruct_surface(cloud)
    assert len(simplified.triangles) < len(pivoted.triangles) / 4
    assert np.max(distances_to(mesh, simplified.vertices)) < 0.5e-3
    # and it still covers the object: the true surface is near the simplified one
    assert np.percentile(distances_to(simplified, pivoted.vertices), 99) < 1e-3


def test_a_simplified_partial_view_keeps_its_border():
    box = make_box((0.1, 0.06, 0.1))
    cloud = VirtualDepthSensor(box).partial_cloud(direction=(0, -1, 0.3))
    pivoted = reconstruct_surface(cloud, decimation=0)
    simplified = reconstruct_surface(cloud)
    assert len(simplified.triangles) < len(pivoted.triangles) / 10
    np.testing.assert_allclose(simplified.vertices.min(axis=0), pivoted.vertices.min(axis=0),
                               atol=1e-3)
    np.testing.assert_allclose(simplified.vertices.max(axis=0), pivoted.vertices.max(axis=0),
                               atol=1e-3)
