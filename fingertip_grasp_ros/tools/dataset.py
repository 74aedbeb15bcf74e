"""``fingertip-grasp dataset``: K distinct grasps per object, each judged, one Parquet file per
object.

For every object: scan it fully with the virtual sensor, plan up to K grasps in one plan
(:attr:`PlannerConfig.grasp_count`: distinct triples of fingertip cells), and judge each on
the true mesh: *Stable* (:func:`~fingertip_grasp_ros.sim.execute.execute_grasp`), *Held*
(:func:`~fingertip_grasp_ros.sim.held.held_test`: lift and shake) and DexGraspBench's
disturbance protocol (:func:`~fingertip_grasp_ros.sim.disturbance_protocol.disturbance_test`), in
pybullet and, with ``physics`` ``mujoco`` or ``both``, in MuJoCo (:mod:`.engines`).

One task is one object (:func:`run_object`); a backend (:mod:`.backends`) runs the tasks in
local processes or on a Ray cluster, and this process writes each object's file as its task
finishes: to a temporary name first, renamed into place when whole, so a file that exists is
complete. A rerun with the same ``--out`` skips the objects whose file is there (and refuses
other settings). The layout of a file is in docs/results.md ("The grasp dataset").

Records depend on the seed, the object's name and the settings only: the plan is bounded by
rounds, not time (the time budget is far beyond what the rounds take), so the same seeds give
the same records on every backend of one machine.
"""
from __future__ import annotations

import hashlib
import json
import os
import time
import zlib
from dataclasses import asdict, dataclass, field

import numpy as np

from fingertip_grasp_ros.tools.backends import LocalBackend
from fingertip_grasp_ros.tools.engines import PHYSICS, engines_of, judge_physics

SUFFIX = '.parquet'
JUDGES = ('stable', 'held', 'protocol')
#: Columns that measure this machine's speed, not the grasp: left out when records from two
#: runs are compared.
TIMING_COLUMNS = ('plan_time', 'judge_time')


@dataclass(frozen=True)
class DatasetSettings:
    """What every object's plan and judges use (stored in each file's metadata).

    Attributes
    ----------
    grasps : int
        K, grasps asked of the plan.
    radius : str
        Fingertip radius: ``r1``, ``r2`` or metres.
    seed : int
        With the object's name (:func:`object_seed`), seeds the scan and the plan.
    friction : float
        Coulomb coefficient of the planner and of every judge.
    max_rounds : int
        Rounds of Algorithm 1 for the K grasps.
    time_budget : float
        Seconds; far beyond the rounds' time, so the plan does not depend on the machine.
    judges : tuple of str
        Of :data:`JUDGES`.
    physics : str
        Of :data:`PHYSICS`: the engines that run ``held`` and ``protocol``.
    """

    grasps: int = 10
    radius: str = 'r1'
    seed: int = 0
    friction: float = 0.5
    max_rounds: int = 40
    time_budget: float = 3600.0
    judges: tuple = JUDGES
    physics: str = 'pybullet'

    def __post_init__(self):
        if not 1 <= self.grasps <= 100:
            raise ValueError(f'--grasps must be in 1 … 100, got {self.grasps}')
        unknown = set(self.judges) - set(JUDGES)
        if unknown:
            raise ValueError(f'unknown judges {sorted(unknown)}; known: {", ".join(JUDGES)}')
        if self.physics not in PHYSICS:
            raise ValueError(f'--physics must be one of {", ".join(PHYSICS)}')


@dataclass(frozen=True)
class ObjectTask:
    """One object of the dataset: what a worker needs."""

    object: str
    settings: DatasetSettings


@dataclass
class ObjectRecords:
    """What a task sends back: the object's description and one row per grasp."""

    object: str
    label: str
    mesh_sha1: str
    scale: float
    extent: list
    object_seed: int
    rows: list = field(default_factory=list)
    plan_reason: str = ''
    plan_rounds: int = 0

    def metadata(self, settings: DatasetSettings) -> dict:
        return {'object': self.object, 'mesh_sha1': self.mesh_sha1, 'scale': self.scale,
                'extent_m': self.extent, 'seed': settings.seed,
                'object_seed': self.object_seed, 'plan_seed': [settings.seed, self.object_seed],
                'settings': asdict(settings), 'plan_reason': self.plan_reason,
                'plan_rounds': self.plan_rounds, 'hand': 'barrett_bh8_282',
                'frame': 'object (the mesh as object_mesh gives it, metres, '
                         'bounding-box centre at the origin)'}


def object_seed(name: str) -> int:
    """A seed of the object's name (not of its place in the list)."""
    return zlib.crc32(name.encode())


def mesh_sha1(mesh) -> str:
    digest = hashlib.sha1(np.ascontiguousarray(mesh.vertices, float).tobytes())
    digest.update(np.ascontiguousarray(mesh.triangles, np.int64).tobytes())
    return digest.hexdigest()


def object_label(name: str) -> str:
    """The file name of an object: a built-in's name, or a mesh file's name without folder
    and suffix."""
    return os.path.splitext(os.path.basename(name))[0]


def resolve_objects(spec: str) -> list[str]:
    """Objects from ``DIR`` (its mesh files), a text file (one name or path a line), or a
    comma-separated list of built-in names and mesh paths."""
    from fingertip_grasp_ros.core.geometry.cloud import MESH_SUFFIXES
    if os.path.isdir(spec):
        names = sorted(os.path.join(spec, f) for f in os.listdir(spec)
                       if os.path.splitext(f)[1].lower() in MESH_SUFFIXES + ('.ply',))
        if not names:
            raise ValueError(f'{spec}: no mesh files ({", ".join(MESH_SUFFIXES)}, .ply)')
    elif os.path.isfile(spec) and spec.endswith('.txt'):
        with open(spec) as lines:
            names = [line.strip() for line in lines if line.strip()
                     and not line.startswith('#')]
    else:
        names = [name.strip() for name in spec.split(',') if name.strip()]
    if not names:
        raise ValueError('--objects names no object')
    labels = [object_label(n) for n in names]
    repeated = sorted({label for label in labels if labels.count(label) > 1})
    if repeated:
        raise ValueError(f'objects share a file name: {", ".join(repeated)}')
    return names


_WORKER = {}  # per process: the planner (with its manifold), by settings


def _planner(settings: DatasetSettings):
    from fingertip_grasp_ros.core.planner import GraspPlanner
    from fingertip_grasp_ros.core.planner_config import PlannerConfig
    from fingertip_grasp_ros.core.space.fingertip_space import fingertip_radius
    if settings not in _WORKER:
        config = PlannerConfig(fingertip_radius=fingertip_radius(settings.radius),
                               friction=settings.friction, max_rounds=settings.max_rounds,
                               time_budget=settings.time_budget, grasp_count=settings.grasps)
        _WORKER[settings] = GraspPlanner(config)
        _WORKER[settings].manifold  # offline work, before any clock
    return _WORKER[settings]


def run_object(task: ObjectTask) -> ObjectRecords:
    """Scan, plan K grasps and judge each: the task of one object (runs in a worker)."""
    from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
    from fingertip_grasp_ros.sim.execute import TrueObject, execute_grasp
    from fingertip_grasp_ros.sim.objects import object_mesh
    from fingertip_grasp_ros.sim.scanner import scan_object

    settings = task.settings
    mesh = object_mesh(task.object)
    seed = object_seed(task.object)
    records = ObjectRecords(task.object, object_label(task.object), mesh_sha1(mesh), 1.0,
                            [float(v) for v in mesh.extent], seed)
    planner = _planner(settings)
    cloud = scan_object(mesh, rng=np.random.default_rng([settings.seed, seed, 0]))
    started = time.perf_counter()
    result = planner.plan(cloud, rng=np.random.default_rng([settings.seed, seed]))
    plan_time = (time.perf_counter() - started) / max(len(result.grasps), 1)
    records.plan_reason, records.plan_rounds = result.reason, result.rounds
    with BarrettHand() as hand:
        truth = TrueObject(mesh, hand)
        for index, grasp in enumerate(result.grasps):
            started = time.perf_counter()
            row = _grasp_row(task.object, index, grasp, settings)
            if 'stable' in settings.judges:
                execution = execute_grasp(truth, grasp.joint_positions, grasp.position,
                                          grasp.quat_xyzw,
                                          preshape_positions=grasp.preshape_positions,
                                          close_step=planner.config.close_step,
                                          friction=settings.friction)
                row.update(stable=bool(execution.stable), true_quality=float(execution.quality),
                           execution=execution.reason)
            for engine in engines_of(settings.physics):
                row.update(judge_physics(engine, mesh, grasp.joint_positions,
                                         grasp.preshape_positions, grasp.position,
                                         grasp.quat_xyzw, friction=settings.friction,
                                         held='held' in settings.judges,
                                         protocol='protocol' in settings.judges))
            row.update(plan_time=plan_time, judge_time=time.perf_counter() - started)
            records.rows.append(row)
    return records


def _grasp_row(name: str, index: int, grasp, settings: DatasetSettings) -> dict:
    return {'object': name, 'grasp': index, 'seed': settings.seed,
            'joint_positions': grasp.joint_positions.tolist(),
            'preshape_positions': grasp.preshape_positions.tolist(),
            'position': grasp.position.tolist(), 'quat_xyzw': grasp.quat_xyzw.tolist(),
            'contacts': grasp.contacts.ravel().tolist(),
            'contact_normals': grasp.contact_normals.ravel().tolist(),
            'quality': float(grasp.quality), 'psi': float(grasp.psi),
            'residual': float(grasp.residual), 'unbalanced': float(grasp.unbalanced)}


def write_object_file(path: str, records: ObjectRecords, settings: DatasetSettings) -> None:
    """One Parquet file: a row per grasp, the object and settings in the schema's metadata
    (key ``fingertip_grasp``, JSON); written whole under a temporary name, then renamed."""
    import pyarrow
    import pyarrow.parquet as parquet

    metadata = {b'fingertip_grasp': json.dumps(records.metadata(settings)).encode()}
    table = (pyarrow.Table.from_pylist(records.rows) if records.rows
             else pyarrow.table({'object': pyarrow.array([], pyarrow.string())}))
    table = table.replace_schema_metadata(metadata)
    temporary = os.path.join(os.path.dirname(path),
                             f'.{os.path.basename(path)}.{os.getpid()}.partial')
    parquet.write_table(table, temporary)
    os.replace(temporary, path)  # whole file or none: a file that exists counts as done


def read_object_file(path: str):
    """``(rows: list of dict, metadata: dict)`` of one object's file."""
    import pyarrow.parquet as parquet
    table = parquet.read_table(path)
    metadata = json.loads(table.schema.metadata[b'fingertip_grasp'])
    rows = table.to_pylist() if metadata and table.num_rows else []
    return rows, metadata


@dataclass(frozen=True)
class DatasetRun:
    """What :func:`build_dataset` did: objects written now, skipped (already there)."""

    written: tuple
    skipped: tuple
    paths: tuple


def build_dataset(objects, out_dir: str, settings: DatasetSettings, *, backend=None,
                  progress=lambda done, total: None) -> DatasetRun:
    """Plan and judge every object not yet in ``out_dir``; one file per object.

    Raises
    ------
    ValueError
        For an unknown object (before any work), or an ``out_dir`` holding files made with
        other settings.
    """
    from fingertip_grasp_ros.sim.objects import object_mesh

    backend = backend or LocalBackend()
    objects = list(objects)
    for name in objects:
        object_mesh(name)  # an unknown object or a bad file fails here, before any work
    engines_of(settings.physics)  # a missing engine fails here, before any work
    os.makedirs(out_dir, exist_ok=True)
    paths = {name: os.path.join(out_dir, object_label(name) + SUFFIX) for name in objects}
    skipped = []
    for name, path in paths.items():
        if os.path.exists(path):
            recorded = read_object_file(path)[1]['settings']
            if recorded != json.loads(json.dumps(asdict(settings))):
                raise ValueError(f'{path} was made with {recorded}, not {asdict(settings)}: '
                                 'resume with those settings or choose another --out')
            skipped.append(name)
    todo = [ObjectTask(name, settings) for name in objects if name not in skipped]
    written = []
    progress(len(skipped), len(objects))
    for records in backend.imap_unordered(run_object, todo):
        write_object_file(paths[records.object], records, settings)
        written.append(records.object)
        progress(len(skipped) + len(written), len(objects))
    return DatasetRun(tuple(written), tuple(skipped), tuple(paths[n] for n in objects))


def add_dataset_command(commands) -> None:
    """The ``dataset`` sub-command on the command line's sub-parsers."""
    from fingertip_grasp_ros.tools.backends import add_backend_arguments
    parser = commands.add_parser('dataset', help='K judged grasps per object, a Parquet file '
                                                 'per object (resumable)')
    parser.add_argument('--objects', required=True, metavar='DIR_OR_LIST',
                        help='a folder of mesh files, a .txt file of names, or comma-separated '
                             'built-in names (random_N too) and mesh files')
    parser.add_argument('--grasps', type=int, default=10, metavar='K', help='grasps per object')
    parser.add_argument('--out', required=True, help='folder of the files (resumes)')
    parser.add_argument('--radius', default='r1', help='r1, r2 or metres')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--friction', type=float, default=0.5, metavar='MU')
    parser.add_argument('--max-rounds', type=int, default=40, help='rounds of Algorithm 1')
    parser.add_argument('--judges', default=','.join(JUDGES),
                        help='comma-separated: stable, held, protocol (default all)')
    parser.add_argument('--physics', choices=PHYSICS, default='pybullet',
                        help='the engine(s) of the hold test and the protocol')
    add_backend_arguments(parser)
    parser.set_defaults(handler=_command_dataset)


def _command_dataset(args) -> int:
    from fingertip_grasp_ros.tools.backends import backend_from_args
    from fingertip_grasp_ros.tools.progress import ProgressBar

    judges = tuple(j.strip() for j in args.judges.split(',') if j.strip())
    settings = DatasetSettings(grasps=args.grasps, radius=args.radius, seed=args.seed,
                               friction=args.friction, max_rounds=args.max_rounds,
                               judges=judges, physics=args.physics)
    objects = resolve_objects(args.objects)
    run = build_dataset(objects, args.out, settings, backend=backend_from_args(args),
                        progress=ProgressBar('dataset'))
    print(f'{len(run.written)} objects written, {len(run.skipped)} already there; '
          f'files in {args.out}')
    return 0
