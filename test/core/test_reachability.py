import logging

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.hand.barrett import coupled_joints
from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
from fingertip_grasp_ros.core.hand.reachability import (
    ReachabilityConfig, build_manifold, cache_key, load_or_build_manifold)

SMALL = ReachabilityConfig(samples=400, seed=3)


@pytest.fixture(scope='module')
def manifold():
    return build_manifold(SMALL)


def test_samples_are_feasible(manifold):
    with BarrettHand() as hand:
        for k in range(0, len(manifold.actuated), 40):
            hand.set_joint_positions(coupled_joints(manifold.actuated[k, 0],
                                                    manifold.actuated[k, 1:]))
            assert hand.self_collisions() == []
            positions, normals = hand.pad_frames()
            assert_allclose(positions, manifold.pad_positions[k], atol=1e-6)
            towards = positions.mean(axis=0) - positions
            assert np.all(np.einsum('ij,ij->i', normals, towards) > 0)
    assert manifold.tried > len(manifold.actuated)  # rejection actually rejected something


def test_residual_is_zero_for_the_pads_of_any_sample(manifold):
    for k in (0, 17, 399):
        # Contacts whose outward normals are the negated pad normals: the pads' own grasp.
        residual, index = manifold.query(manifold.pad_positions[k], -manifold.pad_normals[k])
        assert residual == pytest.approx(0.0, abs=1e-9)
        assert_allclose(manifold.codes[index], manifold.codes[k])


def test_residual_is_invariant_under_rigid_motion(manifold, rng):
    positions, normals = manifold.pad_positions[5] + 0.01, -manifold.pad_normals[5]
    positions = positions + rng.normal(0, 0.01, (3, 3))  # off the manifold a little
    base, _ = manifold.query(positions, normals)
    for _ in range(5):
        rotation = Rotation.random(random_state=rng).as_matrix()
        moved, _ = manifold.query(positions @ rotation.T + rng.normal(size=3),
                                  normals @ rotation.T)
        assert moved == pytest.approx(base, rel=1e-9, abs=1e-12)


def test_residual_grows_as_a_contact_moves_away(manifold):
    positions, normals = manifold.pad_positions[9].copy(), -manifold.pad_normals[9]
    centre = positions.mean(axis=0)
    outward = (positions[2] - centre) / np.linalg.norm(positions[2] - centre)
    residuals = []
    for shift in (0.0, 0.05, 0.1, 0.2, 0.4):
        moved = positions.copy()
        moved[2] = positions[2] + shift * outward
        residuals.append(manifold.query(moved, normals)[0])
    assert residuals[0] == pytest.approx(0, abs=1e-9)
    assert residuals[-1] > residuals[1] > 0
    assert all(b >= a - 1e-9 for a, b in zip(residuals[1:], residuals[2:]))


def test_batched_queries(manifold):
    residual, index = manifold.query(manifold.pad_positions[:10], -manifold.pad_normals[:10])
    assert residual.shape == index.shape == (10,)
    assert_allclose(residual, 0, atol=1e-9)


def test_cache_round_trip_and_rebuild_on_corruption(tmp_path, caplog):
    first = load_or_build_manifold(SMALL, cache_dir=str(tmp_path))
    files = list(tmp_path.glob('reachability-*.npz'))
    assert len(files) == 1
    again = load_or_build_manifold(SMALL, cache_dir=str(tmp_path))
    probe = first.pad_positions[:20] + 0.003, -first.pad_normals[:20]
    assert_allclose(again.query(*probe)[0], first.query(*probe)[0])
    assert_allclose(again.actuated, first.actuated)

    files[0].write_bytes(b'this is not an npz file')
    with caplog.at_level(logging.WARNING):
        rebuilt = load_or_build_manifold(SMALL, cache_dir=str(tmp_path))
    assert 'rebuilding' in caplog.text
    assert_allclose(rebuilt.codes, first.codes)
    assert_allclose(load_or_build_manifold(SMALL, cache_dir=str(tmp_path)).codes, first.codes)


def test_cache_key_changes_with_settings_and_urdf(tmp_path):
    from fingertip_grasp_ros.core.hand.urdf import default_urdf_path
    urdf = default_urdf_path()
    assert cache_key(SMALL, urdf) != cache_key(ReachabilityConfig(samples=401, seed=3), urdf)
    edited = tmp_path / 'hand.urdf'
    edited.write_text(open(urdf).read().replace('0.07 0 0', '0.071 0 0'))
    assert cache_key(SMALL, urdf) != cache_key(SMALL, str(edited))


def test_two_processes_building_at_once_leave_one_good_cache(tmp_path):
    import subprocess
    import sys
    code = ('from fingertip_grasp_ros.core.hand.reachability import *; import sys; '
            'm = load_or_build_manifold(ReachabilityConfig(samples=300, seed=1), '
            'cache_dir=sys.argv[1]); print(len(m.actuated))')
    runs = [subprocess.Popen([sys.executable, '-c', code, str(tmp_path)],
                             stdout=subprocess.PIPE, text=True) for _ in range(2)]
    outputs = [run.communicate(timeout=120)[0] for run in runs]
    assert all(run.returncode == 0 for run in runs) and all('300' in o for o in outputs)
    assert len(list(tmp_path.glob('reachability-*.npz'))) == 1
    assert not list(tmp_path.glob('.reachability-*'))  # no temporary left behind
    assert len(load_or_build_manifold(ReachabilityConfig(samples=300, seed=1),
                                      cache_dir=str(tmp_path)).actuated) == 300


def test_tip_contact_samples_touch_with_the_fingers_front_edges(manifold):
    """Every contact sample is its configuration touching with pads or tips as its flags say,
    and each can press."""
    config = manifold.config
    angle = np.radians(config.tip_angle_deg)
    tipped = np.flatnonzero(manifold.tips.any(axis=1))
    assert len(tipped) > len(manifold.actuated)  # most configurations have some tip mode
    with BarrettHand() as hand:
        for k in tipped[::97]:
            joints = manifold.joints(k)
            hand.set_joint_positions(coupled_joints(joints[0], joints[1:]))
            for finger, tip in enumerate(manifold.tips[k]):
                origin, rotation = hand.link_frame(f'f{finger + 1}_pad_link')
                point = origin + tip * config.tip_reach * rotation[:, 0]
                normal = (rotation @ [np.sin(angle), 0, np.cos(angle)] if tip
                          else rotation[:, 2])
                assert_allclose(manifold.contact_positions[k, finger], point, atol=1e-6)
                assert_allclose(manifold.contact_normals[k, finger], normal, atol=1e-6)
            positions, normals = manifold.contact_positions[k], manifold.contact_normals[k]
            towards = positions.mean(axis=0) - positions
            towards /= np.linalg.norm(towards, axis=1)[:, None]
            assert np.all(np.einsum('ij,ij->i', normals, towards) >= config.min_press_cosine)


def test_pads_only_is_the_first_mode(manifold):
    pads = build_manifold(ReachabilityConfig(samples=400, seed=3, tip_angle_deg=0))
    assert len(pads) == len(pads.actuated) == 400 and not pads.tips.any()
    assert_allclose(manifold.codes[:400], pads.codes)  # mode 0 numbers the configurations
    assert_allclose(manifold.configurations[:400], np.arange(400))


def test_a_thin_plate_pinch_is_nearer_a_tip_grasp_than_any_pad_grasp(manifold):
    """An 8 mm plate, fingers 1 and 2 on its top face 5 cm apart, the thumb underneath between
    them: pads face each other only with the fingers open, 10 cm apart, but the tips meet
    there."""
    pads = build_manifold(ReachabilityConfig(samples=400, seed=3, tip_angle_deg=0))
    contacts = np.array([[0.0, 0.025, 0.004], [0.0, -0.025, 0.004], [0.0, 0.0, -0.004]])
    normals = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
    with_tips, index = manifold.query(contacts, normals)
    pads_only, _ = pads.query(contacts, normals)
    assert with_tips < pads_only - 0.2
    assert manifold.tips[index].any()
