"""The one rule for NaN/Inf in a cloud, whether it comes from a file
(:func:`~fingertip_grasp_ros.core.geometry.cloud.load_cloud`) or a PointCloud2 message
(:mod:`fingertip_grasp_ros.ros.pointcloud2`): drop the non-finite points, refuse only when too
few are left, and say how many were dropped.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

#: Fewer finite points than this span no surface (a plane fit takes three): such a cloud is
#: refused, whether it comes from a file or a PointCloud2 message.
MIN_CLOUD_POINTS = 3


class FinitePoints(NamedTuple):
    """The rows of a cloud that carry only finite values, and how many were dropped."""

    points: np.ndarray            # (K, 3) float64
    normals: np.ndarray | None    # (K, 3) float64, or None
    index: np.ndarray             # (K,) int: each kept row's position in the input
    dropped: int                  # input rows left out (N - K)


def finite_points(points, normals=None, *, min_points: int = MIN_CLOUD_POINTS) -> FinitePoints:
    """The one rule for NaN/Inf in a cloud: drop the non-finite rows, refuse only when fewer
    than ``min_points`` are left.

    Parameters
    ----------
    points : array-like, shape (N, 3)
        Positions; a row with any NaN or Inf coordinate is dropped.
    normals : array-like, shape (N, 3), optional
        With normals, a row whose normal is non-finite or (near) zero is dropped too.
    min_points : int
        The fewest finite rows a usable cloud has.

    Raises
    ------
    ValueError
        For a wrong shape, or when fewer than ``min_points`` rows are finite (the message says
        how many of how many).
    """
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f'points must have shape (N, 3), got {points.shape}')
    with np.errstate(invalid='ignore', over='ignore'):
        keep = np.all(np.isfinite(points), axis=1)
        if normals is not None:
            normals = np.asarray(normals, dtype=float)
            if normals.shape != points.shape:
                raise ValueError(f'normals shape {normals.shape} does not match points shape '
                                 f'{points.shape}')
            length = np.linalg.norm(normals, axis=1)
            keep &= np.isfinite(length) & (length > 1e-6)
    kept, total = int(np.count_nonzero(keep)), points.shape[0]
    if kept == 0:
        raise ValueError(f'no finite point among {total}')
    if kept < min_points:
        raise ValueError(f'only {kept} of {total} points are finite (NaN/Inf dropped): at '
                         f'least {min_points} needed')
    index = np.flatnonzero(keep)
    return FinitePoints(points[index], None if normals is None else normals[index], index,
                        total - kept)
