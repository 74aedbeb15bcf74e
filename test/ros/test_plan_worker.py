"""The plan worker without DDS: requests first (a request preempts or shares an automatic
plan, which then resumes), cancels before a plan exists, frames checked before planning,
stale clouds, the fused cloud it plans on, the same as ``replay --fuse``'s, and automatic plans
of a static scene that keep re-validating one grasp (``track_grasps``)."""
from concurrent.futures import Future

import numpy as np
from builtin_interfaces.msg import Time

from fingertip_grasp_ros.core.geometry.transform_buffer import TransformBuffer
from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.ros import bags
from fingertip_grasp_ros.ros.parameters import NODE_PARAMETERS
from fingertip_grasp_ros.ros.plan_jobs import (
    CANCELLED, CLOUD_REFUSED, NO_TRANSFORM, OK, STALE_CLOUD, Waiter)
from fingertip_grasp_ros.ros.plan_worker import PREPARATION_STAGES, PlanWorker
from fingertip_grasp_ros.ros.stamps import stamp_ns
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.tabletop import TabletopScene
from fingertip_grasp_ros.tools.replay import replay_offline
from fingertip_grasp_ros.tools.scan import record_scan

from node_helpers import cloud_message, wait_for

FRAME = 'camera_depth_optical'


def make_worker(manifold, config=PlannerConfig(friction=1.0, max_rounds=80, time_budget=60.0),
                lookup=None, now_ns=lambda: 0, **settings):
    values = {p.name: p.default for p in NODE_PARAMETERS}
    values.update(auto_plan=False, max_cloud_age=0.0, seed=4, plan_timeout=120.0)
    values.update(settings)
    buffer = TransformBuffer()
    published, logs = [], []
    worker = PlanWorker(config, values, manifold, publish=published.append,
                        log=lambda level, text: logs.append((level, text)), now_ns=now_ns,
                        lookup=lookup or (lambda t, s, stamp, wait: buffer.lookup(
                            t, s, stamp or None)))
    worker.published, worker.logs = published, logs
    worker.start()
    return worker


def view_message(view, sec):
    points = view.points_optical().reshape(-1, 3)
    return cloud_message(points[np.isfinite(points).all(axis=1)], FRAME, Time(sec=sec))


def three_points(sec):
    """A cloud of 3 points 1 mm apart: refused (no object a hand grasps)."""
    return cloud_message(np.array([[0.0, 0.0, 0.5], [0.001, 0.0, 0.5], [0.0, 0.001, 0.5]]),
                         FRAME, Time(sec=sec))


def ask(worker, cloud=None, timeout=120.0):
    waiter = Waiter(Future())
    worker.submit(waiter, cloud)
    return waiter.future.result(timeout)


def automatic_plan_searching(worker, sec):
    job = worker._board.running
    return job is not None and job.auto and job.header.stamp.sec == sec and \
        job.progress[0] == 'search'


def test_a_request_preempts_an_automatic_plan_which_then_resumes(manifold, bunny_partial_view):
    # No grasp passes Q > 0.99: the automatic plan would run for its whole plan_timeout.
    worker = make_worker(manifold, PlannerConfig(friction=1.0, min_quality=0.99,
                                                 max_rounds=10000, time_budget=600.0),
                         auto_plan=True)
    try:
        worker.receive(view_message(bunny_partial_view, 10))
        assert wait_for(lambda: automatic_plan_searching(worker, 10), 60.0)
        reply = ask(worker, three_points(11))
        assert reply.reason == CLOUD_REFUSED and reply.header.stamp.sec == 11, reply.message
        assert worker.counters['preempted'] == 1
        # The automatic plan of the newest cloud starts again once the request is answered.
        assert wait_for(lambda: automatic_plan_searching(worker, 10), 60.0)
    finally:
        assert worker.stop()


def test_a_request_preempts_an_automatic_plan_still_preparing_its_cloud(
        manifold, bunny_partial_view):
    worker = make_worker(manifold, PlannerConfig(friction=1.0, min_quality=0.99,
                                                 max_rounds=10000, time_budget=600.0),
                         auto_plan=True)
    try:
        worker.receive(view_message(bunny_partial_view, 70))
        assert wait_for(lambda: worker._board.running is not None and
                        worker._board.running.progress[0] in PREPARATION_STAGES, 60.0)
        reply = ask(worker, three_points(71))
        assert reply.reason == CLOUD_REFUSED and reply.header.stamp.sec == 71, reply.message
        # Stopped at its next stage, before any round: the planner never returned a plan.
        assert worker.counters['preempted'] == 1 and worker.counters['planned'] == 0
    finally:
        assert worker.stop()


def test_a_request_for_the_cloud_the_automatic_plan_plans_shares_that_plan(
        manifold, bunny_partial_view):
    worker = make_worker(manifold, auto_plan=True)
    try:
        worker.receive(view_message(bunny_partial_view, 20))
        assert wait_for(lambda: worker._board.running is not None, 60.0)
        reply = ask(worker)  # the newest cloud: the one being planned
        assert reply.header.stamp.sec == 20 and reply.reason == OK, reply.message
        counters = worker.counters
        assert counters['planned'] == 1 and counters['preempted'] == 0, counters
        assert len(worker.published) == 1
    finally:
        assert worker.stop()


def test_a_request_cancelled_before_it_reaches_a_plan_is_answered_cancelled(
        manifold, bunny_partial_view):
    worker = make_worker(manifold)
    try:
        early = Waiter(Future())
        assert worker.withdraw(early)  # cancelled before it was submitted
        worker.submit(early, view_message(bunny_partial_view, 30))
        assert early.future.result(10.0).reason == CANCELLED
        converting = Waiter(Future())  # cancelled while its cloud waits or is converted
        worker.submit(converting, view_message(bunny_partial_view, 31))
        assert worker.withdraw(converting)
        assert wait_for(lambda: worker.idle, 60.0)
        assert worker.published == [] and not converting.future.done()
    finally:
        assert worker.stop()


def test_an_unknown_target_frame_is_refused_before_planning(manifold, bunny_partial_view):
    worker = make_worker(manifold, target_frame='world', transform_timeout=0.0)
    try:
        reply = ask(worker, view_message(bunny_partial_view, 40))
        assert reply.reason == NO_TRANSFORM and "'world'" in reply.message, reply.message
        assert worker.counters['planned'] == 0
        own = Waiter(Future(), target_frame='elsewhere')
        worker.configure(worker._config, dict(worker._settings, target_frame=''))
        worker.submit(own, view_message(bunny_partial_view, 41))
        reply = own.future.result(60.0)
        assert reply.reason == NO_TRANSFORM and "'elsewhere'" in reply.message
        assert worker.counters['planned'] == 0
    finally:
        assert worker.stop()


def test_a_stale_newest_cloud_is_answered_with_its_age(manifold, bunny_partial_view):
    now = [50 * 10 ** 9]
    worker = make_worker(manifold, now_ns=lambda: now[0],
                         max_cloud_age=NODE_PARAMETERS[3].default)
    try:
        assert NODE_PARAMETERS[3].name == 'max_cloud_age' and 0 < NODE_PARAMETERS[3].default
        worker.receive(view_message(bunny_partial_view, 49))
        now[0] = 62 * 10 ** 9  # the camera went quiet 13 s ago
        reply = ask(worker)
        assert reply.reason == STALE_CLOUD and '13.0 s old' in reply.message, reply.message
        assert worker.counters['planned'] == 0
    finally:
        assert worker.stop()


def test_replay_fuse_and_the_node_plan_on_the_same_fused_cloud(tmp_path, manifold,
                                                               monkeypatch):
    """One bag of three frames of the milk box on a table, fused two at a time."""
    bag = str(tmp_path / 'table')
    record_scan(load_object('milk_box'), bag, 3, table=True, rng=np.random.default_rng(3),
                start_ns=1_700_000_000_000_000_000)
    planned = []
    original = GraspPlanner.plan

    def recording(self, cloud, **options):
        planned.append(cloud)
        return original(self, cloud, **options)
    monkeypatch.setattr(GraspPlanner, 'plan', recording)
    config = PlannerConfig(fingertip_radius=0.026, max_rounds=1, time_budget=10.0)
    replay_offline(bag, fuse=2, config=config)
    replayed, planned[:] = list(planned), []

    buffer = TransformBuffer(cache_ns=2 ** 62)
    reader = bags.open_bag(bag)
    try:
        for topic, static in (('/tf', False), ('/tf_static', True)):
            for stamp, parent, child, translation, quat in bags.read_transforms(reader, topic):
                buffer.set_transform(parent, child, stamp, translation, quat, static=static)
        messages = [item.message for item in bags.read_clouds(
            reader, bags.cloud_topic(reader, None))]
    finally:
        reader.close()
    worker = make_worker(manifold, config, fuse_clouds=2, target_frame='table',
                         lookup=lambda t, s, stamp, wait: buffer.lookup(t, s, stamp or None))
    try:
        for message in messages:
            worker.receive(message)
            ask(worker)
    finally:
        assert worker.stop()
    assert len(replayed) == len(planned) == 3
    assert [c.frame_id for c in planned] == [c.frame_id for c in replayed] == [
        FRAME, 'table', 'table']
    for ours, theirs in zip(planned, replayed):
        np.testing.assert_array_equal(ours.points, theirs.points)
        np.testing.assert_array_equal(ours.normals, theirs.normals)
    assert stamp_ns(messages[0].header.stamp) == 1_700_000_000_000_000_000


def test_automatic_plans_of_a_static_scene_keep_re_validating_the_same_grasp(manifold):
    scene = TabletopScene(load_object('cylinder'))
    frames = [scene.view(rng=np.random.default_rng(k)).view for k in range(3)]
    worker = make_worker(manifold, PlannerConfig(max_rounds=40, time_budget=60.0),
                         auto_plan=True)
    try:
        worker.receive(view_message(frames[0], 50))
        assert wait_for(lambda: worker.idle and worker.counters['planned'] == 1, 120.0)
        assert len(worker.published) == 1, worker.logs
        first = worker.published[0].grasps[0]
        for sec, frame in ((51, frames[1]), (52, frames[2])):
            worker.receive(view_message(frame, sec))
            assert wait_for(lambda: worker.idle and worker.published[-1].cloud_header.stamp.sec
                            == sec, 120.0), worker.logs
            np.testing.assert_array_equal(worker.published[-1].grasps[0].contacts,
                                          first.contacts)
        reply = ask(worker)  # the newest cloud's answer: the re-validated grasp
        assert reply.reason == OK and 're-validated' in reply.message, reply.message
    finally:
        assert worker.stop()


def test_without_track_grasps_every_automatic_plan_is_new(manifold):
    scene = TabletopScene(load_object('cylinder'))
    frames = [scene.view(rng=np.random.default_rng(k)).view for k in range(2)]
    worker = make_worker(manifold, PlannerConfig(max_rounds=40, time_budget=60.0),
                         auto_plan=True, track_grasps=False)
    try:
        for sec, frame in ((60, frames[0]), (61, frames[1])):
            worker.receive(view_message(frame, sec))
            assert wait_for(lambda: worker.idle and worker.counters['planned'] >= sec - 59,
                            120.0), worker.logs
        reply = ask(worker)
        assert reply.success and 're-validated' not in reply.message, reply.message
        assert 'round' in reply.message
    finally:
        assert worker.stop()


def test_a_request_cloud_fresh_when_asked_is_planned_however_long_it_waits(
        manifold, bunny_partial_view):
    now = [100 * 10 ** 9]
    worker = make_worker(manifold, now_ns=lambda: now[0], max_cloud_age=5.0)
    try:
        first, second = Waiter(Future()), Waiter(Future())
        worker.submit(first, view_message(bunny_partial_view, 100))
        assert wait_for(lambda: worker._board.running is not None)
        worker.submit(second, view_message(bunny_partial_view, 101))  # queued behind it
        now[0] = 160 * 10 ** 9  # a minute later, before the second is converted
        assert first.future.result(120.0).reason == OK
        reply = second.future.result(120.0)
        assert reply.reason == OK and reply.header.stamp.sec == 101, reply.message
    finally:
        assert worker.stop()
