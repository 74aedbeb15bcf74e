"""Run by test_ray_backend.py inside a private network namespace (``unshare -n``, loopback up):
the same small dataset and evaluation on the local backend (two processes) and on a real
local Ray cluster of two workers, one of whose workers is killed while it runs a dataset task.
Prints one JSON object with what the test checks."""
import json
import os
import shutil
import signal
import sys
import tempfile
import threading
import time

import ray

from fingertip_grasp_ros.tools.backends import LocalBackend, RayBackend, ray_init_options
from fingertip_grasp_ros.tools.dataset import DatasetSettings, build_dataset, read_object_file
from fingertip_grasp_ros.tools.evaluate import evaluate
from fingertip_grasp_ros.tools.jsonl_records import read_records

OBJECTS = ['milk_box', 'spatula', 'cylinder']
SETTINGS = DatasetSettings(grasps=2, max_rounds=8, judges=('stable',))


def descendants(root: int) -> list[int]:
    """Processes below ``root`` (this driver started the cluster: raylet, then its workers)."""
    children = {}
    for entry in os.listdir('/proc'):
        if entry.isdigit():
            try:
                with open(f'/proc/{entry}/stat') as stat:
                    parent = int(stat.read().rsplit(')', 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(parent, []).append(int(entry))
    found, todo = [], [root]
    while todo:
        for child in children.get(todo.pop(), []):
            found.append(child)
            todo.append(child)
    return found


def command_line(pid: int) -> str:
    try:
        with open(f'/proc/{pid}/cmdline', 'rb') as line:
            return line.read().replace(b'\0', b' ').decode(errors='replace')
    except OSError:
        return ''


def kill_a_busy_worker(killed: dict, stop: threading.Event) -> None:
    """SIGKILL the first worker of this cluster seen running a dataset task (Ray names a busy
    worker's process after its task)."""
    while not stop.is_set():
        for pid in descendants(os.getpid()):
            if command_line(pid).startswith('ray::run_object'):
                os.kill(pid, signal.SIGKILL)
                killed['pid'] = pid
                return
        time.sleep(0.01)


def worker_niceness() -> int:
    return os.nice(0)


def dataset_rows(folder: str) -> dict:
    rows = {}
    for name in sorted(os.listdir(folder)):
        if name.endswith('.parquet'):
            table, _ = read_object_file(os.path.join(folder, name))
            rows[name] = table
    return rows


def main(out: str) -> None:
    report = {}
    local = build_dataset(OBJECTS, os.path.join(out, 'local'), SETTINGS,
                          backend=LocalBackend(2))
    report['local_written'] = list(local.written)
    evaluation = dict(objects=['milk_box'], radii=['r2'], runs=2, methods=('hfts',),
                      max_rounds=8)
    evaluate(out_dir=os.path.join(out, 'evaluate_local'), backend=LocalBackend(2), **evaluation)

    ray_files = tempfile.mkdtemp(prefix='ray', dir='/tmp')  # short: Ray's socket paths
    ray.init(num_cpus=2, _temp_dir=ray_files, **ray_init_options())
    report['ray_node_address'] = ray.nodes()[0]['NodeManagerAddress']
    report['driver_niceness'] = os.nice(0)
    report['worker_niceness'] = ray.get(ray.remote(worker_niceness).remote())
    killed, stop = {}, threading.Event()
    killer = threading.Thread(target=kill_a_busy_worker, args=(killed, stop))
    killer.start()
    try:
        on_ray = build_dataset(OBJECTS, os.path.join(out, 'ray'), SETTINGS,
                               backend=RayBackend())
    finally:
        stop.set()
        killer.join()
    report['killed_pid'] = killed.get('pid')
    report['ray_written'] = list(on_ray.written)
    evaluate(out_dir=os.path.join(out, 'evaluate_ray'), backend=RayBackend(), **evaluation)
    ray.shutdown()
    shutil.rmtree(ray_files, ignore_errors=True)  # Ray's temporary folder: its logs and sockets
    report['local_rows'] = dataset_rows(os.path.join(out, 'local'))
    report['ray_rows'] = dataset_rows(os.path.join(out, 'ray'))
    report['evaluate_local'] = read_records(os.path.join(out, 'evaluate_local', 'runs.jsonl'))
    report['evaluate_ray'] = read_records(os.path.join(out, 'evaluate_ray', 'runs.jsonl'))
    print(json.dumps(report))


if __name__ == '__main__':
    main(sys.argv[1])
