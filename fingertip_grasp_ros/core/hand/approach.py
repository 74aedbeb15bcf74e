"""Where the hand may come from: an allowed approach cone and a box the palm must stay in.

An arm reaches some approaches and not others: a task asks for top grasps, or side grasps
only. :class:`ApproachConstraint` holds the cone (a direction in the cloud's frame, the
direction the palm moves in towards the object, which is the palm's +z, and a half angle) and
an optional box (the cloud's frame) the palm's origin (the wrist) must stay in. The search
pays for a hand outside them (:mod:`~fingertip_grasp_ros.core.space.search`) and the planner
refuses such a hypothesis before realising it; realisation starts only from hands inside them
and refuses a grasp whose final hand left them
(:mod:`~fingertip_grasp_ros.core.grasp.realize`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ApproachConstraint:
    """An allowed approach cone and palm box; either may be absent.

    Attributes
    ----------
    direction : tuple of 3 float or None
        The approach direction (the cloud's frame, normalised here): where the palm moves
        towards the object. None: any approach.
    half_angle : float
        Degrees the palm's approach may turn from ``direction``. Range [0, 180].
    palm_min, palm_max : tuple of 3 float or None
        Corners (m, the box's frame) of the box the palm's origin must stay in; both or
        neither.
    box_rotation : tuple of 3 tuples of 3 float or None
        The box's axes in the cloud's frame (columns, a rotation matrix; a box given in an
        arm's frame is axis-aligned there); None: the cloud's own axes.
    box_origin : tuple of 3 float or None
        The box frame's origin in the cloud's frame (m); None: the cloud's origin.
    """

    direction: tuple | None = None
    half_angle: float = 180.0
    palm_min: tuple | None = None
    palm_max: tuple | None = None
    box_rotation: tuple | None = None
    box_origin: tuple | None = None

    def __post_init__(self):
        if self.direction is not None:
            direction = np.asarray(self.direction, dtype=float)
            length = float(np.linalg.norm(direction)) if direction.shape == (3,) else 0.0
            if not np.isfinite(length) or length < 1e-9:
                raise ValueError(f'an approach direction is 3 finite numbers, not all zero, '
                                 f'got {self.direction!r}')
            object.__setattr__(self, 'direction', tuple(float(v) for v in direction / length))
        if not 0.0 <= float(self.half_angle) <= 180.0:
            raise ValueError(f'the approach half angle must be in [0, 180] degrees, got '
                             f'{self.half_angle}')
        if (self.palm_min is None) != (self.palm_max is None):
            raise ValueError('a palm box needs both corners')
        if self.palm_min is not None:
            low, high = (np.asarray(v, dtype=float) for v in (self.palm_min, self.palm_max))
            if low.shape != (3,) or high.shape != (3,) or not (
                    np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(low < high)):
                raise ValueError(f'a palm box is XMIN,YMIN,ZMIN < XMAX,YMAX,ZMAX, finite, got '
                                 f'{self.palm_min!r}, {self.palm_max!r}')
            object.__setattr__(self, 'palm_min', tuple(low.tolist()))
            object.__setattr__(self, 'palm_max', tuple(high.tolist()))
        if self.box_rotation is not None:
            rotation = np.asarray(self.box_rotation, dtype=float)
            if rotation.shape != (3, 3) or not np.allclose(rotation @ rotation.T, np.eye(3),
                                                           atol=1e-6):
                raise ValueError(f'a palm box rotation is a 3 x 3 rotation matrix, got '
                                 f'{self.box_rotation!r}')
            object.__setattr__(self, 'box_rotation', tuple(map(tuple, rotation.tolist())))
        if self.box_origin is not None:
            origin = np.asarray(self.box_origin, dtype=float)
            if origin.shape != (3,) or not np.all(np.isfinite(origin)):
                raise ValueError(f'a palm box origin is 3 finite numbers, got '
                                 f'{self.box_origin!r}')
            object.__setattr__(self, 'box_origin', tuple(origin.tolist()))

    @property
    def active(self) -> bool:
        """Whether it constrains anything."""
        return (self.direction is not None and self.half_angle < 180.0) or \
            self.palm_min is not None

    def angle_excess(self, rotations) -> np.ndarray:
        """Radians (n,) by which each hand's approach (the z column of ``rotations`` (n, 3, 3),
        palm to cloud frame) lies outside the cone; 0 inside it."""
        rotations = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
        if self.direction is None:
            return np.zeros(len(rotations))
        cosine = np.clip(rotations[:, :, 2] @ np.asarray(self.direction), -1.0, 1.0)
        return np.maximum(np.arccos(cosine) - np.radians(self.half_angle), 0.0)

    def box_excess(self, positions) -> np.ndarray:
        """Metres (n,) each palm origin (``positions`` (n, 3), cloud frame) lies outside the
        palm box; 0 inside it."""
        positions = np.asarray(positions, dtype=float).reshape(-1, 3)
        if self.palm_min is None:
            return np.zeros(len(positions))
        if self.box_origin is not None:
            positions = positions - np.asarray(self.box_origin)
        if self.box_rotation is not None:  # into the box's frame
            positions = positions @ np.asarray(self.box_rotation)
        outside = np.maximum(np.asarray(self.palm_min) - positions, 0.0) + np.maximum(
            positions - np.asarray(self.palm_max), 0.0)
        return np.linalg.norm(outside, axis=1)

    def violation(self, rotations, positions, lever: float) -> np.ndarray:
        """How far (m, n,) each hand is outside: the box excess plus the angle excess times
        ``lever`` (m, the object's size: how far a turn of that angle moves its contacts)."""
        return self.box_excess(positions) + lever * self.angle_excess(rotations)

    def admits(self, rotation, position) -> bool:
        """Whether the hand of ``rotation`` (3, 3) at ``position`` (3,) is inside."""
        return bool(self.violation(rotation, position, 1.0)[0] <= 0.0)

    def describe(self) -> str:
        """The constraint in words, for a reason."""
        parts = []
        if self.direction is not None and self.half_angle < 180.0:
            parts.append('the approach cone of {:.0f} degrees about ({:.2f}, {:.2f}, '
                         '{:.2f})'.format(self.half_angle, *self.direction))
        if self.palm_min is not None:
            parts.append('the palm box ({:.3f}, {:.3f}, {:.3f}) to ({:.3f}, {:.3f}, '
                         '{:.3f})'.format(*self.palm_min, *self.palm_max) + (
                             " (in the box's own frame)" if self.box_rotation is not None
                             or self.box_origin is not None else ''))
        return ' and '.join(parts) or 'no approach constraint'

    def to_dict(self) -> dict:
        return {'direction': None if self.direction is None else list(self.direction),
                'half_angle': self.half_angle,
                'palm_box': None if self.palm_min is None else [list(self.palm_min),
                                                                list(self.palm_max)]}
