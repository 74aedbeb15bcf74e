"""Tabletop frames: the time from a 640x480 depth frame to a grasp, stage by stage.

    .venv/bin/python bench/scene_bench.py [--frames 5] [--objects milk_box,mug,...]

Each frame is one view of a built-in object standing on the table (sim/tabletop.py: 640x480,
58 degree field of view, 0.6 m away, 40 degrees down, 1 mm noise, holes), packed as the
organised PointCloud2 a camera driver publishes (NaN holes included). Per frame: the message
decoded into a PointCloud (`ros/pointcloud2.to_point_cloud`), the depth clean-up (noise,
flying pixels, smoothing), scene preparation (plane, clusters, target), normals, completion,
the fingertip space and hierarchy, the collision surface, and the rounds; each frame is a new cloud (nothing cached). Default planner settings.
Prints a Markdown table of medians.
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
from fingertip_grasp_ros.sim.tabletop import TabletopScene

STAGES = ('depth', 'scene', 'normals', 'completion', 'fingertip_space', 'hierarchy', 'surface',
          'collision_object', 'search', 'realization')


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--frames', type=int, default=5)
    parser.add_argument('--objects', default='bunny,mug,milk_box,duck,cylinder,prism')
    args = parser.parse_args()
    print(f'machine: {platform.machine()}, {os.cpu_count()} cores, python '
          f'{platform.python_version()}, {time.strftime("%Y-%m-%d")}')
    rows = []
    with GraspPlanner(PlannerConfig()) as planner:
        planner.load_manifold()
        for name in args.objects.split(','):
            scene = TabletopScene(load_object(name))
            records = []
            for k in range(args.frames):
                view = scene.view(rng=np.random.default_rng(k)).view
                message = to_ros_message(pack_cloud(view.points_optical().reshape(-1, 3),
                                                    organized_shape=view.points.shape[:2]),
                                         'camera_depth_optical')
                start = time.perf_counter()
                cloud = to_point_cloud(message)
                decode = time.perf_counter() - start
                result = planner.plan(cloud, rng=np.random.default_rng(k))
                records.append((decode, result))
            times = {stage: np.median([r.times.get(stage, 0.0) for _, r in records])
                     for stage in STAGES}
            rows.append((name, len(records[0][1].scene.objects) if records[0][1].scene else 0,
                         sum(r.success for _, r in records), len(records),
                         np.median([d for d, _ in records]),
                         np.median([d + r.times['total'] for d, r in records]),
                         np.mean([r.rounds for _, r in records]), times))
    print('| object | objects found | grasps | decode | ' + ' | '.join(STAGES)
          + ' | frame to grasp (median) | rounds |')
    print('|---|---|---|---|' + '---|' * len(STAGES) + '---|---|')
    for name, objects, grasps, frames, decode, total, rounds, times in rows:
        print(f'| {name} | {objects} | {grasps}/{frames} | {decode:.3f} s | '
              + ' | '.join(f'{times[s]:.3f} s' for s in STAGES)
              + f' | {total:.2f} s | {rounds:.1f} |')


if __name__ == '__main__':
    main()
