"""What one PlanGrasp request asks besides its cloud: which object, from where the hand may
come, and where up is (:class:`PlanOptions`), read from the request's fields.

The fields are those of ``fingertip_grasp_interfaces/srv/PlanGrasp`` (the action's goal has
the same ones); an empty or zero field is not given, so an older client's request asks for
nothing here. Values stay in the frames they were given in: the plan moves them into the
cloud's frame (:mod:`~fingertip_grasp_ros.ros.options_in_cloud`). No ROS types here: fields
are read by name, so the policy is tested without DDS.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple


class FramedVector(NamedTuple):
    """Three numbers (a point or a direction) in ``frame`` ('' : the cloud's frame)."""

    frame: str
    xyz: tuple

    def describe(self) -> str:
        return '({:.3f}, {:.3f}, {:.3f})'.format(*self.xyz) + (
            f" in '{self.frame}'" if self.frame else " in the cloud's frame")


@dataclass(frozen=True)
class PlanOptions:
    """What a request asks for (see the module docstring); every part may be absent.

    Attributes
    ----------
    target_point : FramedVector or None
        The object nearest this point (m).
    target_roi : tuple of 4 int or None
        (x_offset, y_offset, width, height), pixels of an organised cloud.
    target_indices : tuple of int or None
        The object's row-major indices into the cloud.
    approach : FramedVector or None
        The direction the palm moves in towards the object (any length > 0).
    half_angle : float
        Degrees the approach may turn from ``approach``, (0, 180].
    palm_box : tuple (frame, (xmin, ymin, zmin), (xmax, ymax, zmax)) or None
        A box (m, axis-aligned in its frame) the palm's origin must stay in.
    up : FramedVector or None
        Up (any length > 0).
    """

    target_point: FramedVector | None = None
    target_roi: tuple | None = None
    target_indices: tuple | None = None
    approach: FramedVector | None = None
    half_angle: float = 180.0
    palm_box: tuple | None = None
    up: FramedVector | None = None

    @property
    def has_target(self) -> bool:
        return any(v is not None for v in (self.target_point, self.target_roi,
                                           self.target_indices))

    def describe_target(self) -> str:
        """The request's target in words ('' without one)."""
        if self.target_point is not None:
            return f"the request's target_point {self.target_point.describe()}"
        if self.target_roi is not None:
            x, y, width, height = self.target_roi
            return f"the request's target_roi ({width} x {height} pixels at ({x}, {y}))"
        if self.target_indices is not None:
            return f"the request's target_indices ({len(self.target_indices)} points)"
        return ''


#: A request that asks for nothing besides its cloud (and every automatic plan).
NO_OPTIONS = PlanOptions()


#: The largest coordinate a request may give: beyond it, a length overflows.
_LARGEST = 1e6


def _finite(values, name: str) -> tuple:
    values = tuple(float(v) for v in values)
    if not all(math.isfinite(v) and abs(v) <= _LARGEST for v in values):
        raise ValueError(f'{name} must be finite, at most {_LARGEST:g} in size, got {values}')
    return values


def _xyz(value) -> tuple:
    return float(value.x), float(value.y), float(value.z)


def _vector(stamped, name: str) -> FramedVector | None:
    """A PointStamped's point or a Vector3Stamped's vector, or None when it is not given
    (zero, and for a point also an empty frame)."""
    value = stamped.point if hasattr(stamped, 'point') else stamped.vector
    xyz = _finite(_xyz(value), name)
    frame = str(stamped.header.frame_id)
    if frame.startswith('/'):
        raise ValueError(f"{name}.header.frame_id is a tf2 frame id, without a leading '/', "
                         f'got {frame!r}')
    if not any(xyz) and (hasattr(stamped, 'vector') or not frame):
        return None
    return FramedVector(frame, xyz)


def options_of_request(request) -> PlanOptions:
    """The :class:`PlanOptions` of a PlanGrasp request (or action goal).

    Raises
    ------
    ValueError
        For a field no cloud could make right (BAD_REQUEST): more than one target, a half
        angle outside (0, 180], a palm box with a corner not below the other, a NaN.
    """
    point = _vector(request.target_point, 'target_point')
    roi = request.target_roi
    region = (int(roi.x_offset), int(roi.y_offset), int(roi.width), int(roi.height))
    region = region if region[2] and region[3] else None
    indices = tuple(int(i) for i in request.target_indices) or None
    given = [name for name, value in (('target_point', point), ('target_roi', region),
                                      ('target_indices', indices)) if value is not None]
    if len(given) > 1:
        raise ValueError(f'give at most one target, got {" and ".join(given)}')
    approach = _vector(request.approach_direction, 'approach_direction')
    half_angle = 180.0
    if approach is not None:
        half_angle = float(request.approach_half_angle)
        if not 0.0 < half_angle <= 180.0:
            raise ValueError(f'approach_half_angle must be in (0, 180] degrees with an '
                             f'approach_direction, got {half_angle}')
    low = _finite(_xyz(request.palm_box_min), 'palm_box_min')
    high = _finite(_xyz(request.palm_box_max), 'palm_box_max')
    box = None
    if any(low) or any(high):
        if not all(a < b for a, b in zip(low, high)):
            raise ValueError(f'palm_box_min must be below palm_box_max in every coordinate, '
                             f'got {low} and {high}')
        frame = str(request.palm_box_frame)
        if frame.startswith('/'):
            raise ValueError(f"palm_box_frame is a tf2 frame id, without a leading '/', got "
                             f'{frame!r}')
        box = (frame, low, high)
    return PlanOptions(point, region, indices, approach, half_angle, box,
                       _vector(request.up, 'up'))
