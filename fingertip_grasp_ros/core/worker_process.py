"""One worker process that runs the functions sent to it, one at a time, over its stdin and
stdout: a fresh interpreter with the caller's ``sys.path`` and interpreter flags.

multiprocessing's ``spawn`` and ``forkserver`` children import the caller's main module, so a
script without an ``if __name__ == '__main__':`` guard would run again in them (and fail);
a ``fork`` child inherits the locks other threads held (a ROS node's, open3d's). This worker
does neither: it imports only this module, then what each call needs.

A function is sent by reference (an importable function, as pickle sends it) with picklable
arguments; its value or exception comes back the same way. Should the process end, every call
still waiting fails with :class:`~concurrent.futures.process.BrokenProcessPool`, as a
``ProcessPoolExecutor``'s would.
"""
from __future__ import annotations

import os
import pickle
import signal
import subprocess
import sys
import threading
from concurrent.futures import Future
from concurrent.futures.process import BrokenProcessPool
from multiprocessing.connection import Connection

#: prctl's option that sends a signal to this process when its parent ends (linux/prctl.h).
_PR_SET_PDEATHSIG = 1


class WorkerProcess:
    """The worker, started now; :meth:`submit` sends it a call, :meth:`shutdown` ends it.

    The kernel's parent-death signal follows the thread that started the process: start it
    from a thread that lives as long as the calling process.
    """

    def __init__(self):
        bootstrap = (f'import sys; sys.path[:] = {sys.path!r}; '
                     f'from {__name__} import serve; serve()')
        self._process = subprocess.Popen(
            [sys.executable, *subprocess._args_from_interpreter_flags(), '-c', bootstrap],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, close_fds=True)
        self._send = Connection(os.dup(self._process.stdin.fileno()), readable=False)
        self._receive = Connection(os.dup(self._process.stdout.fileno()), writable=False)
        self._process.stdin.close()
        self._process.stdout.close()
        self._lock = threading.Lock()
        self._waiting: dict[int, Future] = {}
        self._next_call = 0
        self._broken = ''
        threading.Thread(target=self._read_replies, name='second-core-replies',
                         daemon=True).start()

    @property
    def pid(self) -> int:
        return self._process.pid

    def submit(self, function, *args) -> Future:
        """A future of ``function(*args)`` in the worker. Raises BrokenProcessPool when the
        worker has ended; a call that cannot be pickled fails its future."""
        future = Future()
        with self._lock:
            if self._broken:
                raise BrokenProcessPool(self._broken)
            try:
                call = pickle.dumps((function, args))
            except Exception as error:  # noqa: BLE001 - any pickling error is the call's
                future.set_exception(error)
                return future
            number, self._next_call = self._next_call, self._next_call + 1
            self._waiting[number] = future
            try:
                self._send.send((number, call))
            except OSError:
                self._waiting.pop(number)
                self._break_locked('the worker process ended')
                raise BrokenProcessPool(self._broken) from None
        return future

    def shutdown(self, wait: bool = False, cancel_futures: bool = True) -> None:
        """End the worker; calls still waiting fail (the signature of an executor's)."""
        with self._lock:
            self._break_locked('the worker process was shut down')
        self._send.close()
        if self._process.poll() is None:
            self._process.kill()
        if wait:
            self._process.wait()

    def _break_locked(self, why: str) -> None:
        if not self._broken:
            self._broken = why
        waiting, self._waiting = self._waiting, {}
        for future in waiting.values():
            if future.set_running_or_notify_cancel():
                future.set_exception(BrokenProcessPool(self._broken))

    def _read_replies(self) -> None:
        while True:
            try:
                number, succeeded, reply = self._receive.recv()
            except (EOFError, OSError):
                with self._lock:
                    self._break_locked('the worker process ended')
                return
            with self._lock:
                future = self._waiting.pop(number, None)
            if future is None or not future.set_running_or_notify_cancel():
                continue  # cancelled while the worker was at it
            try:
                value = pickle.loads(reply)
            except Exception as error:  # noqa: BLE001 - the reply's, raised where it is read
                future.set_exception(error)
                continue
            (future.set_result if succeeded else future.set_exception)(value)


def _reply(value, succeeded: bool) -> tuple:
    """(succeeded, pickled value); a value that cannot be pickled fails the call."""
    try:
        return succeeded, pickle.dumps(value)
    except Exception as error:  # noqa: BLE001 - an unpicklable value or exception
        return False, pickle.dumps(RuntimeError(
            f'the worker could not send back {value!r}: {error}'))


def serve() -> None:
    """In the worker: answer calls until the caller closes the pipe."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the caller's to handle
    try:
        import ctypes
        ctypes.CDLL(None).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):  # not Linux: the closed pipe ends it instead
        pass
    receive = Connection(os.dup(0), writable=False)
    send = Connection(os.dup(1), readable=False)
    # What the calls print goes to stderr, not into the replies.
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    while True:
        try:
            number, call = receive.recv()
        except (EOFError, OSError):
            return
        try:
            function, args = pickle.loads(call)
            value, succeeded = function(*args), True
        except Exception as error:  # noqa: BLE001 - the call's, raised in the caller
            value, succeeded = error, False
        send.send((number, *_reply(value, succeeded)))
