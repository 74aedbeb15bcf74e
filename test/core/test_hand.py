import numpy as np
import pytest
from numpy.testing import assert_allclose

from fingertip_grasp_ros.core.hand.barrett import DISTAL_RATIO, JOINT_NAMES, coupled_joints
from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
from fingertip_grasp_ros.core.geometry.mesh import make_box

REST_BEND = 0.733  # the distal joint's fixed rest bend in the URDF


def pad_by_hand(finger, spread, flex, distal):
    """Pad centre and normal from the published figures (docs/hand.md), by hand:
    knuckle 50 mm, flex axis at z 75.4 mm, proximal 70 mm, pad 52 mm along the distal link and
    7 mm out of its inner face."""
    z = np.array([0.0, 0.0, 1.0])
    if finger == 0:
        pivot, u = np.array([-0.025, 0, 0.0415]), np.array([-np.sin(spread), -np.cos(spread), 0])
    elif finger == 1:
        pivot, u = np.array([0.025, 0, 0.0415]), np.array([np.sin(spread), -np.cos(spread), 0])
    if finger in (0, 1):
        flex_axis = pivot + 0.05 * u + 0.0339 * z
    else:
        flex_axis, u = np.array([0, 0.05, 0.0754]), np.array([0.0, 1.0, 0.0])
    joint = flex_axis + 0.07 * (np.cos(flex) * u + np.sin(flex) * z)
    phi = flex + REST_BEND + distal
    along = np.cos(phi) * u + np.sin(phi) * z
    inward = -np.sin(phi) * u + np.cos(phi) * z
    return joint + 0.052 * along + 0.007 * inward, inward


@pytest.fixture
def hand():
    with BarrettHand() as h:
        yield h


@pytest.mark.parametrize('spread, flex', [
    (0.0, (0.0, 0.0, 0.0)),                 # all zero: fingers open flat
    (np.pi, (2.44, 2.44, 2.44)),           # all at their upper limits
    (np.pi / 3, (0.7, 1.1, 0.4)),
])
def test_pad_frames_match_the_published_kinematics(hand, spread, flex):
    hand.set_configuration(spread, flex)
    positions, normals = hand.pad_frames()
    joints = hand.joint_positions()
    for finger, distal_index in zip(range(3), (2, 5, 7)):
        position, normal = pad_by_hand(finger, spread, flex[finger], joints[distal_index])
        assert_allclose(positions[finger], position, atol=1e-6)
        assert_allclose(normals[finger], normal, atol=1e-6)


def test_zero_configuration_by_the_numbers(hand):
    """Fingers open flat: finger 1's pad is 154 mm out along -y, 115 mm up."""
    positions, _ = hand.pad_frames()
    assert_allclose(positions[0], [-0.025, -0.1540, 0.1154], atol=2e-4)


def test_distal_follows_the_coupling_up_to_its_limit():
    joints = coupled_joints(0.5, [0.3, 1.2, 2.44])
    assert_allclose(joints[[2, 5, 7]], [0.3 * DISTAL_RATIO, 1.2 * DISTAL_RATIO, 2.44 / 3])
    assert joints[0] == joints[3] == 0.5  # one spread drives both fingers
    assert len(joints) == len(JOINT_NAMES)


def test_spreading_fingers_mirror_each_other(hand):
    mirror = np.diag([-1.0, 1.0, 1.0])
    for spread in (0.0, 0.4, 1.5, 3.0):
        hand.set_configuration(spread, [0.9, 0.9, 0.2])
        positions, normals = hand.pad_frames()
        assert_allclose(positions[1], mirror @ positions[0], atol=1e-6)
        assert_allclose(normals[1], mirror @ normals[0], atol=1e-6)


def test_closing_on_a_box_stops_with_the_pads_on_its_faces(hand):
    """A 20 cm box between F3 and F1/F2: the pads end flat on its faces (y = +-0.1)."""
    width = 0.2
    hand.load_object(make_box((0.12, width, 0.1)).transformed(translation=(0, 0, 0.17)))
    hand.set_configuration(0.0, [0.0, 0.0, 0.0])
    assert hand.colliding_links() == set()
    contacts = hand.close_until_contact(step=0.02, tolerance=1e-4)
    assert [c.link for c in contacts] == ['f1_distal_link', 'f2_distal_link', 'f3_distal_link']
    positions, normals = hand.pad_frames()
    assert_allclose(np.abs(positions[:, 1]), width / 2, atol=2e-3)
    assert_allclose(normals[:, 1], [1, 1, -1], atol=0.02)  # each pad faces its box face
    assert hand.colliding_links(margin=2e-3) == set()


def test_closing_on_a_narrow_box_touches_both_faces(hand):
    hand.load_object(make_box((0.1, 0.06, 0.1)).transformed(translation=(0, 0, 0.14)))
    hand.set_configuration(0.0, [0.0, 0.0, 0.0])
    contacts = hand.close_until_contact()
    assert all(c is not None for c in contacts)
    assert_allclose([c.position[1] for c in contacts], [-0.03, -0.03, 0.03], atol=2e-3)
    assert_allclose([c.normal[1] for c in contacts], [-1, -1, 1], atol=1e-6)


@pytest.mark.parametrize('width, height', [(0.04, 0.16), (0.06, 0.14), (0.08, 0.13)])
def test_fingers_touch_a_narrow_box_at_their_pad_frames(hand, width, height):
    """The pad frame is the fingertip, where closing fingers meet an object between them:
    realisation aims it at the contacts, so it must be where the touch happens (it was the
    distal link's middle, 2-3 cm short of the touch)."""
    hand.load_object(make_box((0.1, width, 0.1)).transformed(translation=(0, 0, height)))
    hand.set_configuration(0.0, [0.0, 0.0, 0.0])
    contacts = hand.close_until_contact()
    positions, _ = hand.pad_frames()
    assert all(c is not None for c in contacts)
    for contact, pad in zip(contacts, positions):
        assert np.linalg.norm(contact.position - pad) < 0.01


def test_breakaway_keeps_the_distal_closing(hand):
    """A bar across finger 3's proximal link stops it; the distal closes on past 1/3."""
    hand.load_object(make_box((0.06, 0.01, 0.01)).transformed(translation=(0, 0.09, 0.105)))
    hand.set_configuration(0.0, [0.0, 0.0, 0.0])
    hand.close_until_contact(fingers=(2,))
    joints = hand.joint_positions()
    assert 0.2 < joints[6] < 1.2
    assert joints[7] > joints[6] * DISTAL_RATIO + 0.05


def test_a_hand_pushed_into_the_object_reports_a_palm_collision(hand):
    """The object surface cuts through the palm (a collision body is its surface, so a palm
    wholly inside a closed mesh touches nothing: realisation never gets there from outside)."""
    hand.load_object(make_box((0.3, 0.3, 0.3)).transformed(translation=(0, 0, 0.2)))
    hand.set_configuration(0.0, [0.0, 0.0, 0.0])
    assert 'palm_link' in hand.colliding_links()
    hand.set_pose([0, 0, -0.1], [0, 0, 0, 1])
    assert hand.colliding_links() == set()


def test_self_collision_of_crossing_fingers(hand):
    hand.set_configuration(0.0, [0.5, 0.5, 0.5])
    assert hand.self_collisions() == []
    # Fingers 1 and 2 facing each other (spread 90 deg) and curled: their tips cross.
    hand.set_configuration(np.pi / 2, [2.0, 2.0, 0.0])
    assert ('f1_distal_link', 'f2_distal_link') in hand.self_collisions()


def test_two_hands_in_one_process_do_not_disturb_each_other():
    with BarrettHand() as first, BarrettHand() as second:
        first.set_configuration(1.0, [1.0, 1.0, 1.0])
        first.set_pose([0.3, 0, 0], [0, 0, 0, 1])
        first.load_object(make_box((0.3, 0.3, 0.3)).transformed(translation=(0.3, 0, 0)))
        second.set_configuration(0.0, [0.0, 0.0, 0.0])
        reference, _ = second.pad_frames()
        moved, _ = first.pad_frames()
        assert not np.allclose(moved, reference)
        with BarrettHand() as third:
            assert_allclose(second.pad_frames()[0], third.pad_frames()[0])
        with pytest.raises(RuntimeError, match='no object'):
            second.object_contacts()
        assert first.colliding_links()


def test_bad_joint_values_are_rejected(hand):
    with pytest.raises(ValueError, match='8 finite'):
        hand.set_joint_positions([0.0] * 7)
    with pytest.raises(ValueError, match='8 finite'):
        hand.set_joint_positions([np.nan] * 8)


def test_a_partial_view_cloud_becomes_a_collision_surface(hand):
    """Only the seen side of a box exists: the reconstructed surface still stops a finger."""
    from fingertip_grasp_ros.sim.scanner import VirtualDepthSensor
    box = make_box((0.1, 0.06, 0.1)).transformed(translation=(0, 0, 0.14))
    cloud = VirtualDepthSensor(box).partial_cloud(direction=(0, -1, 0.3))
    assert np.all(cloud.normals[:, 1] < 0.5)  # nothing of the +y face was seen
    hand.load_object_cloud(cloud)
    hand.set_configuration(0.0, [0.0, 0.0, 0.0])
    contacts = hand.close_until_contact(fingers=(0,))
    assert contacts[0] is not None
    assert contacts[0].position[1] == pytest.approx(-0.03, abs=3e-3)


def test_closing_stops_a_finger_before_the_table():
    """A hand just above a table, fingers opening downwards towards it: each finger stops
    short of the table's margin and says so, none goes into it."""
    from fingertip_grasp_ros.core.geometry.mesh import make_box
    with BarrettHand() as hand:
        hand.load_object(make_box((0.01, 0.01, 0.01)).transformed(translation=(5.0, 0, 0)))
        hand.load_support_plane([0.0, 0.0, 1.0], 0.0, margin=0.005)
        # palm 14 cm above the table, approach straight down: closed fingers reach below it
        hand.set_pose([0.0, 0.0, 0.14], [1.0, 0.0, 0.0, 0.0])
        hand.set_configuration(0.0, [0.0, 0.0, 0.0])
        assert not hand.support_contacts()
        touches = hand.close_until_contact(step=0.05)
        assert touches == [None, None, None]
        assert hand.stopped_at_support == {0, 1, 2}
        assert min(c.distance for c in hand.support_contacts(0.1)) > 0.0
        assert not hand.support_contacts()  # all kept above the 5 mm margin
