"""``planner_node``: plans Barrett precision grasps on the clouds of ``points``.

Interfaces (``msg_docs/planner_node.md``): the typed service ``plan_grasp_typed`` and action
``plan_grasp`` (``fingertip_grasp_interfaces``), the ``std_srvs/Trigger`` service
``plan_grasp``, ``reset_fusion``, and the grasp topics.

The node only wires ROS to a :class:`~fingertip_grasp_ros.ros.plan_worker.PlanWorker`, which
holds the policy (which plan runs, what an answer says) and plans on its own thread. Threads:
the executor (a MultiThreadedExecutor) runs the cloud callback, which hands each cloud to the
worker; the services and the action, which are coroutines: each submits its request and
awaits an rclpy Future that the worker completes, so a waiting request holds no executor
thread. Parameters are bound by :class:`~fingertip_grasp_ros.ros.parameters.ParameterBinding`.
"""
from __future__ import annotations

import argparse
import os
import re
import signal
import sys
import threading
import time

import rclpy
from rclpy.action import CancelResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data)
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future
from geometry_msgs.msg import PoseArray, PoseStamped
from sensor_msgs.msg import JointState, PointCloud2
from std_msgs.msg import Header
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray
from fingertip_grasp_interfaces.action import PlanGrasp as PlanGraspAction
from fingertip_grasp_interfaces.msg import SceneObjects
from fingertip_grasp_interfaces.srv import PlanGrasp

from fingertip_grasp_ros.core.hand.reachability import load_or_build_manifold, manifold_cache_path
from fingertip_grasp_ros.core.hand.urdf import UrdfModel
from fingertip_grasp_ros.ros import messages
from fingertip_grasp_ros.ros.dds_profile import use_large_cloud_profile
from fingertip_grasp_ros.ros.moveit_topic import MoveItGraspTopic
from fingertip_grasp_ros.ros.delivery_order import (
    SETTLES_CANCELS, CloudIntake, SettlingActionServer)
from fingertip_grasp_ros.ros.parameters import ParameterBinding
from fingertip_grasp_ros.ros.plan_jobs import (
    BAD_REQUEST, CANCELLED, Publication, Reply, Waiter, reason_name)
from fingertip_grasp_ros.ros.plan_options import options_of_request
from fingertip_grasp_ros.ros.plan_worker import PlanWorker
from fingertip_grasp_ros.ros.scene_messages import scene_markers, scene_objects_message
from fingertip_grasp_ros.ros.stamps import stamp_text
from fingertip_grasp_ros.ros.tf_listener import TransformListener

#: Results are latched: a late subscriber still gets the last grasp.
RESULT_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
_LOG_THROTTLE = 2.0  # seconds between repeated warnings of one kind
#: Seconds the main loop waits for work before it looks at the stop flag again.
_SPIN_SLICE = 0.1


class PlannerNode(Node):
    """The grasp planner node; see the module docstring and msg_docs/planner_node.md."""

    def __init__(self, **kwargs):
        super().__init__('planner_node', **kwargs)
        self._binding = ParameterBinding(self, self._on_parameters)
        config = self._binding.config
        self._hand_model = UrdfModel()
        # Before any service is offered: on a new machine this is a one-time build.
        path = manifold_cache_path(config.reachability_config())
        self.get_logger().info(
            f'loading the reachability manifold from {path}' if os.path.exists(path) else
            f'building the reachability manifold (a one-time build, about half a minute), '
            f'to be cached in {path}')
        manifold = load_or_build_manifold(config.reachability_config())
        self.get_logger().info('reachability manifold ready')

        self._lock = threading.Lock()
        self._in_flight = 0            # service and action requests not yet answered
        self._goals = {}               # action goal id -> Waiter
        self._settled = {}             # goal id -> Future done once its cancel is settled
        self._cancelling = []          # (goal id, withdrawn Waiter or None) to settle
        self._logged = {}              # warning kind -> when it was last logged
        self._pose_pub = self.create_publisher(PoseStamped, 'grasp/pose', RESULT_QOS)
        self._joints_pub = self.create_publisher(JointState, 'grasp/joint_states', RESULT_QOS)
        self._preshape_pub = self.create_publisher(JointState, 'grasp/preshape', RESULT_QOS)
        self._candidates_pub = self.create_publisher(PoseArray, 'grasp/candidates', RESULT_QOS)
        self._markers_pub = self.create_publisher(MarkerArray, 'grasp/markers', RESULT_QOS)
        self._moveit = MoveItGraspTopic(self, log=self._log)
        self._scene_pub = self.create_publisher(SceneObjects, 'scene/objects', RESULT_QOS)
        self._scene_markers_pub = self.create_publisher(MarkerArray, 'scene/markers',
                                                        RESULT_QOS)
        self._tf = TransformListener(self)
        self._worker = PlanWorker(
            config, self._binding.settings, manifold, lookup=self._lookup,
            publish=self._publish, log=self._log, wake=self._wake,
            now_ns=lambda: self.get_clock().now().nanoseconds,
            topic=self.resolve_topic_name('points'))
        self._intake = CloudIntake()
        self._cloud_sub = self.create_subscription(
            PointCloud2, 'points', self._on_cloud, qos_profile_sensor_data,
            callback_group=self._intake)
        requests = ReentrantCallbackGroup()
        self.create_service(Trigger, 'plan_grasp', self._on_plan_grasp, callback_group=requests)
        self.create_service(PlanGrasp, 'plan_grasp_typed', self._on_plan_grasp_typed,
                            callback_group=requests)
        self.create_service(Trigger, 'reset_fusion', self._on_reset_fusion,
                            callback_group=requests)
        self._action = SettlingActionServer(
            self, PlanGraspAction, 'plan_grasp', self._execute_goal,
            cancel_callback=self._on_cancel_goal, callback_group=ReentrantCallbackGroup(),
            after_cancel=self._settle_cancels)
        self._worker.start()
        self.get_logger().info(
            f'planning on "{self.resolve_topic_name("points")}" (auto_plan '
            f'{self._binding.settings["auto_plan"]}); services "'
            f'{self.resolve_service_name("plan_grasp_typed")}", "'
            f'{self.resolve_service_name("plan_grasp")}", action "'
            f'{self.resolve_service_name("plan_grasp")}"')

    # -- parameters --------------------------------------------------------------------------
    def _on_parameters(self, config, settings) -> None:
        self._worker.configure(config, settings)

    def set_parameters(self, parameter_list):
        """Each parameter on its own (as ROS defines it): the valid ones apply, each refusal
        is logged."""
        results = super().set_parameters(parameter_list)
        for parameter, result in zip(parameter_list, results):
            if not result.successful:
                self.get_logger().warning(
                    f'parameter {parameter.name} refused ({parameter.value!r}): '
                    f'{result.reason}')
        return results

    def set_parameters_atomically(self, parameter_list):
        """All or none; a refusal is logged. The set_parameters service calls this once per
        parameter."""
        result = super().set_parameters_atomically(parameter_list)
        if not result.successful:
            names = ', '.join(p.name for p in parameter_list)
            self.get_logger().warning(f'parameter {names} refused: {result.reason}')
        return result

    # -- what the worker is given ------------------------------------------------------------
    def _lookup(self, target: str, source: str, stamp: int, wait: float):
        """``source`` to ``target`` at ``stamp`` (ns; 0: the latest), waiting up to ``wait``
        seconds for /tf to bring it."""
        return self._tf.wait_lookup(target, source, stamp or None, wait,
                                    give_up=self._worker.stopping.is_set)

    def _log(self, level: str, text: str) -> None:
        """One line per kind of message every few seconds (a kind: the text without its
        numbers)."""
        if level != 'info':
            kind = (level, re.sub(r'[0-9.]+', '#', text)[:60])
            now = time.monotonic()
            with self._lock:
                if now - self._logged.get(kind, -_LOG_THROTTLE) < _LOG_THROTTLE:
                    return
                self._logged[kind] = now
        logger = self.get_logger()  # one call per severity: rclpy ties a call to one
        if level == 'error':
            logger.error(text)
        elif level == 'warning':
            logger.warning(text)
        else:
            logger.info(text)

    def _wake(self) -> None:
        executor = self.executor
        if executor is not None:  # a Future set from another thread wakes nobody
            try:
                executor.wake()
            except Exception:  # noqa: BLE001 - an executor being shut down
                pass

    def _publish(self, publication: Publication) -> None:
        if not self.context.ok():
            return
        header = Header(stamp=publication.cloud_header.stamp, frame_id=publication.frame)
        if publication.scene is not None:  # first: a grasp's subscriber may look it up
            self._scene_pub.publish(scene_objects_message(publication.scene, header))
            self._scene_markers_pub.publish(scene_markers(publication.scene, header))
        if not publication.grasps:
            return
        grasp = publication.grasps[0]
        markers = messages.grasp_markers(grasp, header, publication.friction, self._hand_model,
                                         publication.unit_positions, publication.unit_cells)
        self._pose_pub.publish(messages.pose_stamped(grasp, header))
        self._joints_pub.publish(messages.joint_state(grasp, header))
        self._preshape_pub.publish(messages.joint_state(grasp, header, preshape=True))
        self._candidates_pub.publish(messages.pose_array(publication.grasps, header))
        self._markers_pub.publish(markers)
        settings = self._binding.settings
        self._moveit.publish(publication.grasps, header, settings['publish_moveit_grasps'],
                             approach_distance=settings['pregrasp_distance'])
        cloud = publication.cloud_header
        self.get_logger().info(f"grasp of cloud '{cloud.frame_id}' @ {stamp_text(cloud.stamp)} "
                               f"published in '{publication.frame}': "
                               f'Q {grasp.quality:.4f}, R {grasp.residual:.3f}')

    # -- clouds and requests -----------------------------------------------------------------
    def _on_cloud(self, message: PointCloud2) -> None:
        self._worker.receive(message)

    @property
    def counters(self) -> dict:
        """A consistent copy of the counts: received, rejected, dropped, preempted, planned,
        published, failed."""
        return self._worker.counters

    async def _answer(self, waiter: Waiter, cloud) -> Reply:
        with self._lock:
            self._in_flight += 1
        try:
            if cloud is None or int(cloud.width) * int(cloud.height) == 0:
                # The newest cloud: every cloud delivered before this request first.
                self._intake.take_waiting(self._cloud_sub, self._on_cloud)
            self._worker.submit(waiter, cloud)
            return await waiter.future
        finally:
            with self._lock:
                self._in_flight -= 1

    def _grasp_messages(self, reply: Reply) -> list:
        header = Header(stamp=reply.header.stamp, frame_id=reply.frame) if reply.grasps else None
        return [messages.grasp_message(g, header, reply.pregrasp_distance)
                for g in reply.grasps]

    async def _on_plan_grasp(self, request, response):
        reply = await self._answer(Waiter(Future()), None)
        response.success = reply.success
        header = reply.header
        cloud = (f"cloud '{header.frame_id}' @ {stamp_text(header.stamp)}"
                 if header is not None and header.frame_id else 'no cloud')
        response.message = f'{reason_name(reply.reason)}: {reply.message} ({cloud})'
        return response

    async def _typed_answer(self, waiter: Waiter, request) -> Reply:
        """The reply to a typed request (service or goal): planned, or BAD_REQUEST at once."""
        try:
            waiter.options = options_of_request(request)
        except ValueError as error:
            self._log('warning', f'request refused: {error}')
            return Reply(False, BAD_REQUEST, f'bad request: {error}', None)
        return await self._answer(waiter, request.cloud)

    def _filled(self, answer, reply: Reply):
        """The service response or action result ``answer`` with ``reply``'s fields."""
        answer.success, answer.reason, answer.message = reply.success, reply.reason, reply.message
        answer.cloud_header = reply.header if reply.header is not None else Header()
        answer.grasps = self._grasp_messages(reply)
        answer.scene = scene_objects_message(reply.scene, answer.cloud_header)
        return answer

    async def _on_plan_grasp_typed(self, request, response):
        reply = await self._typed_answer(
            Waiter(Future(), request.max_grasps, request.target_frame), request)
        return self._filled(response, reply)

    def _on_reset_fusion(self, request, response):
        forgotten = self._worker.reset_fusion()
        response.success = True
        response.message = f'{forgotten} stored cloud{"s" * (forgotten != 1)} forgotten'
        return response

    async def _execute_goal(self, goal_handle):
        request = goal_handle.request

        def feedback(stage, rounds, best_quality):
            goal_handle.publish_feedback(PlanGraspAction.Feedback(
                stage=stage, rounds=max(0, int(rounds)), best_quality=float(best_quality)))
        waiter = Waiter(Future(), request.max_grasps, request.target_frame, feedback)
        goal_id = bytes(goal_handle.goal_id.uuid)
        with self._lock:
            self._goals[goal_id] = waiter
            # A cancel accepted before the goal executed: answered CANCELLED once submitted.
            waiter.cancelled = goal_id in self._settled or goal_handle.is_cancel_requested
        try:
            reply = await self._typed_answer(waiter, request)
            with self._lock:
                settled = self._settled.get(goal_id)
            if reply.reason == CANCELLED and settled is not None:
                await settled  # until rclpy has marked the goal CANCELING
        finally:
            with self._lock:
                self._goals.pop(goal_id, None)
                self._settled.pop(goal_id, None)
        result = self._filled(PlanGraspAction.Result(), reply)
        if reply.reason == CANCELLED and goal_handle.is_cancel_requested:
            goal_handle.canceled()
        elif reply.success:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return result

    def _on_cancel_goal(self, goal_handle) -> CancelResponse:
        """Accept a cancel: a goal not yet planned or planning stops; its CANCELLED answer
        follows once rclpy has marked it CANCELING (:meth:`_settle_cancels`)."""
        goal_id = bytes(goal_handle.goal_id.uuid)
        with self._lock:
            self._settled.setdefault(goal_id, Future())
            waiter = self._goals.get(goal_id)
        withdrawn = waiter is not None and self._worker.withdraw(waiter)
        with self._lock:
            self._cancelling.append((goal_id, waiter if withdrawn else None))
        if not SETTLES_CANCELS:
            self._settle_cancels()
        return CancelResponse.ACCEPT

    def _settle_cancels(self) -> None:
        with self._lock:
            cancelling, self._cancelling = self._cancelling, []
            settled = [self._settled.get(goal_id) for goal_id, _ in cancelling]
        for (_, waiter), future in zip(cancelling, settled):
            if future is not None and not future.done():
                future.set_result(True)
            if waiter is not None:
                header = waiter.job.header if waiter.job is not None else None
                self._worker.complete(waiter, Reply(
                    False, CANCELLED, 'cancelled before a grasp was found', header))
        self._wake()

    @property
    def idle(self) -> bool:
        """No plan running and none waiting."""
        return self._worker.idle

    @property
    def requests_in_flight(self) -> int:
        """Service calls and action goals not yet answered."""
        with self._lock:
            return self._in_flight

    # -- life cycle --------------------------------------------------------------------------
    def begin_shutdown(self) -> None:
        """Plan nothing more: the running plan stops within milliseconds, and every request
        waiting or arriving from now on is answered SHUTTING_DOWN."""
        self._worker.begin_shutdown()
        self._tf.wake()  # a plan waiting for /tf gives up now

    def stop(self, timeout: float = 10.0) -> bool:
        """Shut down (:meth:`begin_shutdown`) and join the worker."""
        self.begin_shutdown()
        return self._worker.stop(timeout)

    def destroy_node(self):
        self._action.destroy()  # a waitable: Node.destroy_node leaves it
        return super().destroy_node()


USAGE = """Hierarchical Fingertip Space grasp planner for the Barrett hand.

  ros2 run fingertip_grasp_ros planner_node [--ros-args -r points:=/camera/depth/points
      -p fingertip_radius:=0.026 --params-file share/fingertip_grasp_ros/config/planner.yaml]

Subscribes:  points (sensor_msgs/PointCloud2), /tf, /tf_static
Publishes:   grasp/pose, grasp/joint_states, grasp/preshape, grasp/candidates, grasp/markers,
             grasp/moveit (moveit_msgs/msg/Grasp, where moveit_msgs is importable),
             scene/objects (fingertip_grasp_interfaces/msg/SceneObjects), scene/markers
Services:    plan_grasp_typed (fingertip_grasp_interfaces/srv/PlanGrasp),
             plan_grasp (std_srvs/srv/Trigger), reset_fusion (std_srvs/srv/Trigger)
Action:      plan_grasp (fingertip_grasp_interfaces/action/PlanGrasp)
Loads share/fingertip_grasp_ros/config/fastdds_large_clouds.xml as the Fast DDS profile unless
FASTRTPS_DEFAULT_PROFILES_FILE or FASTDDS_DEFAULT_PROFILES_FILE is set.
Interface documentation: share/fingertip_grasp_ros/msg_docs/planner_node.md
"""


def main(args=None) -> int:
    argv = sys.argv[1:] if args is None else list(args)
    ros_start = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
    parser = argparse.ArgumentParser(prog='planner_node', description=USAGE,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.parse_args(argv[:ros_start])
    use_large_cloud_profile()  # before rclpy creates a participant
    # Our own SIGINT/SIGTERM handling: rclpy's handler now and then failed to wake a
    # MultiThreadedExecutor blocked in its wait (about 1 SIGTERM in 8 right after a plan left
    # the node spinning for good), so the executor spins in short slices and the Python
    # handlers, which run between them, end the loop.
    rclpy.init(args=['planner_node'] + argv, signal_handler_options=SignalHandlerOptions.NO)
    stop_requested = threading.Event()
    for number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(number, lambda *_: stop_requested.set())
    node = executor = None
    code = 0
    try:
        node = PlannerNode()
        executor = MultiThreadedExecutor(num_threads=4)
        executor.add_node(node)
        while not stop_requested.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=_SPIN_SLICE)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ParameterException, ValueError) as error:  # a bad -p or parameter file value
        print(f'planner_node: {error}', file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            node.begin_shutdown()
            if executor is not None and rclpy.ok():
                # Every waiting request now has its answer: send them before stopping.
                end = time.monotonic() + 3.0
                while node.requests_in_flight and time.monotonic() < end:
                    executor.spin_once(timeout_sec=0.05)
                for _ in range(4):
                    executor.spin_once(timeout_sec=0.02)
            node.stop()
        if executor is not None:
            # its thread pool is otherwise joined only at interpreter exit, after whatever
            # callback is still running
            executor.shutdown(timeout_sec=5.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
