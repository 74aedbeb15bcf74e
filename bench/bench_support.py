"""Helpers shared by the node benchmarks: memory readings and an in-process ROS graph."""
import threading
import time

from rclpy.executors import MultiThreadedExecutor


def rss_mib(pid='self') -> float:
    """The resident set size of this process (or of ``pid``), MiB (Linux /proc)."""
    with open(f'/proc/{pid}/status') as status:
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



#: What the node benchmarks show the node: built-in objects standing on a table.
TABLETOP_OBJECTS = ('mug', 'milk_box', 'bunny', 'cylinder')


def tabletop_frames(objects=TABLETOP_OBJECTS, views_per_object: int = 2, seed: int = 0):
    """Organised 640x480 depth frames of ``objects`` standing on a table (sim.tabletop: 0.6 m
    away, 40 degrees down, 1 mm noise, holes), each from ``views_per_object`` azimuths evenly
    round it; packed clouds in the camera's optical frame, as a camera driver publishes them.
    The table fills most of each frame (about 300 000 points with NaN holes)."""
    import numpy as np

    from fingertip_grasp_ros.ros.pointcloud2 import pack_cloud
    from fingertip_grasp_ros.sim.objects import load_object
    from fingertip_grasp_ros.sim.tabletop import DEFAULT_AZIMUTH_DEG, TabletopScene
    rng = np.random.default_rng(seed)
    packed = []
    for name in objects:
        scene = TabletopScene(load_object(name))
        for k in range(views_per_object):
            azimuth = DEFAULT_AZIMUTH_DEG + 360.0 * k / views_per_object
            points = scene.view(azimuth, rng=rng).view.points_optical()
            packed.append(pack_cloud(points.reshape(-1, 3), organized_shape=points.shape[:2]))
    return packed
