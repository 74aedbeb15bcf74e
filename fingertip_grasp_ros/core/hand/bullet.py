"""pybullet, imported without its build banner.

``import pybullet`` prints ``pybullet build time: ...`` from C (not through Python's
``sys.stdout``/``sys.stderr``; stderr in the wheels here, stdout in some builds) on every first
import, so it lands in every command's output. Every module of the package imports pybullet
from here (``from fingertip_grasp_ros.core.hand.bullet import pybullet``): the import runs
once, with the process's file descriptors 1 and 2 pointed at /dev/null meanwhile.
"""
from __future__ import annotations

import ctypes
import os
import sys

_QUIET_DESCRIPTORS = (1, 2)


def _import_quietly():
    """``import pybullet`` with stdout and stderr (the descriptors) sent to /dev/null."""
    for stream in (sys.stdout, sys.stderr):
        if stream is not None:
            stream.flush()
    try:
        saved = [os.dup(fd) for fd in _QUIET_DESCRIPTORS]
    except OSError:  # a process without stdout or stderr: nothing to keep clean
        import pybullet as module
        return module
    try:
        with open(os.devnull, 'wb') as null:
            for fd in _QUIET_DESCRIPTORS:
                os.dup2(null.fileno(), fd)
        try:
            import pybullet as module
        finally:
            # The banner may still sit in C's stdio buffer (a pipe is block-buffered): let it
            # go to /dev/null before the descriptors are the real ones again.
            ctypes.CDLL(None).fflush(None)
            for fd, copy in zip(_QUIET_DESCRIPTORS, saved):
                os.dup2(copy, fd)
    finally:
        for copy in saved:
            os.close(copy)
    return module


pybullet = sys.modules.get('pybullet') or _import_quietly()
