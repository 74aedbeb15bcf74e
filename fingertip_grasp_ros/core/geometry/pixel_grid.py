"""An organised view on its pixel grid: thinning it to a spacing whatever the camera's
resolution, and the part of it around an object.

A cloud that keeps its pixels (``PointCloud.pixels``, row and column of each point) is a
depth image: neighbouring pixels are neighbouring rays. A finer camera gives the same object
more points, but the checks on it (the working voxel, the visibility map) need no finer
spacing than their own, so beyond that the object's and its surroundings' points are taken on
every ``stride``-th row and column: the work after it does not grow with the resolution.
A whole frame finer than that is taken on a coarser grid before anything reads it
(:func:`frame_stride`, :func:`thin_frame`): it is then the frame of a camera with fewer
pixels, and its depth clean-up and scene cost what such a camera's do.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from fingertip_grasp_ros.core.geometry.cloud import PointCloud

#: Neighbouring rays of an organised view are thinned on the pixel grid to about this spacing
#: (m) at the object: half the planner's 2 mm working voxel, what a 640 x 480 camera with a 58
#: degree field of view gives 0.6 m away (stride 1 there).
GRID_SPACING = 0.001
#: The window of :func:`around_window`, as a multiple of the object's pixel diagonal from its
#: centre, for a cloud whose view axis is not its optical axis: the visibility map keeps as
#: much again as the object's image on every side, in a basis that may be turned about the
#: view axis (1.5 * sqrt(2) + 0.5, rounded up).
_WINDOW_REACH = 2.7
#: Pixels added to the window on every side against rounding.
_WINDOW_MARGIN = 2
#: The optical frame's view axis (x right, y down, z ahead): there the visibility map's
#: image basis is the pixel grid's, turned by a right angle.
_OPTICAL_AXIS = np.array([0.0, 0.0, 1.0])
#: A frame's pixel spacing is measured on every this many rows: a median needs no more.
_SPACING_ROWS = 32


def pixel_spacing(cloud: PointCloud) -> float:
    """Median spacing (m) of the rays of horizontally neighbouring pixels of ``cloud`` (N
    points with pixels) at their points' range from its viewpoint (the distance between the
    points without a viewpoint); 0 when it has no pixels or no such neighbours.

    Measured across the rays, the depth noise (along them) does not enter it.
    """
    if cloud.pixels is None or len(cloud) < 2:
        return 0.0
    return _ray_spacing(cloud.points, cloud.pixels, cloud.viewpoint)


def _ray_spacing(points: np.ndarray, pixels: np.ndarray, viewpoint) -> float:
    """:func:`pixel_spacing` of ``points`` (N, 3) at ``pixels`` (N, 2)."""
    order = np.lexsort((pixels[:, 1], pixels[:, 0]))
    rows, cols = pixels[order, 0], pixels[order, 1]
    beside = (rows[1:] == rows[:-1]) & (cols[1:] == cols[:-1] + 1)
    if not np.any(beside):
        return 0.0
    points = points[order]
    first, second = points[:-1][beside], points[1:][beside]
    if viewpoint is None:
        return float(np.median(np.linalg.norm(second - first, axis=1)))
    first, second = first - viewpoint, second - viewpoint
    near, far = np.linalg.norm(first, axis=1), np.linalg.norm(second, axis=1)
    # The small angle between the rays (the norm of their unit vectors' cross product).
    angle = np.linalg.norm(np.cross(first / near[:, None], second / far[:, None]), axis=1)
    return float(np.median(angle * (near + far) / 2.0))


def grid_stride(cloud: PointCloud, spacing: float = GRID_SPACING) -> int:
    """The step (pixels, at least 1) at which the neighbouring points of ``cloud`` (an object
    of an organised view) are nearest ``spacing`` metres apart; 1 without pixels."""
    if not spacing > 0:
        raise ValueError(f'spacing must be positive, got {spacing}')
    step = pixel_spacing(cloud)
    return max(1, int(round(spacing / step))) if step > 0 else 1


def frame_stride(cloud: PointCloud, spacing: float = GRID_SPACING) -> int:
    """The step (pixels, at least 1) at which the neighbouring rays of a whole organised
    frame are nearest ``spacing`` metres apart at their median range (measured on every
    :data:`_SPACING_ROWS`-th row); 1 without pixels. A 640 x 480 tabletop frame gives 1, a
    1280 x 720 one 2."""
    if not spacing > 0:
        raise ValueError(f'spacing must be positive, got {spacing}')
    if cloud.pixels is None:
        return 1
    rows = np.flatnonzero(cloud.pixels[:, 0] % _SPACING_ROWS == 0)
    step = _ray_spacing(cloud.points[rows], cloud.pixels[rows], cloud.viewpoint) \
        if len(rows) > 1 else 0.0
    return max(1, int(round(spacing / step))) if step > 0 else 1


def thin_frame(cloud: PointCloud, stride: int) -> PointCloud:
    """An organised frame on every ``stride``-th row and column, as the frame of a camera
    with ``stride`` times fewer pixels each way: pixel (row, column) becomes (row, column) //
    ``stride`` of a ceil(height / stride) x ceil(width / stride) image. ``cloud`` itself at
    stride 1 or without pixels."""
    if stride < 1:
        raise ValueError(f'stride must be at least 1, got {stride}')
    if stride == 1 or cloud.pixels is None:
        return cloud
    kept = np.all(cloud.pixels % stride == 0, axis=1)
    height, width = cloud.image_shape
    return replace(cloud, points=cloud.points[kept],
                   normals=None if cloud.normals is None else cloud.normals[kept],
                   observed=None if cloud.observed is None else cloud.observed[kept],
                   pixels=cloud.pixels[kept] // stride,
                   image_shape=(-(-height // stride), -(-width // stride)))


def thin_on_grid(cloud: PointCloud, stride: int) -> PointCloud:
    """The points of ``cloud`` on every ``stride``-th row and column; ``cloud`` itself at
    stride 1 or without pixels."""
    if stride < 1:
        raise ValueError(f'stride must be at least 1, got {stride}')
    if stride == 1 or cloud.pixels is None:
        return cloud
    return cloud.subset(np.all(cloud.pixels % stride == 0, axis=1))


def around_window(cloud: PointCloud, around: PointCloud, stride: int = 1) -> PointCloud:
    """The points of ``cloud`` (an organised view) whose pixels lie near those of ``around``
    (an object of the same view), on every ``stride``-th row and column: in the optical frame
    the object's pixel box with as much again on every side (what
    :class:`~fingertip_grasp_ros.core.perception.completion.VisibilityMap` keeps of it),
    otherwise within :data:`_WINDOW_REACH` times the object's pixel diagonal of its centre.
    ``cloud`` thinned only when either has no pixels."""
    if cloud.pixels is None or around.pixels is None or len(around) == 0:
        return thin_on_grid(cloud, stride)
    low, high = around.pixels.min(axis=0), around.pixels.max(axis=0)
    centre = (low + high) / 2.0
    if cloud.view_axis is not None and np.allclose(cloud.view_axis, _OPTICAL_AXIS):
        reach = 1.5 * (high - low) + _WINDOW_MARGIN  # the map's own box, in pixels
    else:
        reach = np.full(2, _WINDOW_REACH * max(float(np.linalg.norm(high - low)), 1.0))
    rows, cols = cloud.pixels[:, 0], cloud.pixels[:, 1]
    near = ((np.abs(rows - centre[0]) <= reach[0]) & (np.abs(cols - centre[1]) <= reach[1]))
    if stride > 1:
        near &= (rows % stride == 0) & (cols % stride == 0)
    return cloud.subset(near)
