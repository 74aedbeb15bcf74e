"""A request's options, and the node's default approach constraint, moved into the frame of
the cloud a plan is made on: the planner's target, approach constraint and up.

Every framed value (:class:`~fingertip_grasp_ros.ros.plan_options.FramedVector`, the palm
box) is moved by TF at the cloud's stamp; an empty frame is the cloud's own. Each part of the
approach constraint the request does not give is the node's (``approach_frame``,
``approach_direction``, ``approach_half_angle``, ``palm_box_frame``, ``palm_box_min``,
``palm_box_max``). No ROS types here.
"""
from __future__ import annotations

import math
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from fingertip_grasp_ros.core.geometry.cloud import PointCloud
from fingertip_grasp_ros.core.geometry.transform_buffer import RigidTransform, TransformError
from fingertip_grasp_ros.core.hand.approach import ApproachConstraint
from fingertip_grasp_ros.core.perception.target import ObjectTarget
from fingertip_grasp_ros.ros.plan_jobs import BAD_REQUEST, NO_TRANSFORM, Refusal
from fingertip_grasp_ros.ros.plan_options import FramedVector, PlanOptions


class PlanInputs(NamedTuple):
    """What the planner is given for one plan, all in ``cloud``'s frame."""

    cloud: PointCloud                  # with the request's up, when it gave one
    target: ObjectTarget | None
    approach: ApproachConstraint | None
    note: str                          # the constraint and its source, for the answer


def _given(values) -> bool:
    return all(math.isfinite(v) for v in values)


def default_approach(settings: dict) -> tuple:
    """The node's default cone and box: ``(FramedVector or None, half angle, box or None)``."""
    direction = settings.get('approach_direction', (math.nan,) * 3)
    cone = FramedVector(settings.get('approach_frame', ''), tuple(direction)) \
        if _given(direction) else None
    low = settings.get('palm_box_min', (math.nan,) * 3)
    high = settings.get('palm_box_max', (math.nan,) * 3)
    box = (settings.get('palm_box_frame', ''), tuple(low), tuple(high)) \
        if _given(low) and _given(high) else None
    return cone, float(settings.get('approach_half_angle', 180.0)), box


def approach_settings_problem(settings: dict) -> str:
    """Why the node's default approach parameters cannot make a constraint ('' when they
    can): a zero direction, or a palm box with one corner only or a corner not below the
    other."""
    direction = settings.get('approach_direction', (math.nan,) * 3)
    if _given(direction) and not any(direction):
        return 'approach_direction must not be (0, 0, 0); NaN for none'
    low = settings.get('palm_box_min', (math.nan,) * 3)
    high = settings.get('palm_box_max', (math.nan,) * 3)
    if _given(low) != _given(high):
        return 'palm_box_min and palm_box_max are both set or both NaN'
    if _given(low) and not all(a < b for a, b in zip(low, high)):
        return f'palm_box_min must be below palm_box_max in every coordinate, got {low}, {high}'
    return ''


def options_in_cloud(options: PlanOptions, settings: dict, cloud: PointCloud, stamp_ns: int,
                     lookup) -> PlanInputs:
    """The planner's inputs for ``options`` on ``cloud``.

    ``lookup(target, source, stamp_ns)`` returns a RigidTransform or raises TransformError.

    Raises
    ------
    Refusal
        NO_TRANSFORM when TF cannot bring a frame of the request (or of the default
        constraint) to the cloud's at ``stamp_ns``; BAD_REQUEST for an image region on a
        cloud without pixels (unorganised, or fused), or a value the planner refuses.
    """
    try:
        return _inputs(options, settings, cloud, stamp_ns, lookup)
    except ValueError as error:  # a target or constraint the planner's own checks refuse
        raise Refusal(BAD_REQUEST, f'bad request: {error}') from None


def _inputs(options: PlanOptions, settings: dict, cloud: PointCloud, stamp_ns: int,
            lookup) -> PlanInputs:
    def moved(frame: str, what: str) -> RigidTransform:
        if not frame or frame == cloud.frame_id:
            return RigidTransform.identity()
        try:
            return lookup(cloud.frame_id, frame, stamp_ns)
        except TransformError as error:
            raise Refusal(NO_TRANSFORM, f"no transform from '{frame}' ({what}) to the cloud's "
                                        f"frame '{cloud.frame_id}': {error}") from None
    if options.up is not None:
        up = moved(options.up.frame, "the request's up").rotation @ np.asarray(options.up.xyz)
        length = float(np.linalg.norm(up))
        if not length > 1e-9:  # a vector too short to have a direction (or NaN)
            raise Refusal(BAD_REQUEST, f"the request's up {tuple(options.up.xyz)} is too short "
                                       f'to give a direction')
        cloud = replace(cloud, up=up / length)
    target = None
    if options.target_point is not None:
        point = options.target_point
        target = ObjectTarget(point=moved(point.frame, "the request's target_point").apply(
            np.asarray(point.xyz)))
    elif options.target_roi is not None:
        if cloud.pixels is None:
            raise Refusal(BAD_REQUEST, 'target_roi needs an organised cloud (height > 1), '
                                       'planned alone (fused views have no pixels)')
        target = ObjectTarget(roi=options.target_roi)
    elif options.target_indices is not None:
        target = ObjectTarget(indices=options.target_indices)
    cone, half_angle, box = default_approach(settings)
    sources = ['the node\'s approach_direction', 'the node\'s palm box']
    if options.approach is not None:
        cone, half_angle = options.approach, options.half_angle
        sources[0] = 'the request\'s approach_direction'
    if options.palm_box is not None:
        box, sources[1] = options.palm_box, 'the request\'s palm box'
    parts, notes = {}, []
    if cone is not None and half_angle < 180.0:
        direction = moved(cone.frame, sources[0]).rotation @ np.asarray(cone.xyz)
        parts.update(direction=tuple(direction), half_angle=half_angle)
        notes.append(f'{sources[0]} {cone.describe()}, {half_angle:g} degrees')
    if box is not None:
        frame, low, high = box
        pose = moved(frame, sources[1])
        parts.update(palm_min=low, palm_max=high, box_rotation=tuple(map(tuple, pose.rotation)),
                     box_origin=tuple(pose.translation))
        where = f"'{frame}'" if frame else "the cloud's frame"
        notes.append(f'{sources[1]} {low} to {high} m in {where}')
    approach = ApproachConstraint(**parts) if parts else None
    said = [f"up: the request's {options.up.describe()}"] if options.up is not None else []
    if notes:
        said.append('approach constrained by ' + ' and '.join(notes))
    return PlanInputs(cloud, target, approach, '; '.join(said))
