"""The once-per-cloud work of a plan: scene, normals, completion, fingertip space, hierarchy and
collision surface (:func:`prepare_cloud`), and the key the planner caches it under.

The collision surface needs only the completed object, and only realisation needs it: with
``parallel_stages`` 'parallel' it is built on the second core (:mod:`~fingertip_grasp_ros.core.
second_core`) from the moment the completion is known, while this thread goes on with the
fingertip space, the hierarchy and the first search; :attr:`PreparedCloud.surface` waits for
it where it is first read.

The work reads nothing but the cloud and its :class:`PreparationSettings` (the stage configs
it needs), and the key is made of exactly these (:func:`preparation_key`): a change of any
setting the work depends on makes a new key, with no list of fields to keep.
"""
from __future__ import annotations

import hashlib
import time
from contextlib import contextmanager
from dataclasses import dataclass, fields, replace
from typing import NamedTuple

import numpy as np

from fingertip_grasp_ros.core.geometry.cloud import (
    MAX_OBJECT_EXTENT, MIN_OBJECT_EXTENT, PointCloud, estimate_normals, voxel_downsample)
from fingertip_grasp_ros.core.geometry.depth_image import (
    CleanedDepth, DepthCleanupConfig, clean_depth)
from fingertip_grasp_ros.core.geometry.pixel_grid import (
    frame_stride, grid_stride, thin_frame, thin_on_grid)
from fingertip_grasp_ros.core.geometry.surface import reconstruct_surface
from fingertip_grasp_ros.core.grasp.surface_normals import SurfaceNormals
from fingertip_grasp_ros.core.perception.completion import Completion, CompletionConfig
from fingertip_grasp_ros.core.perception.neighbour_shadow import (
    Boundary, neighbour_shadows, shadow_boundary)
from fingertip_grasp_ros.core.perception.one_view import complete_view
from fingertip_grasp_ros.core.perception.scene import Scene, SceneConfig
from fingertip_grasp_ros.core.perception.support import prepare_supported_scene
from fingertip_grasp_ros.core.perception.target import ObjectTarget
from fingertip_grasp_ros.core.planner_config import PreparationConfig
from fingertip_grasp_ros.core.second_core import Pending
from fingertip_grasp_ros.core.space.fingertip_space import (
    FingertipSpaceConfig, build_fingertip_space)
from fingertip_grasp_ros.core.space.hierarchy import HierarchyConfig, build_hierarchy

#: Clouds denser than this (metres) are thinned before normals, surface and clearance.
WORKING_VOXEL = 0.002
#: Half the width of the Barrett's distal link (m): how far its edge reaches from a pad.
PAD_HALF_WIDTH = 0.0115


@dataclass(frozen=True, eq=False)
class PreparedCloud:
    """The per-cloud work the planner caches.

    Attributes
    ----------
    key : str
        :func:`preparation_key` of the cloud and settings it was made from.
    scene : Scene
    cloud : PointCloud or None
        The target, thinned to :data:`WORKING_VOXEL`, with normals, completed (None when the
        scene has no target).
    hierarchy : FingertipHierarchy or None
        None when the cloud has no fingertip units.
    surface_job : Pending or None
        The collision surface of the target and its obstacles, made or being made (None
        below 3 units); :attr:`surface` is its value.
    obstacle_points : ndarray, shape (P, 3)
        The same, thinned to ``obstacle_voxel``, for the palm clearance.
    surface_normals : SurfaceNormals or None
    times : dict of str to float
        Seconds of each stage that ran.
    completion : Completion or None
    depth : CleanedDepth or None
        What the depth clean-up measured and did.
    """

    key: str
    scene: Scene
    cloud: PointCloud | None
    hierarchy: object
    surface_job: Pending | None
    obstacle_points: np.ndarray
    surface_normals: SurfaceNormals | None
    times: dict
    completion: Completion | None = None
    depth: CleanedDepth | None = None

    @property
    def surface(self):
        """The collision surface (TriangleMesh or None), waiting for the second core if it
        is still at it.

        Raises
        ------
        ValueError
            When no surface could be made of the object.
        """
        return None if self.surface_job is None else self.surface_job.result()


class PreparationSettings(NamedTuple):
    """Every setting the once-per-cloud work reads (and so its cache key)."""

    preparation: PreparationConfig
    depth: DepthCleanupConfig
    scene: SceneConfig
    completion: CompletionConfig
    fingertip_space: FingertipSpaceConfig
    hierarchy: HierarchyConfig
    target: ObjectTarget | None = None

    @classmethod
    def of(cls, config, target: ObjectTarget | None = None) -> PreparationSettings:
        """The settings of a :class:`~fingertip_grasp_ros.core.planner_config.PlannerConfig`,
        for the object ``target`` names (the scene's rule chooses without one)."""
        return cls(config.stage(PreparationConfig), config.stage(DepthCleanupConfig),
                   config.stage(SceneConfig),
                   config.stage(CompletionConfig), config.stage(FingertipSpaceConfig),
                   config.stage(HierarchyConfig), target)


def cloud_digest(cloud: PointCloud) -> str:
    """A hex digest of everything ``cloud`` holds: points, normals, viewpoint, up, view axis,
    pixels, observed mask and frame."""
    digest = hashlib.sha1()
    for item in fields(PointCloud):
        value = getattr(cloud, item.name)
        if isinstance(value, np.ndarray):
            digest.update(f'{item.name}{value.dtype}{value.shape}'.encode())
            digest.update(np.ascontiguousarray(value).tobytes())
        else:
            digest.update(f'{item.name}={value!r}'.encode())
    return digest.hexdigest()


def preparation_key(digest: str, settings: PreparationSettings) -> str:
    """The cache key of the work on the cloud of :func:`cloud_digest` ``digest`` with
    ``settings``."""
    return digest + hashlib.sha1(repr(settings).encode()).hexdigest()


@contextmanager
def timed(times: dict, stage: str, announce=None):
    """Add the seconds the block takes to ``times[stage]``; call ``announce(stage)`` first
    when given (a plan's progress callback)."""
    if announce is not None:
        announce(stage)
    start = time.perf_counter()
    try:
        yield
    finally:
        times[stage] = times.get(stage, 0.0) + time.perf_counter() - start


def prepare_cloud(cloud: PointCloud, settings: PreparationSettings, key: str,
                  announce=None) -> PreparedCloud:
    """Scene, normals, completion, fingertip space, hierarchy and collision surface of
    ``cloud``; ``announce(stage)``, when given, is called as each stage starts.

    Raises
    ------
    ValueError
        When the object is too large for the hand, or no surface can be made of it.
    """
    config = settings.preparation
    times = {}
    target = settings.target
    with timed(times, 'depth', announce):
        # A camera finer than the checks need is taken on a coarser pixel grid before
        # anything reads its frame, which then costs what a 640 x 480 one does (stride 1
        # there: the frame as it came).
        step = frame_stride(cloud)
        if step > 1:
            target = None if target is None else target.on_grid(step, cloud.image_shape[1])
            cloud = thin_frame(cloud, step)
        depth = clean_depth(cloud, settings.depth)
        cloud = depth.cloud
    with timed(times, 'scene', announce):
        scene = prepare_supported_scene(cloud, settings.scene, target)
    if scene.target is None:
        return PreparedCloud(key, scene, None, None, None, np.zeros((0, 3)), None, times,
                             depth=depth)
    extent = float(np.max(scene.target.extent))
    if extent > MAX_OBJECT_EXTENT:
        raise ValueError(f'the object is {extent:.3g} m across, more than '
                         f'{MAX_OBJECT_EXTENT:g} m: not one a Barrett hand grasps (are the '
                         'units metres?)')
    with timed(times, 'normals', announce):
        # A camera finer than the working voxel needs is thinned on its pixel grid first, so
        # that the object's point count (and all the work on it) stays what a 640 x 480 view
        # gives: stride 1 there, the view unchanged.
        stride = grid_stride(scene.target)
        working = voxel_downsample(thin_on_grid(scene.target, stride), WORKING_VOXEL)
        if not working.has_normals:
            working = estimate_normals(working, radius=config.fingertip_radius / 2)
    with timed(times, 'completion', announce):
        completion = complete_view(cloud, working, scene, settings.completion, stride)
        working = completion.cloud
    with timed(times, 'surface'):
        # The hand avoids the objects next to the target too: one collision surface of both.
        collision = _with_obstacles(working, scene, config.fingertip_radius)
        surface_args = (reconstruct_surface, collision, config.surface_spacing,
                        config.surface_decimation)
        beside = Pending.beside(*surface_args) if config.parallel_stages == 'parallel' else None
    with timed(times, 'fingertip_space', announce):
        space = build_fingertip_space(working, config.fingertip_radius,
                                      settings.fingertip_space)
        if scene.plane is not None:
            # A pad lower than its distal link's half width (plus the margin) above the table
            # puts the link in the table, whichever way the finger turns.
            high = scene.plane.height(space.positions) >= config.table_margin + PAD_HALF_WIDTH
            space = replace(space, positions=space.positions[high],
                            normals=space.normals[high], observed=space.observed[high])
    with timed(times, 'hierarchy', announce):
        hierarchy = build_hierarchy(space, settings.hierarchy) if len(space) else None
    with timed(times, 'surface', announce):  # beside: this thread's part only
        surface = None
        if len(space) >= 3:
            surface = beside if beside is not None else Pending.now(*surface_args)
        elif beside is not None:
            beside.cancel()
    obstacles = voxel_downsample(collision, config.obstacle_voxel).points
    return PreparedCloud(key, scene, working, hierarchy, surface, obstacles,
                         SurfaceNormals(working.points, working.normals), times, completion,
                         depth)


def _with_obstacles(working: PointCloud, scene: Scene, radius: float) -> PointCloud:
    """``working`` (the target, with normals) and the scene's obstacles, in one cloud for the
    collision surface: each neighbour's seen points and the boundary of the space behind them
    (:mod:`~fingertip_grasp_ros.core.perception.neighbour_shadow`) when the scene has a seen
    table, a viewpoint and the neighbours told apart; their seen points alone otherwise
    (normals estimated towards the same viewpoint)."""
    obstacles = scene.obstacles
    if len(obstacles) < 3 or float(np.max(np.ptp(obstacles, axis=0))) < MIN_OBJECT_EXTENT:
        return working  # no neighbour, or a sliver of one: nothing to reconstruct
    if (scene.plane is not None and not scene.plane.inferred and working.viewpoint is not None
            and scene.obstacle_labels is not None):
        others = shadow_boundary(neighbour_shadows(obstacles, scene.obstacle_labels,
                                                   scene.plane, working.viewpoint, radius / 2,
                                                   WORKING_VOXEL))
    else:
        seen = estimate_normals(voxel_downsample(
            PointCloud(obstacles, viewpoint=working.viewpoint, frame_id=working.frame_id),
            WORKING_VOXEL), radius=radius / 2)
        others = Boundary(seen.points, seen.normals)
    return PointCloud(np.vstack([working.points, others.points]),
                      np.vstack([working.normals, others.normals]),
                      viewpoint=working.viewpoint, frame_id=working.frame_id)
