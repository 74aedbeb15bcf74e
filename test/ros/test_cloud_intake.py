"""A request for the newest cloud takes the clouds waiting before it, and no more: under a
stream faster than the node converts clouds, a new one is always waiting, and the request
must still be submitted."""
import threading
import time

import pytest

rclpy = pytest.importorskip('rclpy', reason='rclpy (ROS 2 Jazzy wheels) is not installed')

from rclpy.qos import HistoryPolicy, QoSProfile  # noqa: E402
from std_msgs.msg import UInt32  # noqa: E402

from fingertip_grasp_ros.ros.delivery_order import CloudIntake, waiting_bound  # noqa: E402

from node_helpers import wait_for  # noqa: E402

DEPTH = 5


def test_taking_the_waiting_clouds_ends_under_a_stream_that_never_stops(ros_context):
    node = rclpy.create_node('intake_test', context=ros_context)
    try:
        qos = QoSProfile(depth=DEPTH, history=HistoryPolicy.KEEP_LAST)
        intake = CloudIntake()
        publisher = node.create_publisher(UInt32, 'stream', qos)
        subscription = node.create_subscription(UInt32, 'stream', lambda _: None, qos,
                                                callback_group=intake)
        assert wait_for(lambda: publisher.get_subscription_count() == 1, 10.0)
        taken = []

        def convert(message):  # slower than the stream: the next cloud is out before it ends
            taken.append(message.data)
            publisher.publish(UInt32(data=message.data + 1))
            time.sleep(0.02)

        publisher.publish(UInt32(data=0))
        result = []

        def request():  # as a request does, until the first cloud has come
            while not taken:
                result.append(intake.take_waiting(subscription, convert))
        taker = threading.Thread(target=request, daemon=True)
        taker.start()
        assert wait_for(lambda: taken, 10.0)  # the first cloud arrived and was taken
        taker.join(timeout=60.0)  # a guard against a hang, not a speed check
        assert not taker.is_alive(), f'still taking after {len(taken)} clouds'
        assert result[-1] == len(taken) and 1 <= len(taken) <= DEPTH, (result, taken)
    finally:
        node.destroy_node()


def test_the_bound_is_the_history_depth(ros_context):
    node = rclpy.create_node('intake_bound_test', context=ros_context)
    try:
        keep_last = node.create_subscription(UInt32, 'a', lambda _: None,
                                             QoSProfile(depth=7))
        keep_all = node.create_subscription(
            UInt32, 'b', lambda _: None,
            QoSProfile(depth=0, history=HistoryPolicy.KEEP_ALL))
        assert waiting_bound(keep_last) == 7
        assert waiting_bound(keep_all) >= 7
    finally:
        node.destroy_node()
