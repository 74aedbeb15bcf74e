"""What the node plans and who waits for it: clouds, plan jobs, waiting requests, answers.

A *job* is one plan of one cloud (or of the fusion of the newest clouds), identified by its
key: the clouds' identities (frame, stamp, a digest of their bytes) and the settings the plan
depends on. Every request and every automatic plan goes through a job, and a job is planned
once: a request for a cloud whose job is queued, running or done waits for that job or takes
its answer (:class:`JobBoard`).

Requests first: a request never waits behind an automatic plan. It shares the automatic plan
when that plan is of the very cloud (and settings) it asks for; otherwise the running
automatic plan is cancelled (it stops inside its round) and planned again, on the newest
cloud, once no request is left. Nothing here blocks or touches the executor.
"""
from __future__ import annotations

import hashlib
import math
import threading
import time
from collections import OrderedDict, deque
from dataclasses import dataclass, field, replace
from typing import NamedTuple

from fingertip_grasp_interfaces.srv import PlanGrasp

from fingertip_grasp_ros.core.geometry.cloud import PointCloud
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.core.planner_results import PlanResult
from fingertip_grasp_ros.ros.plan_options import NO_OPTIONS, PlanOptions
from fingertip_grasp_ros.ros.stamps import stamp_ns, stamp_text  # noqa: F401 - re-exported

#: The reason codes of PlanGrasp (service and action alike), by name.
REASON_NAMES = ('OK', 'NO_CLOUD', 'CLOUD_REFUSED', 'STALE_CLOUD', 'NO_OBJECT', 'NO_GRASP',
                'TIMEOUT', 'CANCELLED', 'SHUTTING_DOWN', 'PLANNER_ERROR', 'NO_TRANSFORM',
                'BAD_REQUEST')
REASONS = {name: getattr(PlanGrasp.Response, name) for name in REASON_NAMES}
OK = REASONS['OK']
NO_CLOUD = REASONS['NO_CLOUD']
CLOUD_REFUSED = REASONS['CLOUD_REFUSED']
STALE_CLOUD = REASONS['STALE_CLOUD']
NO_OBJECT = REASONS['NO_OBJECT']
NO_GRASP = REASONS['NO_GRASP']
TIMEOUT = REASONS['TIMEOUT']
CANCELLED = REASONS['CANCELLED']
SHUTTING_DOWN = REASONS['SHUTTING_DOWN']
PLANNER_ERROR = REASONS['PLANNER_ERROR']
NO_TRANSFORM = REASONS['NO_TRANSFORM']
BAD_REQUEST = REASONS['BAD_REQUEST']
#: Answers that say nothing about the cloud itself: a later request plans it again.
NOT_KEPT = frozenset({CANCELLED, SHUTTING_DOWN, PLANNER_ERROR})
#: Finished jobs kept for later requests of the same cloud.
KEPT_JOBS = 16


def reason_name(code: int) -> str:
    return REASON_NAMES[code] if 0 <= code < len(REASON_NAMES) else f'REASON_{code}'


def planner_key(config: PlannerConfig) -> PlannerConfig:
    """What a GraspPlanner must be rebuilt for, and a plan's key holds (grasp_count is read
    per plan)."""
    return replace(config, grasp_count=1)


def cloud_key(message) -> tuple:
    """A PointCloud2's identity: frame, stamp and a digest of its layout and bytes."""
    digest = hashlib.sha1(repr((
        int(message.height), int(message.width), int(message.point_step),
        int(message.row_step), bool(message.is_bigendian),
        [(str(f.name), int(f.offset), int(f.datatype), int(f.count)) for f in message.fields]
    )).encode())
    data = message.data
    digest.update(data if isinstance(data, bytes) else memoryview(data).cast('B'))
    return (str(message.header.frame_id), stamp_ns(message.header.stamp), digest.hexdigest())


class Refusal(Exception):
    """A cloud that cannot be planned on, with its reason code."""

    def __init__(self, code: int, message: str):
        super().__init__(message)
        self.code = code
        self.message = message


@dataclass(eq=False)
class CloudItem:
    """One cloud received on ``points`` or given in a request.

    ``cloud`` is None until it is converted (a request's cloud is converted by the worker) or
    when it was refused (``refusal``, ``refusal_code``).
    """

    header: object                  # std_msgs/Header
    key: tuple | None
    cloud: PointCloud | None = None
    message: object = None          # the PointCloud2, kept until converted
    refusal: str = ''
    refusal_code: int = 0
    convert_seconds: float = 0.0

    @property
    def stamp_ns(self) -> int:
        return stamp_ns(self.header.stamp)


@dataclass
class Reply:
    """The answer one request gets (PlanGrasp's response or result fields)."""

    success: bool
    reason: int
    message: str
    header: object                  # std_msgs/Header of the cloud, or None for no cloud
    grasps: list = field(default_factory=list)  # core Grasps, in ``frame``
    frame: str = ''                 # the frame the grasps are answered in
    pregrasp_distance: float = 0.0  # metres the pregrasp pose stands back (the parameter)
    scene: object = None            # a SceneReport in ``frame`` (or the cloud's), or None


@dataclass
class Answer:
    """What one plan came to (before it is cut to a request's max_grasps and frame)."""

    reason: int
    message: str
    header: object
    result: PlanResult | None = None
    frame: str = ''                 # the frame the result's grasps are in
    sought: int = 0                 # grasps the plan looked for
    times: dict = field(default_factory=dict)
    taken_reason: str = ''          # why the scene's object was taken (or none was)


class Publication(NamedTuple):
    """A successful plan, moved into the frame it is published in."""

    cloud_header: object            # the planned cloud's header (its frame and stamp)
    frame: str                      # the frame of every value below
    grasps: list                    # core Grasps, best first
    unit_positions: object          # ndarray (N, 3): fingertip unit centres
    unit_cells: object              # ndarray (N,): their cells at the coarsest level
    friction: float
    scene: object = None            # a SceneReport in ``frame``, or None


class Waiter:
    """One request waiting for its answer: the rclpy Future it awaits, and what it asked."""

    def __init__(self, future, max_grasps: int = 0, target_frame: str = '', feedback=None,
                 options: PlanOptions = NO_OPTIONS):
        self.future = future
        self.max_grasps = int(max_grasps)
        self.target_frame = str(target_frame)
        self.options = options      # the target, approach and up it asked for
        self.feedback = feedback    # feedback(stage, rounds, best_quality), or None
        self.job: PlanJob | None = None
        self.cancelled = False      # withdrawn before it reached a job: answered CANCELLED
        self._lock = threading.Lock()

    def complete(self, reply: Reply) -> bool:
        """Set the Future's result once; False when it already had one."""
        with self._lock:
            if self.future.done():
                return False
            self.future.set_result(reply)
            return True


@dataclass(eq=False)
class PlanJob:
    """One plan of one cloud (``views[0]``, the newest) or of the fusion of ``views``."""

    key: tuple
    views: list                     # CloudItem, newest first
    grasp_count: int
    auto: bool = False
    waiters: list = field(default_factory=list)
    cancel: threading.Event = field(default_factory=threading.Event)
    state: str = 'queued'           # queued, running, done
    answer: Answer | None = None
    created: float = field(default_factory=time.monotonic)
    progress: tuple = ('', 0, math.nan)
    preempted: bool = False         # an automatic plan cancelled for a request
    options: PlanOptions = NO_OPTIONS  # the request's target, approach and up (in its key)

    @property
    def header(self):
        return self.views[0].header


class JobBoard:
    """The jobs of one node: the automatic one (latest wins), the requested ones (first come,
    first planned, before the automatic one), the running one and the last finished ones.
    Not thread-safe by itself: the node holds its lock around every call."""

    def __init__(self):
        self.automatic: PlanJob | None = None
        self.queue: deque = deque()
        self.running: PlanJob | None = None
        self.finished: OrderedDict = OrderedDict()

    def find(self, key: tuple) -> PlanJob | None:
        """The job of ``key`` that is queued, running (and not cancelled) or kept."""
        if self.running is not None and self.running.key == key and \
                not self.running.cancel.is_set():
            return self.running
        if self.automatic is not None and self.automatic.key == key:
            return self.automatic
        for job in self.queue:
            if job.key == key:
                return job
        return self.finished.get(key)

    def request(self, key: tuple, views: list, grasp_count: int,
                options: PlanOptions = NO_OPTIONS) -> PlanJob:
        """The job a request of ``key`` waits for: the existing one, or a new queued one. An
        automatic job that gets a waiter moves to the queue, where no newer cloud replaces it."""
        job = self.find(key)
        if job is None:
            job = PlanJob(key, views, grasp_count, options=options)
            self.queue.append(job)
        elif job is self.automatic:
            self.automatic = None
            self.queue.append(job)
        if job.state == 'queued':
            job.grasp_count = max(job.grasp_count, grasp_count)
        running = self.running
        if job.state == 'queued' and running is not None and running.auto and \
                not running.waiters and not running.cancel.is_set():
            running.preempted = True  # a request never waits behind an automatic plan
            running.cancel.set()
        return job

    def automatic_plan(self, key: tuple, views: list, grasp_count: int) -> tuple[bool, bool]:
        """Plan ``views`` automatically unless that job exists; returns (scheduled, whether a
        waiting automatic job was replaced)."""
        if self.find(key) is not None:
            return False, False
        replaced = self.automatic is not None
        self.automatic = PlanJob(key, views, grasp_count, auto=True)
        return True, replaced

    def next(self) -> PlanJob | None:
        """The job to plan now (it becomes the running one)."""
        job = None
        if self.queue:
            job = self.queue.popleft()
        elif self.automatic is not None:
            job, self.automatic = self.automatic, None
        if job is not None:
            job.state = 'running'
            self.running = job
        return job

    def finish(self, job: PlanJob, answer: Answer) -> list:
        """Record ``job``'s answer; returns its waiters (to be answered). A preempted automatic
        plan becomes the automatic plan again unless a newer cloud took its place."""
        job.answer, job.state = answer, 'done'
        if self.running is job:
            self.running = None
        waiters, job.waiters = job.waiters, []
        if job.preempted and not waiters and self.automatic is None and \
                answer.reason == CANCELLED and self.find(job.key) is None:
            self.automatic = PlanJob(job.key, job.views, job.grasp_count, auto=True)
        # Only the headers are needed any more, not the clouds' points.
        job.views = [CloudItem(item.header, item.key) for item in job.views]
        if answer.reason not in NOT_KEPT:
            self.finished[job.key] = job
            self.finished.move_to_end(job.key)
            while len(self.finished) > KEPT_JOBS:
                self.finished.popitem(last=False)
        return waiters

    def withdraw(self, waiter: Waiter) -> bool:
        """Take a cancelled request off its job; a job nobody else waits for is dropped (queued)
        or cancelled (running). False when the request no longer waits."""
        job = waiter.job
        if job is None:  # not yet on a job: it is answered CANCELLED when it would be
            waiter.cancelled = True
            return True
        if waiter not in job.waiters:
            return False
        job.waiters.remove(waiter)
        if not job.waiters and not job.auto:
            if job.state == 'queued' and job in self.queue:
                self.queue.remove(job)
            elif job.state == 'running':
                job.cancel.set()
        return True

    def drain(self) -> list:
        """Every queued and automatic job taken off the board (shutting down); the running one
        is cancelled. Returns the waiters of the removed jobs."""
        jobs = list(self.queue) + ([self.automatic] if self.automatic is not None else [])
        self.queue.clear()
        self.automatic = None
        if self.running is not None:
            self.running.cancel.set()
        waiters = []
        for job in jobs:
            waiters += job.waiters
            job.waiters = []
        return waiters

    @property
    def idle(self) -> bool:
        return self.running is None and not self.queue and self.automatic is None


def result_reason(result: PlanResult, shutting_down: bool = False) -> int:
    """The reason code of a planner result."""
    if result.success:
        return OK
    if result.stopped == 'timeout':
        return TIMEOUT
    if result.stopped == 'cancelled':
        return SHUTTING_DOWN if shutting_down else CANCELLED
    if result.scene is None:  # the cloud's preparation refused it (too large, no surface)
        return CLOUD_REFUSED
    if result.scene.target is None or result.unit_count < 3:
        return NO_OBJECT
    return NO_GRASP
