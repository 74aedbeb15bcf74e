"""Which of the objects on the support plane to grasp: the one a request names, or by a rule.

A task executive names the object it wants the way a detector gives it (:class:`ObjectTarget`):

* a *point* (x, y, z in the cloud's frame): the object whose points come nearest to it, if
  they come within ``max_distance``;
* *point indices*: the cloud's row-major indices of the object (pixel ``row * width + column``
  of an organised cloud, the point's index in an unorganised one): the object holding most
  of them;
* an image *region* (x_offset, y_offset, width, height in pixels, as
  ``sensor_msgs/RegionOfInterest``; organised clouds only): the object with most pixels in it.

A target that names none of the objects gets no object, and a note naming the nearest
object's distance (:class:`TargetChoice`). Without a target the rule of
:class:`~fingertip_grasp_ros.core.perception.scene.SceneConfig` ``target`` chooses:
``nearest`` (to the sensor's optical axis) or ``largest`` (the most points).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np
from scipy.spatial import cKDTree

from fingertip_grasp_ros.core.geometry.cloud import PointCloud

#: How far (m) a target point may lie from an object's nearest point and still name it: a
#: detector's box centre on a mug lies inside it, up to its radius from any surface point.
DEFAULT_TARGET_DISTANCE = 0.05


@dataclass(frozen=True)
class ObjectTarget:
    """The object a request asks for: exactly one of ``point``, ``indices`` or ``roi``.

    Attributes
    ----------
    point : tuple of 3 float or None
        A point (m) in the cloud's frame; the object nearest to it is meant.
    indices : tuple of int or None
        The object's row-major indices in the cloud (see the module docstring).
    roi : tuple of 4 int or None
        (x_offset, y_offset, width, height), pixels of an organised cloud's image.
    max_distance : float
        A point farther than this (m) from every object names none. Range (0, 1] m.
    grid : (int, int) or None
        (stride, width) when the cloud it is applied to is an organised frame of ``width``
        columns taken on every ``stride``-th row and column (:meth:`on_grid`): indices and
        region still name the pixels of the frame as it came.
    """

    point: tuple | None = None
    indices: tuple | None = None
    roi: tuple | None = None
    max_distance: float = DEFAULT_TARGET_DISTANCE
    grid: tuple | None = None

    def on_grid(self, stride: int, width: int) -> ObjectTarget:
        """This target, for the frame of ``width`` columns thinned at ``stride``
        (:func:`~fingertip_grasp_ros.core.geometry.pixel_grid.thin_frame`)."""
        return replace(self, grid=(int(stride), int(width)))

    def __post_init__(self):
        given = [name for name in ('point', 'indices', 'roi') if getattr(self, name) is not None]
        if len(given) != 1:
            raise ValueError(f'a target is a point, point indices or an image region: give '
                             f'exactly one, got {given or "none"}')
        if self.point is not None:
            point = tuple(float(v) for v in self.point)
            if len(point) != 3 or not np.all(np.isfinite(point)):
                raise ValueError(f'a target point is 3 finite coordinates, got {self.point!r}')
            object.__setattr__(self, 'point', point)
        if self.indices is not None:
            indices = np.asarray(self.indices)
            if indices.ndim != 1 or len(indices) == 0 or not (
                    np.issubdtype(indices.dtype, np.integer) and np.all(indices >= 0)):
                raise ValueError('target indices are a non-empty list of non-negative integers')
            object.__setattr__(self, 'indices', tuple(int(i) for i in indices))
        if self.roi is not None:
            roi = tuple(self.roi)
            if len(roi) != 4 or not all(isinstance(v, (int, np.integer)) for v in roi) or \
                    min(roi[:2]) < 0 or min(roi[2:]) <= 0:
                raise ValueError(f'a target region is (x_offset, y_offset, width, height), '
                                 f'offsets >= 0 and sizes > 0 pixels, got {self.roi!r}')
            object.__setattr__(self, 'roi', tuple(int(v) for v in roi))
        if not 0 < self.max_distance <= 1:
            raise ValueError(f'max_distance must be in (0, 1] m, got {self.max_distance}')
        if self.grid is not None and (len(self.grid) != 2 or min(self.grid) < 1):
            raise ValueError(f'a target grid is (stride, width), both >= 1, got {self.grid!r}')

    def describe(self) -> str:
        """What the target names, in a few words."""
        if self.point is not None:
            return 'the point ({:.3f}, {:.3f}, {:.3f})'.format(*self.point)
        if self.indices is not None:
            return f'{len(self.indices)} point indices'
        x, y, width, height = self.roi
        return f'the image region {width} x {height} at ({x}, {y})'

    def to_dict(self) -> dict:
        if self.point is not None:
            return {'point': list(self.point)}
        if self.indices is not None:
            return {'indices': len(self.indices)}
        return {'roi': list(self.roi)}


class TargetChoice(NamedTuple):
    """The object chosen: its index among the objects (-1: none) and, for a target that
    names none, why (the nearest object's distance)."""

    index: int
    note: str = ''


def choose_object(objects, members, cloud: PointCloud, rule: str,
                  target: ObjectTarget | None = None) -> TargetChoice:
    """The object to grasp.

    Parameters
    ----------
    objects : list of SceneObject
        The objects on the plane (their centroids in the cloud's frame).
    members : list of ndarray of int
        Each object's indices into ``cloud``.
    cloud : PointCloud
        The cloud the objects were found in.
    rule : str
        'nearest' or 'largest', for no target.
    target : ObjectTarget, optional

    Raises
    ------
    ValueError
        For a region on a cloud without pixels (not organised).
    """
    if target is not None:
        return _named(members, cloud, target)
    if rule == 'largest' or len(objects) == 1:
        return TargetChoice(int(np.argmax([o.points for o in objects])))
    viewpoint = np.zeros(3) if cloud.viewpoint is None else cloud.viewpoint
    axis = cloud.view_axis
    if axis is None:  # looking at the middle of what it saw
        axis = cloud.points.mean(axis=0) - viewpoint
        axis /= max(np.linalg.norm(axis), 1e-12)
    offsets = np.array([o.centroid for o in objects]) - viewpoint
    off_axis = np.linalg.norm(offsets - np.outer(offsets @ axis, axis), axis=1)
    return TargetChoice(int(np.argmin(off_axis)))


def _named(members, cloud: PointCloud, target: ObjectTarget) -> TargetChoice:
    if target.point is not None:
        point = np.asarray(target.point)
        gaps = [float(np.min(np.linalg.norm(cloud.points[m] - point, axis=1)))
                for m in members]
        best = int(np.argmin(gaps))
        if gaps[best] <= target.max_distance:
            return TargetChoice(best)
        return TargetChoice(-1, f'{target.describe()} names no object: the nearest of the '
                                f'{len(members)} found (object {best + 1}) is {gaps[best]:.3f} '
                                f'm from it (at most {target.max_distance:.3f} m counts)')
    hit = _hit_mask(cloud, target)
    counts = [int(np.count_nonzero(hit[m])) for m in members]
    best = int(np.argmax(counts))
    if counts[best] > 0:
        return TargetChoice(best)
    named = cloud.points[hit]
    if len(named) == 0:
        return TargetChoice(-1, f'{target.describe()} holds no point of the cloud')
    tree = cKDTree(named)
    gaps = [float(tree.query(cloud.points[m])[0].min()) for m in members]
    nearest = int(np.argmin(gaps))
    return TargetChoice(-1, f'{target.describe()} holds no point of an object: the nearest '
                            f'of the {len(members)} found (object {nearest + 1}) is '
                            f'{gaps[nearest]:.3f} m from its points')


def _hit_mask(cloud: PointCloud, target: ObjectTarget) -> np.ndarray:
    """Which points of ``cloud`` (n,) the indices or region name."""
    if target.roi is not None:
        if cloud.pixels is None:
            raise ValueError('an image region needs an organised cloud (with pixels)')
        x, y, width, height = target.roi
        rows, columns = _frame_pixels(cloud, target).T
        return (columns >= x) & (columns < x + width) & (rows >= y) & (rows < y + height)
    indices = np.asarray(target.indices)
    if cloud.pixels is not None:  # row-major pixel indices of the organised image
        width = cloud.image_shape[1] if target.grid is None else target.grid[1]
        rows, columns = _frame_pixels(cloud, target).T
        return np.isin(rows * width + columns, indices)
    hit = np.zeros(len(cloud), dtype=bool)
    hit[indices[indices < len(cloud)]] = True
    return hit


def _frame_pixels(cloud: PointCloud, target: ObjectTarget) -> np.ndarray:
    """(row, column) of each point of ``cloud`` in the frame as it came (N, 2)."""
    return cloud.pixels if target.grid is None else cloud.pixels * target.grid[0]
