"""Grasps that follow the scene: a static tabletop scene streamed, then its object moved.

    .venv/bin/python bench/tracking_bench.py [--frames 30] [--objects cylinder,mug,milk_box]

Per object (sim/tabletop.py: 640x480, 0.6 m away, 40 degrees down, 1 mm noise, holes): the
frames are rendered first (rendering is the simulator's cost, not the planner's), then fed in
order to one :class:`GraspTracker`, as a node's automatic plans take the newest frame:

- a static scene: the first frame is planned, then ``--frames`` frames with fresh depth noise
  each. Counted: frames whose answer re-validated the grasp, frames whose published grasp is
  the same grasp as the frame before (same contacts to 1 mm), and the time of a re-validation
  (the rate it allows is 1 / that time), wall clock and the process's CPU time (on a
  shared machine the wall clock includes waiting for a core);
- the object moved 5 cm along the table (the camera staying where it was): the time from that
  frame to the next valid grasp, and whether it was a new plan.

Prints Markdown tables.
"""
import argparse
import os
import platform
import time

import fingertip_grasp_ros  # noqa: F401  (before numpy: one BLAS thread)
import numpy as np

from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.core.planner_tracking import GraspTracker
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.tabletop import TabletopScene

#: How far the object is moved along the table (m, world x).
MOVE = 0.05


def wilson(successes: int, n: int, z: float = 1.96):
    """The 95 % Wilson interval of a proportion, (low, high)."""
    if n == 0:
        return float('nan'), float('nan')
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return centre - half, centre + half


def same_grasp(first, second) -> bool:
    return (first is not None and second is not None
            and np.allclose(first.contacts, second.contacts, atol=1e-3))


def run_object(planner: GraspPlanner, name: str, frames: int, seed: int) -> dict:
    scene = TabletopScene(load_object(name))
    rotation, translation = scene.object_pose
    moved_scene = TabletopScene(load_object(name),
                                pose=(rotation, translation + [MOVE, 0.0, 0.0]))
    first = scene.view(rng=np.random.default_rng(seed))
    camera = first.camera_pose
    static = [first.optical_cloud()] + [
        scene.view(rng=np.random.default_rng(seed + 1 + k)).optical_cloud()
        for k in range(frames)]
    moved = [moved_scene.view(rng=np.random.default_rng(seed + 1000 + k)).cloud_in(camera)
             for k in range(3)]
    tracker = GraspTracker(planner)
    rng = np.random.default_rng(seed)
    planned = tracker.update(static[0], rng=rng)
    published, revalidated, same, times, cpu, reasons = planned.grasp, 0, 0, [], [], []
    for cloud in static[1:]:
        start, start_cpu = time.perf_counter(), time.process_time()
        result = tracker.update(cloud, rng=rng)
        elapsed, used = time.perf_counter() - start, time.process_time() - start_cpu
        if result.tracking.revalidated:
            revalidated += 1
            times.append(elapsed)
            cpu.append(used)
        else:
            reasons.append(result.tracking.reason)
        if result.success:
            same += same_grasp(published, result.grasp)
            published = result.grasp
    start, start_cpu = time.perf_counter(), time.process_time()
    to_new, to_new_cpu, new_plan = float('nan'), float('nan'), False
    for cloud in moved:
        result = tracker.update(cloud, rng=rng)
        if result.success:
            to_new = time.perf_counter() - start
            to_new_cpu = time.process_time() - start_cpu
            new_plan = not result.tracking.revalidated
            break
    return {'name': name, 'planned': planned.success, 'frames': frames,
            'revalidated': revalidated, 'same': same, 'times': times, 'cpu': cpu,
            'reasons': reasons, 'to_new': to_new, 'to_new_cpu': to_new_cpu, 'new_plan': new_plan, 'moved_reason': result.tracking.reason}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--frames', type=int, default=30)
    parser.add_argument('--objects', default='cylinder,mug,milk_box')
    parser.add_argument('--seed', type=int, default=0)
    args = parser.parse_args()
    print(f'machine: {platform.machine()}, {os.cpu_count()} cores, python '
          f'{platform.python_version()}, {time.strftime("%Y-%m-%d")}')
    rows = []
    with GraspPlanner(PlannerConfig()) as planner:
        planner.load_manifold()
        for name in args.objects.split(','):
            rows.append(run_object(planner, name, args.frames, args.seed))
    print('| object | first plan | re-validated | same grasp as the frame before | '
          're-validation (median, p90) | its CPU time (median) | rate it allows (wall, CPU) | '
          'moved 5 cm: to a valid grasp (wall, CPU) | new plan |')
    print('|---|---|---|---|---|---|---|---|---|')
    totals = [0, 0, 0]
    for row in rows:
        n = row['frames']
        totals[0] += n
        totals[1] += row['revalidated']
        totals[2] += row['same']
        median = np.median(row['times']) if row['times'] else float('nan')
        p90 = np.percentile(row['times'], 90) if row['times'] else float('nan')
        cpu = np.median(row['cpu']) if row['cpu'] else float('nan')
        print(f'| {row["name"]} | {"grasp" if row["planned"] else "none"} | '
              f'{row["revalidated"]}/{n} | {row["same"]}/{n} | {median * 1000:.0f} ms, '
              f'{p90 * 1000:.0f} ms | {cpu * 1000:.0f} ms | {1 / median:.1f} Hz, '
              f'{1 / cpu:.1f} Hz | {row["to_new"]:.2f} s, {row["to_new_cpu"]:.2f} s | '
              f'{"yes" if row["new_plan"] else "no: " + row["moved_reason"]} |')
    n, kept, same = totals
    for label, count in (('re-validated', kept), ('same grasp', same)):
        low, high = wilson(count, n)
        print(f'\nall objects, {label}: {count}/{n} = {count / n:.1%} '
              f'(95 % Wilson {low:.1%}-{high:.1%})')
    for row in rows:
        for reason in sorted(set(row['reasons'])):
            print(f'- {row["name"]}: {row["reasons"].count(reason)} x {reason}')


if __name__ == '__main__':
    main()
