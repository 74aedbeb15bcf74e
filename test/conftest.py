"""Shared fixtures: seeded generators, synthetic surfaces with known geometry, and the stored
grasps the physics tests run on."""
import json
import signal
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest

# A shell without job control starts a background job (the suite run as `make test &`, under
# nohup or a CI runner's script) with Ctrl-C ignored, and every command a test starts would
# inherit that; the tests that press Ctrl-C on a command need it to start as a terminal's
# foreground job does, with Ctrl-C's default action (a Python handler is reset on exec).
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


class StoredGrasp(NamedTuple):
    """A grasp planned once and kept in ``test/fixtures/stored_grasps.json``, with where it
    came from (``provenance``: cloud, seed, commit, CPU, OpenBLAS kernel)."""

    joint_positions: np.ndarray
    preshape_positions: np.ndarray
    position: np.ndarray
    quat_xyzw: np.ndarray
    provenance: dict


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


@pytest.fixture(scope='session')
def stored_grasps():
    """Fixed grasps by scene name (``'milk_box'``: object frame; ``'milk_box_on_table'``: the
    world of the default tabletop scene). The physics tests take these rather than planning:
    a plan's grasp differs between CPUs (test/fixtures/plan_stored_grasps.py)."""
    path = Path(__file__).parent / 'fixtures' / 'stored_grasps.json'
    return {scene: [StoredGrasp(*(np.asarray(g[k], dtype=float) for k in StoredGrasp._fields[:4]),
                                provenance=g['provenance']) for g in grasps]
            for scene, grasps in json.loads(path.read_text()).items()}
