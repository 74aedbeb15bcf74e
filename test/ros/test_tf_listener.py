"""TransformListener with real rclpy publishers of /tf and /tf_static: in one context, from
another process, with bad transforms and a backward jump of ROS time."""
import math
import subprocess
import sys

import pytest
import rclpy
from numpy.testing import assert_allclose
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import TransformStamped
from rosgraph_msgs.msg import Clock
from tf2_msgs.msg import TFMessage

from fingertip_grasp_ros.core.geometry.transform_buffer import ExtrapolationError, UnknownFrameError
from fingertip_grasp_ros.ros.tf_listener import TF_QOS, TF_STATIC_QOS, TransformListener

import node_helpers

#: The type hash real ROS 2 Jazzy systems report for /tf (tf2_msgs/msg/TFMessage).
TFMESSAGE_TYPE_HASH = 'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087'
#: What tf2_ros's StaticTransformBroadcaster publishes with: keep last 1, transient local.
STATIC_BROADCASTER_QOS = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                                    reliability=ReliabilityPolicy.RELIABLE)
S = 1_000_000_000


def wait_for(predicate, timeout=15.0):
    return node_helpers.wait_for(predicate, timeout)


def transform(parent, child, stamp_ns, translation, yaw_deg=0.0, quat_xyzw=None):
    message = TransformStamped()
    message.header.frame_id = parent
    message.child_frame_id = child
    message.header.stamp = Time(sec=stamp_ns // S, nanosec=stamp_ns % S)
    message.transform.translation.x, message.transform.translation.y, \
        message.transform.translation.z = (float(v) for v in translation)
    if quat_xyzw is None:
        half = math.radians(yaw_deg) / 2
        quat_xyzw = (0.0, 0.0, math.sin(half), math.cos(half))
    rotation = message.transform.rotation
    rotation.x, rotation.y, rotation.z, rotation.w = (float(v) for v in quat_xyzw)
    return message


# The listeners' subscriptions go with their node, which the spin fixture destroys after it
# stopped the executor: destroying them under a spinning executor can raise InvalidHandle in
# its thread (rclpy 7.1.6).


@pytest.fixture
def listener(ros_context, spin):
    return TransformListener(spin(rclpy.create_node('tf_listener_test', context=ros_context)))


def test_static_and_dynamic_transforms_are_received_and_looked_up(ros_context, spin):
    broadcaster = spin(rclpy.create_node('tf_broadcaster_test', context=ros_context))
    static = broadcaster.create_publisher(TFMessage, '/tf_static', STATIC_BROADCASTER_QOS)
    # Published before any listener exists: transient-local delivers it late.
    static.publish(TFMessage(transforms=[transform('world', 'base', 0, (1.0, 0.0, 0.0))]))
    listener = TransformListener(spin(rclpy.create_node('tf_listener_test',
                                                        context=ros_context)))
    dynamic = broadcaster.create_publisher(TFMessage, '/tf', TF_QOS)
    assert wait_for(lambda: dynamic.get_subscription_count() > 0)
    dynamic.publish(TFMessage(transforms=[transform('base', 'camera', 10 * S,
                                                    (0.0, 0.0, 1.0), yaw_deg=0)]))
    dynamic.publish(TFMessage(transforms=[transform('base', 'camera', 12 * S,
                                                    (0.0, 0.0, 1.2), yaw_deg=90)]))
    buffer = listener.buffer
    assert wait_for(lambda: buffer.can_transform('world', 'base'))  # the latched static
    assert wait_for(lambda: buffer.can_transform('world', 'camera', 12 * S))
    midway = buffer.lookup('world', 'camera', 11 * S)
    half = math.sqrt(0.5)
    assert_allclose(midway.apply([1.0, 0.0, 0.0]), [1.0 + half, half, 1.1], atol=1e-9)
    assert_allclose(buffer.lookup('camera', 'world').apply([1.0, 1.0, 1.2]),
                    [1.0, 0.0, 0.0], atol=1e-9)
    assert listener.received == 3 and listener.rejected == 0
    with pytest.raises(ExtrapolationError, match='data from 10.0'):
        buffer.lookup('world', 'camera', 13 * S)


def test_subscriptions_use_tf2_qos_and_the_real_tf2_msgs_type_hash(listener):
    node = listener._node
    by_topic = {topic: node.get_subscriptions_info_by_topic(topic)
                for topic in ('/tf', '/tf_static')}
    for topic, infos in by_topic.items():
        assert len(infos) == 1, topic
        assert infos[0].topic_type == 'tf2_msgs/msg/TFMessage'
        assert str(infos[0].topic_type_hash) == TFMESSAGE_TYPE_HASH
        assert infos[0].qos_profile.reliability == ReliabilityPolicy.RELIABLE
    assert by_topic['/tf'][0].qos_profile.durability == DurabilityPolicy.VOLATILE
    assert by_topic['/tf_static'][0].qos_profile.durability == \
        DurabilityPolicy.TRANSIENT_LOCAL
    assert TF_STATIC_QOS.depth == 100 and TF_QOS.depth == 100


def test_bad_transforms_are_skipped_and_the_rest_still_used(ros_context, spin, listener):
    publisher = spin(rclpy.create_node('tf_bad_test', context=ros_context)).create_publisher(
        TFMessage, '/tf', TF_QOS)
    assert wait_for(lambda: publisher.get_subscription_count() > 0)
    publisher.publish(TFMessage(transforms=[
        transform('world', 'nan_frame', S, (math.nan, 0.0, 0.0)),
        transform('world', 'zero_quat', S, (0.0, 0.0, 0.0), quat_xyzw=(0, 0, 0, 0)),
        transform('', 'no_parent', S, (0.0, 0.0, 0.0)),
        transform('world', '', S, (0.0, 0.0, 0.0)),
        transform('world', 'good', S, (0.0, 2.0, 0.0)),
    ]))
    assert wait_for(lambda: listener.received + listener.rejected >= 5)
    assert (listener.received, listener.rejected) == (1, 4)
    assert listener.buffer.frames() == ['good', 'world']
    # The callbacks keep working after the refusals.
    publisher.publish(TFMessage(transforms=[transform('world', 'good', 2 * S, (0, 3.0, 0))]))
    assert wait_for(lambda: listener.received == 2)
    assert_allclose(listener.buffer.lookup('world', 'good', 3 * S // 2).translation,
                    [0.0, 2.5, 0.0], atol=1e-9)
    with pytest.raises(UnknownFrameError, match="'nan_frame'"):
        listener.buffer.lookup('world', 'nan_frame')


def test_destroy_removes_both_subscriptions(ros_context):
    node = rclpy.create_node('tf_destroy_test', context=ros_context)  # not spinning
    try:
        listener = TransformListener(node)
        assert (node.count_subscribers('/tf'), node.count_subscribers('/tf_static')) == (1, 1)
        listener.destroy()
        assert (node.count_subscribers('/tf'), node.count_subscribers('/tf_static')) == (0, 0)
        listener.destroy()  # twice is harmless
    finally:
        node.destroy_node()


def test_backward_jump_of_ros_time_clears_the_buffer(ros_context, spin):
    node = spin(rclpy.create_node('tf_sim_time_test', context=ros_context,
                                  parameter_overrides=[Parameter('use_sim_time', value=True)]))
    listener = TransformListener(node)
    clock = spin(rclpy.create_node('clock_test', context=ros_context)).create_publisher(
        Clock, '/clock', 10)
    assert wait_for(lambda: clock.get_subscription_count() > 0)
    clock.publish(Clock(clock=Time(sec=100)))
    assert wait_for(lambda: node.get_clock().now().nanoseconds == 100 * S)
    listener.buffer.set_transform('world', 'base', 100 * S, [0, 0, 0], [0, 0, 0, 1])
    clock.publish(Clock(clock=Time(sec=50)))  # the bag starts again
    assert wait_for(lambda: listener.buffer.frames() == [])


BROADCASTER_PROCESS = '''
import time, rclpy
from rclpy.qos import QoSProfile, DurabilityPolicy
from geometry_msgs.msg import TransformStamped
from tf2_msgs.msg import TFMessage
rclpy.init()
node = rclpy.create_node('tf_broadcaster_process')
static = node.create_publisher(TFMessage, '/tf_static',
                               QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
dynamic = node.create_publisher(TFMessage, '/tf', 100)
def make(parent, child, sec, x):
    t = TransformStamped()
    t.header.frame_id, t.child_frame_id = parent, child
    t.header.stamp.sec = sec
    t.transform.translation.x = x
    t.transform.rotation.w = 1.0
    return t
static.publish(TFMessage(transforms=[make('map', 'odom', 0, 5.0)]))
deadline = time.monotonic() + 30
while dynamic.get_subscription_count() == 0 and time.monotonic() < deadline:
    time.sleep(0.05)
for sec in (1, 2, 3):
    dynamic.publish(TFMessage(transforms=[make('odom', 'base', sec, float(sec))]))
time.sleep(2.0)
node.destroy_node()
rclpy.shutdown()
'''


def test_transforms_from_another_process(listener):
    process = subprocess.Popen([sys.executable, '-c', BROADCASTER_PROCESS],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert wait_for(lambda: listener.buffer.can_transform('map', 'base', 3 * S), 30.0), \
            f'nothing received; broadcaster said: {process.communicate(timeout=30)[0]}'
        assert_allclose(listener.buffer.lookup('map', 'base', 5 * S // 2).translation,
                        [7.5, 0.0, 0.0], atol=1e-9)
        assert_allclose(listener.buffer.lookup('base', 'map').translation, [-8.0, 0.0, 0.0],
                        atol=1e-9)
        assert process.wait(timeout=30) == 0
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()


def test_a_lookup_waits_for_the_transform_to_arrive_and_a_wake_can_end_the_wait(
        ros_context, spin, listener):
    import threading
    broadcaster = spin(rclpy.create_node('tf_wait_broadcaster', context=ros_context))
    publisher = broadcaster.create_publisher(TFMessage, '/tf', TF_QOS)
    assert wait_for(lambda: publisher.get_subscription_count() > 0)
    found, failed = [], []

    def look_up():
        try:
            found.append(listener.wait_lookup('world', 'camera', 5 * S, timeout=60.0))
        except Exception as error:  # noqa: BLE001 - the test reports it
            failed.append(error)
    waiting = threading.Thread(target=look_up)
    waiting.start()
    publisher.publish(TFMessage(transforms=[transform('world', 'camera', 5 * S, (1, 2, 3))]))
    waiting.join(60.0)
    assert not failed and found, failed
    assert_allclose(found[0].translation, (1, 2, 3))
    # Given up on: a wake ends a long wait at once, with the lookup's error.
    stop = threading.Event()
    waiting = threading.Thread(target=lambda: failed.append(pytest.raises(
        UnknownFrameError, listener.wait_lookup, 'world', 'nowhere', None, 600.0,
        stop.is_set)))
    waiting.start()
    stop.set()
    listener.wake()
    waiting.join(60.0)
    assert not waiting.is_alive() and len(failed) == 1
