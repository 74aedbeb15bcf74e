"""planner_node latency and memory: 640x480 organised tabletop frames.

    .venv/bin/python bench/node_latency_bench.py [--clouds 200] [--latency-runs 20]

Latency: the node (auto_plan on) and a publisher share one process and one rclpy context, so
a 3.7 MB cloud is delivered whole (see msg_docs, "Large clouds"); we time from publishing a
cloud to receiving the grasp/pose stamped with it, one cloud at a time, over the frames of
bench_support.tabletop_frames (four objects standing on a table, each from two sides). Memory: resident set size of the process while 200 clouds are published at 5 Hz
(faster than planning: most are dropped, latest wins).

Planner settings: the defaults.
"""
import argparse
import os
import platform
import time

import numpy as np
import rclpy
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import PointCloud2

from bench_support import rss_mib, spin_in_process, tabletop_frames, wait_for_subscriber
from fingertip_grasp_ros.ros.planner_node import RESULT_QOS, PlannerNode
from fingertip_grasp_ros.ros.pointcloud2 import to_ros_message



def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--clouds', type=int, default=200)
    parser.add_argument('--latency-runs', type=int, default=16)
    args = parser.parse_args()
    packed = tabletop_frames()

    context = rclpy.Context()
    rclpy.init(context=context)
    node = PlannerNode(context=context, parameter_overrides=[
        Parameter('seed', value=0)])
    driver = rclpy.create_node('bench_driver', context=context)
    executor = spin_in_process(context, node, driver)
    publisher = driver.create_publisher(PointCloud2, 'points', qos_profile_sensor_data)
    arrivals = {}
    driver.create_subscription(PoseStamped, 'grasp/pose', lambda m: arrivals.setdefault(
        (m.header.stamp.sec, m.header.stamp.nanosec), time.perf_counter()), RESULT_QOS)
    wait_for_subscriber(publisher)
    print(f'machine: {platform.machine()}, {os.cpu_count()} cores, python '
          f'{platform.python_version()}, {time.strftime("%Y-%m-%d")}')

    latencies, failures = [], 0
    for run in range(args.latency_runs + 1):
        stamp = driver.get_clock().now().to_msg()
        message = to_ros_message(packed[run % len(packed)], 'camera_depth_optical', stamp)
        planned_before = node.counters['planned']
        sent = time.perf_counter()
        publisher.publish(message)
        while node.counters['planned'] == planned_before:
            time.sleep(0.005)
        time.sleep(0.05)
        arrived = arrivals.get((stamp.sec, stamp.nanosec))
        if run == 0:
            continue  # the first plan loads the manifold: not a steady-state latency
        if arrived is None:
            failures += 1
        else:
            latencies.append(arrived - sent)
    print(f'latency over {args.latency_runs} organised 640x480 clouds: median '
          f'{np.median(latencies):.2f} s, p90 {np.quantile(latencies, 0.9):.2f} s, '
          f'max {max(latencies):.2f} s; {failures} without a grasp')

    samples = [(0, rss_mib())]
    started = time.monotonic()
    for k in range(args.clouds):
        message = to_ros_message(packed[k % len(packed)], 'camera_depth_optical',
                                 driver.get_clock().now().to_msg())
        publisher.publish(message)
        time.sleep(0.2)
        if (k + 1) % 25 == 0:
            samples.append((k + 1, rss_mib()))
    while not node.idle:
        time.sleep(0.1)
    samples.append((args.clouds, rss_mib()))
    print(f'memory over {args.clouds} clouds at 5 Hz ({time.monotonic() - started:.0f} s): '
          + ', '.join(f'{k}: {m:.0f} MiB' for k, m in samples))
    print('counters:', node.counters)
    node.stop()
    executor.shutdown(timeout_sec=5)
    rclpy.try_shutdown(context=context)


if __name__ == '__main__':
    main()
