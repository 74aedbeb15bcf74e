"""A PointCloud2 checked and converted for planning: its stamp (``max_cloud_age``), its
structure and size (``max_points``) and whether its normals can be oriented. Messages are read
by their fields only: no ROS types here.
"""
from __future__ import annotations

import time

from fingertip_grasp_ros.ros.cloud_views import (
    needs_viewpoint, no_viewpoint_text, viewpoint_configured)
from fingertip_grasp_ros.ros.plan_jobs import CLOUD_REFUSED, OK, STALE_CLOUD, CloudItem
from fingertip_grasp_ros.ros.pointcloud2 import to_point_cloud
from fingertip_grasp_ros.ros.stamps import NANOSECONDS_PER_SECOND, stamp_ns


def stamp_problem(header, max_age: float, now_ns: int) -> tuple[int, str]:
    """(reason code, why) when the header's stamp is unusable, else (OK, '').

    A stamp more than ``max_age`` seconds (0: no limit) before ``now_ns`` (the node's clock)
    is STALE_CLOUD, one as far after it CLOUD_REFUSED; both say by how much.
    """
    stamp = header.stamp
    if not 0 <= stamp.nanosec < NANOSECONDS_PER_SECOND:
        return CLOUD_REFUSED, f'stamp nanosec {stamp.nanosec} is not in [0, 1e9)'
    if max_age > 0:
        age = (now_ns - stamp_ns(stamp)) / NANOSECONDS_PER_SECOND
        if age > max_age:
            return STALE_CLOUD, f'stamp is {age:.1f} s old (max_cloud_age {max_age:g} s)'
        if age < -max_age:
            return CLOUD_REFUSED, f'stamp is {-age:.1f} s in the future'
    return OK, ''


def convert_cloud(item: CloudItem, message, settings: dict, now_ns: int) -> CloudItem:
    """``item`` with the PointCloud of ``message``, or refused with the reason and its code.

    ``settings`` holds the node parameters ``max_cloud_age``, ``max_points``,
    ``sensor_frame`` and ``viewpoint``. Never raises.
    """
    started = time.perf_counter()
    try:
        code, problem = stamp_problem(message.header, settings['max_cloud_age'], now_ns)
        if problem:
            item.refusal_code, item.refusal = code, problem
            return item
        cloud = to_point_cloud(message, settings['max_points'])
        if needs_viewpoint(cloud) and not viewpoint_configured(settings):
            item.refusal_code, item.refusal = CLOUD_REFUSED, no_viewpoint_text(cloud.frame_id)
            return item
        item.cloud = cloud
    except ValueError as error:  # CloudFormatError included
        item.refusal_code, item.refusal = CLOUD_REFUSED, str(error)
    except Exception as error:  # noqa: BLE001 - never raise into the executor
        item.refusal_code = CLOUD_REFUSED
        item.refusal = f'unexpected {type(error).__name__}: {error}'
    finally:
        item.convert_seconds = time.perf_counter() - started
    return item
