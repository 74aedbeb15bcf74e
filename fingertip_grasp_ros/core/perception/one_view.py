"""Completing one view: which completion runs on a cloud, on what evidence, or why none does.

A single view is completed when it has a viewpoint (the sensor's origin) and a support: a
seen table, or one inferred under a segmented object
(:mod:`~fingertip_grasp_ros.core.perception.support`). The evidence a hypothesis is scored
against is what the camera saw (:class:`~fingertip_grasp_ros.core.perception.completion.
VisibilityMap`). A segmented view lost the table around the object; it is put back as the
camera would have seen it: the support's points around the object that the object does not
hide. When completion does not run, the result says why and how to have it.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from fingertip_grasp_ros.core.geometry.cloud import PointCloud
from fingertip_grasp_ros.core.geometry.pixel_grid import around_window
from fingertip_grasp_ros.core.perception.completion import (
    Completion, CompletionConfig, VisibilityMap, complete_by_symmetry)
from fingertip_grasp_ros.core.perception.scene import Scene
from fingertip_grasp_ros.core.perception.shadow_completion import complete_by_shadow
from fingertip_grasp_ros.core.perception.support import support_points

#: Spacing (m) of the support put back around a segmented object for the visibility map.
_SUPPORT_SPACING = 0.004
#: A mirror plane this consistent with the view (its share of contradicting mirrored points
#: below this) is trusted alone; otherwise the shadow hypothesis is kept beside it, and a
#: grasp must hold under both. Kept beside every mirror completion, it took Stable on
#: segmented views of five built-ins from 95 % to 25 % (docs/results.md): the two disagree
#: on most of the hidden side, where the mirror's is the better guess.
_MIRROR_TRUSTED = 0.2


def view_evidence(cloud: PointCloud, scene: Scene, around: np.ndarray,
                  tolerance: float) -> VisibilityMap:
    """What the camera of ``cloud`` saw around ``around`` (k, 3): the cloud itself, and for a
    support the cloud does not show, that support where the seen points do not hide it."""
    seen = VisibilityMap(cloud.points, cloud.viewpoint, cloud.view_axis, around=around)
    if scene.plane is None or not scene.plane.inferred:
        return seen
    table = support_points(scene.plane, around, _SUPPORT_SPACING)
    table = table[seen.contradicts(table, tolerance)]  # in front of, or beside, the object
    return seen.with_points(table)


def skipped_because(cloud: PointCloud, working: PointCloud, scene: Scene,
                    config: CompletionConfig) -> str:
    """Why ``working`` (the target of ``cloud``) is not completed, with how to have it; ''
    when it can be."""
    if config.completion == 'none':
        return 'completion "none" was asked for'
    if cloud.viewpoint is None:
        return ('the cloud has no viewpoint (a merged scan); for one view, give where the '
                'sensor was (--viewpoint X,Y,Z, or viewpoint= in the API)')
    if scene.plane is None:
        return scene.support_note or 'no support plane'
    if not working.has_normals:
        return 'the points have no normals'
    return ''


def complete_view(cloud: PointCloud, working: PointCloud, scene: Scene,
                  config: CompletionConfig = CompletionConfig(), stride: int = 1) -> Completion:
    """The target ``working`` (with normals, from ``cloud``) completed, or as it is with the
    reason (see the module docstring).

    When ``cloud`` and ``working`` keep their pixels (an organised view), the evidence is the
    part of the view around the target, on every ``stride``-th row and column
    (:func:`~fingertip_grasp_ros.core.geometry.pixel_grid.around_window`): the same map as
    the whole frame's at stride 1, and no more work on a finer camera."""
    reason = skipped_because(cloud, working, scene, config)
    if reason:
        return Completion(working, 'none', note=reason)
    visibility = view_evidence(around_window(cloud, working, stride), scene, working.points,
                               config.visibility_tolerance)
    mirror = complete_by_symmetry(working, scene.plane, visibility, config)
    shadow = complete_by_shadow(working, scene.plane, cloud.viewpoint, config.fill_spacing)
    if shadow is None:
        return mirror
    if mirror.method == 'none':
        return Completion(shadow.cloud, 'shadow', [shadow])
    if mirror.hypotheses[0].score < _MIRROR_TRUSTED:
        return mirror
    return replace(mirror, hypotheses=[*mirror.hypotheses, shadow])
