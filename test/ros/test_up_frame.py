"""The node's up_frame: the planned cloud's up is that frame's +z from TF at the cloud's stamp
(the policy, without DDS); a frame TF cannot place is said and up left to be estimated."""
import numpy as np
from builtin_interfaces.msg import Time
from numpy.testing import assert_allclose
from std_msgs.msg import Header

from fingertip_grasp_ros.core.geometry.cloud import PointCloud
from fingertip_grasp_ros.core.geometry.transform_buffer import RigidTransform, TransformError
from fingertip_grasp_ros.ros.cloud_views import cloud_to_plan
from fingertip_grasp_ros.ros.plan_jobs import CloudItem

SETTINGS = {'sensor_frame': '', 'viewpoint': (float('nan'),) * 3, 'target_frame': ''}


def item():
    points = np.random.default_rng(0).random((50, 3)) * 0.1 + [0, 0, 0.5]
    cloud = PointCloud(points, viewpoint=np.zeros(3), frame_id='camera_optical')
    return CloudItem(Header(stamp=Time(sec=5), frame_id='camera_optical'), ('a',), cloud)


def test_up_frame_gives_the_cloud_its_up():
    down_40 = np.radians(40)
    # base_link's axes in the camera's optical frame: its +z is (0, -cos, -sin) there
    rotation = np.array([[1.0, 0, 0], [0, np.sin(down_40), -np.cos(down_40)],
                         [0, -np.cos(down_40), -np.sin(down_40)]])
    rotation[:, 0] = np.cross(rotation[:, 1], rotation[:, 2])
    asked = []

    def lookup(target, source, stamp_ns):
        asked.append((target, source, stamp_ns))
        return RigidTransform(rotation, np.zeros(3))
    planned = cloud_to_plan([item()], {**SETTINGS, 'up_frame': 'base_link'}, lookup)
    assert asked == [('camera_optical', 'base_link', 5 * 10 ** 9)]
    assert_allclose(planned.cloud.up, [0, -np.cos(down_40), -np.sin(down_40)], atol=1e-12)
    assert cloud_to_plan([item()], SETTINGS, lookup).cloud.up is None  # not set: not asked


def test_an_up_frame_tf_cannot_place_is_said():
    def lookup(target, source, stamp_ns):
        raise TransformError(f'no transform from {source}')
    planned = cloud_to_plan([item()], {**SETTINGS, 'up_frame': 'base_link'}, lookup)
    assert planned.cloud.up is None and "up_frame 'base_link'" in planned.note
