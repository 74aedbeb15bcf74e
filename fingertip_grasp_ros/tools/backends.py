"""Where the tasks of an evaluation or a dataset run: local processes, or a Ray cluster.

A backend maps a picklable, module-level function over picklable tasks and hands back each
result as soon as it is done, in any order; the caller (the driver) writes them, so nothing a
task returns is written twice and a task that dies writes nothing.

* :class:`LocalBackend`: ``jobs`` spawned processes on this machine (in this process when
  ``jobs`` is 1).
* :class:`RayBackend`: one Ray task per item on a cluster (``address``) or on a local one it
  starts (``num_cpus`` workers). Ray keeps its worker processes alive between tasks, so the
  per-process caches of the task functions (planners, pybullet clients, true objects) are
  kept per worker as in a local pool. A task whose worker dies (killed, out of memory, its
  machine gone) is run again elsewhere, up to ``max_retries`` times (Ray's task retries);
  an exception raised by the task itself is not retried but re-raised here.

Ray is optional: ``pip install .[cluster]`` (or ``-r requirements-cluster.txt``).
"""
from __future__ import annotations

import multiprocessing
import os
from dataclasses import dataclass

BACKENDS = ('local', 'ray')
RAY_MISSING = ('--backend ray needs Ray, which is not installed: pip install .[cluster] '
               '(or pip install -r requirements-cluster.txt)')


def require_ray():
    """The ``ray`` module, or a ValueError that says how to install it."""
    try:
        import ray
    except ImportError as error:
        raise ValueError(RAY_MISSING) from error
    return ray


@dataclass(frozen=True)
class LocalBackend:
    """``jobs`` processes on this machine.

    Attributes
    ----------
    jobs : int
        Processes (1: in this process, no pool).
    """

    jobs: int = 1
    name = 'local'

    def __post_init__(self):
        if self.jobs < 1:
            raise ValueError(f'--jobs must be at least 1, got {self.jobs}')

    def imap_unordered(self, function, tasks):
        """Yield ``function(task)`` for every task, each as soon as it is done."""
        tasks = list(tasks)
        if not tasks:
            return
        if self.jobs == 1 or len(tasks) == 1:
            for task in tasks:
                yield function(task)
            return
        with _one_thread_per_process():
            pool = multiprocessing.get_context('spawn').Pool(min(self.jobs, len(tasks)))
        with pool:
            yield from pool.imap_unordered(function, tasks)


@dataclass(frozen=True)
class RayBackend:
    """One Ray task per item.

    Attributes
    ----------
    address : str, optional
        A running cluster's address (``ray start --head`` prints it; ``'auto'`` finds the
        one on this machine); None starts a local cluster of ``num_cpus`` workers for the
        duration of the call.
    num_cpus : int
        Workers of the local cluster (ignored with ``address``).
    max_retries : int
        Times Ray runs a task again whose worker died.
    """

    address: str | None = None
    num_cpus: int = 2
    max_retries: int = 3
    name = 'ray'

    def __post_init__(self):
        if self.num_cpus < 1:
            raise ValueError(f'--jobs must be at least 1, got {self.num_cpus}')
        if self.max_retries < 0:
            raise ValueError(f'max_retries must be >= 0, got {self.max_retries}')

    def imap_unordered(self, function, tasks):
        """Yield ``function(task)`` for every task, each as soon as its Ray task is done."""
        ray = require_ray()
        tasks = list(tasks)
        if not tasks:
            return
        started_here = not ray.is_initialized()
        if started_here:
            if self.address is None:
                ray.init(num_cpus=self.num_cpus, **ray_init_options())
            else:
                ray.init(address=self.address, **ray_init_options())
        try:
            remote = ray.remote(num_cpus=1, max_retries=self.max_retries)(function)
            pending = [remote.remote(task) for task in tasks]
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for reference in done:
                    yield ray.get(reference)
        finally:
            if started_here:
                ray.shutdown()


def ray_init_options() -> dict:
    """The keywords of ``ray.init`` for our tasks (the backend's own, and for a caller that
    starts Ray itself): no dashboard, workers' output not copied here, and the workers'
    environment: one thread per numerical library, and ``RAY_worker_niceness`` 0.

    Ray lowers its workers' priority by 15 (its ``worker_niceness``) to keep its own processes
    responsive. On a machine shared with other work, a niceness of 15 gives the workers a
    small part of the CPU that a local pool's workers, at the driver's niceness, get there
    (bench/RESULTS.md); at 0 they run at the niceness of the Ray processes that start them,
    the driver's on a local cluster, like the pool's.
    """
    return dict(include_dashboard=False, log_to_driver=False,
                runtime_env={'env_vars': dict(_worker_environment(), RAY_worker_niceness='0')})


def make_backend(name: str, jobs: int = 1, ray_address: str | None = None):
    """The backend called ``name`` (:data:`BACKENDS`); ``jobs`` processes (or local Ray
    workers)."""
    if name == 'local':
        if ray_address is not None:
            raise ValueError('--ray-address needs --backend ray')
        return LocalBackend(jobs)
    if name == 'ray':
        require_ray()
        return RayBackend(ray_address, num_cpus=jobs)
    raise ValueError(f'unknown backend {name!r}; known: {", ".join(BACKENDS)}')


def add_backend_arguments(parser) -> None:
    """``--jobs``, ``--backend`` and ``--ray-address`` on an argparse parser."""
    parser.add_argument('--jobs', type=int, default=1,
                        help='processes (with --backend ray and no --ray-address: the local '
                             "cluster's workers)")
    parser.add_argument('--backend', choices=BACKENDS, default='local',
                        help='local processes, or tasks on a Ray cluster (pip install '
                             '.[cluster])')
    parser.add_argument('--ray-address', default=None, metavar='ADDR',
                        help="with --backend ray: a running cluster's address, e.g. "
                             "'auto' or HOST:6379 (default: start a local one)")


def backend_from_args(args):
    return make_backend(args.backend, args.jobs, args.ray_address)


#: Threads each worker's numerical libraries may use: one, so that N workers on N cores do not
#: fight over them, and local and Ray workers (Ray sets the same) compute alike.
_THREAD_VARIABLES = ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS')


def _worker_environment() -> dict:
    return {name: '1' for name in _THREAD_VARIABLES}


class _one_thread_per_process:
    """Spawned children inherit the environment: set the thread limits while they start."""

    def __enter__(self):
        self.saved = {name: os.environ.get(name) for name in _THREAD_VARIABLES}
        os.environ.update(_worker_environment())

    def __exit__(self, *exc):
        for name, value in self.saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
