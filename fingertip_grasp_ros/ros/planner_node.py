"""``planner_node``: plans Barrett precision grasps on the clouds of ``points``.

Interfaces (``msg_docs/planner_node.md``): the typed service ``plan_grasp_typed`` and action
``plan_grasp`` (``fingertip_grasp_interfaces``), the ``std_srvs/Trigger`` service
``plan_grasp``, ``reset_fusion``, and the grasp topics.

Threads: the executor (a MultiThreadedExecutor) runs the cloud callback, which validates and
converts a cloud and records it as the newest; the services and the action, which are
coroutines: each puts its request on a plan job (:mod:`~fingertip_grasp_ros.ros.plan_jobs`)
and awaits an rclpy Future that the worker completes, so a waiting request holds no executor
thread. One worker thread plans every job, one at a time, and publishes. A cloud is planned
once: a request for a cloud that is being or was planned gets that plan's answer.
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import time
import traceback
from collections import deque
from dataclasses import fields, replace

import rclpy
from rclpy.action import ActionServer, CancelResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data)
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future
from rcl_interfaces.msg import SetParametersResult
from geometry_msgs.msg import PoseArray, PoseStamped
from sensor_msgs.msg import JointState, PointCloud2
from std_msgs.msg import Header
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray
from fingertip_grasp_interfaces.action import PlanGrasp as PlanGraspAction
from fingertip_grasp_interfaces.srv import PlanGrasp

from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.core.hand.reachability import load_or_build_manifold, manifold_cache_path
from fingertip_grasp_ros.core.geometry.transform_buffer import (
    ExtrapolationPastError, RigidTransform, TransformError)
from fingertip_grasp_ros.core.hand.urdf import UrdfModel
from fingertip_grasp_ros.ros import messages
from fingertip_grasp_ros.ros.cloud_views import (
    cloud_to_plan, needs_viewpoint, no_viewpoint_text, viewpoint_configured)
from fingertip_grasp_ros.ros.dds_profile import use_large_cloud_profile
from fingertip_grasp_ros.ros.parameters import (
    NODE_PARAMETERS, coerce_parameter, parameter_declarations, validate_node_parameter,
    validated_config)
from fingertip_grasp_ros.ros.plan_jobs import (
    CANCELLED, CLOUD_REFUSED, NO_CLOUD, NO_TRANSFORM, OK, PLANNER_ERROR, SHUTTING_DOWN,
    STALE_CLOUD, Answer, CloudItem, JobBoard, Refusal, Reply, Waiter, cloud_key, reason_name,
    result_reason, stamp_ns, stamp_text)
from fingertip_grasp_ros.ros.pointcloud2 import to_point_cloud
from fingertip_grasp_ros.ros.tf_listener import TransformListener

#: Results are latched: a late subscriber still gets the last grasp.
RESULT_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
_LOG_THROTTLE = 2.0  # seconds between repeated warnings of one kind
#: Seconds the main loop waits for work before it looks at the stop flag again.
_SPIN_SLICE = 0.1
#: Most grasps one plan looks for (PlannerConfig.grasp_count's bound).
_MOST_GRASPS = 100
#: Settings a plan's result depends on besides the planner's configuration.
_PLAN_SETTINGS = ('sensor_frame', 'viewpoint', 'target_frame', 'fuse_clouds')


def _planner_key(config: PlannerConfig) -> PlannerConfig:
    """What a GraspPlanner must be rebuilt for (grasp_count is read per plan)."""
    return replace(config, grasp_count=1)


def _grasps_wanted(waiter: Waiter, default_count: int) -> int:
    """How many grasps a request asks for: its ``max_grasps`` (0: ``default_count``, the
    grasp_count parameter), at most :data:`_MOST_GRASPS`."""
    return min(waiter.max_grasps or default_count, _MOST_GRASPS)


class PlannerNode(Node):
    """The grasp planner node; see the module docstring and msg_docs/planner_node.md."""

    def __init__(self, **kwargs):
        super().__init__('planner_node', **kwargs)
        # ROS reads "-p friction:=1" (and "[0, 0, 1]") as integers; a double parameter takes
        # them as doubles. rclpy keeps command-line and parameter-file values here.
        overrides = getattr(self, '_parameter_overrides', None)
        self._defaults = {}
        for name, default, descriptor in parameter_declarations():
            if isinstance(overrides, dict) and name in overrides:
                overrides[name] = coerce_parameter(default, overrides[name])
            self.declare_parameter(name, default, descriptor)
            self._defaults[name] = default
        self._config = validated_config(PlannerConfig(), {
            item.name: self.get_parameter(item.name).value for item in fields(PlannerConfig)})
        self._settings = {}
        for parameter in NODE_PARAMETERS:
            value = coerce_parameter(parameter.default, self.get_parameter(parameter.name)).value
            validate_node_parameter(parameter.name, value)
            self._settings[parameter.name] = (tuple(float(v) for v in value)
                                              if isinstance(parameter.default, tuple) else value)
        self.add_pre_set_parameters_callback(self._coerce_parameters)
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

        self._hand_model = UrdfModel()
        # Before any service is offered: on a new machine this is a one-time build.
        path = manifold_cache_path(self._config.reachability_config())
        self.get_logger().info(
            f'loading the reachability manifold from {path}' if os.path.exists(path) else
            f'building the reachability manifold (a one-time build, about half a minute), '
            f'to be cached in {path}')
        self._manifold = load_or_build_manifold(self._config.reachability_config())
        self.get_logger().info('reachability manifold ready')

        self._lock = threading.Condition()
        self._board = JobBoard()
        self._newest: CloudItem | None = None
        self._views: deque = deque()   # accepted clouds of points, newest last
        self._reset = False            # reset_fusion since the last cloud
        self._stopping = threading.Event()
        self._counts = {'received': 0, 'rejected': 0, 'dropped': 0, 'planned': 0,
                        'published': 0, 'failed': 0}
        self._in_flight = 0            # service and action requests not yet answered
        self._goals = {}               # action goal id -> Waiter

        self._pose_pub = self.create_publisher(PoseStamped, 'grasp/pose', RESULT_QOS)
        self._joints_pub = self.create_publisher(JointState, 'grasp/joint_states', RESULT_QOS)
        self._preshape_pub = self.create_publisher(JointState, 'grasp/preshape', RESULT_QOS)
        self._candidates_pub = self.create_publisher(PoseArray, 'grasp/candidates', RESULT_QOS)
        self._markers_pub = self.create_publisher(MarkerArray, 'grasp/markers', RESULT_QOS)
        self._tf = TransformListener(self)
        self.create_subscription(PointCloud2, 'points', self._on_cloud, qos_profile_sensor_data,
                                 callback_group=MutuallyExclusiveCallbackGroup())
        requests = ReentrantCallbackGroup()
        self.create_service(Trigger, 'plan_grasp', self._on_plan_grasp, callback_group=requests)
        self.create_service(PlanGrasp, 'plan_grasp_typed', self._on_plan_grasp_typed,
                            callback_group=requests)
        self.create_service(Trigger, 'reset_fusion', self._on_reset_fusion,
                            callback_group=requests)
        self._action = ActionServer(self, PlanGraspAction, 'plan_grasp', self._execute_goal,
                                    cancel_callback=self._on_cancel_goal,
                                    callback_group=ReentrantCallbackGroup())
        self._worker = threading.Thread(target=self._work, name='grasp_planner', daemon=True)
        self._worker.start()
        self.get_logger().info(
            f'planning on "{self.resolve_topic_name("points")}" (auto_plan '
            f'{self._settings["auto_plan"]}); services "'
            f'{self.resolve_service_name("plan_grasp_typed")}", "'
            f'{self.resolve_service_name("plan_grasp")}", action "'
            f'{self.resolve_service_name("plan_grasp")}"')

    # -- parameters --------------------------------------------------------------------------
    def _coerce_parameters(self, parameters: list[Parameter]) -> list[Parameter]:
        return [coerce_parameter(self._defaults[p.name], p) if p.name in self._defaults else p
                for p in parameters]

    def _validate_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        """The parameters of one call together: one bad value rejects them all."""
        changes = {p.name: p.value for p in parameters}
        try:
            validated_config(self._config, changes)
            for name, value in changes.items():
                validate_node_parameter(name, value)
        except (ValueError, TypeError) as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters: list[Parameter]) -> None:
        changes = {p.name: p.value for p in parameters}
        with self._lock:
            self._config = validated_config(self._config, changes)
            for name in self._settings:
                if name in changes:
                    value = changes[name]
                    self._settings[name] = (tuple(float(v) for v in value)
                                            if isinstance(self._defaults[name], tuple)
                                            else type(self._defaults[name])(value))
            while len(self._views) > self._settings['fuse_clouds']:
                self._views.popleft()

    def _log_refusals(self, parameters, results) -> None:
        for parameter, result in zip(parameters, results):
            if not result.successful:
                self.get_logger().warning(
                    f'parameter {parameter.name} refused ({parameter.value!r}): '
                    f'{result.reason}')

    def set_parameters(self, parameter_list):
        """Each parameter on its own (as ROS defines it): the valid ones apply, each refusal
        is logged."""
        results = super().set_parameters(parameter_list)
        self._log_refusals(parameter_list, results)
        return results

    def set_parameters_atomically(self, parameter_list):
        """All or none; a refusal is logged. The set_parameters service calls this once per
        parameter."""
        result = super().set_parameters_atomically(parameter_list)
        if not result.successful:
            names = ', '.join(p.name for p in parameter_list)
            self.get_logger().warning(f'parameter {names} refused: {result.reason}')
        return result

    def _plan_key(self, views) -> tuple:
        """A plan's identity: its clouds and every setting its result depends on."""
        return (tuple(item.key for item in views), repr(_planner_key(self._config)),
                tuple(self._settings[name] for name in _PLAN_SETTINGS))

    # -- counters ----------------------------------------------------------------------------
    @property
    def counters(self) -> dict:
        """A consistent copy of the counts: received, rejected, dropped, planned, published,
        failed."""
        with self._lock:
            return dict(self._counts)

    def _count(self, name: str) -> None:
        with self._lock:
            self._counts[name] += 1

    # -- clouds ------------------------------------------------------------------------------
    def _stamp_problem(self, header) -> tuple[int, str]:
        """(reason code, why) when the header's stamp is unusable, else (OK, '')."""
        stamp = header.stamp
        if not 0 <= stamp.nanosec < 1_000_000_000:
            return CLOUD_REFUSED, f'stamp nanosec {stamp.nanosec} is not in [0, 1e9)'
        max_age = self._settings['max_cloud_age']
        if max_age > 0:
            now = self.get_clock().now().nanoseconds * 1e-9
            age = now - (stamp.sec + stamp.nanosec * 1e-9)
            if age > max_age:
                return STALE_CLOUD, f'stamp is {age:.1f} s old (max_cloud_age {max_age:g} s)'
            if age < -max_age:
                return CLOUD_REFUSED, f'stamp is {-age:.1f} s in the future'
        return OK, ''

    def _converted(self, item: CloudItem, message) -> CloudItem:
        """``item`` with its cloud, or refused with the reason."""
        started = time.perf_counter()
        try:
            code, problem = self._stamp_problem(message.header)
            if problem:
                item.refusal_code, item.refusal = code, problem
                return item
            cloud = to_point_cloud(message, self._settings['max_points'])
            if needs_viewpoint(cloud) and not viewpoint_configured(self._settings):
                item.refusal_code, item.refusal = CLOUD_REFUSED, no_viewpoint_text(
                    cloud.frame_id)
                return item
            item.cloud = cloud
        except ValueError as error:  # CloudFormatError included
            item.refusal_code, item.refusal = CLOUD_REFUSED, str(error)
        except Exception as error:  # noqa: BLE001 - never raise into the executor
            item.refusal_code = CLOUD_REFUSED
            item.refusal = f'unexpected {type(error).__name__}: {error}'
        finally:
            item.convert_seconds = time.perf_counter() - started
        return item

    def _on_cloud(self, message: PointCloud2) -> None:
        try:
            item = self._converted(CloudItem(message.header, cloud_key(message)), message)
        except Exception as error:  # noqa: BLE001 - a header or data nobody can read
            item = CloudItem(Header(), None, refusal=f'unreadable message: {error}',
                             refusal_code=CLOUD_REFUSED)
        with self._lock:
            # Counted once stored or refused, received and rejected together, so a client that
            # sees the count rise can ask about this cloud.
            self._counts['received'] += 1
            self._newest = item
            self._reset = False
            if item.refusal:
                self._counts['rejected'] += 1
            else:
                self._views.append(item)
                while len(self._views) > self._settings['fuse_clouds']:
                    self._views.popleft()
                if self._settings['auto_plan'] and not self._stopping.is_set():
                    views = list(reversed(self._views))
                    scheduled, replaced = self._board.automatic_plan(
                        self._plan_key(views), views, self._config.grasp_count)
                    # Not planned: the waiting one replaced (latest wins), or this very cloud
                    # (the same stamp and bytes) already planned or waiting.
                    if replaced or not scheduled:
                        self._counts['dropped'] += 1
                    if scheduled:
                        self._lock.notify_all()
        if item.refusal:
            self.get_logger().warning(
                f'cloud {item.header.frame_id or "(no frame)"} @ {stamp_text(item.header.stamp)}'
                f' refused: {item.refusal}', throttle_duration_sec=_LOG_THROTTLE)

    # -- requests ----------------------------------------------------------------------------
    def _submit(self, waiter: Waiter, cloud) -> None:
        """Put a request on its job, or answer it at once (no cloud, refused, stale, a finished
        plan, shutting down)."""
        given = cloud is not None and int(cloud.width) * int(cloud.height) > 0
        item = None
        if given:  # structure and conversion are the worker's; the identity is cheap
            try:
                item = CloudItem(cloud.header, cloud_key(cloud), message=cloud)
            except Exception as error:  # noqa: BLE001 - a request nobody can read
                waiter.complete(Reply(False, CLOUD_REFUSED, f'unreadable cloud: {error}',
                                      Header()))
                return
        immediate, answer = None, None
        with self._lock:
            wanted = _grasps_wanted(waiter, self._config.grasp_count)
            views = None
            if self._stopping.is_set():
                immediate = Reply(False, SHUTTING_DOWN, 'the node is shutting down',
                                  item.header if item else Header())
            elif item is not None:
                code, problem = self._stamp_problem(item.header)
                if not item.header.frame_id:
                    code, problem = CLOUD_REFUSED, 'empty frame_id'
                if problem:
                    immediate = Reply(False, code, f'cloud refused: {problem}', item.header)
                else:
                    views = [item]
            elif self._newest is None:
                topic = self.resolve_topic_name('points')
                immediate = Reply(False, NO_CLOUD, f'no cloud received on {topic} ' + (
                    'since reset_fusion' if self._reset else 'yet'), Header())
            elif self._newest.refusal:
                immediate = Reply(False, self._newest.refusal_code,
                                  f'the newest cloud was refused: {self._newest.refusal}',
                                  self._newest.header)
            else:
                code, problem = self._stamp_problem(self._newest.header)
                if problem:
                    immediate = Reply(False, code, f'the newest cloud is stale: {problem}',
                                      self._newest.header)
                else:
                    views = list(reversed(self._views))
            if views is not None:
                job = self._board.request(self._plan_key(views), views, wanted)
                waiter.job = job
                if job.state == 'done':
                    answer = job.answer
                else:
                    job.waiters.append(waiter)
                    self._lock.notify_all()
        if immediate is not None:
            self._complete(waiter, immediate)
        elif answer is not None:
            self._complete(waiter, self._reply(answer, waiter, wait=0.0))

    def _complete(self, waiter: Waiter, reply: Reply) -> None:
        if waiter.complete(reply):
            executor = self.executor
            if executor is not None:  # a Future set from another thread wakes nobody
                try:
                    executor.wake()
                except Exception:  # noqa: BLE001 - an executor being shut down
                    pass

    async def _answer(self, waiter: Waiter, cloud) -> Reply:
        with self._lock:
            self._in_flight += 1
        try:
            self._submit(waiter, cloud)
            return await waiter.future
        finally:
            with self._lock:
                self._in_flight -= 1

    async def _on_plan_grasp(self, request, response):
        reply = await self._answer(Waiter(Future()), None)
        response.success = reply.success
        header = reply.header
        cloud = (f"cloud '{header.frame_id}' @ {stamp_text(header.stamp)}" if header.frame_id
                 else 'no cloud')
        response.message = f'{reason_name(reply.reason)}: {reply.message} ({cloud})'
        return response

    async def _on_plan_grasp_typed(self, request, response):
        reply = await self._answer(Waiter(Future(), request.max_grasps, request.target_frame),
                                   request.cloud)
        response.success, response.reason, response.message = (reply.success, reply.reason,
                                                                reply.message)
        response.cloud_header, response.grasps = reply.header, reply.grasps
        return response

    def _on_reset_fusion(self, request, response):
        with self._lock:
            forgotten = len(self._views)
            self._views.clear()
            self._newest = None
            self._reset = True
            if self._board.automatic is not None:
                self._board.automatic = None
                self._counts['dropped'] += 1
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
        self._goals[goal_id] = waiter
        try:
            reply = await self._answer(waiter, request.cloud)
        finally:
            self._goals.pop(goal_id, None)
        result = PlanGraspAction.Result(success=reply.success, reason=reply.reason,
                                        message=reply.message, cloud_header=reply.header,
                                        grasps=reply.grasps)
        if reply.reason == CANCELLED:
            # The cancel callback answered before rclpy marked the goal as canceling.
            end = time.monotonic() + 1.0
            while not goal_handle.is_cancel_requested and time.monotonic() < end:
                time.sleep(0.001)
        if reply.reason == CANCELLED and goal_handle.is_cancel_requested:
            goal_handle.canceled()
        elif reply.success:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return result

    def _on_cancel_goal(self, goal_handle) -> CancelResponse:
        waiter = self._goals.get(bytes(goal_handle.goal_id.uuid))
        if waiter is None:
            return CancelResponse.REJECT
        with self._lock:
            withdrawn = self._board.withdraw(waiter)
            header = waiter.job.header if waiter.job is not None else Header()
        if withdrawn:
            self._complete(waiter, Reply(False, CANCELLED, 'cancelled before a grasp was found',
                                         header))
        return CancelResponse.ACCEPT

    # -- transforms --------------------------------------------------------------------------
    def _lookup(self, target: str, source: str, stamp: int, wait: float) -> RigidTransform:
        """``source`` to ``target`` at ``stamp`` (ns; 0: the latest), waiting up to ``wait``
        seconds for /tf to reach it."""
        if target == source:
            return RigidTransform.identity()
        deadline = time.monotonic() + wait
        while True:
            try:
                return self._tf.buffer.lookup(target, source, stamp or None)
            except ExtrapolationPastError:
                raise  # older than what is kept: waiting does not help
            except TransformError:
                if time.monotonic() >= deadline or self._stopping.is_set():
                    raise
                time.sleep(0.01)

    # -- answers -----------------------------------------------------------------------------
    def _reply(self, answer: Answer, waiter: Waiter, wait: float) -> Reply:
        """``answer`` cut to what ``waiter`` asked: at most max_grasps grasps, in its frame."""
        try:
            return self._cut(answer, waiter, wait)
        except Exception as error:  # noqa: BLE001 - a waiter is always answered
            self.get_logger().error(f'answer failed: {type(error).__name__}: {error}',
                                    throttle_duration_sec=_LOG_THROTTLE)
            return Reply(False, PLANNER_ERROR, f'answer failed: {type(error).__name__}: '
                                               f'{error}', answer.header)

    def _cut(self, answer: Answer, waiter: Waiter, wait: float) -> Reply:
        if answer.reason != OK:
            return Reply(False, answer.reason, answer.message, answer.header)
        with self._lock:
            settings = dict(self._settings)
            default_count = self._config.grasp_count
        wanted = _grasps_wanted(waiter, default_count)
        grasps = answer.result.grasps[:wanted]
        frame = waiter.target_frame or settings['target_frame'] or answer.frame
        stamp = answer.header.stamp
        try:
            grasps = self._in_frame(grasps, answer.frame, frame, answer.header, wait)
        except TransformError as error:
            return Reply(False, NO_TRANSFORM, f"no transform from '{answer.frame}' to "
                                              f"'{frame}' at {stamp_text(stamp)}: {error}",
                         answer.header)
        header = Header(stamp=stamp, frame_id=frame)
        found = len(answer.result.grasps)
        text = f'{len(grasps)} grasp{"s" * (len(grasps) != 1)} of {wanted} asked'
        if found < wanted:
            text += (f' (the plan of this cloud looked for {answer.sought} and found '
                     f'{found})' if answer.sought < wanted else
                     f' (found {found} within the plan\'s budget)')
        return Reply(True, OK, f'{text}; {answer.message}', answer.header, [
            messages.grasp_message(g, header, settings['pregrasp_distance']) for g in grasps])

    def _in_frame(self, grasps, source: str, target: str, header, wait: float):
        if target == source:
            return grasps
        transform = self._lookup(target, source, stamp_ns(header.stamp), wait)
        return [messages.transformed_grasp(g, transform, target) for g in grasps]

    def _summary(self, result, note: str, times: dict) -> str:
        best = result.grasp
        parts = []
        if best is not None:
            parts.append(f'best Q {best.quality:.4f}, R {best.residual:.3f}, '
                         f'{best.observed_contacts} of 3 contacts observed')
        parts.append(f'{result.rounds} round{"s" * (result.rounds != 1)}, '
                     f'{result.unit_count} fingertip units')
        if result.stopped:
            parts.append(f'stopped: {result.stopped}')
        if note:
            parts.append(note)
        order = ['queued', 'convert', 'views', *(k for k in result.times if k != 'total'),
                 'plan', 'node']
        shown = ', '.join(f'{k} {times[k]:.2f}' for k in order if k in times)
        parts.append(f'times (s): {shown}')
        return '; '.join(parts)

    # -- the worker --------------------------------------------------------------------------
    def _work(self) -> None:
        planner = None
        try:
            while True:
                with self._lock:
                    while self._board.idle and not self._stopping.is_set():
                        self._lock.wait(0.5)
                    if self._stopping.is_set():
                        return
                    job = self._board.next()
                    config = replace(self._config, grasp_count=job.grasp_count)
                    settings = dict(self._settings)
                try:
                    if planner is None or _planner_key(planner.config) != _planner_key(config):
                        if planner is not None:
                            planner.close()
                        # the reachability settings are read-only: the manifold never changes
                        planner = GraspPlanner(config, manifold=self._manifold)
                    planner.config = config
                    answer = self._plan(job, planner, config, settings)
                except Exception as error:  # noqa: BLE001 - the worker outlives anything
                    answer = self._planner_error(job, error)
                self._finish(job, answer, config, settings)
        finally:
            if planner is not None:
                planner.close()

    def _progress(self, job):
        def report(stage, rounds, best_quality):
            job.progress = (stage, rounds, best_quality)
            with self._lock:
                targets = [w.feedback for w in job.waiters if w.feedback is not None]
            for feedback in targets:
                try:
                    feedback(stage, rounds, best_quality)
                except Exception:  # noqa: BLE001 - a goal that just ended
                    pass
        return report

    def _plan(self, job, planner: GraspPlanner, config: PlannerConfig, settings: dict) -> Answer:
        """Plan one job; never raises."""
        started = time.monotonic()
        deadline = started + settings['plan_timeout']
        times = {'queued': started - job.created}
        header = job.header
        try:
            for item in job.views:
                if item.cloud is None and item.message is not None:  # a request's cloud
                    self._converted(item, item.message)
                    item.message = None
                    if item.refusal:
                        return Answer(item.refusal_code, f'cloud refused: {item.refusal}',
                                      header)
            times['convert'] = sum(item.convert_seconds for item in job.views)
            start = time.perf_counter()
            cloud, _, note = cloud_to_plan(job.views, settings, lambda target, source, stamp: (
                self._lookup(target, source, stamp, settings['transform_timeout'])))
            times['views'] = time.perf_counter() - start
            # one seed on one cloud gives one grasp; a negative seed: fresh entropy per plan
            seed = settings['seed'] if settings['seed'] >= 0 else None
            result = planner.plan(cloud, seed=seed, cancel=job.cancel, deadline=deadline,
                                  progress=self._progress(job))
        except Refusal as refusal:
            return Answer(refusal.code, refusal.message, header, times=times)
        except Exception as error:  # noqa: BLE001 - the worker must outlive any failure
            return self._planner_error(job, error, times)
        self._count('planned')
        try:
            for grasp in result.grasps:
                messages.check_finite_grasp(grasp)
        except ValueError as error:  # nothing non-finite is ever answered or published
            return self._planner_error(job, error, times)
        times.update(result.times)
        times['plan'] = result.times.get('total', 0.0)
        times['node'] = time.monotonic() - job.created
        reason = result_reason(result, self._stopping.is_set())
        summary = self._summary(result, note, times)
        if reason == OK:
            message = summary
        elif reason == SHUTTING_DOWN:
            message = f'the node is shutting down ({summary})'
        elif reason == CANCELLED:
            message = f'cancelled ({summary})'
        else:
            message = f'{result.reason} ({summary})'
        return Answer(reason, message, header, result, cloud.frame_id, config.grasp_count,
                      times)

    def _planner_error(self, job, error: Exception, times=None) -> Answer:
        if self._stopping.is_set() or not self.context.ok():
            return Answer(SHUTTING_DOWN, 'the node is shutting down', job.header,
                          times=times or {})
        self._count('failed')
        message = f'planner error: {type(error).__name__}: {error}'
        self.get_logger().error(message + '\n' + traceback.format_exc(limit=4),
                                throttle_duration_sec=_LOG_THROTTLE)
        return Answer(PLANNER_ERROR, message, job.header, times=times or {})

    def _finish(self, job, answer: Answer, config: PlannerConfig, settings: dict) -> None:
        """Publish a successful plan, then answer everyone waiting for it."""
        if answer.reason == OK:
            try:
                self._publish(answer, config, settings)
            except TransformError as error:
                self.get_logger().warning(
                    f"grasp of cloud {stamp_text(answer.header.stamp)} not published: no "
                    f"transform from '{answer.frame}' to target_frame "
                    f"'{settings['target_frame']}': {error}", throttle_duration_sec=_LOG_THROTTLE)
            except Exception as error:  # noqa: BLE001 - a context shut down meanwhile
                self.get_logger().warning(f'grasp not published: {error}',
                                          throttle_duration_sec=_LOG_THROTTLE)
        elif answer.reason not in (SHUTTING_DOWN, CANCELLED):
            self.get_logger().warning(
                f'no grasp for cloud {stamp_text(answer.header.stamp)}: '
                f'{reason_name(answer.reason)}: {answer.message}',
                throttle_duration_sec=_LOG_THROTTLE)
        with self._lock:
            waiters = self._board.finish(job, answer)
            self._lock.notify_all()
        wait = settings['transform_timeout']
        for waiter in waiters:
            self._complete(waiter, self._reply(answer, waiter, wait))

    def _publish(self, answer: Answer, config: PlannerConfig, settings: dict) -> None:
        result = answer.result
        frame = settings['target_frame'] or answer.frame
        grasps = self._in_frame(result.grasps, answer.frame, frame, answer.header,
                                settings['transform_timeout'])
        units = result.unit_positions
        if frame != answer.frame and len(units):
            units = self._lookup(frame, answer.frame, stamp_ns(answer.header.stamp),
                                 0.0).apply(units)
        if not self.context.ok():
            return
        header = Header(stamp=answer.header.stamp, frame_id=frame)
        grasp = grasps[0]
        markers = messages.grasp_markers(grasp, header, config.friction, self._hand_model,
                                         units, result.unit_cells)
        self._pose_pub.publish(messages.pose_stamped(grasp, header))
        self._joints_pub.publish(messages.joint_state(grasp, header))
        self._preshape_pub.publish(messages.joint_state(grasp, header, preshape=True))
        self._candidates_pub.publish(messages.pose_array(grasps, header))
        self._markers_pub.publish(markers)
        self._count('published')
        self.get_logger().info(f"grasp of cloud '{answer.header.frame_id}' @ "
                               f"{stamp_text(answer.header.stamp)} published in '{frame}': "
                               f'Q {grasp.quality:.4f}, R {grasp.residual:.3f}')

    @property
    def idle(self) -> bool:
        """No plan running and none waiting."""
        with self._lock:
            return self._board.idle

    @property
    def requests_in_flight(self) -> int:
        """Service calls and action goals not yet answered."""
        with self._lock:
            return self._in_flight

    # -- life cycle --------------------------------------------------------------------------
    def begin_shutdown(self) -> None:
        """Plan nothing more: the running plan stops within milliseconds, and every request
        waiting or arriving from now on is answered SHUTTING_DOWN."""
        self._stopping.set()
        with self._lock:
            waiters = self._board.drain()
            self._lock.notify_all()
        for waiter in waiters:
            header = waiter.job.header if waiter.job is not None else Header()
            self._complete(waiter, Reply(False, SHUTTING_DOWN, 'the node is shutting down',
                                         header))

    def stop(self, timeout: float = 10.0) -> bool:
        """Shut down (:meth:`begin_shutdown`) and join the worker."""
        self.begin_shutdown()
        self._worker.join(timeout)
        return not self._worker.is_alive()

    def destroy_node(self):
        self._action.destroy()  # a waitable: Node.destroy_node leaves it
        return super().destroy_node()


USAGE = """Hierarchical Fingertip Space grasp planner for the Barrett hand.

  ros2 run fingertip_grasp_ros planner_node [--ros-args -r points:=/camera/depth/points
      -p fingertip_radius:=0.026 --params-file share/fingertip_grasp_ros/config/planner.yaml]

Subscribes:  points (sensor_msgs/PointCloud2), /tf, /tf_static
Publishes:   grasp/pose, grasp/joint_states, grasp/preshape, grasp/candidates, grasp/markers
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
