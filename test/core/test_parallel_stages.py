"""Parallel stages give the same grasp as serial ones: the collision surface made on the second
core (a worker process) while the planning thread goes on is the one the thread would make,
so a plan of one frame with one seed does not change with ``parallel_stages``."""
import os
import re
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.core.second_core import Pending
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.tabletop import TabletopScene


@pytest.fixture(scope='module')
def frames():
    """Two 640 x 480 tabletop frames (the camera's organised view, noise, holes)."""
    return [TabletopScene(load_object(name)).view(rng=np.random.default_rng(seed))
            .view.optical_cloud() for name, seed in (('mug', 0), ('milk_box', 1))]


def plans(frames, parallel: str):
    # no time budget to speak of: the rounds end at max_rounds, whatever the machine's load
    config = PlannerConfig(parallel_stages=parallel, max_rounds=6, time_budget=3600)
    with GraspPlanner(config) as planner:
        results = [planner.plan(frame, seed=seed) for frame in frames for seed in (0, 1)]
        made_in = [planner.prepare(frame)[0].surface_job.pid for frame in frames[-1:]]
    return results, made_in


def untimed(reason: str) -> str:
    """A failure's reason without the seconds it names."""
    return re.sub(r'\(\d+\.\d s\)', '', reason)


def test_parallel_stages_give_the_same_grasp_as_serial_ones(frames):
    serial, serial_pid = plans(frames, 'serial')
    parallel, parallel_pid = plans(frames, 'parallel')
    assert serial_pid == [os.getpid()]
    assert parallel_pid[0] != os.getpid()  # the surface was made in the worker process
    assert any(result.success for result in serial)
    for one, other in zip(serial, parallel):
        assert (one.success, one.rounds) == (other.success, other.rounds)
        assert untimed(one.reason) == untimed(other.reason)
        assert len(one.grasps) == len(other.grasps)
        for a, b in zip(one.grasps, other.grasps):
            np.testing.assert_array_equal(a.position, b.position)
            np.testing.assert_array_equal(a.quat_xyzw, b.quat_xyzw)
            np.testing.assert_array_equal(a.joint_positions, b.joint_positions)
            np.testing.assert_array_equal(a.contacts, b.contacts)
            assert a.quality == b.quality


def test_a_stage_that_fails_on_the_second_core_raises_its_own_error_where_it_is_read():
    pending = Pending.beside(int, 'not a number')
    with pytest.raises(ValueError, match='invalid literal'):
        pending.result()
    with pytest.raises(ValueError, match='invalid literal'):  # and again: nothing lost
        pending.result()
    assert Pending.now(int, '7').result() == 7


def _stage_in_a_daemonic_process(_):
    pending = Pending.beside(os.getpid)
    return pending.result() == os.getpid() == pending.pid


def test_a_daemonic_pool_worker_runs_its_stages_itself():
    import multiprocessing
    with multiprocessing.get_context('spawn').Pool(1) as pool:  # as evaluate --jobs N
        assert pool.map(_stage_in_a_daemonic_process, [0]) == [True]


def test_the_worker_outlives_the_thread_that_first_used_it():
    # in a fresh interpreter: the worker is started by that short-lived thread
    code = textwrap.dedent('''
        import os, threading
        from fingertip_grasp_ros.core.second_core import Pending
        if __name__ == '__main__':
            pids = []
            first = threading.Thread(
                target=lambda: pids.append(Pending.beside(os.getpid).result()))
            first.start()
            first.join()
            print(pids[0], Pending.beside(os.getpid).result(), os.getpid())
        ''')
    run = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True)
    first, later, caller = run.stdout.split()
    assert first == later != caller  # the same worker, still there


def test_a_script_without_a_main_guard_plans_on_the_second_core(tmp_path):
    # The README's example as a script: its top level must run once, not again in the worker.
    script = tmp_path / 'unguarded.py'
    script.write_text(textwrap.dedent('''
        import os
        import numpy as np
        from fingertip_grasp_ros import GraspPlanner, PlannerConfig
        from fingertip_grasp_ros.sim.objects import load_object
        from fingertip_grasp_ros.sim.tabletop import TabletopScene
        print('top level', os.getpid(), flush=True)
        frame = TabletopScene(load_object('mug')).view(rng=np.random.default_rng(0))
        config = PlannerConfig(parallel_stages='parallel', max_rounds=2, time_budget=3600)
        cloud = frame.view.optical_cloud()
        with GraspPlanner(config) as planner:
            result = planner.plan(cloud, seed=0)
            made_in = planner.prepare(cloud)[0].surface_job.pid
        # planned to the end (whether a grasp was found differs between CPUs)
        print('surface made elsewhere', made_in != os.getpid(), result.rounds >= 1)
        '''))
    run = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    assert run.stdout.count('top level') == 1, run.stdout
    assert 'surface made elsewhere True True' in run.stdout, run.stdout
    assert 'freeze_support' not in run.stderr and 'Traceback' not in run.stderr, run.stderr


def test_the_worker_reports_what_it_cannot_send_and_survives_it():
    from fingertip_grasp_ros.core.worker_process import WorkerProcess
    worker = WorkerProcess()
    try:
        with pytest.raises(RuntimeError, match='could not send back'):
            worker.submit(threading_lock).result(timeout=60)
        assert worker.submit(os.getpid).result(timeout=60) == worker.pid  # still serving
        unpicklable = worker.submit(os.getpid, lambda: None)  # refused here, not sent
        with pytest.raises(Exception, match='pickle|lambda'):
            unpicklable.result(timeout=60)
    finally:
        worker.shutdown(wait=True)
    from concurrent.futures.process import BrokenProcessPool
    with pytest.raises(BrokenProcessPool):
        worker.submit(os.getpid)


def threading_lock():
    import threading
    return threading.Lock()
