"""Helpers shared by the node tests: waiting, publishing until received, service calls."""
import time

import numpy as np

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
