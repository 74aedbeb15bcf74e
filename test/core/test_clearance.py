import numpy as np
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.hand.clearance import PALM_TOP, align_pads, palm_intrusion


def test_alignment_recovers_a_known_hand_pose(rng):
    pads = np.array([[-0.03, 0.0, 0.15], [0.03, 0.0, 0.15], [0.0, 0.06, 0.15]])
    pad_normals = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, -1.0, 0]])
    true_rotation = Rotation.random(random_state=1)
    true_translation = np.array([0.2, -0.1, 0.3])
    contacts = true_rotation.apply(pads) + true_translation
    outward = -true_rotation.apply(pad_normals)  # pads press into the object
    rotations, translations = align_pads(contacts, outward, pads[None], pad_normals[None], 0.02)
    assert_allclose(rotations[0], true_rotation.as_matrix(), atol=1e-9)
    assert_allclose(translations[0], true_translation, atol=1e-9)
    assert_allclose(np.linalg.det(rotations[0]), 1.0)


def test_palm_intrusion_measures_depth_below_the_knuckles():
    identity, origin = np.eye(3)[None], np.zeros((1, 3))
    above = np.array([[0.0, 0.0, PALM_TOP + 0.01]])          # between the fingers: fine
    beside = np.array([[0.2, 0.0, 0.05]])                     # outside the palm's radius
    inside = np.array([[0.01, 0.0, PALM_TOP - 0.02]])         # 2 cm into the palm
    assert palm_intrusion(above, identity, origin)[0] == 0
    assert palm_intrusion(beside, identity, origin)[0] == 0
    assert_allclose(palm_intrusion(np.vstack([above, inside]), identity, origin)[0], 0.02)
    moved = palm_intrusion(inside + [0, 0, 1.0], identity, np.array([[0, 0, 1.0]]))
    assert_allclose(moved[0], 0.02)
    assert palm_intrusion(np.zeros((0, 3)), identity, origin).shape == (1,)


def test_palm_height_is_the_lowest_point_of_the_palm_cylinder_above_a_plane():
    from scipy.spatial.transform import Rotation

    from fingertip_grasp_ros.core.hand.clearance import (
        PALM_BOTTOM, PALM_RADIUS, PALM_TOP, palm_height)
    up = np.array([0.0, 0.0, 1.0])
    # approaching straight down, the wrist 0.3 m up: the lowest point is the top (knuckles)
    down = Rotation.from_euler('x', np.pi).as_matrix()
    sideways = Rotation.from_euler('y', np.pi / 2).as_matrix()  # approach along +x
    upwards = np.eye(3)                                          # approach along +z: from below
    heights = palm_height(up, 0.0, [down, sideways, upwards], [[0, 0, 0.3]] * 3)
    assert np.allclose(heights, [0.3 - PALM_TOP, 0.3 - PALM_RADIUS, 0.3 + PALM_BOTTOM])
    # the plane z = 0.1 (offset -0.1) lowers every height by 0.1
    assert np.allclose(palm_height(up, -0.1, [down], [[0, 0, 0.3]]), 0.2 - PALM_TOP)
    # a tilted plane sees the tilted cylinder's rim, by brute force over its surface
    normal = np.array([0.3, -0.2, 1.0]) / np.linalg.norm([0.3, -0.2, 1.0])
    turn = Rotation.from_euler('xyz', [0.4, -1.1, 0.2]).as_matrix()
    angles = np.linspace(0, 2 * np.pi, 721)
    rim = np.column_stack([PALM_RADIUS * np.cos(angles), PALM_RADIUS * np.sin(angles)])
    points = np.concatenate([np.column_stack([rim, np.full(len(rim), z)])
                             for z in (PALM_BOTTOM, PALM_TOP)])
    lowest = np.min((points @ turn.T + [0.1, 0.0, 0.2]) @ normal + 0.05)
    assert np.isclose(palm_height(normal, 0.05, [turn], [[0.1, 0.0, 0.2]])[0], lowest,
                      atol=1e-5)
