"""The URDF in numpy: found without a ROS index, and its kinematics agree with pybullet's."""
import numpy as np
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.hand.barrett import JOINT_NAMES, coupled_joints
from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
from fingertip_grasp_ros.core.hand.urdf import UrdfModel, default_urdf_path


def test_the_urdf_is_found_and_read():
    model = UrdfModel(default_urdf_path())
    assert model.root == 'palm_link'
    assert set(JOINT_NAMES) <= set(model.joints)
    assert model.joints['f1_proximal_joint'].effort > 0
    kinds = {shape.kind for shape in model.shapes}
    assert kinds == {'box', 'cylinder'}


def test_link_frames_match_pybullet(rng):
    model = UrdfModel()
    with BarrettHand() as hand:
        for _ in range(5):
            joints = coupled_joints(rng.uniform(0, np.pi), rng.uniform(0, 2.44, 3))
            hand.set_joint_positions(joints)
            frames = model.link_frames(dict(zip(JOINT_NAMES, joints)))
            for link in ('f1_distal_link', 'f2_pad_link', 'f3_proximal_link'):
                position, rotation = hand.link_frame(link)
                assert_allclose(frames[link][:3, 3], position, atol=1e-6)
                assert_allclose(frames[link][:3, :3], rotation, atol=1e-6)


def test_posed_shapes_follow_the_palm_pose():
    model = UrdfModel()
    joints = dict(zip(JOINT_NAMES, coupled_joints(0.3, [1.0, 1.0, 1.0])))
    here = model.posed_shapes(joints, np.zeros(3), [0, 0, 0, 1.0])
    turn = Rotation.from_euler('z', 0.7)
    moved = model.posed_shapes(joints, [0.1, -0.2, 0.3], turn.as_quat())
    assert len(here) == len(moved) == len(model.shapes)
    for (link, kind, size, p0, q0), (_, _, _, p1, q1) in zip(here, moved):
        assert_allclose(p1, turn.apply(p0) + [0.1, -0.2, 0.3], atol=1e-12)
        assert_allclose(np.abs(np.dot(q1, (turn * Rotation.from_quat(q0)).as_quat())), 1.0,
                        atol=1e-12)
