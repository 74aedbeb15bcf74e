"""The node's ``grasp/moveit`` topic: each plan's grasps as ``moveit_msgs/msg/Grasp``.

Offered only where ``moveit_msgs`` is importable (:func:`moveit_msgs_available`); the
``publish_moveit_grasps`` parameter turns the publishing off and on at run time. moveit_msgs
has no array of grasps, so each of a plan's grasps is one message, best first, its ``id``
naming the cloud's stamp, its rank and the plan's count (``'1712.000000001:1/3'``): a
subscriber knows when it holds a whole plan. Reliable and transient-local like the other
result topics, keeping as many messages as a plan can find (``grasp_count``'s upper bound), so
a late subscriber still gets the last plan whole (and older ones before it, told apart by the
stamp in their ids).
"""
from __future__ import annotations

from dataclasses import fields

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.ros.moveit_grasp import grasp_id, moveit_grasp, moveit_msgs_available

TOPIC = 'grasp/moveit'
#: The most grasps one plan publishes: ``grasp_count``'s upper bound.
MOST_GRASPS = int(next(item for item in fields(PlannerConfig)
                       if item.name == 'grasp_count').metadata['range'].high)
QOS = QoSProfile(depth=MOST_GRASPS, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.TRANSIENT_LOCAL)


class MoveItGraspTopic:
    """The ``grasp/moveit`` publisher of ``node``, or nothing without moveit_msgs.

    Parameters
    ----------
    node : rclpy.node.Node
    log : callable, optional
        ``log(level, text)`` for a grasp that cannot be converted (default: the node's
        logger, warning).
    """

    def __init__(self, node, log=None):
        self.available = moveit_msgs_available()
        self._log = log or (lambda level, text: node.get_logger().warning(text))
        self._publisher = None
        if self.available:
            from moveit_msgs.msg import Grasp as MoveItGrasp
            self._publisher = node.create_publisher(MoveItGrasp, TOPIC, QOS)
        else:
            node.get_logger().info(f'moveit_msgs is not importable: no {TOPIC} topic')

    def publish(self, grasps, header, enabled: bool = True,
                approach_distance: float | None = None) -> int:
        """Publish ``grasps`` (core Grasps in ``header``'s frame, best first); returns how many
        went out (0 when disabled or without moveit_msgs). ``approach_distance`` is passed to
        :func:`moveit_grasp`. A grasp that cannot be converted is skipped with a warning; the
        rest still go."""
        if self._publisher is None or not enabled:
            return 0
        sent = 0
        for rank, grasp in enumerate(grasps, start=1):
            try:
                message = moveit_grasp(grasp, header, grasp_id(header, rank, len(grasps)),
                                       approach_distance=approach_distance)
            except ValueError as error:
                self._log('warning', f'{TOPIC}: grasp {rank} not published: {error}')
                continue
            self._publisher.publish(message)
            sent += 1
        return sent
