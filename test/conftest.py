"""Shared fixtures: seeded generators and synthetic surfaces with known geometry."""
import numpy as np
import pytest


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def grid_plate(size=0.2, spacing=0.001):
    """A flat square plate in z = 0, side ``size``, as an (N, 3) grid and +z normals."""
    ticks = np.arange(-size / 2, size / 2 + 1e-12, spacing)
    x, y = np.meshgrid(ticks, ticks)
    points = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    normals = np.tile([0.0, 0.0, 1.0], (points.shape[0], 1))
    return points, normals


@pytest.fixture(scope='session')
def manifold():
    """The default reachability manifold (from the user cache; about 10 s to build on a clean
    machine), shared by the planner tests."""
    from fingertip_grasp_ros.core.reachability import load_or_build_manifold
    return load_or_build_manifold()


@pytest.fixture(scope='session')
def milk_box_cloud():
    from fingertip_grasp_ros.sim.objects import load_object
    from fingertip_grasp_ros.sim.scanner import scan_object
    return scan_object(load_object('milk_box'), rng=np.random.default_rng(0))
