"""What the node publishes for a plan: its grasps, fingertip units and scene moved into the
frame they are published in (a :class:`~fingertip_grasp_ros.ros.plan_jobs.Publication`; no ROS
types here)."""
from __future__ import annotations

from fingertip_grasp_ros.ros.answers import in_frame
from fingertip_grasp_ros.ros.plan_jobs import Answer, Publication
from fingertip_grasp_ros.core.perception.scene_report import scene_report


def publication_of(answer: Answer, frame: str, transform, friction: float) -> Publication:
    """The publication of ``answer`` (a plan with a result, in ``answer.frame``) in ``frame``;
    ``transform`` (a RigidTransform) maps ``answer.frame`` to ``frame``. A plan that found no
    grasp publishes its scene only (``grasps`` empty)."""
    result = answer.result
    units = result.unit_positions
    if len(units):
        units = transform.apply(units)
    grasps = in_frame(result.grasps, answer.frame, frame, answer.header.stamp,
                      lambda *_: transform, 0.0)
    scene = None if result.scene is None else scene_report(
        result.scene, answer.taken_reason, frame, transform)
    return Publication(answer.header, frame, grasps, units, result.unit_cells, friction, scene)
