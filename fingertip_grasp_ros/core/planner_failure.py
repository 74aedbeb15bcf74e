"""Why a plan found no grasp, in words a user can act on: the rounds, the last round's reason
and, for one view on a support, which side was not seen and where a camera would see it."""
from __future__ import annotations

import numpy as np

from fingertip_grasp_ros.core.planner_preparation import PreparedCloud
from fingertip_grasp_ros.core.planner_results import PlanResult


def failure_reason(result: PlanResult, seconds: float) -> str:
    """Why no round gave a grasp: the rounds, the last round's reason and, for one view on a
    table, which side was not seen and where a camera would see it."""
    last = result.round_reasons[-1] if result.round_reasons else 'no round ran'
    reason = f'no stable grasp in {result.rounds} rounds ({seconds:.1f} s); last: {last}'
    if result.unseen_side is not None:
        a, b = result.unseen_side, result.next_viewpoint
        reason += (f'. From this view: the object\'s far side, facing ({a[0]:.2f}, '
                   f'{a[1]:.2f}, {a[2]:.2f}) in "{result.frame_id}", was not seen; a camera '
                   f'near ({b[0]:.2f}, {b[1]:.2f}, {b[2]:.2f}) would see it')
    return reason


def unseen_side(prepared: PreparedCloud):
    """For one view of an object on a support plane: the horizontal direction its unseen
    side faces (unit, away from the camera) and where a camera would see it (the viewpoint
    turned 180 degrees about the plane's normal through the object's centre); else None,
    None."""
    plane, cloud = prepared.scene.plane, prepared.cloud
    if plane is None or cloud is None or cloud.viewpoint is None:
        return None, None
    centre = cloud.points[cloud.observed_mask].mean(axis=0)
    offset = cloud.viewpoint - centre
    upward = (offset @ plane.normal) * plane.normal
    across = offset - upward
    if np.linalg.norm(across) < 1e-6:
        return None, None  # looking straight down: no side is hidden
    return -across / np.linalg.norm(across), centre - across + upward
