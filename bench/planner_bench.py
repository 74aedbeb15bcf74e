"""Time per round and per stage of GraspPlanner on the bunny (r1, r2; full and partial view).

    .venv/bin/python bench/planner_bench.py [--plans N] [--profile]

Views: the merged full scan; the single view ``scan_object(partial=True)`` uses
(DEFAULT_VIEW_DIRECTION, front right at 25 degrees elevation, which offers no force-closure
triple at mu = 0.5); and a single view from the side at 30 degrees elevation, which does.

The single views carry where up is (the object frame's +z, as a robot's tf gives it): with no
table in them, the planner infers the support under the object's lowest points along it and
completes the view on it (:mod:`fingertip_grasp_ros.core.perception.support`).

Prints a Markdown table: success over N seeded plans, mean rounds, median time per round
(search + realisation of one round), and the per-stage times of the first (uncached) plan.
With --profile, the top functions of a cProfile run of the r1 full-view plans.
"""
import argparse
import cProfile
import io
import platform
import pstats
import time
from dataclasses import replace

import numpy as np

from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.scanner import VirtualDepthSensor, scan_object, view_direction

#: From the side (azimuth 90 degrees) at 30 degrees elevation: circling_directions(8)[2], and
#: ``--partial --view 90,30`` on the command line.
SIDE_VIEW = view_direction(90, 30)


def run(cloud, radius, plans):
    rows = []
    with GraspPlanner(PlannerConfig(fingertip_radius=radius)) as planner:
        planner.manifold  # load outside the timings
        for seed in range(plans):
            rows.append(planner.plan(cloud, rng=np.random.default_rng(seed)))
    return rows


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--plans', type=int, default=10)
    parser.add_argument('--profile', action='store_true')
    args = parser.parse_args()
    mesh = load_object('bunny')
    print(f'machine: {platform.machine()}, {platform.processor() or "?"}, '
          f'python {platform.python_version()}, {time.strftime("%Y-%m-%d")}')
    print('| view | r | units | stable | rounds (mean) | time/round (median) | '
          'space | hierarchy | surface | search/round | realisation/round |')
    print('|---|---|---|---|---|---|---|---|---|---|---|')
    sensor = VirtualDepthSensor(mesh)
    up = np.array([0.0, 0.0, 1.0])
    clouds = {'full': scan_object(mesh, rng=np.random.default_rng(0)),
              'partial (default view)': replace(scan_object(
                  mesh, partial=True, rng=np.random.default_rng(0)), up=up),
              'partial (side view)': replace(sensor.partial_cloud(
                  SIDE_VIEW, rng=np.random.default_rng(0)), up=up)}
    for view, cloud in clouds.items():
        for name, radius in (('r1', 0.0115), ('r2', 0.026)):
            results = run(cloud, radius, args.plans)
            per_round = [(r.times['search'] + r.times['realization']) / r.rounds
                         for r in results if r.rounds]
            search = np.median([r.times['search'] / r.rounds for r in results if r.rounds])
            realise = np.median([r.times['realization'] / r.rounds for r in results if r.rounds])
            first = results[0].times
            print(f'| {view} | {name} | {results[0].unit_count} | '
                  f'{sum(r.success for r in results)}/{len(results)} | '
                  f'{np.mean([r.rounds for r in results]):.2f} | {np.median(per_round):.3f} s | '
                  f'{first["fingertip_space"]:.3f} s | {first["hierarchy"]:.3f} s | '
                  f'{first["surface"]:.3f} s | {search:.3f} s | {realise:.3f} s |', flush=True)
    if args.profile:
        cloud = scan_object(mesh, rng=np.random.default_rng(0))
        profiler = cProfile.Profile()
        profiler.enable()
        run(cloud, 0.0115, args.plans)
        profiler.disable()
        text = io.StringIO()
        pstats.Stats(profiler, stream=text).sort_stats('tottime').print_stats(12)
        print(text.getvalue())


if __name__ == '__main__':
    main()
