"""ROS stamps (``builtin_interfaces/Time``: sec, nanosec) as integer nanoseconds and back.

The one place the two spellings meet. It reads any object with ``sec`` and ``nanosec`` (an
rclpy message, a rosbags one), so modules that must stay free of rclpy can use it too.
"""
from __future__ import annotations

from typing import NamedTuple

NANOSECONDS_PER_SECOND = 1_000_000_000


class StampParts(NamedTuple):
    """A stamp's two fields: whole seconds and the nanoseconds in [0, 1e9) past them."""

    sec: int
    nanosec: int


def stamp_ns(stamp) -> int:
    """``stamp`` (``sec``, ``nanosec``) as integer nanoseconds."""
    return int(stamp.sec) * NANOSECONDS_PER_SECOND + int(stamp.nanosec)


def stamp_parts(nanoseconds: int) -> StampParts:
    """Integer nanoseconds as the fields of a ``builtin_interfaces/Time``."""
    sec, nanosec = divmod(int(nanoseconds), NANOSECONDS_PER_SECOND)
    return StampParts(sec, nanosec)


def stamp_text(stamp) -> str:
    """``stamp`` as 'sec.nanosec' with nine digits, the way logs and answers name a cloud."""
    return f'{int(stamp.sec)}.{int(stamp.nanosec):09d}'
