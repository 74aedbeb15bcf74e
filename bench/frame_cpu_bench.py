"""Tabletop frames at two camera resolutions: the CPU time from a frame to a grasp, stage by
stage.

    .venv/bin/python bench/frame_cpu_bench.py [--frames 2] [--objects mug,milk_box,...]
        [--resolutions 640x480,1280x720]

The scenes are scene_bench's (sim/tabletop.py: 58 degree field of view, 0.6 m away, 40 degrees
down, 1 mm noise, holes), rendered at each resolution, packed as the organised PointCloud2 a
camera driver publishes and decoded. Times are this process's CPU seconds
(``time.process_time``), not wall clock, so that a loaded machine changes them little; a stage
is the CPU time from its start (the plan's progress callback) to the next one's. With
``parallel_stages`` 'parallel', the collision surface is made in the second core's worker process:
the CPU seconds of that process meanwhile are added to the total (``surface_worker``), and the
wall time of each frame is printed beside it. The frame's cost without the search's rounds (``preparation``: the total
less ``search`` and ``realization``) is given apart: the rounds vary with what the search
meets, the preparation with the frame. Prints the
grasp of each frame (same seed, same frame: a change of code that should not change the plan
must leave these lines alone) and a Markdown table of medians.
"""
import argparse
import os
import platform
import time

import fingertip_grasp_ros  # noqa: F401  (before numpy: one BLAS thread)
import numpy as np

from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.ros.pointcloud2 import pack_cloud, to_point_cloud, to_ros_message
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.scanner import DepthCamera
from fingertip_grasp_ros.sim.tabletop import DEFAULT_DISTANCE, TabletopScene


class StageClock:
    """CPU seconds of each stage, from the plan's progress callback."""

    def __init__(self):
        self.times, self._stage, self._start = {}, None, 0.0

    def __call__(self, stage, *_):
        self._close()
        self._stage, self._start = stage, time.process_time()

    def _close(self):
        if self._stage is not None:
            self.times[self._stage] = (self.times.get(self._stage, 0.0)
                                       + time.process_time() - self._start)
        self._stage = None

    def finish(self) -> dict:
        self._close()
        return self.times


def frame_to_grasp(planner, view, seed):
    """CPU seconds (total, by stage) and the plan of one frame."""
    message = to_ros_message(pack_cloud(view.points_optical().reshape(-1, 3),
                                        organized_shape=view.points.shape[:2]),
                             'camera_depth_optical')
    clock = StageClock()
    start, wall = time.process_time(), time.perf_counter()
    clock('decode')
    cloud = to_point_cloud(message)
    result = planner.plan(cloud, rng=np.random.default_rng(seed), progress=clock)
    times = clock.finish()
    if 'surface_worker' in result.times:  # made in the second core's worker
        job = planner.prepare(cloud)[0].surface_job  # the planner's cache: no work
        times['surface_worker'] = job.cpu_seconds
    total = time.process_time() - start + times.get('surface_worker', 0.0)
    return total, times, result, time.perf_counter() - wall


def grasp_line(result) -> str:
    if not result.success:
        return 'no grasp'
    grasp = result.grasps[0]
    return ('palm ' + ' '.join(f'{v:.6f}' for v in grasp.position) + ', Q '
            + f'{grasp.quality:.6f}, {result.rounds} rounds')


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--frames', type=int, default=2)
    parser.add_argument('--objects', default='bunny,mug,milk_box,duck,cylinder,prism')
    parser.add_argument('--resolutions', default='640x480,1280x720')
    args = parser.parse_args()
    print(f'machine: {platform.machine()}, {os.cpu_count()} cores, python '
          f'{platform.python_version()}, {time.strftime("%Y-%m-%d")}; CPU seconds')
    resolutions = [tuple(int(v) for v in r.split('x')) for r in args.resolutions.split(',')]
    totals = {r: [] for r in resolutions}
    preparation = {r: [] for r in resolutions}
    stages = {r: {} for r in resolutions}
    with GraspPlanner(PlannerConfig()) as planner:
        planner.load_manifold()
        for name in args.objects.split(','):
            mesh = load_object(name)
            for width, height in resolutions:
                camera = DepthCamera(width=width, height=height, distance=DEFAULT_DISTANCE)
                scene = TabletopScene(mesh, camera=camera)
                for k in range(args.frames):
                    view = scene.view(rng=np.random.default_rng(k)).view
                    total, times, result, wall = frame_to_grasp(planner, view, k)
                    totals[(width, height)].append(total)
                    prepared = total - times.get('search', 0.0) - times.get('realization', 0.0)
                    preparation[(width, height)].append(prepared)
                    for stage, seconds in times.items():
                        stages[(width, height)].setdefault(stage, []).append(seconds)
                    print(f'{name} {width}x{height} frame {k}: {total:.3f} s CPU '
                          f'({prepared:.3f} s before the search), '
                          f'{wall:.3f} s wall, '
                          f'{len(view.points.reshape(-1, 3))} pixels; {grasp_line(result)}',
                          flush=True)
    names = sorted({s for r in resolutions for s in stages[r]},
                   key=lambda s: np.median(stages[resolutions[0]].get(s, [0.0])), reverse=True)
    print('\n| resolution | n | median | p90 | preparation (median) | ' + ' | '.join(names)
          + ' |')
    print('|---|---|---|---|---|' + '---|' * len(names))
    for r in resolutions:
        print(f'| {r[0]}x{r[1]} | {len(totals[r])} | {np.median(totals[r]):.3f} s | '
              f'{np.percentile(totals[r], 90):.3f} s | {np.median(preparation[r]):.3f} s | '
              + ' | '.join(f'{np.median(stages[r].get(s, [0.0])):.3f}' for s in names) + ' |')
    if len(resolutions) > 1:
        base = np.median(totals[resolutions[0]])
        for r in resolutions[1:]:
            print(f'{r[0]}x{r[1]} / {resolutions[0][0]}x{resolutions[0][1]} median CPU: '
                  f'{np.median(totals[r]) / base:.2f}x, preparation '
                  f'{np.median(preparation[r]) / np.median(preparation[resolutions[0]]):.2f}x')


if __name__ == '__main__':
    main()
