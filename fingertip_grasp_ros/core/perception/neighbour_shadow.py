"""The objects beside the target as obstacles: their seen surface and the space behind it.

One camera sees the near side of each object standing next to the target. Its far side is
not in the frame, but it is not free space either: the object fills the space behind its seen
surface along the camera's rays, down to the support. A hand that avoids only the seen points
puts its knuckles, or closes a finger, into the neighbour's unseen half. So each neighbour
(the scene's other objects, :attr:`~fingertip_grasp_ros.core.perception.scene.Scene.obstacles`
grouped by ``obstacle_labels``) becomes its *shadow volume*: the rays through its seen points
continued behind them to the support, or to a back cap at the neighbour's own depth bound
(the larger of its seen width across the view and its seen depth along it, at most
:data:`MAX_DEPTH`), the same bounded shadow
:func:`~fingertip_grasp_ros.core.perception.shadow_completion.complete_by_shadow` takes as the
target's largest hypothesis. Its boundary (the seen points, the back cap, the sides along the
silhouette's rays and the bottom on the support, with outward normals) goes into the collision
surface and the palm's obstacle points, so the pre-shape and the closing fingers keep off it:
a finger that closes onto it stops on it, off the target, and realisation refuses that grasp.

A neighbour seen from straight above, by fewer than :data:`MIN_POINTS` points, or less than
a centimetre across (a sliver at the image's edge, or of one mostly behind the target) keeps
its seen points only, with normals towards the camera.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.spatial import cKDTree

from fingertip_grasp_ros.core.geometry.cloud import (
    MIN_OBJECT_EXTENT, PointCloud, estimate_normals, voxel_downsample)
from fingertip_grasp_ros.core.perception.scene import SupportPlane
from fingertip_grasp_ros.core.perception.shadow_completion import (
    complete_by_shadow, depth_bound)

#: The deepest (m) a neighbour's shadow is taken to reach behind its front: the largest object
#: a Barrett hand grasps is about as deep.
MAX_DEPTH = 0.2
#: Fewer seen points than this make no shadow (noise, or a sliver at the image's edge).
MIN_POINTS = 10


class Boundary(NamedTuple):
    """Points on a volume's boundary and their outward normals, the cloud's frame.

    Attributes
    ----------
    points : ndarray, shape (b, 3)
    normals : ndarray, shape (b, 3)
        Unit, outward.
    """

    points: np.ndarray
    normals: np.ndarray


@dataclass(frozen=True, eq=False)
class NeighbourShadow:
    """One neighbour's seen points and the bounded shadow volume behind them.

    Attributes
    ----------
    seen : ndarray, shape (k, 3)
        Its seen points (thinned), the cloud's frame.
    viewpoint : ndarray, shape (3,)
        The camera's origin, the cloud's frame.
    plane : SupportPlane
    back : ndarray, shape (3,) or None
        The horizontal view direction (unit, away from the camera); None for a view straight
        down, whose shadow is not bounded here.
    cap : float
        The back cap: points with ``x . back`` above it (m) are behind the neighbour.
    boundary : Boundary
        The volume's boundary with outward normals: seen points first, then the inferred
        back, sides and bottom.
    """

    seen: np.ndarray
    viewpoint: np.ndarray
    plane: SupportPlane
    back: np.ndarray | None
    cap: float
    boundary: Boundary

    def contains(self, points, tolerance: float = 0.002) -> np.ndarray:
        """Whether each of ``points`` (n, 3, the cloud's frame) lies in the shadow volume:
        on the ray of a seen point (within ``tolerance`` metres across it, at the seen
        point's range), behind that point, above the support and before the back cap (each
        within ``tolerance``); shape (n,) of bool."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        inside = np.zeros(len(points), dtype=bool)
        if self.back is None or len(points) == 0:
            return inside
        seen_range = np.linalg.norm(self.seen - self.viewpoint, axis=1)
        seen_rays = (self.seen - self.viewpoint) / seen_range[:, None]
        offset = points - self.viewpoint
        ranges = np.linalg.norm(offset, axis=1)
        rays = offset / np.maximum(ranges, 1e-12)[:, None]
        candidates = ((self.plane.height(points) >= -tolerance)
                      & (points @ self.back <= self.cap + tolerance))
        # angle within tolerance at the nearest seen range: a chord on the unit sphere
        reach = tolerance / max(float(seen_range.min()), 1e-6)
        tested = np.flatnonzero(candidates)
        nearby = cKDTree(seen_rays).query_ball_point(rays[tested], reach)
        for k, near in zip(tested, nearby):
            inside[k] = bool(near) and bool(np.any(seen_range[near] <= ranges[k] + tolerance))
        return inside


def neighbour_shadows(points, labels, plane: SupportPlane, viewpoint, normal_radius: float,
                      spacing: float = 0.002, fill_spacing: float = 0.003
                      ) -> list[NeighbourShadow]:
    """The shadow volume of each neighbour (see the module docstring).

    Parameters
    ----------
    points : array-like, shape (m, 3)
        The neighbours' seen points, the cloud's frame.
    labels : array-like of int, shape (m,)
        Which neighbour each point is of (any integers: one shadow per distinct value).
    plane : SupportPlane
        The support they stand on, the same frame.
    viewpoint : array-like, shape (3,)
        The camera's origin, the same frame.
    normal_radius : float
        Radius (m) of the seen points' normal estimation.
    spacing : float
        The seen points are thinned to this voxel (m) first.
    fill_spacing : float
        Spacing (m) of the inferred boundary points.

    Returns
    -------
    list of NeighbourShadow
        One per neighbour.

    Raises
    ------
    ValueError
        When ``points`` is not (m, 3), ``labels`` not (m,) or ``viewpoint`` not (3,).
    """
    points = np.asarray(points, dtype=float)
    labels = np.asarray(labels)
    viewpoint = np.asarray(viewpoint, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f'neighbour points must be (m, 3), got shape {points.shape}')
    if labels.shape != (len(points),):
        raise ValueError(f'neighbour labels must be ({len(points)},), got shape '
                         f'{labels.shape}')
    if viewpoint.shape != (3,):
        raise ValueError(f'the viewpoint must be (3,), got shape {viewpoint.shape}')
    shadows = []
    for label in np.unique(labels):
        own = points[labels == label]
        if len(own) < MIN_POINTS or float(np.max(np.ptp(own, axis=0))) < MIN_OBJECT_EXTENT:
            towards_camera = viewpoint - own
            towards_camera /= np.linalg.norm(towards_camera, axis=1, keepdims=True)
            shadows.append(NeighbourShadow(own, viewpoint, plane, None, np.inf,
                                           Boundary(own, towards_camera)))
            continue
        seen = voxel_downsample(PointCloud(own, viewpoint=viewpoint), spacing)
        seen = estimate_normals(seen, radius=normal_radius)
        shadows.append(_shadow(seen, plane, viewpoint, fill_spacing))
    return shadows


def _shadow(seen: PointCloud, plane: SupportPlane, viewpoint: np.ndarray,
            fill_spacing: float) -> NeighbourShadow:
    """The shadow of one neighbour's seen points (with normals towards the camera)."""
    back, cap = _back_cap(seen.points, plane, viewpoint)
    hypothesis = None
    if back is not None:
        hypothesis = complete_by_shadow(seen, plane, viewpoint, fill_spacing)
    if hypothesis is None:
        return NeighbourShadow(seen.points, viewpoint, plane, None, np.inf,
                               Boundary(seen.points, seen.normals))
    filled = hypothesis.cloud
    # the shadow's own bound may reach farther than any graspable object is deep
    keep = filled.points @ back <= cap + 1e-9
    return NeighbourShadow(seen.points, viewpoint, plane, back, cap,
                           Boundary(filled.points[keep], filled.normals[keep]))


def _back_cap(points: np.ndarray, plane: SupportPlane, viewpoint: np.ndarray):
    """The horizontal view direction (unit, away from the camera) over ``points`` (k, 3) and
    the back cap along it (the front plus the depth bound, at most :data:`MAX_DEPTH`), as the
    shadow completion places it; (None, inf) for a view straight down."""
    rays = points - viewpoint
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    bound = depth_bound(points, rays, plane.normal)
    if bound is None:
        return None, np.inf
    back, front, depth = bound
    return back, front + min(depth, MAX_DEPTH)


def shadow_boundary(shadows: list[NeighbourShadow]) -> Boundary:
    """The boundaries of ``shadows`` together (no points for none)."""
    if not shadows:
        return Boundary(np.zeros((0, 3)), np.zeros((0, 3)))
    return Boundary(np.vstack([s.boundary.points for s in shadows]),
                    np.vstack([s.boundary.normals for s in shadows]))
