"""The ``planner_node`` executable.

The node itself (subscriptions, the plan_grasp service, the worker thread) arrives with the node
issue; until then this entry point parses the standard ROS arguments and prints its usage, so
that the ``ros2 run fingertip_grasp_ros planner_node`` layout is already in place.
"""
from __future__ import annotations

import argparse
import sys

USAGE = """planner_node: Hierarchical Fingertip Space grasp planner for the Barrett hand.

usage: ros2 run fingertip_grasp_ros planner_node [--help] [--ros-args ...]

Subscribes:  points (sensor_msgs/PointCloud2)
Publishes:   grasp/pose, grasp/joint_states, grasp/candidates, grasp/markers
Service:     plan_grasp (std_srvs/srv/Trigger)
Interface documentation: share/fingertip_grasp_ros/msg_docs/
"""


def main(args=None) -> int:
    argv = sys.argv[1:] if args is None else list(args)
    ros_args_start = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
    parser = argparse.ArgumentParser(prog='planner_node', description=USAGE,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.parse_args(argv[:ros_args_start])
    print(USAGE)
    print('The planning node is not implemented in this version: only the layout is installed.')
    return 0


if __name__ == '__main__':
    sys.exit(main())
