"""The clouds the evaluation plans on: the virtual sensor's scan of each run (merged, one
view, a table frame, a table frame's object pixels only, or views fused on the table), and
how far the up the planner took is from the truth.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np


def scan_for(task, mesh, scene, cache: dict):
    """The cloud the planner sees in this run, and the rigid transform ``(rotation (3, 3),
    translation (3,))`` from the cloud's frame to the true mesh's. A noise-free scan is the
    same every run (so the planner's cache holds); a noisy one is fresh each run."""
    from fingertip_grasp_ros.sim.scanner import scan_object, view_direction

    identity = (np.eye(3), np.zeros(3))
    key = ('scan', task.object, task.partial, task.view, task.table, task.fuse, task.noise,
           task.segmented, task.up, task.flying_pixels)
    if task.noise == 0 and key in cache:
        return cache[key]
    rng = np.random.default_rng([task.seed, task.run])
    if scene is None:
        view = None if task.view is None else view_direction(*task.view)
        scanned = scan_object(mesh, partial=task.partial, noise_std=task.noise, rng=rng,
                              view=view), identity
    else:
        scanned = _table_scan(task, scene, rng)
    if task.noise == 0:
        cache[key] = scanned
    return scanned


def _table_scan(task, scene, rng):
    """A tabletop scan: one frame in the camera's optical frame (as a robot gets it), or
    ``task.fuse`` frames evenly round the object (or eight) merged in the table's frame, each with
    normals estimated towards its own camera."""
    from fingertip_grasp_ros.core.geometry.cloud import PointCloud
    from fingertip_grasp_ros.core.perception.fusion import fuse_views
    from fingertip_grasp_ros.sim import tabletop

    azimuth, elevation = task.view if task.view is not None else (
        tabletop.DEFAULT_AZIMUTH_DEG, tabletop.DEFAULT_ELEVATION_DEG)
    flying = tabletop.FlyingPixels(task.flying_pixels) if task.flying_pixels else None
    if task.partial and task.fuse == 1:
        frame = scene.view(azimuth, elevation, task.noise, rng, flying)
        if not task.segmented:
            return frame.optical_cloud(), frame.camera_pose
        up = frame.up_optical if task.up == 'truth' else task.up
        cloud = frame.segmented_cloud()
        return (cloud if up is None else replace(cloud, up=up)), frame.camera_pose
    # fused views evenly round the object: two are the first and the one the planner asks for
    # when one view is not enough (the camera turned half way round)
    azimuths = [azimuth + 360.0 * k / (task.fuse if task.partial else 8)
                for k in range(task.fuse if task.partial else 8)]
    views = []
    for view_azimuth in azimuths:
        frame = scene.view(view_azimuth, elevation, task.noise, rng, flying).view.cloud(
            tabletop.TABLE_FRAME)
        views.append(PointCloud(frame.points, viewpoint=frame.viewpoint,
                                frame_id=frame.frame_id))
    return fuse_views(views), (np.eye(3), np.zeros(3))


def up_error_deg(result, to_world) -> float | None:
    """Degrees between the up the plan took and the truth (the true mesh's +z brought into
    the cloud's frame); None without an up."""
    scene = result.scene
    if scene is None or scene.up is None:
        return None
    truth = np.asarray(to_world[0]).T @ np.array([0.0, 0.0, 1.0])
    return float(np.degrees(np.arccos(np.clip(scene.up.direction @ truth, -1.0, 1.0))))
