"""Where each cloud was seen from, and several clouds made one: viewpoints from TF or the
node's parameters, clouds moved into another frame, views fused.

A cloud without normals needs its sensor's origin (the viewpoint) to orient the normals the
planner estimates: an optical frame is the sensor itself; a cloud in another frame takes the
origin of ``sensor_frame`` from TF at the cloud's stamp, else the ``viewpoint`` parameter;
with neither it is refused. Fusion merges the newest clouds that share a fixed (non-optical)
frame, or that TF brings into ``target_frame`` at their stamps
(:func:`~fingertip_grasp_ros.core.perception.fusion.fuse_views`).
"""
from __future__ import annotations

import math
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from fingertip_grasp_ros.core.geometry.cloud import PointCloud
from fingertip_grasp_ros.core.perception.fusion import fuse_views
from fingertip_grasp_ros.core.geometry.transform_buffer import TransformError
from fingertip_grasp_ros.ros.plan_jobs import CLOUD_REFUSED, NO_TRANSFORM, Refusal
from fingertip_grasp_ros.ros.pointcloud2 import is_optical_frame
from fingertip_grasp_ros.ros.stamps import stamp_text


def needs_viewpoint(cloud: PointCloud) -> bool:
    """Whether the cloud's normals still need a viewpoint to be oriented."""
    return not cloud.has_normals and cloud.viewpoint is None


def viewpoint_configured(settings: dict) -> bool:
    return bool(settings['sensor_frame']) or all(math.isfinite(v)
                                                 for v in settings['viewpoint'])


def no_viewpoint_text(frame: str) -> str:
    return (f"the cloud is in '{frame}', which is not a camera's optical frame ('..._optical' "
            "or '..._optical_frame'), and has no normals, so its normals cannot be turned "
            "out of the object: set the parameter sensor_frame to the camera's frame (its "
            "origin then comes from /tf at the cloud's stamp), or viewpoint to the camera's "
            f"position in '{frame}', or publish the cloud in the camera's optical frame or "
            "with normal_x/normal_y/normal_z fields")


def oriented_cloud(cloud: PointCloud, stamp_ns: int, settings: dict, lookup) -> PointCloud:
    """``cloud`` with the viewpoint its normals need (unchanged when it has one or normals).

    ``lookup(target, source, stamp_ns)`` returns a RigidTransform or raises TransformError.

    Raises
    ------
    Refusal
        NO_TRANSFORM when ``sensor_frame`` is set but TF cannot place it at the stamp (and no
        ``viewpoint`` is set); CLOUD_REFUSED when neither is set.
    """
    if not needs_viewpoint(cloud):
        return cloud
    sensor, problem = settings['sensor_frame'], None
    if sensor:
        try:
            pose = lookup(cloud.frame_id, sensor, stamp_ns)
            axis = pose.rotation[:, 2] if is_optical_frame(sensor) else cloud.view_axis
            return replace(cloud, viewpoint=pose.translation, view_axis=axis)
        except TransformError as error:
            problem = error
    if all(math.isfinite(v) for v in settings['viewpoint']):
        return replace(cloud, viewpoint=np.array(settings['viewpoint'], dtype=float))
    if problem is not None:
        raise Refusal(NO_TRANSFORM, f"no viewpoint: sensor_frame '{sensor}' cannot be placed "
                                    f"in '{cloud.frame_id}' at the cloud's stamp ({problem}), "
                                    'and the viewpoint parameter is not set')
    raise Refusal(CLOUD_REFUSED, no_viewpoint_text(cloud.frame_id))


class CloudToPlan(NamedTuple):
    """The one cloud a plan is made on, how many views it holds and what was left out."""

    cloud: PointCloud
    views: int
    note: str


def cloud_to_plan(items, settings: dict, lookup) -> CloudToPlan:
    """The cloud to plan on for ``items`` (CloudItems with clouds, newest first): the newest
    alone, or the fusion of those that can join it; and a note of what was fused or left out.

    ``settings`` holds ``sensor_frame``, ``viewpoint``, ``target_frame`` and optionally
    ``up_frame`` (the node's parameters: the planned cloud's ``up`` is that frame's +z, from TF
    at the newest cloud's stamp; a frame TF cannot place is said in the note and up is left
    to be estimated); ``lookup(target, source, stamp_ns)`` returns a RigidTransform or raises
    TransformError.

    Raises
    ------
    Refusal
        When the newest cloud cannot be planned on (no viewpoint, or no transform into
        ``target_frame`` while fusing).
    """
    planned = _fused(items, settings, lookup)
    up_frame = settings.get('up_frame', '')
    if not up_frame or planned.cloud.up is not None:
        return planned
    try:
        pose = lookup(planned.cloud.frame_id, up_frame, items[0].stamp_ns)
    except TransformError as error:
        return planned._replace(note=planned.note + f"; up_frame '{up_frame}' cannot be "
                                                    f'placed ({error}): up not given')
    return planned._replace(cloud=replace(planned.cloud, up=pose.rotation[:, 2]))


def _fused(items, settings: dict, lookup) -> CloudToPlan:
    """:func:`cloud_to_plan` before up is given."""
    newest = items[0]
    oriented = [oriented_cloud(newest.cloud, newest.stamp_ns, settings, lookup)]
    if len(items) == 1:
        return CloudToPlan(oriented[0], 1, '')
    left_out = []
    for item in items[1:]:
        try:
            oriented.append(oriented_cloud(item.cloud, item.stamp_ns, settings, lookup))
        except Refusal as refusal:
            oriented.append(None)
            left_out.append(f'{_when(item)}: {refusal.message}')
    target = settings['target_frame']
    frame = newest.cloud.frame_id
    common = target or frame
    if is_optical_frame(common):
        common = None  # a camera's optical frame moves with it: no fixed frame to fuse in
    views = []
    for item, cloud in zip(items, oriented):
        if cloud is None:
            continue
        if cloud.frame_id == common:
            views.append(cloud)
        elif common is not None and target:
            try:
                moved = lookup(target, cloud.frame_id, item.stamp_ns)
                views.append(cloud.transformed(moved.rotation, moved.translation,
                                               frame_id=target))
            except TransformError as error:
                if item is newest:
                    raise Refusal(NO_TRANSFORM, f"cannot fuse in target_frame '{target}': "
                                                f'{error}') from None
                left_out.append(f'{_when(item)}: {error}')
        elif common is None:
            if item is not newest:
                left_out.append(f"{_when(item)}: clouds in an optical frame are fused only "
                                'in a fixed target_frame, and none is set')
        else:
            left_out.append(f"{_when(item)}: in '{cloud.frame_id}', not '{common}'")
    if common is None or len(views) == 1:
        note = f'1 of {len(items)} views planned on'
        cloud = oriented[0] if common is None else views[0]
    else:
        cloud = fuse_views(views)
        note = f"{len(views)} of {len(items)} views fused in '{common}'"
    return CloudToPlan(cloud, 1 if common is None else len(views),
                       note + ''.join(f'; left out {text}' for text in left_out))


def _when(item) -> str:
    return f'the view of {stamp_text(item.header.stamp)}'
