"""``fingertip-grasp``: the command line.

Exit status: 0 on success, 2 on bad input (with a one-line reason on stderr).
"""
from __future__ import annotations

import argparse
import logging
import os
import sys
import time

import numpy as np


def _add_source_arguments(parser: argparse.ArgumentParser) -> None:
    source = parser.add_mutually_exclusive_group()
    source.add_argument('--object', default=None,
                        help='a built-in object (see `fingertip-grasp objects`); default bunny')
    source.add_argument('--cloud', default=None, metavar='FILE',
                        help='a point cloud (.ply .pcd .xyz .xyzn) or mesh (.obj .stl) file')
    parser.add_argument('--radius', default='r1',
                        help='fingertip radius: r1 (11.5 mm), r2 (26 mm) or metres')
    parser.add_argument('--partial', action='store_true',
                        help='plan on a single virtual view of a built-in object')
    parser.add_argument('--noise', type=float, default=0.0, metavar='SIGMA',
                        help='Gaussian depth noise in metres along the virtual sensor rays')
    parser.add_argument('--seed', type=int, default=0, help='random seed')


def _load_source(args):
    """The cloud named by --object/--cloud, and a label for it."""
    from fingertip_grasp_ros.core.cloud import load_cloud
    from fingertip_grasp_ros.sim.objects import load_object
    from fingertip_grasp_ros.sim.scanner import scan_object

    rng = np.random.default_rng(args.seed)
    if args.cloud is not None:
        if args.partial or args.noise:
            raise ValueError('--partial and --noise apply to built-in objects, not to --cloud')
        return load_cloud(args.cloud, rng=rng), os.path.basename(args.cloud)
    name = args.object or 'bunny'
    if not (args.noise >= 0 and np.isfinite(args.noise)):
        raise ValueError(f'--noise must be a non-negative number of metres, got {args.noise}')
    label = name + (' (partial view)' if args.partial else '') + \
        (f' (noise {args.noise * 1000:g} mm)' if args.noise else '')
    return scan_object(load_object(name), partial=args.partial, noise_std=args.noise,
                       rng=rng), label


def _command_space(args) -> int:
    from fingertip_grasp_ros.core.fingertip_space import build_fingertip_space
    from fingertip_grasp_ros.core.hierarchy import build_hierarchy
    from fingertip_grasp_ros.tools.render import render_fingertip_space

    cloud, label = _load_source(args)
    start = time.perf_counter()
    space = build_fingertip_space(cloud, args.radius)
    space_time = time.perf_counter() - start
    if len(space) == 0:
        print(f'{label}: {len(cloud)} points, {space.candidate_count} candidates, '
              f'no fingertip units at r = {space.radius * 1000:.1f} mm', file=sys.stderr)
        return 1
    start = time.perf_counter()
    hierarchy = build_hierarchy(space)
    hierarchy_time = time.perf_counter() - start
    print(f'{label}: {len(cloud)} points, {space.candidate_count} candidates, '
          f'{len(space)} fingertip units at r = {space.radius * 1000:.1f} mm')
    print(f'cells per level (0 = units … root): {hierarchy.cell_counts}')
    print(f'time: fingertip space {space_time:.3f} s, hierarchy {hierarchy_time:.3f} s')
    if args.image:
        os.makedirs(os.path.dirname(os.path.abspath(args.image)), exist_ok=True)
        render_fingertip_space(cloud, hierarchy, args.image, title=label)
        print(f'picture: {args.image}')
    return 0


def _command_demo(args) -> int:
    args.object, args.cloud, args.partial, args.noise = 'bunny', None, False, 0.0
    args.image = os.path.join(args.out, 'bunny_fingertip_space.png')
    return _command_space(args)


def _command_objects(args) -> int:
    from fingertip_grasp_ros.sim.objects import BUILTIN_OBJECTS
    for name, spec in sorted(BUILTIN_OBJECTS.items()):
        print(f'{name:10s} {spec.description}')
    print(f'{"random_N":10s} pybullet_data random_urdfs object N (0 … 999), at its URDF scale')
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='fingertip-grasp',
        description='Hierarchical Fingertip Space precision grasps for the Barrett hand.')
    parser.add_argument('-v', '--verbose', action='store_true', help='log debug messages')
    commands = parser.add_subparsers(dest='command', required=True)

    demo = commands.add_parser('demo', help='the built-in example: the bunny\'s fingertip space')
    demo.add_argument('--out', default='out', help='folder for the pictures (default out/)')
    demo.add_argument('--radius', default='r1', help='r1, r2 or metres')
    demo.add_argument('--seed', type=int, default=0)
    demo.set_defaults(handler=_command_demo)

    space = commands.add_parser('space', help='build the fingertip space and its hierarchy')
    _add_source_arguments(space)
    space.add_argument('--image', default=None, metavar='PATH', help='write a PNG picture')
    space.set_defaults(handler=_command_space)

    objects = commands.add_parser('objects', help='list the built-in objects')
    objects.set_defaults(handler=_command_objects)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.WARNING,
                        format='%(levelname)s %(name)s: %(message)s')
    try:
        return args.handler(args)
    except (ValueError, FileNotFoundError) as error:
        print(f'fingertip-grasp: error: {error}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
