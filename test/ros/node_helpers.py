"""Helpers shared by the node tests: waiting, publishing until received, service calls, the
partial-view settings and clouds the node tests plan on."""
import time

import numpy as np

from rclpy.parameter import Parameter

from fingertip_grasp_ros.ros.pointcloud2 import pack_cloud, to_ros_message


def wait_for(predicate, timeout=30.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.02)
    return False


def publish_until_received(node, publisher, message, count=1, attempts=100, wait=0.3):
    """Publish a best-effort message until the node has counted ``count`` more clouds, up to
    ``attempts`` times, waiting ``wait`` seconds after each."""
    target = node.counters['received'] + count
    for _ in range(attempts):
        publisher.publish(message)
        if wait_for(lambda: node.counters['received'] >= target, wait):
            return
    raise AssertionError('the node never received the cloud')


def call_service(client, request, timeout=120.0):
    # Not a test module, so pytest does not rewrite its asserts and python -O drops them:
    # every check here raises by itself.
    if not client.wait_for_service(timeout_sec=10.0):
        raise AssertionError(f'no service {client.srv_name}')
    future = client.call_async(request)
    if not wait_for(future.done, timeout):
        raise AssertionError(f'no answer from {client.srv_name}')
    return future.result()


def stamp_text(stamp) -> str:
    return f'{stamp.sec}.{stamp.nanosec:09d}'


def cloud_message(points, frame, stamp, organized_shape=None):
    message = to_ros_message(pack_cloud(points, organized_shape=organized_shape), frame)
    message.header.stamp = stamp
    return message


def no_z_message(frame, stamp):
    """A cloud the node must refuse: x and y only."""
    message = cloud_message(np.random.default_rng(0).uniform(size=(100, 3)), frame, stamp)
    message.fields = [f for f in message.fields if f.name != 'z']
    return message


#: Planner settings for the partial bunny view: with mu = 1 (rubber pads) its grasps take 2-7
#: rounds, with mu = 0.5 2-25 (a single view offers few opposing normals; README, "Partial
#: views"), so tests stay quick and far from their limits.
# max_cloud_age off: the tests' clouds carry made-up stamps (sec=10, 100, ...).
PARTIAL_VIEW_PARAMETERS = [Parameter('friction', value=1.0), Parameter('max_rounds', value=80),
                           Parameter('time_budget', value=60.0),
                           Parameter('plan_timeout', value=90.0), Parameter('seed', value=4),
                           Parameter('max_cloud_age', value=0.0)]


def call(client, timeout=120.0):
    """Call the Trigger service ``plan_grasp`` and return its answer."""
    from std_srvs.srv import Trigger
    return call_service(client, Trigger.Request(), timeout)


def optical_cloud_message(view, stamp, frame='camera_depth_optical', dense=False):
    """The view in the camera's optical frame: organised 640x480 with NaN holes, or (dense)
    only its valid points."""
    points = view.points_optical().reshape(-1, 3)
    if dense:
        message = to_ros_message(pack_cloud(points[np.isfinite(points).all(axis=1)]), frame)
    else:
        message = to_ros_message(pack_cloud(points, organized_shape=view.points.shape[:2]),
                                 frame)
    message.header.stamp = stamp
    return message


def fixed_grasp(squeeze=0.1, up=(0.0, 0.0, 1.0), lift=0.12, frame='world'):
    """A fixed grasp, execution-ready as the planner makes it (hand trajectory, palm path),
    joints well inside limits."""
    from scipy.spatial.transform import Rotation
    from fingertip_grasp_ros.core.hand.barrett import JOINT_NAMES, coupled_joints
    from fingertip_grasp_ros.core.hand.trajectory import (
        PREGRASP_DISTANCE, hand_trajectory, palm_path)
    from fingertip_grasp_ros.core.planner_results import Grasp
    quat = Rotation.from_euler('xyz', [0.3, -0.2, 1.1]).as_quat()
    joints = coupled_joints(0.2, [1.2, 1.1, 1.3])
    preshape = coupled_joints(0.2, [0.9, 0.8, 1.0])
    position = np.array([0.1, -0.05, 0.4])
    contacts = np.array([[0.03, 0.01, 0.1], [0.03, -0.01, 0.1], [-0.03, 0.0, 0.1]])
    return Grasp(JOINT_NAMES, joints, preshape, position, quat, contacts, contacts, contacts,
                 0.04, 0.1, -0.01, 0.002, frame,
                 trajectory=hand_trajectory(preshape, joints, squeeze),
                 palm_path=palm_path(position, quat, np.asarray(up), PREGRASP_DISTANCE, lift))


def message_fields(value):
    """A ROS message as nested dicts of its fields in the message's order (sequences as
    lists), the layout ``ros2 topic echo`` prints."""
    if hasattr(value, 'get_fields_and_field_types'):
        return {name: message_fields(getattr(value, name))
                for name in value.get_fields_and_field_types()}
    if isinstance(value, (list, tuple, np.ndarray)) or type(value).__name__ == 'array':
        return [message_fields(item) for item in value]
    return value


def assert_same_fields(actual, expected, path='', rel=1e-6):
    """``actual`` and ``expected`` (nested dicts and lists) hold the same keys in the same
    order and equal values, floats within ``rel`` (float32 fields round)."""
    import pytest
    if isinstance(expected, dict):
        assert isinstance(actual, dict) and list(actual) == list(expected), (path, actual)
        for key in expected:
            assert_same_fields(actual[key], expected[key], f'{path}.{key}', rel)
    elif isinstance(expected, list):
        assert isinstance(actual, list) and len(actual) == len(expected), (path, actual)
        for k, (a, e) in enumerate(zip(actual, expected)):
            assert_same_fields(a, e, f'{path}[{k}]', rel)
    elif isinstance(expected, float):
        assert actual == pytest.approx(expected, rel=rel, abs=1e-12), path
    else:
        assert actual == expected and type(actual) is type(expected), (path, actual, expected)
