"""Helpers shared by the node benchmarks: memory readings and an in-process ROS graph."""
import threading
import time

from rclpy.executors import MultiThreadedExecutor


def rss_mib() -> float:
    """This process's resident set size, MiB (Linux /proc)."""
    with open('/proc/self/status') as status:
        for line in status:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024
    return float('nan')


def spin_in_process(context, *nodes, threads: int = 4) -> MultiThreadedExecutor:
    """Spin ``nodes`` of one rclpy context on a background thread (one participant, so large
    clouds are delivered whole); returns the executor to shut down."""
    executor = MultiThreadedExecutor(num_threads=threads, context=context)
    for node in nodes:
        executor.add_node(node)
    threading.Thread(target=executor.spin, daemon=True).start()
    return executor


def wait_for_subscriber(publisher, poll: float = 0.05) -> None:
    while publisher.get_subscription_count() == 0:
        time.sleep(poll)

