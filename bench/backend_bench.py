"""Throughput of the dataset command's backends on the same work: local processes vs Ray.

    unshare -n sh -c 'ip link set lo up && .venv/bin/python bench/backend_bench.py \
        [--objects milk_box,spatula,...] [--grasps 3] [--judges stable,held] [--jobs 2]'

(Ray's processes talk over the machine's address; in a private network namespace with
loopback up they bind to 127.0.0.1 and their traffic stays there.)

Runs the same dataset three times into fresh folders: ``--jobs N`` local processes; Ray with
a local cluster of N workers started for the run (``ray.init`` inside the timing); and Ray on
a cluster already running (the timing starts with the tasks). Each wall time runs from the
call to the last file written, pool or worker start-up and every worker's planner (its
reachability manifold) included. Checks that the three wrote identical records (timing
columns aside) and prints a Markdown table.
"""
import argparse
import os
import platform
import subprocess
import tempfile
import time

from fingertip_grasp_ros.tools.backends import LocalBackend, RayBackend
from fingertip_grasp_ros.tools.dataset import (
    TIMING_COLUMNS, DatasetSettings, build_dataset, read_object_file)

OBJECTS = 'milk_box,spatula,cylinder,prism,duck,mug,random_1,random_3'


def rows_of(folder: str) -> dict:
    rows = {}
    for name in sorted(os.listdir(folder)):
        if name.endswith('.parquet'):
            rows[name] = [{k: v for k, v in r.items() if k not in TIMING_COLUMNS}
                          for r in read_object_file(os.path.join(folder, name))[0]]
    return rows


def main():
    import ray

    parser = argparse.ArgumentParser()
    parser.add_argument('--objects', default=OBJECTS)
    parser.add_argument('--grasps', type=int, default=3)
    parser.add_argument('--judges', default='stable,held')
    parser.add_argument('--jobs', type=int, default=2)
    args = parser.parse_args()
    objects = args.objects.split(',')
    settings = DatasetSettings(grasps=args.grasps, max_rounds=20,
                               judges=tuple(args.judges.split(',')))
    out = tempfile.mkdtemp(prefix='backend_bench')
    timings, folders = {}, {}

    def timed(label, backend):
        folders[label] = os.path.join(out, f'run{len(folders)}')
        started = time.perf_counter()
        build_dataset(objects, folders[label], settings, backend=backend)
        timings[label] = time.perf_counter() - started

    timed(f'local --jobs {args.jobs}', LocalBackend(args.jobs))
    timed(f'ray, local cluster of {args.jobs} started in the run', RayBackend(num_cpus=args.jobs))
    ray.init(num_cpus=args.jobs, include_dashboard=False, log_to_driver=False)
    timed(f'ray, cluster of {args.jobs} already running', RayBackend())
    ray.shutdown()
    reference = rows_of(folders[f'local --jobs {args.jobs}'])
    identical = all(rows_of(folder) == reference for folder in folders.values())
    cpu = subprocess.run(['sh', '-c', "lscpu | grep 'Model name'"], capture_output=True,
                         text=True).stdout.split(':')[-1].strip()
    grasps = sum(len(rows) for rows in reference.values())
    print(f'{len(objects)} objects, {grasps} grasps judged ({args.judges}); {cpu}; '
          f'python {platform.python_version()}, {time.strftime("%Y-%m-%d")}; '
          f'records identical across backends: {identical}')
    base = timings[f'local --jobs {args.jobs}']
    print('| backend | wall time | objects / min | throughput vs local |')
    print('|---|---|---|---|')
    for label, seconds in timings.items():
        print(f'| {label} | {seconds:.1f} s | {60 * len(objects) / seconds:.2f} | '
              f'{100 * base / seconds:.0f} % |')


if __name__ == '__main__':
    main()
