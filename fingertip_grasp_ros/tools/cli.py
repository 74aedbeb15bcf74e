"""``fingertip-grasp``: the command line.

Exit status: 0 on success, 1 when no grasp (or no fingertip unit) was found, 2 on bad input
(with a one-line reason on stderr), 130 when stopped by Ctrl-C (SIGINT), as a shell reports it.
"""
from __future__ import annotations

import argparse
import logging
import os
import sys
import time

import numpy as np

from fingertip_grasp_ros.tools import noise_sweep
from fingertip_grasp_ros.tools.config_cli import add_config_commands
from fingertip_grasp_ros.tools.planner_options import add_planner_arguments, planner_config
from fingertip_grasp_ros.tools.request_options import (
    add_request_arguments, request_approach, request_target)
from fingertip_grasp_ros.tools.replay_cli import add_replay_command
from fingertip_grasp_ros.tools.view_sets import add_view_set_argument
from fingertip_grasp_ros.tools.sources import (
    add_noise_argument, add_source_arguments, add_up_argument, add_view_argument,
    describe_view, load_source, noise_of)


#: The exit status after Ctrl-C (128 + SIGINT).
INTERRUPTED = 130


def _command_space(args) -> int:
    from fingertip_grasp_ros.core.space.fingertip_space import build_fingertip_space
    from fingertip_grasp_ros.core.space.hierarchy import build_hierarchy
    from fingertip_grasp_ros.tools.render import render_fingertip_space

    cloud, label = load_source(args)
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


def _write_json(path: str, record: dict) -> None:
    import json
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, 'w') as out:
        json.dump(record, out, indent=2)
        out.write('\n')


def _load_manifold(planner) -> None:
    """Load the planner's reachability manifold, saying so (with a progress bar on a terminal)
    when this machine has to build it first."""
    import os.path

    from fingertip_grasp_ros.core.hand.reachability import manifold_cache_path
    from fingertip_grasp_ros.tools.progress import ProgressBar

    path = manifold_cache_path(planner.config.reachability_config(), planner.urdf_path)
    progress = None
    if not os.path.exists(path):
        print('building the hand\'s reachability manifold: a one-time build (about half a '
              f'minute), cached in {os.path.dirname(path)}', file=sys.stderr, flush=True)
        progress = ProgressBar('reachability manifold')
    planner.load_manifold(progress)


def _command_plan(args) -> int:
    from fingertip_grasp_ros.core.space.fingertip_space import fingertip_radius
    from fingertip_grasp_ros.core.planner import GraspPlanner
    from fingertip_grasp_ros.tools.moveit_file import moveit_format
    from fingertip_grasp_ros.tools.render import render_grasp, render_trace

    if args.moveit:
        moveit_format(args.moveit)  # a bad suffix is refused before the plan, not after
    radius = fingertip_radius(args.radius)
    cloud, label = load_source(args)
    config = planner_config(args, grasp_count=args.grasps)
    target, approach = request_target(args), request_approach(args)
    with GraspPlanner(config) as planner:
        _load_manifold(planner)
        result = planner.plan(cloud, rng=np.random.default_rng(args.seed), target=target,
                              approach=approach)
        prepared = planner.prepare(cloud, target=target)[0]
        surface, completion = prepared.surface, prepared.completion
    times = result.times
    print(f'{label}: {len(cloud)} points, {result.unit_count} fingertip units at '
          f'r = {radius * 1000:.1f} mm')
    print(f'view: {describe_view(cloud)}')
    if result.scene is not None:
        scene = result.scene
        up = '' if scene.up is None else (f'; up {scene.up.source}: '
                                          f'{np.round(scene.up.direction, 3).tolist()}')
        print(f'scene: {scene.describe()}{up}')
    print('completion: ' + ('none' if completion is None else completion.describe()))
    per_round = (times.get('search', 0) + times.get('realization', 0)) / max(result.rounds, 1)
    print(f'rounds {result.rounds}, {result.evaluations} objective evaluations, '
          f'{per_round:.3f} s per round; time: ' + ', '.join(
              f'{name} {value:.3f} s' for name, value in times.items()))
    if args.json:
        _write_json(args.json, {'source': label, 'fingertip_radius': radius,
                                'seed': args.seed,
                                'target': None if target is None else target.to_dict(),
                                'approach': None if approach is None else approach.to_dict(),
                                **result.to_dict(),
                                'scene_objects': _scene_objects(result, target, config)})
        print(f'result: {args.json}')
    if args.trace and result.trace:
        os.makedirs(os.path.dirname(os.path.abspath(args.trace)), exist_ok=True)
        render_trace(result.trace, args.trace, title=f'Algorithm 1 on {label}')
        print(f'trace: {args.trace}')
    if not result.success:
        print(f'no grasp: {result.reason}', file=sys.stderr)
        return _write_moveit(args.moveit, result.grasps) or 1
    for rank, grasp in enumerate(result.grasps):
        print(f'grasp {rank + 1}: Q {grasp.quality:.4f}, R {grasp.residual:.3f}, '
              f'{grasp.observed_contacts} of 3 contacts on observed surface, palm at '
              f'{np.round(grasp.position, 3).tolist()} orientation_xyzw '
              f'{np.round(grasp.quat_xyzw, 3).tolist()} in "{grasp.frame_id}"')
    if args.image:
        os.makedirs(os.path.dirname(os.path.abspath(args.image)), exist_ok=True)
        plane = result.scene.plane if result.scene is not None else None
        render_grasp(surface, result.grasp, args.image,
                     title=f'{label}: Q {result.grasp.quality:.3f}, {result.rounds} rounds',
                     support=None if plane is None else (plane.normal, plane.offset))
        print(f'picture: {args.image}')
    return _write_moveit(args.moveit, result.grasps)


def _scene_objects(result, target, config) -> dict | None:
    """The plan's scene as ``SceneObjects``' fields in the cloud's frame (which object was
    taken and why), or None without one."""
    from fingertip_grasp_ros.core.perception.scene_report import plan_scene_report
    report = plan_scene_report(result, target, config.target)
    return None if report is None else report.to_dict()


def _write_moveit(path, grasps) -> int:
    """Write ``grasps`` as moveit_msgs/Grasp to ``path`` (none: nothing); 0, or 2 when the
    file cannot be written (said on stderr; what was printed and written stays)."""
    from fingertip_grasp_ros.tools.moveit_file import write_moveit_file
    if not path:
        return 0
    try:
        count = write_moveit_file(path, grasps)
    except OSError as error:
        print(f'fingertip-grasp: error: --moveit: cannot write {path}: '
              f'{error.strerror or error}', file=sys.stderr)
        return 2
    print(f'moveit_msgs/Grasp: {path} ({count} grasp{"s" * (count != 1)})')
    return 0


def _settings(items) -> tuple:
    """``NAME=VALUE`` strings as (name, value) pairs of PlannerConfig fields, each value of its
    field's type."""
    from dataclasses import fields

    from fingertip_grasp_ros.core.planner_config import PlannerConfig
    kinds = {item.name: type(item.default) for item in fields(PlannerConfig)}
    pairs = []
    for item in items:
        name, _, value = item.partition('=')
        if name not in kinds or not value:
            raise ValueError(f'--set takes NAME=VALUE of a planner setting, got {item!r}')
        kind = kinds[name]
        pairs.append((name, value if kind is str else kind(float(value)) if kind is int
                      else kind(value)))
    return tuple(pairs)


def _command_scan(args) -> int:
    from fingertip_grasp_ros.tools.scan import record_scan
    from fingertip_grasp_ros.sim.objects import load_object
    from fingertip_grasp_ros.tools.progress import ProgressBar

    summary = record_scan(load_object(args.object), args.out, args.views,
                          noise_std=noise_of(args), storage=args.storage,
                          organized=args.organized, table=args.table,
                          rng=np.random.default_rng(args.seed),
                          progress=ProgressBar(f'scanning {args.object}'))
    print(f'{args.out}: {summary.views} views of {args.object} on /camera/depth/points '
          f'({"organised 640x480" if args.organized else "valid points only"}, '
          f'{args.storage}), {min(summary.points)}–{max(summary.points)} points per view')
    return 0


def _command_evaluate(args) -> int:
    from fingertip_grasp_ros.tools import backends, clutter_evaluation, evaluate, jsonl_records
    from fingertip_grasp_ros.tools.progress import ProgressBar

    objects = [name.strip() for name in args.objects.split(',') if name.strip()]
    radii = [name.strip() for name in args.radius.split(',') if name.strip()]
    methods = [name.strip() for name in args.methods.split(',') if name.strip()]
    if args.clutter is not None:  # several objects on the table, each asked for by a point
        args.table = True
        levels, _ = noise_sweep.levels_from_args(args)
        return clutter_evaluation.clutter_command(args, objects, radii, levels[0],
                                                  _settings(args.set),
                                                  backends.backend_from_args(args))
    levels, shares = noise_sweep.levels_from_args(args)
    common = dict(methods=methods, partial=args.partial, view=args.view,
                  backend=backends.backend_from_args(args), seed=args.seed,
                  friction=args.friction, max_rounds=args.max_rounds,
                  time_budget=args.time_budget, table=args.table, fuse=args.fuse,
                  completion=args.completion, protocol=args.protocol,
                  physics=args.physics, settings=_settings(args.set),
                  segmented=args.segmented, up=args.up, execute=args.execute,
                  views=args.views)
    if len(levels) * len(shares) > 1:  # one evaluation per level, one table of them all
        return noise_sweep.print_sweep(objects, radii, args.runs, args.out, levels, shares,
                                       common)
    rows = evaluate.evaluate(objects, radii, args.runs, args.out, noise=levels[0],
                             flying_pixels=shares[0], progress=ProgressBar('evaluating'),
                             **common)
    print(evaluate.markdown_table(rows), end='')
    print(f'tables: {os.path.join(args.out, "results.md")}, '
          f'{os.path.join(args.out, "results.csv")}; runs: {os.path.join(args.out, "runs.jsonl")}')
    if args.execute == 'trajectory':
        _print_paired(jsonl_records.read_records(os.path.join(args.out, 'runs.jsonl')), args.out)
    if args.plot:
        records = jsonl_records.read_records(os.path.join(args.out, 'runs.jsonl'))
        evaluate.plot_tolerance(rows, os.path.join(args.out, 'tolerance.png'))
        for path in [os.path.join(args.out, 'tolerance.png')] + evaluate.render_examples(
                records, args.out):
            print(f'picture: {path}')
    return 0


def _print_paired(records, out: str) -> None:
    """The trajectory against the joint states on the same grasps, and where it is."""
    from fingertip_grasp_ros.tools.execution_comparison import (
        paired_holds, paired_table, write_paired_table)
    path = write_paired_table(records, out)
    if path:
        print(paired_table(paired_holds(records)), end='')
        print(f'trajectory against joints: {path}')


def _command_demo(args) -> int:
    args.object, args.cloud, args.partial, args.noise = 'bunny', None, False, 0.0
    args.view, args.table, args.completion = None, False, 'mirror'
    args.segmented, args.viewpoint, args.up = False, 'file', None
    args.target, args.approach, args.palm_box = None, None, None
    args.target_indices, args.target_roi = None, None
    args.image = os.path.join(args.out, 'bunny_grasp.png')
    args.trace = os.path.join(args.out, 'bunny_trace.png')
    args.json = os.path.join(args.out, 'bunny_grasp.json')
    args.moveit = None
    args.max_rounds, args.time_budget, args.grasps, args.friction = 20, 30.0, 1, 0.5
    return _command_plan(args)


def _command_reindex(args) -> int:
    from fingertip_grasp_ros.ros.bag_writer import reindex
    print(f'{args.bag}: {reindex(args.bag)} messages, metadata.yaml written')
    return 0


def _command_objects(args) -> int:
    from fingertip_grasp_ros.sim.objects import BUILTIN_OBJECTS
    for name, spec in sorted(BUILTIN_OBJECTS.items()):
        print(f'{name:10s} {spec.description}')
    print(f'{"random_N":10s} pybullet_data random_urdfs object N (0 … 999), at its URDF scale')
    return 0


def build_parser() -> argparse.ArgumentParser:
    from fingertip_grasp_ros.tools import (
        backends, clutter_evaluation, dataset, dexgraspbench_export, engines)
    parser = argparse.ArgumentParser(
        prog='fingertip-grasp',
        description='Hierarchical Fingertip Space precision grasps for the Barrett hand.')
    parser.add_argument('-v', '--verbose', action='store_true', help='log debug messages')
    commands = parser.add_subparsers(dest='command', required=True)

    demo = commands.add_parser('demo', help='the built-in example: plan a grasp on the bunny')
    demo.add_argument('--out', default='out', help='folder for the results (default out/)')
    demo.add_argument('--radius', default='r1', help='r1, r2 or metres')
    demo.add_argument('--seed', type=int, default=0)
    demo.set_defaults(handler=_command_demo)

    space = commands.add_parser('space', help='build the fingertip space and its hierarchy')
    add_source_arguments(space)
    space.add_argument('--image', default=None, metavar='PATH', help='write a PNG picture')
    space.set_defaults(handler=_command_space)

    plan = commands.add_parser('plan', help='plan a precision grasp')
    add_source_arguments(plan)
    plan.add_argument('--json', default=None, metavar='PATH',
                      help='write the result as JSON: each grasp with its hand trajectory and '
                           'palm path, the scene (plane, objects, which was taken and why)')
    plan.add_argument('--moveit', default=None, metavar='FILE',
                      help='write the grasps as moveit_msgs/Grasp: .yaml (as ros2 topic echo '
                           'prints them) or .json')
    plan.add_argument('--image', default=None, metavar='PATH',
                      help='write a PNG of the hand grasping the object')
    plan.add_argument('--trace', default=None, metavar='PATH',
                      help='write a PNG plot of Psi, Q and R over the iterations')
    plan.add_argument('--grasps', type=int, default=1, metavar='K',
                      help='collect the K best distinct grasps (default 1)')
    add_request_arguments(plan)
    add_planner_arguments(plan)
    plan.set_defaults(handler=_command_plan)

    scan = commands.add_parser('scan', help='record virtual single-view scans into a rosbag2')
    scan.add_argument('--object', default='bunny', help='a built-in object')
    scan.add_argument('--views', type=int, default=8, metavar='K', help='views around it')
    scan.add_argument('--out', required=True, metavar='BAG', help='the bag folder to create')
    add_noise_argument(scan)
    scan.add_argument('--table', action='store_true',
                      help='the object stands on a table the camera sees too (0.6 m away, '
                           '40 degrees down)')
    scan.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap',
                      help='the bag\'s storage (default mcap, as ros2 bag record on Jazzy)')
    scan.add_argument('--organized', action='store_true',
                      help='640x480 organised clouds with NaN holes (default: valid points)')
    scan.add_argument('--seed', type=int, default=0)
    scan.set_defaults(handler=_command_scan)

    add_replay_command(commands)

    evaluation = commands.add_parser('evaluate', help="the paper's experiments and baselines")
    evaluation.add_argument('--objects', default='bunny',
                            help='comma-separated built-in object names or mesh files (metres)')
    evaluation.add_argument('--runs', type=int, default=100, help='runs per object and radius')
    evaluation.add_argument('--radius', default='r1,r2', help='comma-separated radii')
    evaluation.add_argument('--methods', default='hfts,flat,random',
                            help='hfts (Algorithm 1), flat, random')
    noise_sweep.add_arguments(evaluation)
    evaluation.add_argument('--partial', action='store_true', help='plan on a single view')
    evaluation.add_argument('--table', action='store_true',
                            help='each object stands on a table the camera sees too; '
                                 'execution and the hold test run with the table')
    evaluation.add_argument('--segmented', action='store_true',
                            help='plan on the table frame\'s object pixels only (camera frame, '
                                 'no table), as a perception pipeline\'s cluster; the hold test '
                                 'keeps the table')
    add_up_argument(evaluation, truth=True)
    evaluation.add_argument('--fuse', type=int, default=1, metavar='K',
                            help='with --partial --table: merge K views evenly round the object')
    add_view_argument(evaluation)
    add_view_set_argument(evaluation)
    backends.add_backend_arguments(evaluation)
    evaluation.add_argument('--seed', type=int, default=0)
    evaluation.add_argument('--out', default='out/evaluation', help='results folder (resumes)')
    evaluation.add_argument('--plot', action='store_true', help='write PNG figures')
    evaluation.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                            help='another planner setting (a PlannerConfig field), repeatable')
    engines.add_judge_arguments(evaluation)
    clutter_evaluation.add_clutter_arguments(evaluation)
    add_planner_arguments(evaluation)
    evaluation.set_defaults(handler=_command_evaluate)

    mend = commands.add_parser('reindex', help='make a bag cut short by a crash open again '
                                               '(like ros2 bag reindex)')
    mend.add_argument('bag', help='the bag folder (one .mcap or .db3 file)')
    mend.set_defaults(handler=_command_reindex)

    add_config_commands(commands)

    commands.add_parser('objects', help='list the built-in objects').set_defaults(
        handler=_command_objects)
    dataset.add_dataset_command(commands)
    dexgraspbench_export.add_export_command(commands)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.WARNING,
                        format='%(levelname)s %(name)s: %(message)s')
    try:
        return args.handler(args)
    except (ValueError, FileNotFoundError) as error:  # BagError is a ValueError
        print(f'fingertip-grasp: error: {error}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C: what was written so far is kept (files are closed)
        print(f'\nfingertip-grasp {args.command}: interrupted', file=sys.stderr)
        return INTERRUPTED


if __name__ == '__main__':
    sys.exit(main())
