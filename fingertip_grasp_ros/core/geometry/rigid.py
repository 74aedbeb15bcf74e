"""Small rigid-body helpers shared by the core: cross products, skew matrices, rotation
vectors and tangent bases.

They are written for the hot paths (the search and the realisation's descent call them tens
of thousands of times a plan), so they take plain arrays and avoid per-call object
construction (numpy's ``np.cross`` and scipy's ``Rotation`` cost tens of microseconds of
overhead a call on 3-vectors).
"""
from __future__ import annotations

import numpy as np


def cross(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Row-wise cross product of arrays of shape (..., 3)."""
    return np.stack([first[..., 1] * second[..., 2] - first[..., 2] * second[..., 1],
                     first[..., 2] * second[..., 0] - first[..., 0] * second[..., 2],
                     first[..., 0] * second[..., 1] - first[..., 1] * second[..., 0]], axis=-1)


def skew_matrices(vectors: np.ndarray) -> np.ndarray:
    """Cross-product matrices (..., 3, 3) of vectors (..., 3): ``skew(a) @ b == a x b``."""
    x, y, z = np.moveaxis(np.asarray(vectors, dtype=float), -1, 0)
    zero = np.zeros_like(x)
    return np.stack([np.stack([zero, -z, y], -1), np.stack([z, zero, -x], -1),
                     np.stack([-y, x, zero], -1)], -2)


def _skew(vector: np.ndarray) -> np.ndarray:
    """The cross-product matrix (3, 3) of one vector (3,), without the batching overhead."""
    x, y, z = vector
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def rotvec_matrix(rotvec: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of a rotation vector (3,) (Rodrigues' formula)."""
    angle = float(np.sqrt(rotvec @ rotvec))
    if angle < 1e-12:
        return np.eye(3)
    k = _skew(rotvec / angle)
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def rotvec_left_jacobian(rotvec: np.ndarray) -> np.ndarray:
    """Left Jacobian (3, 3) of SO(3) at ``rotvec`` (3,): exp(v + d) = exp(J_l(v) d) exp(v) to
    first order in d."""
    angle = float(np.sqrt(rotvec @ rotvec))
    k = _skew(rotvec)
    if angle < 1e-6:
        return np.eye(3) + 0.5 * k
    return (np.eye(3) + (1.0 - np.cos(angle)) / angle ** 2 * k
            + (angle - np.sin(angle)) / angle ** 3 * (k @ k))


def perpendicular(vectors: np.ndarray) -> np.ndarray:
    """Unit vectors (..., 3) perpendicular to the unit vectors ``vectors`` (..., 3): the cross
    product with x, or with y where a vector is within about 25 degrees of x (a zero vector
    gives zeros)."""
    vectors = np.asarray(vectors, dtype=float)
    helper = np.where(np.abs(vectors[..., :1]) < 0.9, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    result = cross(vectors, helper)
    return result / np.maximum(np.linalg.norm(result, axis=-1, keepdims=True), 1e-12)


def tangent_basis(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit tangents (u, v), each (..., 3), completing unit ``normals`` (..., 3) to a
    right-handed frame (u, v, n)."""
    u = perpendicular(normals)
    return u, cross(normals, u)
