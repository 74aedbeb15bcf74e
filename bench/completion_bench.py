"""CPU time of completing one view (``complete_view``), every hypothesis included, on tabletop
frames with the table in the cloud and on segmented views (the object's pixels only, up given).

    .venv/bin/python bench/completion_bench.py [--repeats 3] [--objects bunny,mug,...]
        [--resolutions 640x480,1280x720] [--save DIR | --compare DIR]

The frames are the default view of sim/tabletop.py (58 degree field of view, 0.6 m away, 40
degrees down, 1 mm noise, holes; seed 0), each object at each resolution, as a camera's
optical frame. The planner's own preparation runs up to the completion (depth clean-up,
scene, normals); the arguments it hands ``complete_view`` are kept and the call is repeated
``--repeats`` times: the best of its CPU seconds (``time.process_time``, which the machine's
load changes little) is printed, and the wall time beside it.

``--save DIR`` writes each frame's completion (every hypothesis's points, normals and
observed flags, and its score) to DIR; ``--compare DIR`` checks the completions against
those saved and prints the largest difference: a change that should not change the
completion must leave it within 1e-9 m (the same planes) or say by how much it moved.
"""
import argparse
import os
import platform
import time
from dataclasses import replace

import fingertip_grasp_ros  # noqa: F401  (before numpy: one BLAS thread)
import numpy as np

from fingertip_grasp_ros.core import planner_preparation
from fingertip_grasp_ros.core.perception import one_view
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.core.planner_preparation import PreparationSettings, prepare_cloud
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.scanner import DepthCamera
from fingertip_grasp_ros.sim.tabletop import DEFAULT_DISTANCE, TabletopScene

OBJECTS = 'bunny,milk_box,cylinder,prism,mug,duck'
#: A completion within this (m) of the saved one, point for point, is the same.
SAME = 1e-9


def completion_arguments(cloud, settings):
    """The arguments the planner's preparation of ``cloud`` hands ``complete_view``."""
    kept = []

    def keep(*args):
        kept.append(args)
        return one_view.complete_view(*args)

    planner_preparation.complete_view = keep
    try:
        prepare_cloud(cloud, settings, key='')
    finally:
        planner_preparation.complete_view = one_view.complete_view
    return kept[0]


def best_of(args, repeats):
    """The completion of ``args``, the best CPU seconds of ``repeats`` calls, and the wall
    seconds of that call."""
    best, wall, completion = np.inf, np.inf, None
    for _ in range(repeats):
        start, start_wall = time.process_time(), time.perf_counter()
        completion = one_view.complete_view(*args)
        seconds = time.process_time() - start
        if seconds < best:
            best, wall = seconds, time.perf_counter() - start_wall
    return completion, best, wall


def flatten(completion) -> dict:
    """The arrays of ``completion`` (its hypotheses in order) to save or compare."""
    arrays = {'method': np.array(completion.method)}
    for k, hypothesis in enumerate(completion.hypotheses):
        cloud = hypothesis.cloud
        arrays[f'h{k}_points'] = cloud.points
        arrays[f'h{k}_normals'] = cloud.normals
        arrays[f'h{k}_observed'] = cloud.observed_mask
        arrays[f'h{k}_score'] = np.array(hypothesis.score)
    if not completion.hypotheses:
        arrays['points'] = completion.cloud.points
    return arrays


def difference(saved: dict, arrays: dict) -> str:
    """How far ``arrays`` is from ``saved``: 'same', or what changed and by how much."""
    if sorted(saved) != sorted(arrays) or str(saved['method']) != str(arrays['method']):
        return (f'DIFFERENT hypotheses: {str(saved["method"])} {len(saved)} arrays -> '
                f'{str(arrays["method"])} {len(arrays)}')
    worst = 0.0
    for name, value in arrays.items():
        if name == 'method':
            continue
        if saved[name].shape != value.shape:
            return f'DIFFERENT {name}: shape {saved[name].shape} -> {value.shape}'
        if value.dtype == bool:
            if np.any(saved[name] != value):
                return f'DIFFERENT {name}'
            continue
        worst = max(worst, float(np.max(np.abs(saved[name] - value), initial=0.0)))
    return 'same' if worst <= SAME else f'DIFFERENT by up to {worst:.3g}'


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--objects', default=OBJECTS)
    parser.add_argument('--resolutions', default='640x480,1280x720')
    store = parser.add_mutually_exclusive_group()
    store.add_argument('--save', metavar='DIR')
    store.add_argument('--compare', metavar='DIR')
    args = parser.parse_args()
    print(f'machine: {platform.machine()}, {os.cpu_count()} cores, python '
          f'{platform.python_version()}, {time.strftime("%Y-%m-%d")}, load average '
          + ', '.join(f'{v:.2f}' for v in os.getloadavg()) + f'; best of {args.repeats}')
    settings = PreparationSettings.of(PlannerConfig(parallel_stages='serial'))
    if args.save:
        os.makedirs(args.save, exist_ok=True)
    rows, changed = [], 0
    print('| object | resolution | view | frame points | hypotheses | completion CPU (best) '
          '| wall | compared |')
    print('|---|---|---|---|---|---|---|---|')
    for name in args.objects.split(','):
        mesh = load_object(name)
        for resolution in args.resolutions.split(','):
            width, height = (int(v) for v in resolution.split('x'))
            scene = TabletopScene(mesh, camera=DepthCamera(width=width, height=height,
                                                           distance=DEFAULT_DISTANCE))
            frame = scene.view(rng=np.random.default_rng(0))
            clouds = {'table': frame.optical_cloud(),
                      'segmented': replace(frame.segmented_cloud(), up=frame.up_optical)}
            for view, cloud in clouds.items():
                arguments = completion_arguments(cloud, settings)
                completion, seconds, wall = best_of(arguments, args.repeats)
                arrays = flatten(completion)
                label = f'{name}-{resolution}-{view}'
                compared = ''
                if args.save:
                    np.savez(os.path.join(args.save, label + '.npz'), **arrays)
                if args.compare:
                    with np.load(os.path.join(args.compare, label + '.npz')) as saved:
                        compared = difference(dict(saved), arrays)
                    changed += compared != 'same'
                rows.append((view, resolution, seconds))
                print(f'| {name} | {resolution} | {view} | {len(arguments[0])} | '
                      f'{len(completion.hypotheses)} ({completion.method}) | {seconds:.3f} s | '
                      f'{wall:.3f} s | {compared} |', flush=True)
    print()
    for view in ('table', 'segmented'):
        for resolution in args.resolutions.split(','):
            times = [s for v, r, s in rows if v == view and r == resolution]
            if times:
                print(f'{view} {resolution}: {min(times):.3f}-{max(times):.3f} s '
                      f'(median {np.median(times):.3f} s, n = {len(times)})')
    if args.compare:
        print(f'completions changed: {changed} of {len(rows)}')


if __name__ == '__main__':
    main()
