"""The search's table check sees the fingers: the distal links' corners, placed by the pad
kinematics, are where pybullet has the links, and on a segmented view of a bumpy object every
hypothesis the search calls clear of the table keeps its distal links above the table's
margin, closed on the contacts, half open and pre-shaped."""
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.hand.barrett import FINGERS, opened_flex
from fingertip_grasp_ros.core.hand.clearance import align_pads
from fingertip_grasp_ros.core.hand.finger_corners import (
    CLOSING_SHARES, distal_corners_in_pads, finger_corners, lowest_corner_height)
from fingertip_grasp_ros.core.hand.pad_kinematics import PadKinematics
from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand

DISTAL_LINKS = [f'{finger}_distal_link' for finger in FINGERS]


def distal_heights(hand: BarrettHand) -> float:
    """The lowest distal link's signed distance to the hand's support plane, by pybullet."""
    return min(contact.distance for contact in hand.support_contacts(1.0, DISTAL_LINKS))


def test_batched_link_points_are_the_pad_frames_of_each_configuration(rng):
    kinematics = PadKinematics()
    actuated = np.column_stack([rng.uniform(0, np.pi, 6), rng.uniform(0, 2.4, (6, 3))])
    points = rng.normal(scale=0.02, size=(3, 4, 3))
    placed = kinematics.link_points(actuated, points)
    assert placed.shape == (6, 3, 4, 3)
    for k, joints in enumerate(actuated):
        for p in range(4):
            assert_allclose(placed[k, :, p], kinematics.pad_frames(joints, points=points[:, p])[0],
                            atol=1e-12)


def test_the_pad_centre_lies_on_its_distal_links_inner_face():
    corners = distal_corners_in_pads()
    assert corners.shape == (3, 8, 3)
    for box in corners:  # the pad frame's origin on the face the pad normal (z) leaves
        low, high = box.min(axis=0), box.max(axis=0)
        assert low[0] < 0 < high[0] and low[1] < 0 < high[1]
        assert_allclose(high[2], 0.0, atol=1e-9)
        assert low[2] < -0.005  # the link's thickness is behind the pad


def test_lowest_corner_is_the_distal_links_lowest_point_as_pybullet_has_it(rng):
    # Configurations within the joint limits, the distal joints not clipped by the coupling.
    actuated = np.column_stack([rng.uniform(0, np.pi, 8), rng.uniform(0.1, 2.4, (8, 3))])
    corners = finger_corners(SimpleNamespace(actuated=actuated), 0.25)
    assert corners.shape == (8, 72, 3)
    up, offset = np.array([0.0, 0.0, 1.0]), 0.0
    hand = BarrettHand()
    try:
        hand.load_support_plane(up, offset)
        for k, joints in enumerate(actuated):
            rotation = Rotation.random(random_state=k)
            position = np.array([0.0, 0.0, 0.4])
            hand.set_pose(position, rotation.as_quat())
            for share, rows in zip(CLOSING_SHARES, (slice(0, 24), slice(24, 48),
                                                    slice(48, 72))):
                flex = opened_flex(joints[1:], share * 0.25)
                hand.set_configuration(joints[0], flex)
                lowest = lowest_corner_height(corners[k:k + 1, rows], up, offset,
                                              rotation.as_matrix()[None], position[None])
                assert_allclose(lowest[0], distal_heights(hand), atol=1e-3)
    finally:
        hand.close()


@pytest.fixture(scope='module')
def bumpy_view():
    """A segmented view of random_402 (bumpy, 8 cm tall), the table's up given, prepared."""
    from fingertip_grasp_ros.core.planner import GraspPlanner
    from fingertip_grasp_ros.core.planner_config import PlannerConfig
    from fingertip_grasp_ros.sim.objects import load_object
    from fingertip_grasp_ros.sim.tabletop import TabletopScene

    frame = TabletopScene(load_object('random_402')).view(rng=np.random.default_rng(0))
    cloud = replace(frame.segmented_cloud(), up=frame.up_optical)
    with GraspPlanner(PlannerConfig()) as planner:
        prepared, _ = planner.prepare(cloud)
    return prepared


def test_hypotheses_the_search_calls_clear_keep_the_fingers_above_the_table(bumpy_view,
                                                                            manifold):
    from fingertip_grasp_ros.core.planner_config import PlannerConfig
    from fingertip_grasp_ros.core.space.search import GraspObjective, SearchConfig

    config = PlannerConfig()
    plane = bumpy_view.scene.plane
    objective = GraspObjective(bumpy_view.hierarchy, manifold, config.stage(SearchConfig),
                               bumpy_view.obstacle_points, plane, config.table_margin,
                               preshape_opening=config.preshape_opening)
    units = len(bumpy_view.hierarchy.space)
    picker = np.random.default_rng(0)
    hand = BarrettHand()
    clear = refused = 0
    try:
        hand.load_support_plane(plane.normal, plane.offset)
        for _ in range(150):
            cells = tuple(int(c) for c in picker.choice(units, 3, replace=False))
            value = objective(0, cells)
            if value.below_support > 0:
                refused += 1
                continue
            clear += 1
            contacts, normals = objective.contacts(0, cells)
            sample = value.sample
            rotation, translation = align_pads(
                contacts, normals, manifold.contact_positions[sample][None],
                manifold.contact_normals[sample][None], config.normal_weight)
            hand.set_pose(translation[0], Rotation.from_matrix(rotation[0]).as_quat())
            joints = manifold.joints(sample)
            for share in CLOSING_SHARES:
                hand.set_configuration(joints[0], opened_flex(
                    joints[1:], share * config.preshape_opening))
                assert distal_heights(hand) > config.table_margin - 1e-3, cells
    finally:
        hand.close()
    # The check has work on this view: some hypotheses are refused, some pass.
    assert clear > 0 and refused > 0, (clear, refused)
