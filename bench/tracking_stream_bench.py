"""The node's worker on a 30 Hz stream of one static tabletop scene: how often it publishes a
grasp, and how often the grasp published is the one published before.

    .venv/bin/python bench/tracking_stream_bench.py [--seconds 30] [--rate 30] [--object mug]

The ROS-free :class:`~fingertip_grasp_ros.ros.plan_worker.PlanWorker` (the node's policy and
worker thread, no DDS) with the node's defaults (``auto_plan`` and ``track_grasps`` on;
``max_cloud_age`` off, as the stamps are synthetic), fed organised 640x480 PointCloud2
messages of the object standing on the table (sim/tabletop.py: 1 mm noise, holes, flying
pixels; ``--frames`` different noise draws, cycled) at ``--rate`` Hz through
``PlanWorker.receive``, as the node's subscription callback hands them over. Once the first
grasp is published, for ``--seconds``: publications per second, the share of frames whose
newest publication is the grasp published before (same contacts), and the worker's counters.
Once with ``track_grasps`` on, once off.
"""
import argparse
import os
import platform
import threading
import time

import fingertip_grasp_ros  # noqa: F401  (before numpy: one BLAS thread)
import numpy as np
from builtin_interfaces.msg import Time

from fingertip_grasp_ros.core.hand.reachability import load_or_build_manifold
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.ros.parameters import NODE_PARAMETERS
from fingertip_grasp_ros.ros.plan_worker import PlanWorker
from fingertip_grasp_ros.ros.pointcloud2 import pack_cloud, to_ros_message
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.tabletop import TabletopScene


def stream(manifold, packed, seconds: float, rate: float, track: bool) -> dict:
    settings = {p.name: p.default for p in NODE_PARAMETERS}
    settings.update(max_cloud_age=0.0, track_grasps=track)
    published, lock = [], threading.Lock()

    def publish(publication):
        with lock:
            published.append((time.monotonic(), publication.grasps[0]))
    worker = PlanWorker(PlannerConfig(), settings, manifold, publish=publish,
                        log=lambda level, text: None, now_ns=lambda: 0,
                        lookup=lambda *args: None)
    worker.start()
    sent, start, window = 0, time.monotonic(), None
    try:
        while True:
            now = time.monotonic()
            if window is None and published:
                window = now
                first_count = len(published)
                counters_before = worker.counters
            if window is not None and now - window >= seconds:
                break
            if window is None and now - start > 600:
                raise RuntimeError('no grasp published in 600 s')
            time.sleep(max(0.0, start + sent / rate - now))
            message = to_ros_message(packed[sent % len(packed)], 'camera_depth_optical',
                                     Time(sec=1 + sent // 1000, nanosec=(sent % 1000) * 1000))
            worker.receive(message)
            sent += 1
    finally:
        worker.stop()
    with lock:
        kept = [(t, g) for t, g in published[first_count - 1:] if t <= window + seconds]
    same = sum(np.allclose(a.contacts, b.contacts, atol=1e-3)
               for (_, a), (_, b) in zip(kept, kept[1:]))
    after = worker.counters
    return {'track': track, 'publications': len(kept) - 1, 'same': same,
            'rate': (len(kept) - 1) / seconds,
            'planned': after['planned'] - counters_before['planned'],
            'dropped': after['dropped'] - counters_before['dropped'],
            'received': after['received'] - counters_before['received']}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--seconds', type=float, default=30.0)
    parser.add_argument('--rate', type=float, default=30.0)
    parser.add_argument('--object', default='mug')
    parser.add_argument('--frames', type=int, default=8)
    args = parser.parse_args()
    print(f'machine: {platform.machine()}, {os.cpu_count()} cores, python '
          f'{platform.python_version()}, {time.strftime("%Y-%m-%d %H:%M")}')
    scene = TabletopScene(load_object(args.object))
    packed = []
    for k in range(args.frames):
        view = scene.view(rng=np.random.default_rng(k)).view
        packed.append(pack_cloud(view.points_optical().reshape(-1, 3),
                                 organized_shape=view.points.shape[:2]))
    manifold = load_or_build_manifold()
    rows = [stream(manifold, packed, args.seconds, args.rate, track) for track in (True, False)]
    print('| track_grasps | clouds received | plans and re-validations | dropped | '
          'grasps published | per second | same grasp as the one before |')
    print('|---|---|---|---|---|---|---|')
    for row in rows:
        share = row['same'] / row['publications'] if row['publications'] else float('nan')
        print(f'| {"on" if row["track"] else "off"} | {row["received"]} | {row["planned"]} | '
              f'{row["dropped"]} | {row["publications"]} | {row["rate"]:.1f} | '
              f'{row["same"]}/{row["publications"]} ({share:.0%}) |')


if __name__ == '__main__':
    main()
