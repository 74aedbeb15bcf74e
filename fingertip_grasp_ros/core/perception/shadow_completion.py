"""Completion without a mirror plane: the hidden part bounded by the camera's free space.

What one camera sees of an object is its near surface; everything in front of it along the
rays is free space, so the hidden part lies inside the *shadow volume* behind the seen
surface, above the support. The shadow hypothesis fills that volume, bounded:

1. Each seen point's ray is continued behind it to where it meets the support, or a *back
   cap*: the vertical plane across the horizontal view direction at the object's front plus
   its depth bound, the larger of its seen width across the view and its seen depth along it
   (an object is rarely much deeper than it is wide; a box seen at a corner shows both).
2. The ray ends on the cap are the hidden back (normals along the horizontal view direction,
   away from the camera); the rays through the silhouette (seen points whose surface grazes
   the ray) are the hidden sides, filled along the ray every ``fill_spacing`` (normals the
   seen normal's part across the ray); the bottom and the lowest band close it on the
   support as the mirror completion does.

It assumes no symmetry: it is the largest object the view and the depth bound allow, where
the mirror's is a guess of the true one. Grasps are checked under every kept hypothesis
(check (g)): a contact on the hidden side must be on both, within the check's reach, so what
the two disagree about carries no grasp, and contacts on seen surface carry it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fingertip_grasp_ros.core.geometry.cloud import PointCloud
from fingertip_grasp_ros.core.perception.completion import close_on_support
from fingertip_grasp_ros.core.perception.scene import SupportPlane

#: A seen point's surface grazes its ray (a silhouette point) when |normal . ray| is below this.
_GRAZING = 0.35
#: Hidden sides are filled from silhouette points at most this far apart (m).
_SIDE_SPACING = 0.004


@dataclass(frozen=True, eq=False)
class ShadowHypothesis:
    """The hidden part as the shadow volume behind the seen surface, bounded by a back cap.

    Attributes
    ----------
    depth : float
        The depth bound (m) the back cap is placed at, from the object's front.
    score : float
        0: the view never contradicts it (it lies behind what was seen by construction).
    cloud : PointCloud
        Observed and completed points with outward normals and ``observed`` flags.
    kind : str
        'shadow'.
    """

    depth: float
    score: float
    cloud: PointCloud
    kind: str = 'shadow'


def complete_by_shadow(observed: PointCloud, plane: SupportPlane, viewpoint,
                       fill_spacing: float = 0.003) -> ShadowHypothesis | None:
    """The shadow hypothesis of ``observed`` (the object's seen points with outward normals,
    one view from ``viewpoint`` (3,), the cloud's frame) on ``plane`` (see the module
    docstring); None when the view is straight down (no horizontal view direction) or too
    few points are seen."""
    if not observed.has_normals or len(observed) < 10:
        return None
    viewpoint = np.asarray(viewpoint, dtype=float)
    up = plane.normal
    points, normals = observed.points, observed.normals
    rays = points - viewpoint
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    bound = depth_bound(points, rays, up)
    if bound is None:
        return None
    back, front, depth = bound
    cap = front + depth
    ends, on_cap = _ray_ends(points, rays, plane, back, cap)
    sample = ends[_thinned(ends[on_cap], fill_spacing)] if np.any(on_cap) else np.zeros((0, 3))
    sides, side_normals = _silhouette_sides(points, normals, rays, viewpoint, plane, back,
                                            cap)
    new = np.vstack([sample, sides])
    new_normals = np.vstack([np.tile(back, (len(sample), 1)), side_normals])
    closing, closing_normals = close_on_support(np.vstack([points, new]),
                                                np.vstack([normals, new_normals]), plane,
                                                fill_spacing)
    extra = np.vstack([new, closing])
    extra_normals = np.vstack([new_normals, closing_normals])
    cloud = PointCloud(np.vstack([points, extra]), np.vstack([normals, extra_normals]),
                       viewpoint=observed.viewpoint, frame_id=observed.frame_id,
                       view_axis=observed.view_axis,
                       observed=np.r_[np.ones(len(points), bool), np.zeros(len(extra), bool)])
    return ShadowHypothesis(depth, 0.0, cloud)


def depth_bound(points: np.ndarray, rays: np.ndarray, up: np.ndarray):
    """The horizontal view direction over ``points`` (k, 3) seen along the unit ``rays``
    (k, 3) (unit, away from the camera), the points' front along it (m) and the depth bound
    behind the front (m): the larger of their extent across the view and along it. None for
    a view straight down (no horizontal view direction)."""
    mean = rays.mean(axis=0)
    across_view = mean - (mean @ up) * up
    if np.linalg.norm(across_view) < 1e-3:
        return None
    back = across_view / np.linalg.norm(across_view)
    along = points @ back
    depth = max(float(np.ptp(points @ np.cross(up, back))), float(np.ptp(along)))
    return back, float(along.min()), depth


def _thinned(points: np.ndarray, spacing: float) -> np.ndarray:
    """Indices of one of ``points`` (k, 3) per ``spacing`` voxel (however few or close)."""
    keys = np.floor(points / spacing).astype(np.int64)
    return np.unique(keys, axis=0, return_index=True)[1]


def _ray_ends(points, rays, plane: SupportPlane, back, cap: float):
    """Where each ray (from its seen point on) leaves the bounded shadow: on the support or on
    the back cap; the end points (n, 3) and whether each is on the cap (n,)."""
    descent = rays @ plane.normal
    to_support = np.where(descent < -1e-9, -plane.height(points) / np.minimum(descent, -1e-9),
                          np.inf)
    recede = rays @ back
    to_cap = np.where(recede > 1e-9, (cap - points @ back) / np.maximum(recede, 1e-9), np.inf)
    to_cap = np.maximum(to_cap, 0.0)
    length = np.minimum(to_support, to_cap)
    length = np.where(np.isfinite(length), length, 0.0)
    return points + length[:, None] * rays, (to_cap <= to_support) & np.isfinite(to_cap)


def _silhouette_sides(points, normals, rays, viewpoint, plane: SupportPlane, back,
                      cap: float):
    """The shadow's sides: silhouette points' rays filled from the point to their end every
    ``_SIDE_SPACING``, with the seen normal's part across the ray (outward)."""
    grazing = np.abs(np.einsum('ij,ij->i', normals, rays)) < _GRAZING
    if not np.any(grazing):
        return np.zeros((0, 3)), np.zeros((0, 3))
    keep = np.flatnonzero(grazing)[_thinned(points[grazing], _SIDE_SPACING)]
    edge = PointCloud(points[keep], normals[keep]) if len(keep) >= 2 and np.ptp(
        points[keep], axis=0).max() >= 0.01 else None
    if edge is None:
        return np.zeros((0, 3)), np.zeros((0, 3))
    edge_rays = edge.points - viewpoint
    edge_rays /= np.linalg.norm(edge_rays, axis=1, keepdims=True)
    ends, _ = _ray_ends(edge.points, edge_rays, plane, back, cap)
    lengths = np.linalg.norm(ends - edge.points, axis=1)
    steps = np.arange(_SIDE_SPACING, max(float(lengths.max()), 0.0) + 1e-9, _SIDE_SPACING)
    if len(steps) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3))
    filled = edge.points[None] + steps[:, None, None] * edge_rays[None]
    inside = steps[:, None] < lengths[None]
    across = edge.normals - np.einsum('ij,ij->i', edge.normals, edge_rays)[:, None] * edge_rays
    length = np.linalg.norm(across, axis=1, keepdims=True)
    across = np.where(length > 1e-6, across / np.maximum(length, 1e-6), edge.normals)
    return filled[inside], np.broadcast_to(across[None], filled.shape)[inside]
