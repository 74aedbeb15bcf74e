"""Throughput of the dataset command's backends on the same work: local processes vs Ray.

    unshare -n sh -c 'ip link set lo up && .venv/bin/python bench/backend_bench.py \
        [--objects milk_box,spatula,...] [--grasps 3] [--judges stable,held] [--jobs 2]'

(Ray's processes talk over the machine's address; in a private network namespace with
loopback up they bind to 127.0.0.1 and their traffic stays there.)

Runs the same dataset three times into fresh folders: ``--jobs N`` local processes; Ray with
a local cluster of N workers started for the run (``ray.init`` inside the timing); and Ray on
a cluster already running (the timing starts with the tasks); ``--repeats`` rounds of the
three, interleaved, so that a shared machine's changing load falls on all of them. Each wall
time runs from the call to the last file written, pool or worker start-up and every worker's
planner (its reachability manifold) included; the CPU time is that of the bench's whole
process tree (its pool, or the Ray cluster it started: workers and Ray's own processes,
sampled every 0.5 s, :mod:`process_tree_cpu`). Checks that every run wrote identical records
(timing columns aside) and prints Markdown tables.
"""
import argparse
import os
import platform
import subprocess
import tempfile
import time
from typing import NamedTuple

from process_tree_cpu import TreeCpuMeter

from fingertip_grasp_ros.tools.backends import LocalBackend, RayBackend, ray_init_options
from fingertip_grasp_ros.tools.dataset import (
    TIMING_COLUMNS, DatasetSettings, build_dataset, read_object_file)

OBJECTS = 'milk_box,spatula,cylinder,prism,duck,mug,random_1,random_3'


class Run(NamedTuple):
    """One timed run: wall seconds, CPU seconds of the process tree, load averages."""

    label: str
    repeat: int
    wall: float
    cpu: float
    load_start: float
    load_end: float
    folder: str
    cpu_by_kind: dict  # process kind -> CPU seconds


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
    parser.add_argument('--repeats', type=int, default=2,
                        help='rounds of the three runs, interleaved')
    args = parser.parse_args()
    objects = args.objects.split(',')
    settings = DatasetSettings(grasps=args.grasps, max_rounds=20,
                               judges=tuple(args.judges.split(',')))
    out = tempfile.mkdtemp(prefix='backend_bench')
    runs, folders = [], {}

    def timed(label, repeat, backend):
        folder = os.path.join(out, f'run{len(runs)}')
        folders.setdefault(label, folder)
        load = os.getloadavg()[0]
        meter = TreeCpuMeter().start()
        started = time.perf_counter()
        build_dataset(objects, folder, settings, backend=backend)
        wall = time.perf_counter() - started
        runs.append(Run(label, repeat, wall, meter.stop(), load, os.getloadavg()[0], folder,
                        meter.by_kind()))

    local = f'local --jobs {args.jobs}'
    for repeat in range(args.repeats):  # interleaved, so the load's drift falls on all three
        timed(local, repeat, LocalBackend(args.jobs))
        timed(f'ray, local cluster of {args.jobs} started in the run', repeat,
              RayBackend(num_cpus=args.jobs))
        ray.init(num_cpus=args.jobs, **ray_init_options())
        timed(f'ray, cluster of {args.jobs} already running', repeat, RayBackend())
        ray.shutdown()
    reference = rows_of(runs[0].folder)
    identical = all(rows_of(run.folder) == reference for run in runs)
    cpu = subprocess.run(['sh', '-c', "lscpu | grep 'Model name'"], capture_output=True,
                         text=True).stdout.split(':')[-1].strip()
    grasps = sum(len(rows) for rows in reference.values())
    print(f'{len(objects)} objects, {grasps} grasps judged ({args.judges}); {cpu}; '
          f'python {platform.python_version()}, {time.strftime("%Y-%m-%d")}; '
          f'{args.repeats} repeats; records identical across all {len(runs)} runs: {identical}')
    print('| backend | repeat | wall time | objects / min | throughput vs local, same repeat '
          '| CPU s / grasp (process tree) | load average at start, end |')
    print('|---|---|---|---|---|---|---|')
    base = {run.repeat: run.wall for run in runs if run.label == local}
    for run in runs:
        print(f'| {run.label} | {run.repeat + 1} | {run.wall:.1f} s | '
              f'{60 * len(objects) / run.wall:.2f} | {100 * base[run.repeat] / run.wall:.0f} % | '
              f'{run.cpu / max(grasps, 1):.1f} | {run.load_start:.1f}, {run.load_end:.1f} |')
    print('| backend | runs | mean wall time | throughput vs local (ratio of sums) | '
          'CPU s / grasp |')
    print('|---|---|---|---|---|')
    labels = list(dict.fromkeys(run.label for run in runs))
    local_wall = sum(run.wall for run in runs if run.label == local)
    for label in labels:
        mine = [run for run in runs if run.label == label]
        wall = sum(run.wall for run in mine)
        print(f'| {label} | {len(mine)} | {wall / len(mine):.1f} s | '
              f'{100 * local_wall / wall:.0f} % | '
              f'{sum(run.cpu for run in mine) / len(mine) / max(grasps, 1):.1f} |')
    print('\nCPU seconds by process kind, summed over the runs of each backend:')
    for label in labels:
        kinds = {}
        for run in (run for run in runs if run.label == label):
            for kind, seconds in run.cpu_by_kind.items():
                kinds[kind] = kinds.get(kind, 0.0) + seconds
        print(f'* {label}: ' + ', '.join(f'{kind} {seconds:.1f}' for kind, seconds in
                                         sorted(kinds.items(), key=lambda item: -item[1])))


if __name__ == '__main__':
    main()
