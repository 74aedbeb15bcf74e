"""Time and peak memory to build the fingertip space and its hierarchy on the bunny.

Run: ``make bench`` (or ``.venv/bin/python bench/fingertip_space_bench.py``). Prints a Markdown
table; each figure is the median of ``--repeats`` builds on one cloud (the scan is not timed).
Peak memory is the largest Python/numpy heap in use during one build (tracemalloc), above what
the cloud itself holds.
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
import tracemalloc

import numpy as np

from fingertip_grasp_ros.core.space.fingertip_space import build_fingertip_space
from fingertip_grasp_ros.core.space.hierarchy import build_hierarchy
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.scanner import scan_object

PAPER_UNITS = {'r1': 3276, 'r2': 293}


def measure(cloud, radius, repeats):
    space_times, hierarchy_times = [], []
    for _ in range(repeats):
        start = time.perf_counter()
        space = build_fingertip_space(cloud, radius)
        middle = time.perf_counter()
        hierarchy = build_hierarchy(space)
        space_times.append(middle - start)
        hierarchy_times.append(time.perf_counter() - middle)
    tracemalloc.start()
    build_hierarchy(build_fingertip_space(cloud, radius))
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return space, hierarchy, statistics.median(space_times), statistics.median(
        hierarchy_times), peak


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeats', type=int, default=5)
    args = parser.parse_args()
    mesh = load_object('bunny')
    print(f'machine: {platform.node()} {platform.machine()}, {os.cpu_count()} cores, '
          f'Python {platform.python_version()}, numpy {np.__version__}')
    print('| cloud | points | radius | candidates | units (paper) | cells per level | '
          'space [s] | hierarchy [s] | peak memory [MiB] |')
    print('|---|---|---|---|---|---|---|---|---|')
    for partial in (False, True):
        cloud = scan_object(mesh, partial=partial, rng=np.random.default_rng(0))
        for radius in ('r1', 'r2'):
            space, hierarchy, t_space, t_hierarchy, peak = measure(cloud, radius, args.repeats)
            print(f'| bunny {"partial" if partial else "full"} | {len(cloud)} | {radius} | '
                  f'{space.candidate_count} | {len(space)} ({PAPER_UNITS[radius]}) | '
                  f'{hierarchy.cell_counts} | {t_space:.3f} | {t_hierarchy:.3f} | '
                  f'{peak / 2 ** 20:.1f} |')


if __name__ == '__main__':
    main()
