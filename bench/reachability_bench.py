"""Reachability manifold: build time and size at the default sample count, query time.

Run: ``.venv/bin/python bench/reachability_bench.py`` (part of ``make bench``). Builds the
manifold afresh (not from the cache), then times R(C) queries for random contact triples, one
at a time (as a hill-climbing step asks) and batched.
"""
from __future__ import annotations

import io
import os
import platform
import time

import numpy as np

from fingertip_grasp_ros.core.hand.reachability import ARRAYS, ReachabilityConfig, build_manifold


def main():
    config = ReachabilityConfig()
    start = time.perf_counter()
    manifold = build_manifold(config)
    build_seconds = time.perf_counter() - start
    buffer = io.BytesIO()
    np.savez(buffer, **{name: getattr(manifold, name) for name in ARRAYS})
    rng = np.random.default_rng(0)
    positions = rng.uniform(-0.08, 0.08, (20000, 3, 3))
    normals = rng.normal(size=(20000, 3, 3))
    normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    start = time.perf_counter()
    for k in range(2000):
        manifold.query(positions[k], normals[k])
    single = (time.perf_counter() - start) / 2000
    start = time.perf_counter()
    manifold.query(positions, normals)
    batched = (time.perf_counter() - start) / 20000
    print(f'machine: {platform.machine()}, {os.cpu_count()} cores, Python '
          f'{platform.python_version()}')
    print('| configurations kept | drawn | contact samples | build [s] | cache file [MiB] | '
          'query, single [µs] | query, batched [µs per hypothesis] |')
    print('|---|---|---|---|---|---|---|')
    print(f'| {len(manifold.actuated)} | {manifold.tried} | {len(manifold)} | '
          f'{build_seconds:.1f} | {buffer.tell() / 2 ** 20:.2f} | {single * 1e6:.0f} | '
          f'{batched * 1e6:.1f} |')


if __name__ == '__main__':
    main()
