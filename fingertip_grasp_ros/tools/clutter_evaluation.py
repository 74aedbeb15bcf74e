"""The evaluation in clutter (``evaluate --clutter N``): N objects on the table, each asked for
in turn by a point.

Each *layout* (one per run; its seed is ``[seed, run]``) stands N objects drawn from the
``objects`` given (without repeats while there are enough) on the table, 3-15 cm apart
(:func:`~fingertip_grasp_ros.sim.clutter.clutter_layout`), and takes one depth frame of them
(:class:`~fingertip_grasp_ros.sim.clutter.ClutterScene`). For each object in turn the planner
gets the whole frame and a target point: the mean of the object's pixels in the frame, as a
detector's mask with depth gives it (an object with fewer than :data:`MIN_SEEN` pixels is
*not seen* and counts as failed). The grasp is judged on the true meshes
(:mod:`~fingertip_grasp_ros.sim.clutter_judge`): Stable, wrong object touched, neighbour hit;
and Held by the hold test of the target on the table
(:func:`~fingertip_grasp_ros.sim.held.held_test`; the other objects are not in that scene),
closing by the finger drive (``execute='joints'``) or by playing the grasp's hand trajectory
(``'trajectory'``, :mod:`~fingertip_grasp_ros.sim.trajectory_playback`).

Every layout's records (one per object) are JSON lines in ``clutter.jsonl`` as soon as the
layout is done; a rerun with the same ``--out`` skips the layouts already there.
"""
from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass

import numpy as np

from fingertip_grasp_ros.tools.intervals import percent_with_interval, wilson_interval
from fingertip_grasp_ros.tools.jsonl_records import drop_cut_line, read_records

#: An object seen by fewer pixels than this has no target point a detector would give.
MIN_SEEN = 30
EXECUTE_MODES = ('joints', 'trajectory')


@dataclass(frozen=True)
class ClutterTask:
    run: int
    names: tuple           # the layout's objects, in placing order
    seed: int
    radius: float
    friction: float
    max_rounds: int
    time_budget: float
    noise: float
    execute: str = 'joints'
    settings: tuple = ()


_WORKER = {}


def _planner(task: ClutterTask):
    from fingertip_grasp_ros.core.planner import GraspPlanner
    from fingertip_grasp_ros.core.planner_config import PlannerConfig
    key = (task.radius, task.friction, task.max_rounds, task.time_budget, task.settings)
    if key not in _WORKER:
        _WORKER[key] = GraspPlanner(PlannerConfig(
            fingertip_radius=task.radius, friction=task.friction, max_rounds=task.max_rounds,
            time_budget=task.time_budget, **dict(task.settings)))
        _WORKER[key].manifold  # offline work: before any run's clock
    return _WORKER[key]


def layout_names(pool, count: int, rng: np.random.Generator) -> tuple:
    """``count`` names from ``pool``: without repeats while the pool has enough."""
    pool = list(pool)
    if count <= len(pool):
        return tuple(str(n) for n in rng.choice(pool, size=count, replace=False))
    return tuple(str(n) for n in rng.choice(pool, size=count, replace=True))


def _taken_label(result, view) -> int | None:
    """The label (layout index) most of the chosen object's points carry; None without one."""
    scene = result.scene
    if scene is None or scene.target is None or scene.target.pixels is None:
        return None
    image = np.full(view.cloud.image_shape, -3)
    image[tuple(view.cloud.pixels.T)] = view.labels
    labels = image[tuple(scene.target.pixels.T)]
    values, counts = np.unique(labels, return_counts=True)
    return int(values[np.argmax(counts)])


def run_layout(task: ClutterTask) -> list[dict]:
    """Stand the layout, ask for each object in turn, judge; one JSON-ready record each."""
    from scipy.spatial.transform import Rotation

    from fingertip_grasp_ros.core.perception.target import ObjectTarget
    from fingertip_grasp_ros.sim.clutter import ClutterScene, clutter_layout
    from fingertip_grasp_ros.sim.clutter_judge import TABLE, ClutterJudge
    from fingertip_grasp_ros.sim.held import held_test

    planner = _planner(task)
    layout = clutter_layout(task.names, np.random.default_rng([task.seed, task.run]))
    scene = ClutterScene(layout)
    view = scene.view(noise_std=task.noise, rng=np.random.default_rng([task.seed, task.run, 1]))
    rotation, origin = view.camera_pose
    nearest_gaps = layout.nearest_gaps()
    records = []
    with ClutterJudge([o.mesh for o in layout.objects]) as judge:
        for index, placed in enumerate(layout.objects):
            seen = view.object_points(index)
            record = {'run': task.run, 'count': len(layout.objects), 'index': index,
                      'object': placed.name, 'names': list(task.names),
                      'execute': task.execute, 'seen_points': len(seen),
                      'camera_distance': scene.camera.distance,
                      'nearest_gap': nearest_gaps[index] if nearest_gaps else None,
                      'planned': False, 'stable': False, 'held': False, 'taken': None,
                      'wrong_object_touched': False, 'neighbour_hit': False}
            records.append(record)
            if len(seen) < MIN_SEEN:
                record['reason'] = f'not seen ({len(seen)} pixels)'
                continue
            target = ObjectTarget(point=tuple(seen.mean(axis=0)))
            started = time.perf_counter()
            result = planner.plan(view.cloud, rng=np.random.default_rng(
                [task.seed, task.run, 2, index]), target=target)
            record.update(time=time.perf_counter() - started, planned=result.success,
                          reason=result.reason, taken=_taken_label(result, view),
                          target_point=list(target.point))
            if not result.success:
                continue
            grasp = result.grasp
            position = rotation @ grasp.position + origin
            quat = (Rotation.from_matrix(rotation) * Rotation.from_quat(grasp.quat_xyzw)
                    ).as_quat()
            verdict = judge.judge(index, grasp.joint_positions, position, quat,
                                  preshape_positions=grasp.preshape_positions,
                                  close_step=planner.config.close_step,
                                  friction=task.friction)
            record.update(stable=verdict.stable, judged=verdict.to_dict(),
                          wrong_object_touched=verdict.wrong_object_touched,
                          neighbour_hit=verdict.neighbour_hit,
                          pose={'position': position.tolist(), 'orientation_xyzw': quat.tolist()},
                          joint_positions=grasp.joint_positions.tolist(),
                          preshape_positions=grasp.preshape_positions.tolist())
            hold = held_test(placed.mesh, grasp.joint_positions, position, quat,
                             preshape_positions=grasp.preshape_positions,
                             friction=task.friction, table=TABLE,
                             trajectory=grasp.trajectory if task.execute == 'trajectory'
                             else None)
            record.update(held=hold.held, held_reason=hold.reason, held_phase=hold.phase)
            if task.execute == 'trajectory':  # the same grasp closed by the drive, beside it
                joints = held_test(placed.mesh, grasp.joint_positions, position, quat,
                                   preshape_positions=grasp.preshape_positions,
                                   friction=task.friction, table=TABLE)
                record.update(held_joints=joints.held, held_joints_reason=joints.reason)
    return records


def evaluate_clutter(pool, count: int, runs: int, out_dir: str, *, radius='r1', seed=0,
                     friction=0.5, max_rounds=20, time_budget=10.0, noise=0.001,
                     execute='joints', settings=(), backend=None,
                     progress=lambda done, total: None) -> list[dict]:
    """Run (or resume) ``runs`` layouts of ``count`` objects drawn from ``pool``; returns the
    summary rows (:func:`summarise_clutter`) and writes ``clutter.md`` beside the records."""
    from fingertip_grasp_ros.core.space.fingertip_space import fingertip_radius
    from fingertip_grasp_ros.sim.objects import object_mesh
    from fingertip_grasp_ros.tools.backends import LocalBackend

    pool = list(pool)
    for name in pool:
        object_mesh(name)  # an unknown object fails here, before any work
    if not 2 <= count <= 10:
        raise ValueError(f'--clutter stands 2 to 10 objects on the table, got {count}')
    if runs < 1:
        raise ValueError(f'--runs must be at least 1, got {runs}')
    if execute not in EXECUTE_MODES:
        raise ValueError(f'--execute is one of {", ".join(EXECUTE_MODES)}, got {execute!r}')
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, 'clutter.jsonl')
    drop_cut_line(path)
    records = read_records(path)
    asked = {'count': count, 'execute': execute}
    for record in records:
        if {k: record[k] for k in asked} != asked:
            raise ValueError(f'{path} holds layouts of {record["count"]} objects executed by '
                             f'{record["execute"]}, not {asked}: choose another --out')
    done = {r['run'] for r in records}
    tasks = [ClutterTask(k, layout_names(pool, count, np.random.default_rng([seed, k, 3])),
                         seed, fingertip_radius(radius), friction, max_rounds, time_budget,
                         noise, execute, tuple(settings))
             for k in range(runs) if k not in done]
    backend = backend or LocalBackend(1)
    finished = len(done)
    with open(path, 'a') as out:
        for layout in backend.imap_unordered(run_layout, tasks):
            for record in layout:
                out.write(json.dumps(record) + '\n')
            out.flush()
            finished += 1
            progress(finished, runs)
    rows = summarise_clutter([r for r in read_records(path) if r['run'] < runs])
    with open(os.path.join(out_dir, 'clutter.md'), 'w') as out:
        out.write(clutter_table(rows))
    return rows


def summarise_clutter(records) -> list[dict]:
    """One row per object name and one for all: counts of each verdict and their n."""
    rows = []
    names = sorted({r['object'] for r in records})
    for name, group in [(n, [r for r in records if r['object'] == n]) for n in names] + [
            ('all', list(records))]:
        if not group:
            continue
        rows.append({'object': name, 'asked': len(group),
                     'seen': sum(r['seen_points'] >= MIN_SEEN for r in group),
                     'planned': sum(r['planned'] for r in group),
                     'took_asked': sum(r['taken'] == r['index'] for r in group),
                     'stable': sum(r['stable'] for r in group),
                     'held': sum(r['held'] for r in group),
                     'wrong_object_touched': sum(r['wrong_object_touched'] for r in group),
                     'neighbour_hit': sum(r['neighbour_hit'] for r in group),
                     'nearest_gap_cm': 100 * float(np.mean([r['nearest_gap'] for r in group
                                                            if r['nearest_gap'] is not None]))})
    return rows


CLUTTER_COLUMNS = (('object', 'Object'), ('asked', 'asked'), ('planned', 'planned %'),
                   ('took_asked', 'took the asked object %'), ('stable', 'Stable %'),
                   ('held', 'Held %'), ('wrong_object_touched', 'wrong object touched'),
                   ('neighbour_hit', 'neighbour hit'), ('nearest_gap_cm', 'nearest gap, cm'))


def clutter_table(rows) -> str:
    """The rows as Markdown: rates with their 95 % Wilson interval, the two counts of harm
    as 'k (interval %)' of the row's n."""
    lines = ['| ' + ' | '.join(title for _, title in CLUTTER_COLUMNS) + ' |',
             '|' + '---|' * len(CLUTTER_COLUMNS)]
    for row in rows:
        n = row['asked']
        cells = [row['object'], str(n)]
        for key in ('planned', 'took_asked', 'stable', 'held'):
            cells.append(percent_with_interval(row[key], n))
        for key in ('wrong_object_touched', 'neighbour_hit'):
            cells.append(f'{row[key]} ({wilson_interval(row[key], n).percent()} %)')
        cells.append(f'{row["nearest_gap_cm"]:.1f}')
        lines.append('| ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines) + '\n'


def add_clutter_arguments(parser) -> None:
    """``evaluate``'s ``--clutter`` and ``--execute``."""
    parser.add_argument('--clutter', type=int, default=None, metavar='N',
                        help='stand N of --objects 3-15 cm apart on the table, one layout a '
                             'run, and ask for each in turn by a point (first --radius only)')
    parser.add_argument('--execute', choices=EXECUTE_MODES, default='joints',
                        help='the hold test closes the hand by the finger drive (joints, '
                             'default) or plays the grasp\'s hand trajectory as a controller')


def clutter_command(args, objects, radii, noise, settings, backend) -> int:
    """``evaluate --clutter N``: run, print the table, say where the files are."""
    from fingertip_grasp_ros.tools.progress import ProgressBar
    for option, given in (('--partial', args.partial), ('--segmented', args.segmented),
                          ('--protocol', args.protocol), ('--fuse', args.fuse != 1)):
        if given:
            raise ValueError(f'--clutter plans on one table frame: drop {option}')
    rows = evaluate_clutter(objects, args.clutter, args.runs, args.out, radius=radii[0],
                            seed=args.seed, friction=args.friction,
                            max_rounds=args.max_rounds, time_budget=args.time_budget,
                            noise=noise, execute=args.execute, settings=settings,
                            backend=backend, progress=ProgressBar('layouts'))
    print(clutter_table(rows), end='')
    print(f'table: {os.path.join(args.out, "clutter.md")}; '
          f'records: {os.path.join(args.out, "clutter.jsonl")}')
    if args.execute == 'trajectory':
        from fingertip_grasp_ros.tools.execution_comparison import (
            paired_holds, paired_table, write_paired_table)
        records = read_records(os.path.join(args.out, 'clutter.jsonl'))
        print(paired_table(paired_holds(records)), end='')
        print(f'trajectory against joints: {write_paired_table(records, args.out)}')
    return 0
