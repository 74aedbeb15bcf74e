"""TransformListener: feeds a core TransformBuffer from ``/tf`` and ``/tf_static``.

There is no tf2 wheel, so this stands in for tf2_ros's TransformListener with the same topics
and QoS: ``/tf`` reliable, volatile, keep last 100; ``/tf_static`` reliable, transient-local,
keep last 100 (a late listener still gets every static broadcaster's latched message). The
messages are ``tf2_msgs/msg/TFMessage``, from the tf2_msgs package built into the venv (or the
system's in a ROS workspace), so the type hash matches every other tf2 node's.

A callback never raises into the executor: a transform the buffer refuses (NaN, a zero
quaternion, an empty or equal frame id, a loop) is skipped with one throttled warning, and the
message's other transforms are still used. :meth:`TransformListener.wait_lookup` waits for a
transform on a condition the callbacks signal, never by polling. When ROS time jumps backwards (a bag played again
with ``--clock``) the buffer is cleared, as tf2_ros's Buffer does, since every new sample would
otherwise be older than the kept history.
"""
from __future__ import annotations

import threading
import time

from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.clock import JumpThreshold, TimeJump
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from tf2_msgs.msg import TFMessage

from fingertip_grasp_ros.core.geometry.transform_buffer import (
    ExtrapolationPastError, RigidTransform, TransformBuffer, TransformError)
from fingertip_grasp_ros.ros.stamps import stamp_ns

#: QoS of tf2_ros's listener on /tf.
TF_QOS = QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
#: QoS of tf2_ros's listener on /tf_static.
TF_STATIC_QOS = QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST,
                           reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)
_LOG_THROTTLE = 5.0  # seconds between two warnings of one kind


class TransformListener:
    """Subscribes ``/tf`` and ``/tf_static`` on ``node`` and adds each transform to ``buffer``.

    Parameters
    ----------
    node : rclpy.node.Node
        The node that owns the subscriptions (and whose clock is watched for jumps).
    buffer : TransformBuffer, optional
        Where the transforms go; a new one (10 s history) when omitted.
    callback_group : rclpy.callback_groups.CallbackGroup, optional
        For both subscriptions; by default a reentrant group of their own (as tf2_ros), so
        they never wait for the node's other callbacks.

    Attributes
    ----------
    buffer : TransformBuffer
    received : int
        Transforms added so far.
    rejected : int
        Transforms skipped as invalid or older than the buffer's history.
    """

    def __init__(self, node: Node, buffer: TransformBuffer | None = None, *,
                 callback_group=None):
        self.buffer = buffer if buffer is not None else TransformBuffer()
        self.received = 0
        self.rejected = 0
        self._node = node
        self._arrived = threading.Condition()  # notified when transforms were added
        group = callback_group if callback_group is not None else ReentrantCallbackGroup()
        self._subscriptions = [
            node.create_subscription(TFMessage, '/tf', self._on_tf, TF_QOS,
                                     callback_group=group),
            node.create_subscription(TFMessage, '/tf_static', self._on_tf_static,
                                     TF_STATIC_QOS, callback_group=group),
        ]
        self._jump_handle = node.get_clock().create_jump_callback(
            JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-1),
                          on_clock_change=True),
            post_callback=self._on_time_jump)

    def destroy(self) -> None:
        """Remove the subscriptions and the clock's jump callback (the buffer is kept).

        Call it with the node's executor stopped, or just destroy the node: destroying a
        subscription under a spinning executor can raise InvalidHandle in the executor's
        thread (rclpy 7.1.6).
        """
        for subscription in self._subscriptions:
            self._node.destroy_subscription(subscription)
        self._subscriptions = []
        if self._jump_handle is not None:
            self._jump_handle.unregister()
            self._jump_handle = None

    def wait_lookup(self, target_frame: str, source_frame: str, stamp_ns=None,
                    timeout: float = 0.0, give_up=None) -> RigidTransform:
        """The buffer's lookup, waiting up to ``timeout`` seconds for /tf to bring what it
        needs.

        The wait sleeps until a message adds transforms (or :meth:`wake` is called) and then
        tries again. A stamp older than the history kept fails at once: waiting cannot bring
        it back.

        Parameters
        ----------
        stamp_ns : int or None
            ROS time, nanoseconds; None for the latest.
        give_up : callable, optional
            ``give_up()`` true ends the wait early (checked whenever the wait wakes).

        Raises
        ------
        TransformError
            The last lookup's error when the wait ends without the transform.
        """
        deadline = time.monotonic() + max(0.0, float(timeout))
        with self._arrived:
            while True:
                try:
                    return self.buffer.lookup(target_frame, source_frame, stamp_ns)
                except ExtrapolationPastError:
                    raise
                except TransformError:
                    remaining = deadline - time.monotonic()
                    if remaining <= 0 or (give_up is not None and give_up()):
                        raise
                    self._arrived.wait(remaining)

    def wake(self) -> None:
        """Wake every :meth:`wait_lookup`, which then checks its ``give_up``."""
        with self._arrived:
            self._arrived.notify_all()

    def _on_tf(self, message: TFMessage) -> None:
        self._add(message, static=False)

    def _on_tf_static(self, message: TFMessage) -> None:
        self._add(message, static=True)

    def _add(self, message: TFMessage, static: bool) -> None:
        topic = '/tf_static' if static else '/tf'
        try:
            transforms = list(message.transforms)
        except Exception as error:  # noqa: BLE001 - never raise into the executor
            self._warn(f'{topic}: unreadable message skipped: {error}')
            return
        for transform in transforms:
            try:
                translation = transform.transform.translation
                rotation = transform.transform.rotation
                stored = self.buffer.set_transform(
                    transform.header.frame_id, transform.child_frame_id,
                    stamp_ns(transform.header.stamp),
                    (translation.x, translation.y, translation.z),
                    (rotation.x, rotation.y, rotation.z, rotation.w), static=static)
            except Exception as error:  # noqa: BLE001 - ValueError, or anything unforeseen
                self.rejected += 1
                self._warn(f'{topic}: transform skipped: {error}')
                continue
            if stored:
                self.received += 1
            else:
                self.rejected += 1
                self._warn(f'{topic}: transform {transform.header.frame_id!r} -> '
                           f'{transform.child_frame_id!r} skipped: its stamp is older than '
                           f'the {self.buffer.cache_ns / 1e9:g} s of history kept')
        self.wake()

    def _on_time_jump(self, jump: TimeJump) -> None:
        try:
            self.buffer.clear()
            self._node.get_logger().info(
                f'ROS time jumped ({jump.clock_change}, {jump.delta.nanoseconds / 1e9:+.3f} s): '
                'transform buffer cleared')
        except Exception:  # noqa: BLE001 - a raising jump callback stops later ones
            pass

    def _warn(self, text: str) -> None:
        self._node.get_logger().warning(text, throttle_duration_sec=_LOG_THROTTLE)
