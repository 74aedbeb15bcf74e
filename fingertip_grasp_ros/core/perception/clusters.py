"""The objects standing on a support plane: DBSCAN clusters of the points above it, with the
fragments one view cuts an object into merged back into it.

What stands on the plane is clustered on the cloud thinned to ``plane_voxel`` (open3d's
``cluster_dbscan``, ``cluster_distance``), a small cluster near a bigger one is taken as a
piece of it (a mug's handle seen apart from its body), clusters of fewer than
``min_object_points`` thinned points are noise, and the labels are spread back to every point.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


def open3d_cloud(points):
    """An open3d cloud of ``points`` (n, 3)."""
    import open3d as o3d
    return o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))


def thinned(points: np.ndarray, voxel: float) -> np.ndarray:
    """``points`` (n, 3) thinned to one per ``voxel`` (m) cube, shape (m, 3)."""
    return np.asarray(open3d_cloud(points).voxel_down_sample(voxel).points)


def cluster_objects(points: np.ndarray, config) -> np.ndarray:
    """DBSCAN labels (n,) of ``points`` (n, 3) (-1: noise), clustered on the thinned points and
    spread to all of them; clusters below ``min_object_points`` thinned points are noise."""
    thin = thinned(points, config.plane_voxel)
    labels = np.asarray(open3d_cloud(thin).cluster_dbscan(
        config.cluster_distance, min_points=3), dtype=int)
    counts = np.bincount(labels[labels >= 0], minlength=1) if np.any(labels >= 0) else \
        np.zeros(0, dtype=int)
    labels = _merge_fragments(thin, labels, counts, config)
    counts = np.bincount(labels[labels >= 0], minlength=len(counts)) if np.any(
        labels >= 0) else counts
    keep = np.flatnonzero(counts >= config.min_object_points)
    relabel = np.full(len(counts) + 1, -1)
    relabel[keep] = np.arange(len(keep))
    labels = relabel[labels]  # noise (-1) maps to the last entry, -1
    distance, nearest = cKDTree(thin).query(points)
    spread = labels[nearest]
    spread[distance > config.cluster_distance] = -1
    return spread


def _merge_fragments(points: np.ndarray, labels: np.ndarray, counts: np.ndarray,
                     config) -> np.ndarray:
    """Labels with each fragment (a cluster of at most ``fragment_share`` of a neighbour's
    points, within ``fragment_distance`` of it) merged into that neighbour: one view shows an
    object in pieces where its own parts hide what joins them (a mug's handle behind its
    body)."""
    order = np.argsort(-counts)  # largest first: fragments join the biggest near neighbour
    labels = labels.copy()
    trees = {}
    for small in order[::-1]:
        if counts[small] == 0:
            continue
        mine = points[labels == small]
        for big in order:
            if big == small or counts[big] * config.fragment_share < counts[small]:
                continue
            if big not in trees:
                trees[big] = cKDTree(points[labels == big])
            if trees[big].query(mine, distance_upper_bound=config.fragment_distance)[0].min() \
                    <= config.fragment_distance:
                labels[labels == small] = big
                counts[big] += counts[small]
                counts[small] = 0
                trees.pop(big, None)
                break
    return labels
