"""The paper's evaluation (Sec. V), side by side with baselines, resumable.

For every object, fingertip radius and run: scan the object with the virtual sensor (full or
one view, optional noise; the same cloud for every method of that run), plan, then *execute*
the planned grasp on the ground-truth mesh (:mod:`~fingertip_grasp_ros.sim.execute`) and judge
it there: *Stable* as in the paper (force closure of the contacts the closing fingers find),
and *Held* from physics (:mod:`~fingertip_grasp_ros.sim.held`: close with the Barrett's force
limits, lift, shake). Methods: ``hfts`` (Algorithm 1 over the hierarchy), ``flat`` (hill
climbing over level 0 only) and ``random`` (uniform triples); the baselines get, per round,
the median number of objective evaluations Algorithm 1 made per round on that object and
radius in this evaluation, so the comparison is on one budget and one machine. Time/Round is
the rounds' time; preparing a cloud (fingertip space, hierarchy, surface) is reported apart.

Every run is a JSON line in ``runs.jsonl`` as soon as it finishes; a rerun with the same
``--out`` skips the runs already there. The table (Markdown and CSV) is rebuilt from all
records at the end.
"""
from __future__ import annotations

import functools
import json
import os
import time
from dataclasses import dataclass

import numpy as np

from fingertip_grasp_ros.tools.engines import engines_of
from fingertip_grasp_ros.tools.evaluation_tables import (  # noqa: F401 (their old home)
    COLUMNS, markdown_table, summarise, write_tables)
from fingertip_grasp_ros.tools.jsonl_records import drop_cut_line, read_records
from fingertip_grasp_ros.tools.view_sets import view_set, write_view_tables

METHODS = ('hfts', 'flat', 'random')
TOLERANCE_SAMPLES = 100


@dataclass(frozen=True)
class Task:
    object: str
    radius_name: str
    radius: float
    method: str
    run: int
    seed: int
    partial: bool
    view: tuple | None  # (azimuth, elevation) in degrees of the single view; None: default
    noise: float
    friction: float
    max_rounds: int
    time_budget: float
    budget: int  # evaluations per round for the baselines (0 for hfts)
    table: bool = False  # the object stands on a table the camera sees too
    fuse: int = 1        # views merged (on a table, 90 degrees apart from the first)
    completion: str = 'mirror'
    protocol: bool = False  # also DexGraspBench's disturbance protocol
    settings: tuple = ()    # other PlannerConfig fields, as (name, value) pairs
    physics: str = 'pybullet'  # the engines of the hold test and protocol (tools/engines.py)
    flying_pixels: float = 0.0  # share of the pixels beside a depth edge that fly (on a table)
    segmented: bool = False  # only the object's pixels of the table frame (no table)
    up: object = None  # a segmented view's up: None (estimated), 'truth' or (x, y, z)
    execute: str = 'joints'  # the hold test closes by the drive, or plays the trajectory
    views: str | None = None  # the view set (tools/view_sets.py) ``view`` is one of

    @property
    def key(self) -> tuple:
        return (self.object, self.radius_name, self.method, self.run, self.view)


_WORKER = {}


def _resources(task: Task):
    """Per-process planners and true objects (each with its own pybullet client)."""
    from fingertip_grasp_ros.core.space.baselines import flat_search, random_search
    from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
    from fingertip_grasp_ros.core.planner import GraspPlanner
    from fingertip_grasp_ros.core.planner_config import PlannerConfig
    from fingertip_grasp_ros.sim.execute import TrueObject
    from fingertip_grasp_ros.sim.objects import object_mesh

    if ('object', task.object, task.table) not in _WORKER:
        mesh = object_mesh(task.object)
        if task.table:
            from fingertip_grasp_ros.sim.tabletop import TabletopScene
            scene = TabletopScene(mesh)
            truth = TrueObject(scene.mesh, BarrettHand(), support=(np.array([0.0, 0, 1]), 0.0))
            _WORKER[('object', task.object, task.table)] = (scene.mesh, truth, scene)
        else:
            _WORKER[('object', task.object, task.table)] = (mesh, TrueObject(
                mesh, BarrettHand()), None)
    key = ('planner', task.radius, task.method, task.budget, task.friction, task.max_rounds,
           task.time_budget, task.completion, task.settings)
    if key not in _WORKER:
        search = {'hfts': None,
                  'flat': functools.partial(flat_search, budget=task.budget),
                  'random': functools.partial(random_search, budget=task.budget)}[task.method]
        config = PlannerConfig(fingertip_radius=task.radius, friction=task.friction,
                               max_rounds=task.max_rounds, time_budget=task.time_budget,
                               completion=task.completion, **dict(task.settings))
        manifold = next((v.manifold for k, v in _WORKER.items() if k[0] == 'planner'), None)
        _WORKER[key] = GraspPlanner(config, manifold=manifold, search=search)
        # The manifold is offline work: load it before any run's clock.
        _WORKER[key].manifold
    return _WORKER[('object', task.object, task.table)], _WORKER[key]


def _in_frame(grasp, to_world):
    """The grasp's palm pose and contacts moved into the true mesh's frame."""
    from scipy.spatial.transform import Rotation
    rotation, translation = to_world
    turn = Rotation.from_matrix(rotation)
    return (rotation @ grasp.position + translation,
            (turn * Rotation.from_quat(grasp.quat_xyzw)).as_quat(),
            grasp.target_contacts @ rotation.T + translation)


def run_task(task: Task) -> dict:
    """Scan, plan, execute and judge one run; a JSON-ready record."""
    from fingertip_grasp_ros.sim.execute import contact_tolerance, execute_grasp
    from fingertip_grasp_ros.sim.disturbance_protocol import disturbance_test
    from fingertip_grasp_ros.sim.contact_physics import ContactPhysics
    from fingertip_grasp_ros.sim.held import held_test
    from fingertip_grasp_ros.tools.engines import judge_physics
    from fingertip_grasp_ros.tools.evaluation_scans import scan_for, up_error_deg

    (mesh, truth, scene), planner = _resources(task)
    cloud, to_world = scan_for(task, mesh, scene, _WORKER)
    started = time.perf_counter()
    result = planner.plan(cloud, rng=np.random.default_rng([task.seed, task.run, 1]))
    record = {'object': task.object, 'radius': task.radius_name, 'method': task.method,
              'run': task.run, 'units': result.unit_count, 'planned': result.success,
              'rounds': result.rounds, 'time': time.perf_counter() - started,
              'evaluations': result.evaluations, 'budget': task.budget,
              'reason': result.reason, 'stable': False, 'held': False,
              'partial': task.partial, 'view': task.view, 'views': task.views,
              'noise': task.noise,
              'table': task.table, 'fuse': task.fuse, 'completion': result.completion,
              'execute': task.execute,
              'flying_pixels': task.flying_pixels,
              'depth': None if result.depth is None else result.depth.describe(),
              'scene': None if result.scene is None else result.scene.describe(),
              'hand_in_table': False, 'segmented': task.segmented,
              'up_source': None if result.scene is None or result.scene.up is None
              else result.scene.up.source, 'up_error_deg': up_error_deg(result, to_world)}
    # Preparing a cloud (fingertip space, hierarchy, collision surface) happens once per
    # cloud, not per round: it is its own column, and Time/Round is the rounds' time.
    record['prepare_time'] = result.preparation_time
    record['time_per_round'] = (record['time'] - record['prepare_time']) / max(result.rounds, 1)
    if result.success:
        grasp = result.grasp
        position, quat, targets = _in_frame(grasp, to_world)
        execution = execute_grasp(truth, grasp.joint_positions, position, quat,
                                  preshape_positions=grasp.preshape_positions,
                                  close_step=planner.config.close_step, friction=task.friction)
        grasp_record = grasp.to_dict()
        grasp_record['pose'] = {'frame_id': 'truth', 'position': position.tolist(),
                                'orientation_xyzw': quat.tolist()}
        record.update(stable=execution.stable, true_quality=execution.quality,
                      execution=execution.reason, other_links=list(execution.other_links),
                      planned_quality=grasp.quality, grasp=grasp_record,
                      hand_in_table=execution.hand_in_table,
                      observed_contacts=grasp.observed_contacts)
        if task.physics != 'pybullet':
            record.update(judge_physics('mujoco', mesh, grasp.joint_positions,
                                        grasp.preshape_positions, position, quat,
                                        protocol=task.protocol))
        hold = held_test(mesh, grasp.joint_positions, position, quat,
                         preshape_positions=grasp.preshape_positions, friction=task.friction,
                         table=truth.support, trajectory=grasp.trajectory
                         if task.execute == 'trajectory' else None
                         ) if task.physics != 'mujoco' else None
        if hold is not None:
            record.update(held=hold.held, held_reason=hold.reason, held_drift=hold.drift,
                          mass=hold.mass, held_phase=hold.phase)
        if hold is not None and task.execute == 'trajectory':  # the same grasp, both ways
            joints = held_test(mesh, grasp.joint_positions, position, quat,
                               preshape_positions=grasp.preshape_positions,
                               friction=task.friction, table=truth.support)
            record.update(held_joints=joints.held, held_joints_reason=joints.reason)
        if task.protocol and hold is not None:  # the field's protocol (DexGraspBench), beside ours
            verdict = disturbance_test(mesh, grasp.joint_positions, position, quat,
                                       preshape_positions=grasp.preshape_positions,
                                       physics=ContactPhysics(friction=task.friction),
                                       stop_at_failure=True)
            record.update(protocol_held=verdict.held, protocol_failed=verdict.failed)
        if task.method == 'hfts':
            rng = np.random.default_rng([task.seed, task.run, 2])
            for size in (1, 2):
                record[f'tolerance_{size}r'] = contact_tolerance(
                    truth, targets, size * task.radius, TOLERANCE_SAMPLES, rng, task.friction)
    return record


def _run_all(tasks, backend, out, tick) -> None:
    """Run tasks on the backend (:mod:`.backends`) and append each record as it is done."""
    for record in backend.imap_unordered(run_task, tasks):
        out.write(json.dumps(record) + '\n')
        out.flush()
        tick()


def _refuse_other_scans(records, path: str, asked: dict) -> None:
    """A resumed evaluation must scan as the recorded runs did (a setting a record does not
    have is taken as it is)."""
    for record in records:
        recorded = {key: record[key] for key in asked if key in record}
        if recorded and recorded != {key: asked[key] for key in recorded}:
            raise ValueError(f'{path} holds runs scanned with {recorded}, not {asked}: '
                             'resume with those settings or choose another --out')


def _refuse_other_views(records, path: str, views) -> None:
    """A resumed evaluation must plan from the views the recorded runs planned from."""
    for record in records:
        view = None if record.get('view') is None else tuple(record['view'])
        if view not in views:
            raise ValueError(f'{path} holds runs from the view {view}, not one of {views}: '
                             'resume with that view (set) or choose another --out')


def evaluate(objects, radii, runs: int, out_dir: str, *, methods=METHODS, partial=False,
             view=None, noise=0.0, jobs=1, seed=0, friction=0.5, max_rounds=20,
             time_budget=10.0, table=False, fuse=1, completion='mirror', protocol=False,
             settings=(), backend=None, physics='pybullet', flying_pixels=0.0,
             segmented=False, up=None, execute='joints', views=None,
             progress=lambda done, total: None) -> list[dict]:
    """Run (or resume) the evaluation; returns the summary rows.

    ``table`` stands each object on a table the camera sees too; ``fuse`` merges that many
    views (evenly round the object) of a partial scan; ``completion`` is the planner's ('mirror',
    'none'); ``flying_pixels`` the share of pixels beside a depth edge that fly
    (:class:`~fingertip_grasp_ros.sim.scanner.FlyingPixels`, with ``table``); ``backend`` runs
    the runs (:mod:`.backends`; default ``jobs`` local processes).
    ``segmented`` keeps only the object's pixels of each table frame (camera frame), with
    ``up`` None (estimated), 'truth' (the table's) or (x, y, z) in the camera frame.
    ``execute`` is how the hold test closes the hand: 'joints' (the finger drive closes on
    its own) or 'trajectory' (the grasp's hand trajectory played as a controller plays it).
    ``views`` ('AxE', :mod:`.view_sets`) runs every object ``runs`` times from each view of the
    set (with ``partial``) and also writes ``views.md`` and ``views.csv``: a row per view, and
    per object the average over the views and its worst view."""
    from fingertip_grasp_ros.core.space.fingertip_space import fingertip_radius
    from fingertip_grasp_ros.tools.backends import LocalBackend
    from fingertip_grasp_ros.sim.objects import object_mesh

    for name in objects:
        object_mesh(name)  # an unknown object or a bad mesh file fails here, before any work
    radii = {name: fingertip_radius(name) for name in radii}
    unknown = set(methods) - set(METHODS)
    if unknown:
        raise ValueError(f'unknown methods {sorted(unknown)}; known: {", ".join(METHODS)}')
    if runs < 1:
        raise ValueError(f'--runs must be at least 1, got {runs}')
    if execute not in ('joints', 'trajectory'):
        raise ValueError(f'--execute is joints or trajectory, got {execute!r}')
    if execute == 'trajectory' and physics != 'pybullet':
        raise ValueError('--execute trajectory plays the hand trajectory in pybullet only')
    if 'mujoco' in engines_of(physics) and table:
        raise ValueError('--physics mujoco judges grasps without a table: drop --table')
    if view is not None and not partial:
        raise ValueError('--view chooses the camera of a single view: add --partial')
    view = None if view is None else tuple(float(angle) for angle in view)
    if views is not None and (view is not None or not partial or fuse != 1):
        raise ValueError('--views plans on one view at a time from each of the set: add '
                         '--partial, and drop --view and --fuse')
    chosen = [view] if views is None else view_set(views)
    if up is not None and not segmented:
        raise ValueError('--up is a segmented view\'s: add --segmented')
    partial, table = partial or segmented, table or segmented
    up = up if up is None or isinstance(up, str) else tuple(float(v) for v in up)
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, 'runs.jsonl')
    drop_cut_line(path)
    records = read_records(path)
    if fuse < 1 or (fuse > 1 and not (partial and table)):
        raise ValueError('--fuse merges views of a partial scan on a table: add --partial '
                         '--table, and fuse at least 1 view')
    if flying_pixels and not table:
        raise ValueError('--flying-pixels applies to the tabletop frames: add --table')
    if not 0 <= flying_pixels <= 1:
        raise ValueError(f'--flying-pixels is a share in [0, 1], got {flying_pixels}')
    asked = {'partial': partial, 'noise': noise, 'table': table, 'fuse': fuse,
             'flying_pixels': flying_pixels, 'segmented': segmented, 'execute': execute,
             'views': views}
    if views is None:
        asked['view'] = None if view is None else list(view)
    _refuse_other_scans(records, path, asked)
    _refuse_other_views(records, path, chosen)
    done = {(r['object'], r['radius'], r['method'], r['run'],
             None if r.get('view') is None else tuple(r['view'])) for r in records}
    total = len(objects) * len(radii) * len(methods) * runs * len(chosen)

    def tasks_for(method, budgets):
        # view by view, so that one view's runs follow each other
        return [Task(o, rn, r, method, k, seed, partial, v, noise, friction, max_rounds,
                     time_budget, budgets.get((o, rn), 0), table, fuse, completion, protocol,
                     tuple(settings), physics, flying_pixels, segmented, up, execute, views)
                for o in objects for rn, r in radii.items() for v in chosen
                for k in range(runs) if (o, rn, method, k, v) not in done]

    count = [len(done)]

    def tick():
        count[0] += 1
        progress(count[0], total)

    backend = backend or LocalBackend(jobs)
    with open(path, 'a') as out:
        _run_all(tasks_for('hfts', {}) if 'hfts' in methods else [], backend, out, tick)
        records = read_records(path)
        budgets = {}
        for o in objects:
            for rn in radii:
                per_round = [r['evaluations'] / max(r['rounds'], 1) for r in records
                             if (r['object'], r['radius'], r['method']) == (o, rn, 'hfts')
                             and r['rounds']]
                budgets[(o, rn)] = int(np.median(per_round)) if per_round else 300
        _run_all([t for m in methods if m != 'hfts' for t in tasks_for(m, budgets)], backend,
                 out, tick)
    records = read_records(path)
    # every method with records here, so a baselines run after Algorithm 1's keeps its rows
    present = [m for m in METHODS if any(r['method'] == m for r in records)]
    rows = summarise(records, objects, list(radii), present)
    write_tables(rows, out_dir)
    if views is not None:
        write_view_tables(records, out_dir)
    return rows


def plot_tolerance(rows, path: str) -> None:
    """The paper's Fig. 9 style bar chart: share of perturbed grasps still stable."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    rows = [r for r in rows if r['method'] == 'hfts' and r['tolerance_1r'] != '–']
    figure, ax = plt.subplots(figsize=(max(4, 1.2 * len(rows)), 3.5), dpi=100)
    labels = [f'{_object_label(r["object"])}\n{r["radius"]}' for r in rows]
    for offset, key, label in ((-0.2, 'tolerance_1r', '1 r'), (0.2, 'tolerance_2r', '2 r')):
        values = [float(r[key].split(' ± ')[0]) for r in rows]
        errors = [float(r[key].split(' ± ')[1].rstrip(' %')) for r in rows]
        ax.bar(np.arange(len(rows)) + offset, values, 0.4, yerr=errors, label=label, capsize=3)
    ax.set_xticks(np.arange(len(rows)), labels)
    ax.set_ylabel('perturbed grasps stable [%]')
    ax.set_ylim(0, 100)
    ax.legend()
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)


def _object_label(name: str) -> str:
    """A built-in object's name, or a mesh file's name without folder and suffix."""
    return os.path.splitext(os.path.basename(name))[0]


def render_examples(records, out_dir: str) -> list[str]:
    """One picture per object and radius: the first stable Algorithm 1 grasp, on the true mesh."""
    from types import SimpleNamespace

    from fingertip_grasp_ros.sim.objects import object_mesh
    from fingertip_grasp_ros.tools.render import render_grasp

    written = []
    seen = set()
    for record in sorted(records, key=lambda r: r['run']):
        key = (record['object'], record['radius'])
        if record['method'] != 'hfts' or not record['stable'] or key in seen:
            continue
        seen.add(key)
        grasp = record['grasp']
        shown = SimpleNamespace(joint_positions=np.array(grasp['joint_positions']),
                                position=np.array(grasp['pose']['position']),
                                quat_xyzw=np.array(grasp['pose']['orientation_xyzw']),
                                contacts=np.array(grasp['contacts']))
        label = _object_label(key[0])
        path = os.path.join(out_dir, f'grasp_{label}_{key[1]}.png')
        render_grasp(object_mesh(key[0]), shown, path,
                     title=f'{label} {key[1]}, run {record["run"]}: Q {grasp["quality"]:.3f}')
        written.append(path)
    return written
