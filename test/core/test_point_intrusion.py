"""Points inside the hand at a grasp, from the URDF's collision primitives, at fixed joints and
poses (no planning)."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.hand.barrett import coupled_joints
from fingertip_grasp_ros.core.hand.point_intrusion import points_in_hand
from fingertip_grasp_ros.core.hand.urdf import UrdfModel

#: The palm plate's centre (palm_link frame): its box is 76 x 46 x 12 mm about it.
PALM_PLATE = np.array([0.0, 0.0, 0.072])
CLOSED = coupled_joints(0.5, [1.2, 1.2, 1.2])


@pytest.fixture(scope='module')
def model():
    return UrdfModel()


def distal_box_centre(model, joints, finger='f1'):
    """The centre (palm frame) of a finger's distal link box, and that box."""
    from fingertip_grasp_ros.core.hand.barrett import JOINT_NAMES
    frames = model.link_frames(dict(zip(JOINT_NAMES, joints)))
    shape = next(s for s in model.shapes if s.link == f'{finger}_distal_link' and s.kind == 'box')
    pose = frames[shape.link] @ shape.origin
    return pose, shape


def test_a_point_in_the_palm_is_inside_and_one_far_away_is_not(model):
    points = np.array([PALM_PLATE, [0.0, 0.0, 0.6], [0.3, 0.0, 0.0]])
    found = points_in_hand(model, CLOSED, np.zeros(3), [0, 0, 0, 1], points, 0.003, 0.006)
    assert found.count == 1
    assert found.links == ('palm_link',)
    assert found.deepest > 0.005


def test_the_depth_allowed_decides_a_point_just_inside_a_face(model):
    # 1 mm below the palm plate's top face (z = 0.078): inside by 1 mm
    point = np.array([[0.0, 0.0, 0.077]])
    strict = points_in_hand(model, CLOSED, np.zeros(3), [0, 0, 0, 1], point, 0.0, 0.0)
    lenient = points_in_hand(model, CLOSED, np.zeros(3), [0, 0, 0, 1], point, 0.002, 0.002)
    assert strict.count == 1 and lenient.count == 0


def test_distal_links_have_their_own_depth(model):
    pose, shape = distal_box_centre(model, CLOSED)
    # 3 mm inside the distal box's +z face (its face towards the object when closing)
    local = np.array([0.0, 0.0, shape.dimensions[2] / 2 - 0.003])
    point = (pose[:3, :3] @ local + pose[:3, 3])[None]
    assert points_in_hand(model, CLOSED, np.zeros(3), [0, 0, 0, 1], point, 0.0, 0.002).count == 1
    found = points_in_hand(model, CLOSED, np.zeros(3), [0, 0, 0, 1], point, 0.0, 0.006)
    assert found.count == 0


def test_the_hand_and_the_points_moved_together_find_the_same_points(model, rng):
    points = PALM_PLATE + rng.uniform(-0.15, 0.15, size=(4000, 3))
    here = points_in_hand(model, CLOSED, np.zeros(3), [0, 0, 0, 1], points, 0.0, 0.0)
    turn = Rotation.from_rotvec([0.3, -1.1, 0.7])
    shift = np.array([0.2, -0.4, 0.5])
    there = points_in_hand(model, CLOSED, shift, turn.as_quat(), turn.apply(points) + shift,
                           0.0, 0.0)
    assert here.count > 0
    assert (there.count, there.links) == (here.count, here.links)


def test_bad_shapes_are_refused(model):
    with pytest.raises(ValueError, match='points must have shape'):
        points_in_hand(model, CLOSED, np.zeros(3), [0, 0, 0, 1], np.zeros(3), 0.0, 0.0)
    with pytest.raises(ValueError, match='joint positions'):
        points_in_hand(model, CLOSED[:4], np.zeros(3), [0, 0, 0, 1], np.zeros((1, 3)), 0, 0)
