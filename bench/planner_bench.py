"""Time per round and per stage of GraspPlanner on the bunny (r1, r2; full and partial view).

    .venv/bin/python bench/planner_bench.py [--plans N] [--max-rounds 20]
        [--time-budget 600] [--views default,side,full] [--profile]
        [--completion mirror|none|shadow] [--no-up]

Views: the merged full scan; the single view ``scan_object(partial=True)`` uses
(DEFAULT_VIEW_DIRECTION, front right at 25 degrees elevation, which offers no force-closure
triple at mu = 0.5); and a single view from the side at 30 degrees elevation, which does.

The single views carry where up is (the object frame's +z, as a robot's tf gives it): with no
table in them, the planner infers the support under the object's lowest points along it and
completes the view on it (:mod:`fingertip_grasp_ros.core.perception.support`).

A plan ends by its rounds (``--max-rounds``, the planner's default 20) under a wall-clock budget
(``--time-budget``) generous enough that the machine's load does not end it first, so success
depends on the rounds alone, not on how busy the machine is; a plan the budget stopped all
the same is counted and named.

``--completion`` plans the single views with the mirror completion (the default), with none,
or, as a what-if, with the shadow hypothesis alone (every mirror plane refused, as when none
fits the view: :func:`~fingertip_grasp_ros.core.perception.one_view.complete_view` then keeps
the shadow); ``--no-up`` drops their up, so no support is inferred and nothing is completed.

Prints a Markdown table: success over N seeded plans (with its 95 % Wilson interval), mean
rounds; CPU seconds (``time.process_time``, which load changes little) of the first plan (with
the cloud's preparation, and the collision surface's worker process when ``parallel_stages``
is 'parallel'), the median of the others (they reuse that preparation: their rounds only) and
of their rounds (search + realisation); and the wall seconds of the first plan's stages and
the median wall seconds of a round's search and realisation. With --profile, the top
functions of a cProfile run of the r1 full-view plans.
"""
import argparse
import cProfile
import io
import os
import platform
import pstats
import time
from contextlib import nullcontext
from dataclasses import replace
from unittest import mock

import numpy as np

from fingertip_grasp_ros.core.perception import one_view
from fingertip_grasp_ros.core.perception.completion import Completion
from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.scanner import VirtualDepthSensor, scan_object, view_direction
from fingertip_grasp_ros.tools.intervals import wilson_interval

#: From the side (azimuth 90 degrees) at 30 degrees elevation: circling_directions(8)[2], and
#: ``--partial --view 90,30`` on the command line.
SIDE_VIEW = view_direction(90, 30)


def run(cloud, radius, plans, max_rounds=20, time_budget=600.0, completion='mirror'):
    """The results of ``plans`` seeded plans of ``cloud`` and the CPU seconds of each (the
    first with the cloud's preparation, and its surface worker's, the others cached)."""
    rows, cpu = [], []
    config = PlannerConfig(fingertip_radius=radius, max_rounds=max_rounds,
                           time_budget=time_budget,
                           completion='none' if completion == 'none' else 'mirror')
    with GraspPlanner(config) as planner:
        planner.manifold  # load outside the timings
        for seed in range(plans):
            start = time.process_time()
            rows.append(planner.plan(cloud, rng=np.random.default_rng(seed)))
            seconds = time.process_time() - start
            if seed == 0 and 'surface_worker' in rows[-1].times:
                seconds += planner.prepare(cloud)[0].surface_job.cpu_seconds  # cached
            cpu.append(seconds)
    return rows, cpu


def no_mirror(working, *args, **kwargs):
    """The answer of a mirror search that found no plane: ``working`` as it is."""
    return Completion(working, 'none')


VIEWS = {'full': 'full', 'default': 'partial (default view)', 'side': 'partial (side view)'}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--plans', type=int, default=10)
    parser.add_argument('--max-rounds', type=int, default=20)
    parser.add_argument('--time-budget', type=float, default=600.0,
                        help='wall seconds a plan may take: large, so that rounds end it')
    parser.add_argument('--views', default='full,default,side')
    parser.add_argument('--profile', action='store_true')
    parser.add_argument('--completion', choices=('mirror', 'none', 'shadow'), default='mirror',
                        help="the single views' completion; 'shadow': the mirror refused")
    parser.add_argument('--no-up', action='store_true',
                        help='the single views without their up: no support, no completion')
    args = parser.parse_args()
    mesh = load_object('bunny')
    print(f'machine: {platform.machine()}, {platform.processor() or "?"}, '
          f'python {platform.python_version()}, {time.strftime("%Y-%m-%d")}, load average '
          + ', '.join(f'{v:.2f}' for v in os.getloadavg())
          + f'; at most {args.max_rounds} rounds, {args.time_budget:g} s budget; completion '
          + f'{args.completion}' + (', no up' if args.no_up else ''))
    print('| view | r | units | stable | rounds (mean) | CPU/plan (median) | CPU/round (median) | '
          'first plan CPU | space (wall) | hierarchy | surface | search/round | '
          'realisation/round |')
    print('|---|---|---|---|---|---|---|---|---|---|---|---|---|')
    sensor = VirtualDepthSensor(mesh)
    up = None if args.no_up else np.array([0.0, 0.0, 1.0])
    clouds = {'full': lambda: scan_object(mesh, rng=np.random.default_rng(0)),
              'default': lambda: replace(scan_object(
                  mesh, partial=True, rng=np.random.default_rng(0)), up=up),
              'side': lambda: replace(sensor.partial_cloud(
                  SIDE_VIEW, rng=np.random.default_rng(0)), up=up)}
    for view in args.views.split(','):
        cloud = clouds[view]()
        for name, radius in (('r1', 0.0115), ('r2', 0.026)):
            patch = (mock.patch.object(one_view, 'complete_by_symmetry', no_mirror)
                     if args.completion == 'shadow' else nullcontext())
            with patch:
                results, cpu = run(cloud, radius, args.plans, args.max_rounds,
                                   args.time_budget, args.completion)
            rounds = [r.rounds for r in results]
            # the plans after the first reuse its preparation: their CPU time is the rounds'
            per_round = [c / r.rounds for c, r in zip(cpu[1:], results[1:]) if r.rounds]
            search = np.median([r.times['search'] / r.rounds for r in results if r.rounds])
            realise = np.median([r.times['realization'] / r.rounds for r in results if r.rounds])
            first = results[0].times
            stable = sum(r.success for r in results)
            stopped = sum(r.stopped == 'timeout' for r in results)
            print(f'| {VIEWS[view]} | {name} | {results[0].unit_count} | '
                  f'{stable}/{len(results)} ({wilson_interval(stable, len(results)).percent()} %)'
                  + (f', {stopped} stopped by the budget' if stopped else '') + ' | '
                  f'{np.mean(rounds):.2f} | {np.median(cpu[1:] or cpu):.3f} s | '
                  f'{np.median(per_round) if per_round else float("nan"):.3f} s | '
                  f'{cpu[0]:.3f} s | '
                  f'{first["fingertip_space"]:.3f} s | {first["hierarchy"]:.3f} s | '
                  f'{first["surface"]:.3f} s | {search:.3f} s | {realise:.3f} s |', flush=True)
    if args.profile:
        cloud = scan_object(mesh, rng=np.random.default_rng(0))
        profiler = cProfile.Profile()
        profiler.enable()
        run(cloud, 0.0115, args.plans, args.max_rounds, args.time_budget)
        profiler.disable()
        text = io.StringIO()
        pstats.Stats(profiler, stream=text).sort_stats('tottime').print_stats(12)
        print(text.getvalue())


if __name__ == '__main__':
    main()
