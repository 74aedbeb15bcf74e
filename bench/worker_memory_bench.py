"""Resident memory of the node's worker on a stream of one static scene, without DDS.

    .venv/bin/python bench/worker_memory_bench.py [--seconds 200] [--track on|off]

The ROS-free :class:`~fingertip_grasp_ros.ros.plan_worker.PlanWorker` with the node's defaults
(``max_cloud_age`` off: the stamps are synthetic), fed organised 640x480 PointCloud2 messages
of the mug on the table (8 noise draws, cycled) through ``receive`` as fast as the calling
thread converts them. Prints the resident set size and the worker's counters every 20 s: with
``--track on`` the worker re-validates one grasp on nearly every frame, with ``off`` it plans
the newest frame again and again. What grows here grows in the planner and the worker; what
grows only in the node (``soak_bench.py``) is on the ROS side.
"""
import argparse
import time

import fingertip_grasp_ros  # noqa: F401  (before numpy: one BLAS thread)
import numpy as np
from builtin_interfaces.msg import Time

from bench_support import rss_mib
from fingertip_grasp_ros.core.hand.reachability import load_or_build_manifold
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.ros.parameters import NODE_PARAMETERS
from fingertip_grasp_ros.ros.plan_worker import PlanWorker
from fingertip_grasp_ros.ros.pointcloud2 import pack_cloud, to_ros_message
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.tabletop import TabletopScene


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--seconds', type=float, default=200.0)
    parser.add_argument('--track', choices=('on', 'off'), default='on')
    args = parser.parse_args()
    scene = TabletopScene(load_object('mug'))
    packed = []
    for k in range(8):
        view = scene.view(rng=np.random.default_rng(k)).view
        packed.append(pack_cloud(view.points_optical().reshape(-1, 3),
                                 organized_shape=view.points.shape[:2]))
    settings = {p.name: p.default for p in NODE_PARAMETERS}
    settings.update(max_cloud_age=0.0, track_grasps=args.track == 'on')
    published = []
    worker = PlanWorker(PlannerConfig(), settings, load_or_build_manifold(),
                        publish=published.append, log=lambda level, text: None,
                        now_ns=lambda: 0, lookup=lambda *args: None)
    worker.start()
    start, sent, report = time.monotonic(), 0, 0.0
    try:
        while time.monotonic() - start < args.seconds:
            worker.receive(to_ros_message(packed[sent % len(packed)], 'camera_depth_optical',
                                          Time(sec=1 + sent // 1000,
                                               nanosec=(sent % 1000) * 1000)))
            sent += 1
            elapsed = time.monotonic() - start
            if elapsed >= report:
                report += 20.0
                print(f't {elapsed:4.0f} s  rss {rss_mib():5.0f} MiB  published '
                      f'{len(published)}  {worker.counters}', flush=True)
    finally:
        worker.stop()
    print(f'clouds sent {sent}, grasps published {len(published)}')


if __name__ == '__main__':
    main()
