"""Convex pieces of a mesh for pybullet's dynamics (V-HACD), cached by the mesh's content.

A dynamic pybullet body needs convex collision shapes; a concave object (a mug) is made of the
pieces V-HACD finds, computed once per mesh and kept in the package's cache folder.
"""
from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile

import numpy as np

from fingertip_grasp_ros.core.hand.bullet import pybullet
from fingertip_grasp_ros.core.cache_dir import default_cache_dir
from fingertip_grasp_ros.core.geometry.mesh import TriangleMesh


@contextlib.contextmanager
def quiet_stdout():
    """V-HACD prints its progress on the C-level stdout; keep it out of ours."""
    try:
        fd = os.dup(1)
    except OSError:  # no stdout at all
        yield
        return
    with open(os.devnull, 'w') as null:
        os.dup2(null.fileno(), 1)
        try:
            yield
        finally:
            os.dup2(fd, 1)
            os.close(fd)


def convex_decomposition(mesh: TriangleMesh, cache_dir: str | None = None) -> str:
    """Path of an OBJ file with the V-HACD convex pieces of ``mesh``, cached by its content."""
    digest = hashlib.sha1(np.ascontiguousarray(mesh.vertices, float).tobytes())
    digest.update(np.ascontiguousarray(mesh.triangles, np.int64).tobytes())
    cache_dir = cache_dir or default_cache_dir()
    path = os.path.join(cache_dir, f'vhacd-{digest.hexdigest()[:20]}.obj')
    if os.path.exists(path):
        return path
    os.makedirs(cache_dir, exist_ok=True)
    with tempfile.TemporaryDirectory() as work:
        source, target = os.path.join(work, 'in.obj'), os.path.join(work, 'out.obj')
        with open(source, 'w') as obj:
            mesh.write_obj(obj)
        client = pybullet.connect(pybullet.DIRECT)
        try:
            with quiet_stdout():
                pybullet.vhacd(source, target, os.path.join(work, 'log.txt'),
                               physicsClientId=client)
        finally:
            pybullet.disconnect(physicsClientId=client)
        if not os.path.exists(target) or os.path.getsize(target) == 0:
            raise ValueError('V-HACD made no convex pieces of the mesh')
        os.replace(target, path)  # whole file or nothing, for concurrent evaluations
    return path
