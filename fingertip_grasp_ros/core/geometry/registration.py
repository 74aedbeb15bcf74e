"""How far an object moved between two views of it: a rigid motion found by ICP.

The motion maps the first cloud onto the second, ``x_new = rotation @ x_old + translation``,
both in the same frame. It starts from the shift of the clouds' centroids and is refined by
open3d's point-to-point ICP; its overlaps say how much of each cloud found a partner in the
other within the correspondence distance, which tells the same object from a changed one.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree


@dataclass(frozen=True)
class RigidMotion:
    """A rigid motion ``x -> rotation @ x + translation`` (one frame) and how well it fits.

    Attributes
    ----------
    rotation : ndarray, shape (3, 3)
    translation : ndarray, shape (3,)
        Metres.
    overlap_old : float
        Share of the first cloud's points, moved, within the correspondence distance of the
        second cloud, in [0, 1].
    overlap_new : float
        Share of the second cloud's points within that distance of the moved first cloud.
    rmse : float
        Root mean square distance (m) of the moved first cloud's matched points.
    """

    rotation: np.ndarray
    translation: np.ndarray
    overlap_old: float = 1.0
    overlap_new: float = 1.0
    rmse: float = 0.0

    @classmethod
    def identity(cls) -> RigidMotion:
        return cls(np.eye(3), np.zeros(3))

    @property
    def angle_deg(self) -> float:
        """The rotation's angle, degrees."""
        cosine = np.clip((np.trace(self.rotation) - 1.0) / 2.0, -1.0, 1.0)
        return float(np.degrees(np.arccos(cosine)))

    def shift_of(self, point) -> float:
        """How far (m) the motion moves ``point`` (3,)."""
        point = np.asarray(point, dtype=float)
        return float(np.linalg.norm(self.apply(point) - point))

    def apply(self, points) -> np.ndarray:
        """Points (..., 3) moved."""
        return np.asarray(points, dtype=float) @ self.rotation.T + self.translation

    def turn(self, vectors) -> np.ndarray:
        """Directions (..., 3) turned (the rotation alone)."""
        return np.asarray(vectors, dtype=float) @ self.rotation.T


def register(old: np.ndarray, new: np.ndarray, max_distance: float,
             iterations: int = 30) -> RigidMotion:
    """The rigid motion that takes the points ``old`` onto ``new``.

    Parameters
    ----------
    old, new : ndarray, shape (n, 3), (m, 3)
        Two views of one object, same frame, thinned alike (a few thousand points each).
    max_distance : float
        Correspondence distance (m) of ICP and of the overlaps; also the largest motion
        beyond the centroids' shift it can find.
    iterations : int
        ICP's iteration limit.

    Returns
    -------
    RigidMotion

    Raises
    ------
    ValueError
        For fewer than 3 points on a side or a non-positive distance.
    """
    import open3d as o3d
    old = np.asarray(old, dtype=float)
    new = np.asarray(new, dtype=float)
    if old.ndim != 2 or new.ndim != 2 or len(old) < 3 or len(new) < 3:
        raise ValueError(f'registration needs two clouds of at least 3 points, got '
                         f'{old.shape} and {new.shape}')
    if not max_distance > 0:
        raise ValueError(f'max_distance must be positive, got {max_distance}')
    start = np.eye(4)
    start[:3, 3] = new.mean(axis=0) - old.mean(axis=0)
    source = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(old))
    target = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(new))
    fit = o3d.pipelines.registration.registration_icp(
        source, target, float(max_distance), start,
        o3d.pipelines.registration.TransformationEstimationPointToPoint(),
        o3d.pipelines.registration.ICPConvergenceCriteria(max_iteration=int(iterations)))
    transform = np.asarray(fit.transformation)
    rotation, translation = transform[:3, :3].copy(), transform[:3, 3].copy()
    moved = old @ rotation.T + translation
    to_new, _ = cKDTree(new).query(moved, distance_upper_bound=max_distance)
    to_old, _ = cKDTree(moved).query(new, distance_upper_bound=max_distance)
    matched = np.isfinite(to_new)
    rmse = float(np.sqrt(np.mean(to_new[matched] ** 2))) if np.any(matched) else np.inf
    return RigidMotion(rotation, translation, float(np.mean(matched)),
                       float(np.mean(np.isfinite(to_old))), rmse)
