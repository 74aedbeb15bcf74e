"""The Ray backend on a real local Ray cluster (two workers), against the local backend.

Ray's processes talk over the machine's network address; the cluster runs in a private
network namespace (``unshare -n`` with loopback up), where Ray binds to 127.0.0.1 and none of
its traffic leaves the namespace. That needs root (or user namespaces) and the ``ip`` tool.
"""
import json
import os
import shutil
import subprocess
import sys

import pytest

from fingertip_grasp_ros.tools.backends import RAY_MISSING, make_backend
from fingertip_grasp_ros.tools.dataset import TIMING_COLUMNS

HERE = os.path.dirname(os.path.abspath(__file__))
REPOSITORY = os.path.dirname(os.path.dirname(HERE))
#: evaluate's columns that measure the machine or the worker's cache, not the run
EVALUATE_TIMING = ('time', 'prepare_time', 'time_per_round')


def _skip_reason() -> str | None:
    try:
        import ray  # noqa: F401
    except ImportError:
        return 'ray is not installed (pip install -r requirements-cluster.txt)'
    if shutil.which('unshare') is None or shutil.which('ip') is None:
        return 'unshare or ip (iproute2) missing: no private network namespace for Ray'
    probe = subprocess.run(['unshare', '-n', 'sh', '-c', 'ip link set lo up'],
                           capture_output=True, text=True)
    if probe.returncode != 0:
        return f'cannot make a private network namespace: {probe.stderr.strip()}'
    return None


def _without(record: dict, keys) -> dict:
    return {k: v for k, v in record.items() if k not in keys}


@pytest.fixture(scope='module')
def cluster_report(tmp_path_factory, manifold):
    reason = _skip_reason()
    if reason:
        print(f'SKIPPED: {reason}')
        pytest.skip(reason)
    out = tmp_path_factory.mktemp('ray')
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [REPOSITORY] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]))
    script = (f'ip link set lo up && exec "{sys.executable}" '
              f'"{os.path.join(HERE, "ray_cluster_run.py")}" "{out}"')
    done = subprocess.run(['unshare', '-n', 'sh', '-c', script], capture_output=True,
                          text=True, env=env, cwd=str(out))
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_ray_stays_on_loopback(cluster_report):
    assert cluster_report['ray_node_address'] == '127.0.0.1'


def test_ray_workers_run_at_the_drivers_priority(cluster_report):
    # Ray's default lowers them by 15: on a busy machine they would get a fraction of the CPU
    # a local pool's workers get
    assert cluster_report['worker_niceness'] == cluster_report['driver_niceness']


def test_a_killed_worker_loses_no_object_and_writes_none_twice(cluster_report):
    assert cluster_report['killed_pid'] is not None  # a worker died while running a task
    written = cluster_report['ray_written']
    assert sorted(written) == sorted(cluster_report['local_written'])
    assert len(written) == len(set(written)) == 3
    assert sorted(cluster_report['ray_rows']) == sorted(cluster_report['local_rows'])


def test_ray_records_equal_the_local_backends(cluster_report):
    local, on_ray = cluster_report['local_rows'], cluster_report['ray_rows']
    assert sum(len(rows) for rows in local.values()) >= 3  # grasps were found and judged
    for name, rows in local.items():
        assert [_without(r, TIMING_COLUMNS) for r in on_ray[name]] == [
            _without(r, TIMING_COLUMNS) for r in rows], name


def test_evaluate_on_ray_equals_local(cluster_report):
    def runs(records):
        return sorted((_without(r, EVALUATE_TIMING) for r in records), key=lambda r: r['run'])
    local = runs(cluster_report['evaluate_local'])
    assert len(local) == 2 and local == runs(cluster_report['evaluate_ray'])


def test_backend_choice_is_checked(monkeypatch):
    with pytest.raises(ValueError, match='unknown backend'):
        make_backend('slurm')
    with pytest.raises(ValueError, match='at least 1'):
        make_backend('local', jobs=0)
    # without Ray, --backend ray says how to get it
    monkeypatch.setitem(sys.modules, 'ray', None)
    with pytest.raises(ValueError, match=r'pip install \.\[cluster\]'):
        make_backend('ray')
    assert 'requirements-cluster.txt' in RAY_MISSING
