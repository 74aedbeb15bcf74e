"""``fingertip-grasp replay``: its options, and the command that plans a bag's clouds offline
or plays them onto the ROS graph."""
from __future__ import annotations

import os
import sys

from fingertip_grasp_ros.tools.planner_options import add_planner_arguments, planner_config
from fingertip_grasp_ros.tools.sources import add_up_argument

#: Where ``--publish`` plays the clouds: the topic the planner node subscribes by default.
PUBLISH_TOPIC = 'points'


def add_replay_command(commands) -> None:
    """Add ``replay`` to the ``fingertip-grasp`` sub-command parsers ``commands``."""
    replay = commands.add_parser('replay', help='plan the clouds of a bag, or publish them')
    replay.add_argument('bag', help='a rosbag2 folder (sqlite3 or mcap)')
    replay.add_argument('--topic', default=None,
                        help='the PointCloud2 topic (default: the only one in the bag)')
    replay.add_argument('--every', type=int, default=1, metavar='N', help='every N-th cloud')
    replay.add_argument('--out', default='out/replay', help='folder for the results')
    replay.add_argument('--jsonl', default=None, metavar='PATH', help='JSON lines results')
    replay.add_argument('--out-bag', default=None, metavar='BAG', help='output bag folder')
    replay.add_argument('--no-bag', action='store_true', help='write no output bag')
    replay.add_argument('--storage', choices=('mcap', 'sqlite3'), default=None,
                        help='the output bag\'s storage (default: the input bag\'s)')
    replay.add_argument('--radius', default='r1', help='r1, r2 or metres')
    replay.add_argument('--fuse', type=int, default=1, metavar='K',
                        help='plan on the newest K clouds merged, each brought into the fixed '
                             'frame of the bag\'s /tf at its stamp')
    replay.add_argument('--seed', type=int, default=0)
    add_up_argument(replay)
    add_planner_arguments(replay)
    replay.add_argument('--publish', action='store_true',
                        help='play the clouds onto the ROS graph instead (like ros2 bag play)')
    replay.add_argument('--publish-topic', default=PUBLISH_TOPIC, metavar='TOPIC',
                        help='with --publish: the topic to publish on (default "points", the '
                             'planner node\'s; the recorded name is kept with --publish-topic '
                             '/camera/depth/points)')
    replay.add_argument('--rate', type=float, default=1.0, help='playback speed factor')
    replay.add_argument('--loop', action='store_true', help='play again and again')
    replay.add_argument('--clock', action='store_true',
                        help='with --publish: keep the recorded stamps and publish /clock from '
                             'the bag\'s time (for nodes with use_sim_time); without it each '
                             'cloud is stamped with the time it is published')
    replay.set_defaults(handler=command_replay)


def command_replay(args) -> int:
    if args.publish:
        from fingertip_grasp_ros.ros.dds_profile import use_large_cloud_profile
        use_large_cloud_profile()  # whole 640x480 frames between processes; before rclpy
    from fingertip_grasp_ros.tools.progress import ProgressBar
    from fingertip_grasp_ros.tools.replay import replay_offline

    if args.publish:
        from fingertip_grasp_ros.ros.bags import publish_bag
        published = publish_bag(args.bag, topic=args.topic, rate=args.rate, loop=args.loop,
                                clock=args.clock, output_topic=args.publish_topic)
        print(f'{args.bag}: published {published} clouds')
        return 0 if published else 1
    jsonl = args.jsonl or os.path.join(args.out, 'replay.jsonl')
    out_bag = None if args.no_bag else (args.out_bag or os.path.join(args.out, 'grasps'))
    summary = replay_offline(args.bag, topic=args.topic, every=args.every, jsonl_path=jsonl,
                             out_bag=out_bag, config=planner_config(args), seed=args.seed,
                             fuse=args.fuse, storage=args.storage,
                             progress=ProgressBar('planning'), up=args.up)
    for error in summary.errors:
        print(error, file=sys.stderr)
    print(f'{args.bag}: {summary.clouds} clouds, {summary.planned} planned, '
          f'{summary.successes} grasps, median planning time {summary.median_time:.2f} s; '
          f'records: {jsonl}' + (f'; grasps bag: {out_bag}' if out_bag else ''))
    return 0 if summary.planned else 1
