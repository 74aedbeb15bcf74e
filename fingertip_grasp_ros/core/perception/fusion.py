"""View fusion: several clouds of one scene, in one fixed frame, merged into one.

Each view's normals are estimated towards its own sensor before the views meet (merged, a
point's neighbours come from several views and no single viewpoint orients them right); then
the points are voxel-merged. The merged cloud has no viewpoint: it is not one view, so shape
completion leaves it as it is.
"""
from __future__ import annotations

import numpy as np

from fingertip_grasp_ros.core.geometry.cloud import PointCloud, estimate_normals, voxel_downsample

#: Voxel (m) the merged views are thinned to, and the neighbourhood of each view's normals.
FUSION_VOXEL = 0.002
NORMAL_RADIUS = 0.006


def fuse_views(views, voxel: float = FUSION_VOXEL) -> PointCloud:
    """One cloud of ``views`` (PointClouds in the same frame, each with its viewpoint or its
    normals).

    Raises
    ------
    ValueError
        For no views, views in different frames, or a view with neither normals nor a
        viewpoint (whose normals could not be oriented).
    """
    views = list(views)
    if not views:
        raise ValueError('no views to fuse')
    frames = {view.frame_id for view in views}
    if len(frames) > 1:
        raise ValueError(f'views in different frames cannot be fused: {sorted(frames)}')
    oriented = []
    for index, view in enumerate(views):
        thinned = voxel_downsample(view, voxel)
        if not thinned.has_normals:
            if thinned.viewpoint is None:
                raise ValueError(f'view {index} has neither normals nor a viewpoint')
            thinned = estimate_normals(thinned, radius=NORMAL_RADIUS)
        oriented.append(thinned)
    if len(oriented) == 1 and views[0].viewpoint is not None:
        return views[0]  # one view stays one view, with its viewpoint, pixels and all
    merged = PointCloud(np.vstack([view.points for view in oriented]),
                        np.vstack([view.normals for view in oriented]),
                        frame_id=views[0].frame_id)
    return voxel_downsample(merged, voxel)
