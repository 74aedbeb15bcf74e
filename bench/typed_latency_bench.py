"""Latency of a typed answer: one 640x480 tabletop frame to plan_grasp_typed's response, with
planner_node in another process and its default settings.

    .venv/bin/python bench/typed_latency_bench.py [--calls 20] [--mode request|topic]
        [--stream HZ]

Frames: the milk box standing on a table (sim.tabletop.TabletopScene, default camera 0.6 m
away and 40 degrees down, 1 mm depth noise), organised 640x480 in the camera's optical frame,
each with its own noise (so none is a cloud the node has planned). ``request``: the frame is
the request's cloud; timed from the call to the response. ``topic``: the frame is published on
``points`` (auto_plan plans it) and ``plan_grasp_typed {}`` asked until its answer names that
frame; timed from publishing to that answer. One untimed call first. Both processes load the
large-cloud Fast DDS profile, as the node and `replay --publish` do. Where the time goes comes
from the answers' own timing (their message's "times (s)": the node's conversion and each
planner stage).

``--stream HZ`` (request mode): the calls are made twice in one run, first with nothing else
on ``points``, then while a camera thread streams other frames of the scene on ``points`` at HZ
(restamped, so each is a new cloud that ``auto_plan`` plans); it prints both and the ratio of
their p90 (requests first: a request preempts the automatic plan it meets).
"""
import argparse
import os
import platform
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np


def frames(count):
    from fingertip_grasp_ros.ros.pointcloud2 import pack_cloud
    from fingertip_grasp_ros.sim.objects import load_object
    from fingertip_grasp_ros.sim.tabletop import TabletopScene
    scene = TabletopScene(load_object('milk_box'))
    for k in range(count):
        points = scene.view(rng=np.random.default_rng(1000 + k)).view.points_optical()
        yield pack_cloud(points.reshape(-1, 3), organized_shape=points.shape[:2])


def stage_times(message: str) -> dict:
    shown = message.split('times (s): ')[-1]
    return {name: float(value) for name, value in re.findall(r'(\w+) ([0-9.]+)', shown)}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--calls', type=int, default=20)
    parser.add_argument('--mode', choices=('request', 'topic'), default='request')
    parser.add_argument('--stream', type=float, default=0.0,
                        help='request mode: the calls again with a camera streaming at this rate')
    args = parser.parse_args()
    if args.stream and args.mode != 'request':
        raise SystemExit('--stream goes with --mode request')
    from fingertip_grasp_ros.ros.dds_profile import use_large_cloud_profile
    use_large_cloud_profile()
    import rclpy
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import PointCloud2
    from fingertip_grasp_interfaces.srv import PlanGrasp

    packed = list(frames(args.calls + 1))
    node_process = subprocess.Popen(
        [str(Path(sys.executable).with_name('planner_node'))], stdout=subprocess.DEVNULL,
        stderr=subprocess.STDOUT, env=dict(os.environ))
    rclpy.init()
    client_node = rclpy.create_node('typed_latency_bench')
    client = client_node.create_client(PlanGrasp, 'plan_grasp_typed')
    publisher = client_node.create_publisher(PointCloud2, 'points', qos_profile_sensor_data)

    def answer(request, deadline=300.0):
        future = client.call_async(request)
        end = time.monotonic() + deadline
        while not future.done() and time.monotonic() < end:
            rclpy.spin_once(client_node, timeout_sec=0.005)
        return future.result()

    try:
        if not client.wait_for_service(timeout_sec=120.0):
            raise SystemExit('planner_node did not start')
        print(f'machine: {platform.machine()}, {os.cpu_count()} cores, python '
              f'{platform.python_version()}, {time.strftime("%Y-%m-%d")}; mode {args.mode}')
        p90 = {}
        for streaming in ((False, True) if args.stream else (False,)):
            stop = threading.Event()
            camera = None
            if streaming:
                camera = threading.Thread(target=stream, args=(
                    client_node, publisher, list(frames(3)), args.stream, stop), daemon=True)
                camera.start()
            try:
                p90[streaming] = timed_calls(args, client_node, publisher, packed, answer)
            finally:
                stop.set()
                if camera is not None:
                    camera.join(10.0)
        if args.stream:
            print(f'p90 with a {args.stream:g} Hz stream / without: '
                  f'{p90[True] / p90[False]:.2f}')
    finally:
        node_process.send_signal(2)
        node_process.wait(30)
        client_node.destroy_node()
        rclpy.shutdown()


def stream(client_node, publisher, clouds, rate_hz, stop):
    """Publish ``clouds`` in turn at ``rate_hz``, each stamped now, until ``stop``."""
    from fingertip_grasp_ros.ros.pointcloud2 import to_ros_message
    messages = [to_ros_message(cloud, 'camera_depth_optical') for cloud in clouds]
    k = 0
    while not stop.wait(1.0 / rate_hz):
        message = messages[k % len(messages)]
        message.header.stamp = client_node.get_clock().now().to_msg()
        publisher.publish(message)
        k += 1


def timed_calls(args, client_node, publisher, packed, answer) -> float:
    """Time one call per frame of ``packed`` (the first untimed); print and return the p90."""
    from fingertip_grasp_interfaces.srv import PlanGrasp
    from fingertip_grasp_ros.ros.pointcloud2 import to_ros_message
    latencies, stages, reasons = [], [], {}
    for k, cloud in enumerate(packed):
        message = to_ros_message(cloud, 'camera_depth_optical',
                                 client_node.get_clock().now().to_msg())
        started = time.perf_counter()
        if args.mode == 'request':
            response = answer(PlanGrasp.Request(cloud=message))
        else:
            while publisher.get_subscription_count() == 0:
                time.sleep(0.05)
            publisher.publish(message)
            while True:
                response = answer(PlanGrasp.Request())
                if response.cloud_header.stamp == message.header.stamp:
                    break
                if time.perf_counter() - started > 2.0:  # best effort: lost, send again
                    publisher.publish(message)
                time.sleep(0.02)
        elapsed = time.perf_counter() - started
        if k == 0:
            continue  # the first call: untimed
        latencies.append(elapsed)
        stages.append(stage_times(response.message))
        reasons[response.reason] = reasons.get(response.reason, 0) + 1
    print(f'latency over {len(latencies)} frames: median {np.median(latencies):.2f} s, '
          f'p90 {np.quantile(latencies, 0.9):.2f} s, min {min(latencies):.2f} s, max '
          f'{max(latencies):.2f} s; reasons {reasons} (0 = OK)')
    names = [name for name in stages[0] if all(name in s for s in stages)]
    print('median seconds per stage (from the answers): ' + ', '.join(
        f'{name} {np.median([s[name] for s in stages]):.2f}' for name in names))
    return float(np.quantile(latencies, 0.9))


if __name__ == '__main__':
    main()
