"""Soak: planner_node fed clouds at 30 Hz while several clients call plan_grasp.

    .venv/bin/python bench/soak_bench.py [--minutes 10] [--clients 3] [--rate 30]
        [--trace-after SECONDS]

One process, one rclpy context (so 3.7 MB organised clouds arrive whole; msg_docs, "Large
clouds"): the node with auto_plan on, a publisher of 640x480 organised tabletop frames
(bench_support.tabletop_frames: the mug, the milk box, the bunny and the cylinder standing on a
table, each from two sides), and ``--clients`` threads each calling plan_grasp back to back.
Reports resident memory over time, the node's counters (received, dropped, planned,
published), whether every service call was answered, and the answer latency percentiles.
Planner settings: the defaults, plan_timeout 20 s. The resident memory of the planner's
second-core worker process (core/second_core.py) is printed beside the node's. With
``--trace-after``, tracemalloc starts that many seconds in and the end prints the Python
allocations that grew most since (it slows allocation: the counters then read lower).
"""
import argparse
import multiprocessing
import os
import platform
import threading
import time
import tracemalloc

import numpy as np
import rclpy
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import PointCloud2
from std_srvs.srv import Trigger

from bench_support import rss_mib, spin_in_process, tabletop_frames, wait_for_subscriber
from fingertip_grasp_ros.ros.planner_node import PlannerNode
from fingertip_grasp_ros.ros.pointcloud2 import to_ros_message



def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--minutes', type=float, default=10.0)
    parser.add_argument('--clients', type=int, default=3)
    parser.add_argument('--rate', type=float, default=30.0)
    parser.add_argument('--trace-after', type=float, default=None)
    args = parser.parse_args()
    packed = tabletop_frames()
    context = rclpy.Context()
    rclpy.init(context=context)
    node = PlannerNode(context=context, parameter_overrides=[
        Parameter('plan_timeout', value=20.0)])
    driver = rclpy.create_node('soak_driver', context=context)
    clients = [rclpy.create_node(f'soak_client_{k}', context=context)
               for k in range(args.clients)]
    executor = spin_in_process(context, node, driver, *clients, threads=6)
    publisher = driver.create_publisher(PointCloud2, 'points', qos_profile_sensor_data)
    wait_for_subscriber(publisher)

    stop = threading.Event()
    calls = {'sent': 0, 'answered': 0, 'success': 0, 'latency': [], 'unanswered': 0}
    lock = threading.Lock()

    def call_loop(client):
        service = client.create_client(Trigger, 'plan_grasp')
        service.wait_for_service(timeout_sec=10)
        while not stop.is_set():
            with lock:
                calls['sent'] += 1
            started = time.monotonic()
            future = service.call_async(Trigger.Request())
            deadline = started + 60.0
            while not future.done() and time.monotonic() < deadline:
                time.sleep(0.01)
            with lock:
                if future.done():
                    calls['answered'] += 1
                    calls['success'] += bool(future.result().success)
                    calls['latency'].append(time.monotonic() - started)
                else:
                    calls['unanswered'] += 1

    threads = [threading.Thread(target=call_loop, args=(c,), daemon=True) for c in clients]
    for thread in threads:
        thread.start()
    print(f'machine: {platform.machine()}, {os.cpu_count()} cores, python '
          f'{platform.python_version()}, {time.strftime("%Y-%m-%d %H:%M")}; '
          f'{args.minutes:g} min at {args.rate:g} Hz, {args.clients} service clients', flush=True)
    period, started, sent, k = 1.0 / args.rate, time.monotonic(), 0, 0
    memory = [(0.0, rss_mib())]
    end = started + 60 * args.minutes
    traced = None
    while time.monotonic() < end:
        due = started + sent * period
        time.sleep(max(0.0, due - time.monotonic()))
        message = to_ros_message(packed[sent % len(packed)], 'camera_depth_optical',
                                 driver.get_clock().now().to_msg())
        publisher.publish(message)
        sent += 1
        if traced is None and args.trace_after is not None and \
                time.monotonic() - started >= args.trace_after:
            tracemalloc.start(25)
            traced = tracemalloc.take_snapshot()
        if time.monotonic() - started >= 30 * (k + 1):
            k += 1
            memory.append((time.monotonic() - started, rss_mib()))
            print(f'  t {memory[-1][0]:5.0f} s  rss {memory[-1][1]:6.0f} MiB  '
                  f'{node.counters}  calls {calls["answered"]}/{calls["sent"]}  worker rss '
                  + ' '.join(f'{rss_mib(p.pid):.0f}' for p in multiprocessing.active_children())
                  + ' MiB', flush=True)
    stop.set()
    if traced is not None:
        grown = tracemalloc.take_snapshot().compare_to(traced, 'traceback')
        print('Python allocations grown most since tracemalloc started:')
        for stat in grown[:8]:
            print(f'  {stat.size_diff / 2**20:+.1f} MiB in {stat.count_diff:+d} blocks, at '
                  + ' <- '.join(f'{f.filename.split("/")[-1]}:{f.lineno}'
                                for f in reversed(stat.traceback[-4:])))
        tracemalloc.stop()
    for thread in threads:
        thread.join(70)
    latency = np.array(calls['latency'])
    print(f'clouds published {sent} ({sent / (time.monotonic() - started):.1f} Hz); node '
          f'counters {node.counters}')
    print(f'service calls: {calls["sent"]} sent, {calls["answered"]} answered '
          f'({calls["success"]} with a grasp), {calls["unanswered"]} unanswered; latency '
          f'p50 {np.quantile(latency, 0.5):.2f} s, p90 {np.quantile(latency, 0.9):.2f} s, '
          f'p99 {np.quantile(latency, 0.99):.2f} s, max {latency.max():.2f} s')
    print('rss MiB over time: ' + ', '.join(f'{t:.0f} s: {m:.0f}' for t, m in memory))
    print(f'worker alive: {node._worker.is_alive()}')
    node.stop()
    executor.shutdown(timeout_sec=5)
    rclpy.try_shutdown(context=context)


if __name__ == '__main__':
    main()
