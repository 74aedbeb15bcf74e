"""Where up is, and the support under an object seen without its table.

A segmented view (only the object's points, as most perception pipelines publish them) has no
table to find. Objects rest on something, so the support is inferred instead:

1. *Up.* Given (``PointCloud.up``: a request's, the command line's ``--up`` or the API's),
   or, for a single view in its camera's optical frame (the sensor at the origin, looking
   along +z), estimated. A robot's camera is rarely rolled, so up lies in the optical y-z
   plane, ``up(t) = -cos(t) y - sin(t) z`` for a downward tilt ``t``; the tilt is taken from
   the cloud's own evidence: the object rests on its lowest points, so at the right tilt the
   visible contact with the support is flat, and more of the object's points lie within
   ``_BAND`` of its lowest ones than at a wrong tilt, which leaves one end of that contact
   standing on the other; and what faces up (a box's lid, a can's top) faces up, and walls
   stand upright: half the share of normals within ``_TOP_DEG`` of up and a tenth of the
   share within ``_WALL_DEG`` of horizontal add to the score. A broad prior on the tilt
   (robot cameras look down at a table from 20 to 60 degrees) settles near ties. Tilts from
   0 to 80 degrees are searched. On the built-in objects at 20-50 degrees down, 90 views,
   the error is 2.7 degrees on average and above 10 degrees in 4 views (all of the duck, at
   most 24 degrees).
2. *Support.* The plane with normal ``up`` through the object's lowest points (a low order
   statistic of the heights, so a stray noisy point does not lower it). Everything downstream
   uses it as a seen table: the hand stays ``table_margin`` above it, completion closes the
   object on it, the checks and the hold test keep the hand off it.

What was assumed is said: :class:`UpEstimate` on the scene, in its description and in its
dictionary.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from fingertip_grasp_ros.core.geometry.cloud import PointCloud, estimate_normals, voxel_downsample
from fingertip_grasp_ros.core.geometry.rigid import tangent_basis
from fingertip_grasp_ros.core.perception.scene import (
    Scene, SceneConfig, SupportPlane, prepare_scene)

#: Points within this height (m) of the lowest count as resting on the support.
_BAND = 0.006
#: The tilts searched (degrees down from the optical axis' horizontal), and the prior on them.
_TILTS_DEG = np.arange(0.0, 80.5, 1.0)
_PRIOR_TILT_DEG, _PRIOR_SPREAD_DEG = 35.0, 35.0
#: A normal within this angle (degrees) of up faces up; one within the other of horizontal is
#: a wall's.
_TOP_DEG, _WALL_DEG = 10.0, 5.0
#: The estimate works on the object thinned to this spacing (m).
_ESTIMATE_VOXEL = 0.004
#: The support passes through the k-th lowest point, k this share of the points (at least 3).
_LOW_SHARE = 0.002


@dataclass(frozen=True)
class UpEstimate:
    """Where up was taken to be.

    Attributes
    ----------
    direction : ndarray, shape (3,)
        Unit, in the cloud's frame.
    source : str
        'given' (the cloud's ``up``) or 'estimated' (from the camera and the cloud).
    note : str
        What was assumed, in words.
    """

    direction: np.ndarray
    source: str
    note: str

    def to_dict(self) -> dict:
        return {'direction': self.direction.tolist(), 'source': self.source, 'note': self.note}


def in_camera_frame(cloud: PointCloud) -> bool:
    """Whether ``cloud`` is one view in its camera's optical frame: the sensor at the origin,
    the optical axis +z (or not said)."""
    if cloud.viewpoint is None or np.linalg.norm(cloud.viewpoint) > 1e-6:
        return False
    return cloud.view_axis is None or float(cloud.view_axis[2]) > 0.999


def estimate_up(points: np.ndarray) -> UpEstimate:
    """Up for one view of an object in its camera's optical frame (see the module docstring).

    Parameters
    ----------
    points : ndarray, shape (n, 3)
        The object's points, optical frame (x right, y down, z forward), metres.
    """
    thin = voxel_downsample(PointCloud(np.asarray(points, dtype=float), viewpoint=np.zeros(3)),
                            _ESTIMATE_VOXEL)
    normals = estimate_normals(thin, 2.5 * _ESTIMATE_VOXEL).normals
    thin = thin.points
    tilts = np.radians(_TILTS_DEG)
    ups = np.column_stack([np.zeros_like(tilts), -np.cos(tilts), -np.sin(tilts)])
    heights = thin @ ups.T  # (n, tilts)
    k = min(len(thin) - 1, max(2, int(_LOW_SHARE * len(thin))))
    lowest = np.partition(heights, k, axis=0)[k]
    resting = np.mean(heights - lowest < _BAND, axis=0)
    facing = normals @ ups.T
    facing_up = np.mean(facing > np.cos(np.radians(_TOP_DEG)), axis=0)
    upright = np.mean(np.abs(facing) < np.sin(np.radians(_WALL_DEG)), axis=0)
    prior = np.exp(-0.5 * ((_TILTS_DEG - _PRIOR_TILT_DEG) / _PRIOR_SPREAD_DEG) ** 2)
    best = int(np.argmax((resting + 0.5 * facing_up + 0.1 * upright) * prior))
    return UpEstimate(ups[best], 'estimated',
                      f'estimated: camera not rolled, tilted {_TILTS_DEG[best]:.0f} degrees '
                      'down (flattest resting contact, faces up and walls upright); give up to be sure')


def support_below(points: np.ndarray, up) -> SupportPlane:
    """The plane with normal ``up`` (3,) through the lowest of ``points`` (n, 3) along it."""
    up = np.asarray(up, dtype=float)
    heights = np.asarray(points, dtype=float) @ up
    k = min(len(heights) - 1, max(2, int(_LOW_SHARE * len(heights))))
    return SupportPlane(up, -float(np.partition(heights, k)[k]), 0, inferred=True)


def find_up(cloud: PointCloud) -> tuple[UpEstimate | None, str]:
    """Up for ``cloud``, given or estimated; or None and why neither could be had."""
    if cloud.up is not None:
        return UpEstimate(cloud.up, 'given', 'given'), ''
    if cloud.viewpoint is None:
        return None, ('a merged scan without up: give up (--up X,Y,Z in the cloud\'s frame, '
                      'or up= in the API) to plan it on a support')
    if not in_camera_frame(cloud):
        return None, ('up unknown: the cloud is not in its camera\'s optical frame, so the '
                      'camera\'s tilt cannot be used; give up (--up X,Y,Z in the cloud\'s '
                      'frame, or up= in the API)')
    return estimate_up(cloud.points), ''


def prepare_supported_scene(cloud: PointCloud, config: SceneConfig = SceneConfig(),
                            target=None) -> Scene:
    """:func:`~fingertip_grasp_ros.core.perception.scene.prepare_scene` (of the object
    ``target``, an :class:`~fingertip_grasp_ros.core.perception.target.ObjectTarget`, names),
    and when the cloud
    shows no table, the support inferred under the object (see the module docstring); the
    scene says what was assumed, or why there is no support."""
    scene = prepare_scene(cloud, config, target)
    if scene.plane is not None:
        if cloud.up is None:
            return replace(scene, up=UpEstimate(scene.plane.normal, 'table', 'the seen table'))
        return replace(scene, up=UpEstimate(cloud.up, 'given', 'given'))
    up, why = find_up(cloud)
    if up is None:
        return replace(scene, support_note=f'no table in the cloud; {why}')
    return replace(scene, plane=support_below(cloud.points, up.direction), up=up,
                   support_note=f'no table in the cloud: support under the object\'s lowest '
                                f'points along up ({up.note})')


def support_points(plane: SupportPlane, around: np.ndarray, spacing: float) -> np.ndarray:
    """Points (m, 3) on ``plane`` every ``spacing`` metres over a square around ``around``
    (k, 3), as wide again as their footprint on every side: the table a segmented view cut
    away, for what the camera would have seen."""
    u, v = tangent_basis(plane.normal)
    flat = np.column_stack([around @ u, around @ v])
    low, high = flat.min(axis=0), flat.max(axis=0)
    low, high = low - (high - low), high + (high - low)
    grid = np.stack(np.meshgrid(np.arange(low[0], high[0], spacing),
                                np.arange(low[1], high[1], spacing)), -1).reshape(-1, 2)
    return grid[:, :1] * u + grid[:, 1:] * v - plane.offset * plane.normal

