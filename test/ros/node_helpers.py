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
