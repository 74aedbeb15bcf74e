"""PlanWorker: the node's policy without ROS. Clouds in, plans on one thread, answers out.

It keeps the newest cloud (and the newest views for fusion), puts requests and automatic plans
on the :class:`~fingertip_grasp_ros.ros.plan_jobs.JobBoard`, plans one job at a time on its
own thread, publishes through a callable and answers every waiting request. It imports no
rclpy and no message module: the node gives it ``lookup`` (TF), ``publish``, ``log`` and
``now_ns`` (the node's clock), and reads messages only by their fields, so it is tested
without DDS.

Its rule for a request without a cloud: it answers about the newest cloud received before it
(the node hands every cloud already delivered to the worker before it submits such a request).
"""
from __future__ import annotations

import threading
import time
import traceback
from collections import deque
from dataclasses import replace
from typing import Callable

from fingertip_grasp_ros.core.geometry.transform_buffer import RigidTransform, TransformError
from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.core.stopping import PlanningStopped
from fingertip_grasp_ros.core.planner_tracking import GraspTracker
from fingertip_grasp_ros.ros.answers import (
    cut_answer, grasps_wanted, plan_answer, unconnected_frames)
from fingertip_grasp_ros.ros.cloud_intake import convert_cloud, stamp_problem
from fingertip_grasp_ros.ros.cloud_views import cloud_to_plan
from fingertip_grasp_ros.ros.grasp_frames import check_finite_grasp
from fingertip_grasp_ros.ros.options_in_cloud import options_in_cloud
from fingertip_grasp_ros.ros.plan_options import NO_OPTIONS
from fingertip_grasp_ros.ros.plan_jobs import (
    CANCELLED, CLOUD_REFUSED, NO_CLOUD, NO_GRASP, NO_OBJECT, NO_TRANSFORM, OK, PLANNER_ERROR,
    SHUTTING_DOWN, Answer, CloudItem, JobBoard, Refusal, Reply, Waiter, cloud_key, planner_key,
    reason_name)
from fingertip_grasp_ros.ros.publication import publication_of
from fingertip_grasp_ros.ros.stamps import stamp_ns, stamp_text

#: The planner's stages before its rounds, at whose start a cancelled plan stops.
PREPARATION_STAGES = frozenset({'depth', 'scene', 'normals', 'completion', 'fingertip_space',
                                'hierarchy', 'surface'})
#: Settings a plan's result depends on besides the planner's configuration.
PLAN_SETTINGS = ('sensor_frame', 'viewpoint', 'target_frame', 'fuse_clouds', 'up_frame',
                 'approach_frame', 'approach_direction', 'approach_half_angle',
                 'palm_box_frame', 'palm_box_min', 'palm_box_max')
#: Answers whose scene is published (a stopped plan publishes nothing).
SCENE_PUBLISHED = frozenset({OK, NO_OBJECT, NO_GRASP})
COUNTERS = ('received', 'rejected', 'dropped', 'preempted', 'planned', 'published', 'failed')


class PlanWorker:
    """Plans a node's jobs on its own thread; see the module docstring.

    Parameters
    ----------
    config, settings
        The planner's configuration and the node parameters (:meth:`configure` changes them).
    manifold
        The reachability manifold every planner shares.
    lookup : callable
        ``lookup(target, source, stamp_ns, wait)``: the RigidTransform from ``source`` to
        ``target`` at ``stamp_ns`` (0: the latest), waiting up to ``wait`` s; raises
        TransformError.
    publish, log, now_ns, wake : callable
        ``publish(Publication)`` for each successful plan; ``log(level, text)``, level 'info',
        'warning' or 'error'; ``now_ns()``, the node clock in ns (``max_cloud_age``);
        ``wake()`` after a waiter's future was completed from another thread.
    topic : str
        The cloud topic's name, for the NO_CLOUD answer.
    """

    def __init__(self, config: PlannerConfig, settings: dict, manifold, *,
                 lookup: Callable, publish: Callable, log: Callable, now_ns: Callable,
                 wake: Callable = lambda: None, topic: str = 'points'):
        self._config, self._settings = config, dict(settings)
        self._manifold = manifold
        self._lookup_tf, self._publish, self._log = lookup, publish, log
        self._now_ns, self._wake, self._topic = now_ns, wake, topic
        self._lock = threading.Condition()
        self._board = JobBoard()
        self._newest: CloudItem | None = None
        self._views: deque = deque()   # accepted clouds, newest last
        self._reset = False            # reset_fusion since the last cloud
        self.stopping = threading.Event()
        self._counts = dict.fromkeys(COUNTERS, 0)
        self._thread = threading.Thread(target=self._work, name='grasp_planner', daemon=True)

    # -- state -------------------------------------------------------------------------------
    def start(self) -> None:
        self._thread.start()

    def is_alive(self) -> bool:  # the planning thread
        return self._thread.is_alive()

    @property
    def counters(self) -> dict:
        """A consistent copy of the counts (:data:`COUNTERS`)."""
        with self._lock:
            return dict(self._counts)

    @property
    def idle(self) -> bool:
        """No plan running and none waiting."""
        with self._lock:
            return self._board.idle

    def configure(self, config: PlannerConfig, settings: dict) -> None:
        """New parameters: the next plan uses them."""
        with self._lock:
            self._config, self._settings = config, dict(settings)
            while len(self._views) > self._settings['fuse_clouds']:
                self._views.popleft()

    def _count(self, name: str) -> None:
        with self._lock:
            self._counts[name] += 1

    def _plan_key(self, views, options=NO_OPTIONS) -> tuple:
        """A plan's identity: its clouds, what the request asked and every setting its
        result depends on."""
        return (tuple(item.key for item in views), repr(planner_key(self._config)),
                tuple(self._settings[name] for name in PLAN_SETTINGS), options)

    # -- clouds ------------------------------------------------------------------------------
    def stamp_problem(self, header) -> tuple[int, str]:  # (OK, '') for a usable stamp
        return stamp_problem(header, self._settings['max_cloud_age'], self._now_ns())

    def convert(self, item: CloudItem, message) -> CloudItem:  # with its cloud, or refused
        return convert_cloud(item, message, self._settings, self._now_ns())

    def receive(self, message) -> CloudItem:
        """A cloud of the topic: converted, kept as the newest and planned automatically when
        ``auto_plan`` is on. Never raises."""
        try:
            item = self.convert(CloudItem(message.header, cloud_key(message)), message)
        except Exception as error:  # noqa: BLE001 - a header or data nobody can read
            item = CloudItem(None, None, refusal=f'unreadable message: {error}',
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
                if self._settings['auto_plan'] and not self.stopping.is_set():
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
            header = item.header
            self._log('warning', f'cloud {header.frame_id or "(no frame)"} @ '
                                 f'{stamp_text(header.stamp)} refused: {item.refusal}'
                      if header is not None else f'cloud refused: {item.refusal}')
        return item

    def reset_fusion(self) -> int:
        """Forget every stored cloud; returns how many were forgotten."""
        with self._lock:
            forgotten = len(self._views)
            self._views.clear()
            self._newest = None
            self._reset = True
            if self._board.automatic is not None:
                self._board.automatic = None
                self._counts['dropped'] += 1
        return forgotten

    # -- requests ----------------------------------------------------------------------------
    def complete(self, waiter: Waiter, reply: Reply) -> None:
        if waiter.complete(reply):
            self._wake()

    def submit(self, waiter: Waiter, cloud=None) -> None:
        """Put a request on its job, or answer it at once (no cloud, refused, stale, a finished
        plan, cancelled already, shutting down). ``cloud`` is the request's PointCloud2, or
        None (or an empty one) for the newest cloud received."""
        given = cloud is not None and int(cloud.width) * int(cloud.height) > 0
        item = None
        if given:  # structure and conversion are the worker's; the identity is cheap
            try:
                item = CloudItem(cloud.header, cloud_key(cloud), message=cloud)
            except Exception as error:  # noqa: BLE001 - a request nobody can read
                self.complete(waiter, Reply(False, CLOUD_REFUSED, f'unreadable cloud: {error}',
                                            None))
                return
        immediate, answer = None, None
        with self._lock:
            wanted = grasps_wanted(waiter, self._config.grasp_count)
            views = None
            newest = self._newest
            if self.stopping.is_set():
                immediate = Reply(False, SHUTTING_DOWN, 'the node is shutting down',
                                  item.header if item else None)
            elif waiter.cancelled:
                immediate = Reply(False, CANCELLED, 'cancelled before a grasp was found',
                                  item.header if item else None)
            elif item is not None:
                code, problem = self.stamp_problem(item.header)
                if not item.header.frame_id:
                    code, problem = CLOUD_REFUSED, 'empty frame_id'
                if problem:
                    immediate = Reply(False, code, f'cloud refused: {problem}', item.header)
                else:
                    views = [item]
            elif newest is None:
                immediate = Reply(False, NO_CLOUD, f'no cloud received on {self._topic} ' + (
                    'since reset_fusion' if self._reset else 'yet'), None)
            elif newest.refusal:
                immediate = Reply(False, newest.refusal_code,
                                  f'the newest cloud was refused: {newest.refusal}',
                                  newest.header)
            else:
                code, problem = self.stamp_problem(newest.header)
                if problem:
                    immediate = Reply(False, code, f'the newest cloud is stale: {problem}',
                                      newest.header)
                else:
                    views = list(reversed(self._views))
            if views is not None:
                running = self._board.running
                already = running is not None and running.preempted
                job = self._board.request(self._plan_key(views, waiter.options), views, wanted,
                                          waiter.options)
                if running is not None and running.preempted and not already:
                    self._counts['preempted'] += 1
                waiter.job = job
                if job.state == 'done':
                    answer = job.answer
                else:
                    job.waiters.append(waiter)
                    self._lock.notify_all()
        if immediate is not None:
            self.complete(waiter, immediate)
        elif answer is not None:
            self.complete(waiter, self._reply(answer, waiter, wait=0.0))

    def withdraw(self, waiter: Waiter) -> bool:
        """Take a cancelled request off its job (a plan nobody else waits for stops); False
        when it no longer waits. The caller answers it CANCELLED."""
        with self._lock:
            return self._board.withdraw(waiter)

    # -- transforms and answers --------------------------------------------------------------
    def _lookup(self, target: str, source: str, stamp: int, wait: float) -> RigidTransform:
        if target == source:
            return RigidTransform.identity()
        return self._lookup_tf(target, source, stamp, wait)

    def _reply(self, answer: Answer, waiter: Waiter, wait: float) -> Reply:
        with self._lock:
            settings, default_count = dict(self._settings), self._config.grasp_count
        try:
            return cut_answer(answer, waiter, settings, default_count, self._lookup, wait)
        except Exception as error:  # noqa: BLE001 - a waiter is always answered
            text = f'answer failed: {type(error).__name__}: {error}'
            self._log('error', text)
            return Reply(False, PLANNER_ERROR, text, answer.header)

    def _unreachable_frames(self, job, settings: dict, frame: str) -> list:
        """Before planning: waiters whose target frame TF cannot connect to the cloud's frame
        are answered NO_TRANSFORM now. Returns the problem of the ``target_frame`` setting
        (every answer's) as a one-item list, or an empty one."""
        with self._lock:
            waiters = list(job.waiters)
        problems = unconnected_frames({settings['target_frame']} | {
            w.target_frame for w in waiters}, frame, self._lookup, settings['transform_timeout'])
        if settings['target_frame'] in problems:
            return [problems[settings['target_frame']]]
        for waiter in (w for w in waiters if w.target_frame in problems):
            with self._lock:
                job.waiters = [w for w in job.waiters if w is not waiter]
            self.complete(waiter, Reply(False, NO_TRANSFORM, f"no transform from '{frame}' to '"
                                        f"{waiter.target_frame}': "
                                        f'{problems[waiter.target_frame]}', job.header))
        return []

    # -- the worker --------------------------------------------------------------------------
    def _work(self) -> None:
        planner = tracker = None
        try:
            while True:
                with self._lock:
                    while self._board.idle and not self.stopping.is_set():
                        self._lock.wait()
                    if self.stopping.is_set():
                        return
                    job = self._board.next()
                    config = replace(self._config, grasp_count=job.grasp_count)
                    settings = dict(self._settings)
                try:
                    if planner is None or planner_key(planner.config) != planner_key(config):
                        if planner is not None:
                            planner.close()
                        # the reachability settings are read-only: the manifold never changes
                        planner = GraspPlanner(config, manifold=self._manifold)
                        tracker = GraspTracker(planner)
                    planner.config = config
                    answer = self._plan(job, tracker, config, settings)
                except Exception as error:  # noqa: BLE001 - the worker outlives anything
                    answer = self._planner_error(job, error)
                self._finish(job, answer, config, settings)
        finally:
            if planner is not None:
                planner.close()

    def _progress(self, job):
        def report(stage, rounds, best_quality):
            if stage in PREPARATION_STAGES and job.cancel.is_set():
                raise PlanningStopped('cancelled')  # a request preempts a preparation too
            job.progress = (stage, rounds, best_quality)
            with self._lock:
                targets = [w.feedback for w in job.waiters if w.feedback is not None]
            for feedback in targets:
                try:
                    feedback(stage, rounds, best_quality)
                except Exception:  # noqa: BLE001 - a goal that just ended
                    pass
        return report

    def _plan(self, job, tracker: GraspTracker, config: PlannerConfig, settings: dict) -> Answer:
        """Plan one job (an automatic one re-validates the tracked grasp first, with
        ``track_grasps``); never raises."""
        started = time.monotonic()
        deadline = started + settings['plan_timeout']
        times = {'queued': started - job.created}
        header = job.header
        try:
            for item in job.views:
                if item.cloud is None and item.message is not None:  # a request's cloud
                    # its age was judged when it was submitted, not after its wait here
                    convert_cloud(item, item.message, dict(settings, max_cloud_age=0.0),
                                  self._now_ns())
                    item.message = None
                    if item.refusal:
                        return Answer(item.refusal_code, f'cloud refused: {item.refusal}',
                                      header)
            times['convert'] = sum(item.convert_seconds for item in job.views)
            problem = self._unreachable_frames(job, settings, header.frame_id)
            if problem:
                raise Refusal(NO_TRANSFORM, f"no transform from '{header.frame_id}' to "
                                            f"target_frame '{settings['target_frame']}': "
                                            f'{problem[0]}')
            with self._lock:
                if not job.waiters and not job.auto:
                    return Answer(CANCELLED, 'nobody waits for this plan any more', header)
            start = time.perf_counter()

            def lookup(target, source, stamp):
                return self._lookup(target, source, stamp, settings['transform_timeout'])
            cloud, _, note = cloud_to_plan(job.views, settings, lookup)
            cloud, target, approach, asked = options_in_cloud(
                job.options, settings, cloud, stamp_ns(header.stamp), lookup)
            note = '; '.join(text for text in (note, asked) if text)
            times['views'] = time.perf_counter() - start
            # one seed on one cloud gives one grasp; a negative seed: fresh entropy per plan
            seed = settings['seed'] if settings['seed'] >= 0 else None
            tracked = job.auto and settings['track_grasps'] and approach is None
            more = {} if tracked else {'target': target, 'approach': approach}
            result = (tracker.update if tracked else tracker.planner.plan)(
                cloud, seed=seed, cancel=job.cancel, deadline=deadline,
                progress=self._progress(job), **more)
        except Refusal as refusal:
            return Answer(refusal.code, refusal.message, header, times=times)
        except PlanningStopped:  # in a preparation stage
            return Answer(SHUTTING_DOWN if self.stopping.is_set() else CANCELLED, (
                'preempted by a request' if job.preempted else 'cancelled') +
                ' while its cloud was being prepared', header, times=times)
        except Exception as error:  # noqa: BLE001 - the worker must outlive any failure
            return self._planner_error(job, error, times)
        self._count('planned')
        try:
            for grasp in result.grasps:
                check_finite_grasp(grasp)
        except ValueError as error:  # nothing non-finite is ever answered or published
            return self._planner_error(job, error, times)
        return plan_answer(job, result, cloud.frame_id, note, times, config,
                           self.stopping.is_set())

    def _planner_error(self, job, error: Exception, times=None) -> Answer:
        if self.stopping.is_set():
            return Answer(SHUTTING_DOWN, 'the node is shutting down', job.header,
                          times=times or {})
        self._count('failed')
        message = f'planner error: {type(error).__name__}: {error}'
        self._log('error', message + '\n' + traceback.format_exc(limit=4))
        return Answer(PLANNER_ERROR, message, job.header, times=times or {})

    def _finish(self, job, answer: Answer, config: PlannerConfig, settings: dict) -> None:
        """Publish a plan's grasps (or its scene alone), then answer everyone waiting for it."""
        if answer.reason in SCENE_PUBLISHED and answer.result is not None:
            try:
                self._publish_answer(answer, config, settings)
            except TransformError as error:
                self._log('warning', f"grasp of cloud {stamp_text(answer.header.stamp)} not "
                                     f"published: no transform from '{answer.frame}' to "
                                     f"target_frame '{settings['target_frame']}': {error}")
            except Exception as error:  # noqa: BLE001 - a context shut down meanwhile
                self._log('warning', f'grasp not published: {error}')
        if answer.reason not in (OK, SHUTTING_DOWN, CANCELLED):
            self._log('warning', f'no grasp for cloud {stamp_text(answer.header.stamp)}: '
                                 f'{reason_name(answer.reason)}: {answer.message}')
        with self._lock:
            waiters = self._board.finish(job, answer)
            self._lock.notify_all()
        wait = settings['transform_timeout']
        for waiter in waiters:
            self.complete(waiter, self._reply(answer, waiter, wait))

    def _publish_answer(self, answer: Answer, config: PlannerConfig, settings: dict) -> None:
        frame = settings['target_frame'] or answer.frame
        transform = self._lookup(frame, answer.frame, stamp_ns(answer.header.stamp),
                                 settings['transform_timeout'])
        publication = publication_of(answer, frame, transform, config.friction)
        self._publish(publication)
        if publication.grasps:
            self._count('published')

    # -- life cycle --------------------------------------------------------------------------
    def begin_shutdown(self) -> None:
        """Plan nothing more: the running plan stops within milliseconds, and every request
        waiting or arriving from now on is answered SHUTTING_DOWN."""
        self.stopping.set()
        with self._lock:
            waiters = self._board.drain()
            self._lock.notify_all()
        for waiter in waiters:
            header = waiter.job.header if waiter.job is not None else None
            self.complete(waiter, Reply(False, SHUTTING_DOWN, 'the node is shutting down',
                                        header))

    def stop(self, timeout: float = 10.0) -> bool:
        """Shut down (:meth:`begin_shutdown`) and join the thread; False when it still runs."""
        self.begin_shutdown()
        if self._thread.is_alive():
            self._thread.join(timeout)
        return not self._thread.is_alive()
