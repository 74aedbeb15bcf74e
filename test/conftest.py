"""Shared fixtures: seeded generators and synthetic surfaces with known geometry."""
import numpy as np
import pytest


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(scope='session')
def manifold():
    """The default reachability manifold (from the user cache; about 20 s to build on a clean
    machine), shared by the planner tests."""
    from fingertip_grasp_ros.core.hand.reachability import load_or_build_manifold
    return load_or_build_manifold()


@pytest.fixture(scope='session')
def milk_box_cloud():
    from fingertip_grasp_ros.sim.objects import load_object
    from fingertip_grasp_ros.sim.scanner import scan_object
    return scan_object(load_object('milk_box'), rng=np.random.default_rng(0))
