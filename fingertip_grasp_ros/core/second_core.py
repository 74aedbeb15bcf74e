"""The machine's second core for a plan: one worker process, started once and kept, that runs
a stage beside the planning thread.

open3d's ball pivoting and pybullet hold the GIL while they work, so a thread would wait for
the planning thread instead of running beside it; a process does not. The process is started
on first use (or by :func:`warm`, before a plan's clock starts) as a fresh interpreter that
does not import the caller's main module (:mod:`~fingertip_grasp_ros.core.worker_process`:
a script needs no main guard, and no lock of a ROS node's threads is inherited) and kept for
the life of the calling process,
shared by every planner in it. It ignores Ctrl-C (its parent handles that) and ends with its
parent. A process that may have no children (a daemonic pool worker, such as those of
``evaluate --jobs N``, which keep every core busy already) runs its stages itself.

A stage sent there must be an importable function with picklable arguments and result. The
worker runs the same wheels on the same CPU, so it gives the same bits as a call in the
planning thread: a plan does not change with where its stages ran. Should the worker die,
the stage is run again in the calling thread and the next stage starts a new worker.
"""
from __future__ import annotations

import importlib
import logging
import multiprocessing
import os
import threading
import time
from concurrent.futures.process import BrokenProcessPool

from fingertip_grasp_ros.core.worker_process import WorkerProcess

_log = logging.getLogger(__name__)

_lock = threading.Lock()
_pool: WorkerProcess | None = None
#: (pool, modules) of each :func:`warm` done.
_warmed: set = set()


def _may_start() -> bool:
    """Whether this process may start the worker (a daemonic process may have no child)."""
    return not multiprocessing.current_process().daemon


def _pool_now() -> WorkerProcess:
    global _pool
    with _lock:
        if _pool is None:
            _pool = _start_from_keeper()
        return _pool


def _start_from_keeper() -> WorkerProcess:
    """Start the worker from a thread that lives as long as this process: the kernel's
    parent-death signal follows the thread that started a child, so a worker started by a
    short-lived thread would be ended with it."""
    started = threading.Event()
    worker: list = []

    def keep():
        try:
            worker.append(WorkerProcess())
        except OSError as error:  # no process to be had: the stages run in the caller
            worker.append(error)
        started.set()
        threading.Event().wait()
    threading.Thread(target=keep, name='second-core', daemon=True).start()
    started.wait()
    if isinstance(worker[0], OSError):
        raise BrokenProcessPool(f'the second-core worker could not start: {worker[0]}')
    return worker[0]


def _forget(pool: WorkerProcess) -> None:
    """Drop a broken pool (the next stage starts a new worker)."""
    global _pool
    with _lock:
        if _pool is pool:
            _pool = None
    pool.shutdown(wait=False, cancel_futures=True)


def _timed_call(function, args):
    """In the worker (or the caller): ``function(*args)``, its wall and CPU seconds and this
    process."""
    start, cpu = time.perf_counter(), time.process_time()
    value = function(*args)
    return value, time.perf_counter() - start, time.process_time() - cpu, os.getpid()


def _import(names) -> None:
    for name in names:
        importlib.import_module(name)


def warm(*modules: str) -> None:
    """Start the worker now, have it import ``modules`` (dotted names: what its stages will
    need), and wait until it has (about a second, once a process; nothing when this worker
    has done so already)."""
    if not _may_start():
        return
    try:
        pool = _pool_now()
    except BrokenProcessPool as error:
        _log.warning('%s; its stages run in the planning thread', error)
        return
    if (pool, modules) in _warmed:
        return
    try:
        pool.submit(_import, modules).result()
        _warmed.add((pool, modules))
    except BrokenProcessPool:
        _forget(pool)


class Pending:
    """A stage's result: already computed (:meth:`now`) or being computed in the worker
    (:meth:`beside`).

    Attributes
    ----------
    seconds : float
        Wall seconds the stage's own work took where it ran (0 until it is done).
    cpu_seconds : float
        The CPU seconds of that process meanwhile (0 until it is done).
    pid : int or None
        The process it ran in (None until it is done).
    """

    def __init__(self, function, args, future=None, pool=None):
        self._function, self._args, self._future, self._pool = function, args, future, pool
        self._value = self._error = None
        self._resolved = False
        self.seconds, self.cpu_seconds, self.pid = 0.0, 0.0, None

    @classmethod
    def now(cls, function, *args) -> Pending:
        """``function(*args)`` run in this thread; its exceptions are raised here."""
        pending = cls(function, args)
        pending._settle(*_timed_call(function, args))
        return pending

    @classmethod
    def beside(cls, function, *args) -> Pending:
        """``function(*args)`` sent to the worker; its exceptions are raised by
        :meth:`result`; run here in a process that may not start the worker."""
        if not _may_start():
            return cls.now(function, *args)
        try:
            pool = _pool_now()
        except BrokenProcessPool as error:
            _log.warning('%s; the stage runs here', error)
            return cls.now(function, *args)
        try:
            return cls(function, args, pool.submit(_timed_call, function, args), pool)
        except (BrokenProcessPool, RuntimeError):
            _forget(pool)
            return cls.now(function, *args)

    def _settle(self, value, seconds, cpu_seconds, pid) -> None:
        self._value, self.seconds, self.cpu_seconds, self.pid = value, seconds, cpu_seconds, pid
        self._resolved = True
        self._function = self._args = self._future = self._pool = None

    def cancel(self) -> None:
        """Drop the stage if the worker has not started it (its value is not needed)."""
        if self._future is not None and self._future.cancel():
            self._error = RuntimeError('the stage was cancelled')
            self._function = self._args = self._future = self._pool = None

    def done(self) -> bool:
        """Whether :meth:`result` would not wait."""
        return self._resolved or self._future is None or self._future.done()

    def result(self):
        """The stage's value, waiting for the worker if it is still at it; raises what the
        stage raised."""
        if not self._resolved:
            if self._error is not None:
                raise self._error
            try:
                self._settle(*self._future.result())
            except BrokenProcessPool:
                _log.warning('the second-core worker died; running its stage here')
                _forget(self._pool)
                self._settle(*_timed_call(self._function, self._args))
            except Exception as error:  # the stage's own, raised again on every call
                self._error = error
                self._function = self._args = self._future = self._pool = None
                raise
        return self._value
