"""The job board alone: one job per cloud, requests before automatic plans, what a cancel
and a shutdown leave, and which answers are kept; and the DDS profile's environment."""
import xml.etree.ElementTree as ElementTree

from rclpy.task import Future
from std_msgs.msg import Header

from fingertip_grasp_ros.ros import dds_profile
from fingertip_grasp_ros.ros.plan_jobs import (
    CANCELLED, NO_GRASP, OK, Answer, CloudItem, JobBoard, Waiter)


def views(name):
    return [CloudItem(Header(frame_id=name), (name, 0, 'digest'))]


def test_one_job_per_key_and_requests_go_before_automatic_plans():
    board = JobBoard()
    assert board.automatic_plan('a', views('a'), 1) == (True, False)
    assert board.automatic_plan('a', views('a'), 1) == (False, False)  # the same cloud
    assert board.automatic_plan('b', views('b'), 1) == (True, True)    # latest wins
    job_c = board.request('c', views('c'), 2)
    assert board.request('c', views('c'), 3) is job_c and job_c.grasp_count == 3
    job_b = board.request('b', views('b'), 1)  # the automatic job gets a waiter: queued
    assert board.automatic is None and list(board.queue) == [job_c, job_b]
    assert board.next() is job_c and board.find('c') is job_c
    assert board.request('c', views('c'), 5).grasp_count == 3  # running: not raised
    board.finish(job_c, Answer(OK, '', Header()))
    assert board.find('c') is job_c and board.next() is job_b
    board.finish(job_b, Answer(CANCELLED, '', Header()))
    assert board.find('b') is None and board.idle  # a cancelled plan is planned again


def test_a_withdrawn_request_cancels_only_a_plan_nobody_else_wants():
    board = JobBoard()
    alone, shared = Waiter(Future()), Waiter(Future())
    job = board.request('a', views('a'), 1)
    job.waiters.append(alone)
    alone.job = job
    board.next()
    assert board.withdraw(alone) and job.cancel.is_set()
    assert board.find('a') is None  # a cancelled running plan is not joined
    other = board.request('b', views('b'), 1)
    other.waiters += [alone, shared]
    alone.job = shared.job = other
    assert board.withdraw(alone) and not other.cancel.is_set() and other in board.queue
    assert not board.withdraw(alone)
    assert board.drain() == [shared] and not board.queue and board.automatic is None
    assert board.running.cancel.is_set()  # the running plan stops; its waiters follow


def test_waiters_complete_once():
    waiter = Waiter(Future())
    assert waiter.complete('first') and not waiter.complete('second')
    assert waiter.future.result() == 'first'
    board = JobBoard()
    job = board.request('a', views('a'), 1)
    board.next()
    board.finish(job, Answer(NO_GRASP, '', Header()))
    assert job.views[0].cloud is None and board.find('a') is job


def test_the_profile_is_set_unless_the_user_chose_one():
    environ = {}
    path = dds_profile.use_large_cloud_profile(environ)
    assert path and environ == {name: path for name in dds_profile.PROFILE_VARIABLES}
    segment = ElementTree.parse(path).getroot().find('.//{*}segment_size')
    assert int(segment.text) >= 3 * 640 * 480 * 16  # three frames with normals
    chosen = {'FASTRTPS_DEFAULT_PROFILES_FILE': '/etc/mine.xml'}
    assert dds_profile.use_large_cloud_profile(chosen) is None
    assert chosen == {'FASTRTPS_DEFAULT_PROFILES_FILE': '/etc/mine.xml'}
    assert dds_profile.use_large_cloud_profile({'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}) \
        is None


def test_a_request_preempts_an_automatic_plan_unless_it_shares_it_or_is_answered_already():
    board = JobBoard()
    board.automatic_plan('a', views('a'), 1)
    automatic = board.next()
    shared = board.request('a', views('a'), 1)  # the very cloud: shared, not stopped
    assert shared is automatic and not automatic.cancel.is_set()
    board.finish(automatic, Answer(OK, '', Header()))
    board.automatic_plan('b', views('b'), 1)
    automatic = board.next()
    assert board.request('a', views('a'), 1).state == 'done'  # answered at once
    assert not automatic.cancel.is_set()
    own = board.request('c', views('c'), 1)
    assert automatic.cancel.is_set() and automatic.preempted
    board.finish(automatic, Answer(CANCELLED, '', Header()))
    assert board.next() is own  # the request first,
    board.finish(own, Answer(OK, '', Header()))
    assert board.next().key == 'b'  # then the preempted automatic plan again
