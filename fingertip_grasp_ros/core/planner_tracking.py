"""Grasps that follow the scene: keep the current grasp while a stream shows the same object in
the same place, plan again when it does not.

:class:`GraspTracker` owns the last planned grasp and the object's points it was planned on.
On a new frame (same frame id) it:

1. takes the object's points from the frame where the object was: above the support plane
   the grasp was planned with, inside the object's box grown by ``track_shift`` (one linear
   pass over the frame, no new scene preparation);
2. registers the planned object's points onto them (:func:`~fingertip_grasp_ros.core.geometry.
   registration.register`); the object is the same when both views overlap by
   ``min_overlap``, and in the same place when its centre moved at most ``track_shift`` and
   it turned at most ``track_angle_deg``;
3. moves the grasps by that motion, unless the object is still (below ``still_shift`` and
   ``still_angle_deg``: then the grasps stay exactly as planned), and re-validates them on the
   frame (:func:`~fingertip_grasp_ros.core.grasp.tracking.check_on_frame`: contacts on the
   surface, force closure, no points inside the hand).

When the best grasp holds, the answer carries it (and the other planned grasps that hold) with
``tracking.revalidated``; otherwise the frame is planned from scratch and the new grasp becomes
the one tracked. Motion is always measured against the frame the grasp was planned on, so
small motions do not add up.
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.geometry.cloud import PointCloud, in_box, voxel_downsample
from fingertip_grasp_ros.core.geometry.registration import RigidMotion, register
from fingertip_grasp_ros.core.grasp.tracking import (
    ClosureSettings, ObjectView, TrackingConfig, TrackingVerdict, check_on_frame)
from fingertip_grasp_ros.core.hand.urdf import UrdfModel
from fingertip_grasp_ros.core.perception.scene import Scene, SupportPlane
from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.core.planner_preparation import WORKING_VOXEL
from fingertip_grasp_ros.core.planner_results import Grasp, PlanResult

#: Fewest object points in the new frame's box for a registration.
_MIN_POINTS = 30
#: Spacing (m) of the points registered: a few millimetres fix a motion far below the
#: tolerances, at a fraction of the planner's thinning's cost.
_REGISTRATION_VOXEL = 0.004


@dataclass(frozen=True, eq=False)
class TrackedPlan:
    """The grasps being tracked and what they were planned on.

    Attributes
    ----------
    result : PlanResult
        The plan, successful.
    points : ndarray, shape (n, 3)
        The object's observed points it was planned on, thinned as the planner thins them.
    coarse : ndarray, shape (k, 3)
        The same, thinned for the registration.
    low, high : ndarray, shape (3,)
        Their bounding box (cloud frame, m).
    plane : SupportPlane or None
    centre : ndarray, shape (3,)
        The centre of mass the planner judged force closure about.
    torque_scale : float
    frame_id : str
    config : PlannerConfig
        The planner's settings the grasps were planned with.
    """

    result: PlanResult
    points: np.ndarray
    coarse: np.ndarray
    low: np.ndarray
    high: np.ndarray
    plane: SupportPlane | None
    centre: np.ndarray
    torque_scale: float
    frame_id: str
    config: PlannerConfig


def moved_grasp(grasp: Grasp, motion: RigidMotion) -> Grasp:
    """``grasp`` carried along with the object by ``motion`` (its joints unchanged)."""
    turn = Rotation.from_matrix(motion.rotation)
    quat = (turn * Rotation.from_quat(grasp.quat_xyzw)).as_quat()
    return replace(grasp, position=motion.apply(grasp.position), quat_xyzw=quat,
                   contacts=motion.apply(grasp.contacts),
                   contact_normals=motion.turn(grasp.contact_normals),
                   target_contacts=motion.apply(grasp.target_contacts))


class GraspTracker:
    """Plans on a stream of frames of one scene, re-validating the current grasp first.

    Parameters
    ----------
    planner : GraspPlanner
        Plans the frames the current grasp does not hold on (its cache keeps the last one's
        preparation, which the tracker reads back).
    config : TrackingConfig

    Not thread-safe, as the planner it uses.
    """

    def __init__(self, planner: GraspPlanner, config: TrackingConfig = TrackingConfig()):
        self.planner = planner
        self.config = config
        self._model = UrdfModel(planner.urdf_path)
        self._tracked: TrackedPlan | None = None

    @property
    def tracked(self) -> TrackedPlan | None:
        """The grasps being tracked, or None."""
        return self._tracked

    def reset(self) -> None:
        """Forget the current grasp: the next frame is planned from scratch."""
        self._tracked = None

    def update(self, cloud: PointCloud, rng: np.random.Generator | None = None,
               cancel: threading.Event | None = None, deadline: float | None = None,
               progress=None, seed: int | None = None) -> PlanResult:
        """The answer for a new frame: the current grasp re-validated on it, or a new plan.

        Parameters are those of :meth:`GraspPlanner.plan`. The answer's ``tracking`` says
        which it is; a new successful plan becomes the grasp tracked, a failed one leaves
        nothing tracked.
        """
        verdict = TrackingVerdict(False, 'no grasp was being tracked')
        if self._tracked is not None:
            kept = self.revalidate(cloud)
            if kept.success:
                return kept
            verdict = kept.tracking
        result = self.planner.plan(cloud, rng, cancel, deadline, progress, seed)
        result.tracking = verdict
        self.adopt(cloud, result)
        return result

    def adopt(self, cloud: PointCloud, result: PlanResult) -> None:
        """Track the grasps of ``result``, planned on ``cloud`` by this tracker's planner as
        its last plan; an unsuccessful result clears the tracking."""
        self._tracked = None
        if not result.success or result.scene is None or result.scene.target is None:
            return
        prepared, _ = self.planner.prepare(cloud)  # the planner's cache: no work
        observed = prepared.cloud.points[prepared.cloud.observed_mask]
        space = prepared.hierarchy.space
        coarse = voxel_downsample(PointCloud(observed, frame_id=cloud.frame_id),
                                  _REGISTRATION_VOXEL).points
        self._tracked = TrackedPlan(result, observed, coarse, observed.min(axis=0),
                                    observed.max(axis=0), prepared.scene.plane,
                                    np.asarray(space.centroid, dtype=float),
                                    max(float(space.object_radius), 1e-3), cloud.frame_id,
                                    self.planner.config)

    def revalidate(self, cloud: PointCloud) -> PlanResult:
        """The tracked grasps re-validated on ``cloud``; unsuccessful (``tracking.reason``
        says why) when the best of them does not hold or nothing is tracked. Plans nothing."""
        started = time.perf_counter()
        tracked = self._tracked

        def refused(reason, motion=None, shift=float('nan')):
            angle = float('nan')
            if motion is not None:
                shift, angle = motion.shift_of(tracked.centre), motion.angle_deg
            result = PlanResult(False, f'not re-validated: {reason}', frame_id=cloud.frame_id,
                                tracking=TrackingVerdict(False, reason, shift, angle))
            result.times = {'tracking': time.perf_counter() - started}
            result.times['total'] = result.times['tracking']
            return result
        if tracked is None:
            return refused('no grasp was being tracked')
        if self.planner.config != tracked.config:
            return refused('the planner\'s settings changed since the grasp was planned')
        if cloud.frame_id != tracked.frame_id:
            return refused(f'the frame is "{cloud.frame_id}", the grasp is in '
                           f'"{tracked.frame_id}"')
        config = self.config
        points = self._object_points(cloud.points, tracked)
        if len(points) < _MIN_POINTS:
            return refused(f'{len(points)} points where the object was')
        shift = float(np.linalg.norm(points.mean(axis=0) - tracked.points.mean(axis=0)))
        if shift > 2 * config.track_shift:
            return refused(f'the object moved by about {shift * 100:.1f} cm', shift=shift)
        thinned = voxel_downsample(PointCloud(points, viewpoint=cloud.viewpoint,
                                              frame_id=cloud.frame_id), WORKING_VOXEL)
        if len(thinned) < _MIN_POINTS:
            return refused(f'{len(thinned)} points where the object was')
        motion = register(tracked.coarse, voxel_downsample(thinned, _REGISTRATION_VOXEL).points,
                          config.match_distance)
        overlap = min(motion.overlap_old, motion.overlap_new)
        if overlap < config.min_overlap:
            return refused(f'the object looks different: {overlap:.0%} of its points match '
                           f'the grasp\'s (at least {config.min_overlap:.0%})', motion)
        shift, angle = motion.shift_of(tracked.centre), motion.angle_deg
        if shift > config.track_shift or angle > config.track_angle_deg:
            return refused(f'the object moved by {shift * 100:.1f} cm and turned by '
                           f'{angle:.1f} degrees (at most {config.track_shift * 100:g} cm, '
                           f'{config.track_angle_deg:g} degrees)', motion)
        still = shift <= config.still_shift and angle <= config.still_angle_deg
        carry = RigidMotion.identity() if still else motion
        planner_config = self.planner.config
        view = ObjectView(thinned.points, planner_config.fingertip_radius)
        closure = ClosureSettings(carry.apply(tracked.centre), tracked.torque_scale,
                                  planner_config.friction, planner_config.cone_edges)
        kept, checks = [], []
        for grasp in tracked.result.grasps:
            candidate = grasp if still else moved_grasp(grasp, carry)
            check = check_on_frame(candidate, view, cloud.points, closure, self._model,
                                   config)
            checks.append(check)
            if not check.reason:
                kept.append(candidate)
            elif not kept:  # the best grasp fails: the frame is planned again
                return refused(check.reason, motion)
        planned = tracked.result
        result = PlanResult(True, '', kept, frame_id=cloud.frame_id,
                            unit_count=planned.unit_count, completion=planned.completion,
                            unit_positions=carry.apply(planned.unit_positions),
                            unit_cells=planned.unit_cells,
                            tracking=TrackingVerdict(True, '', shift, angle, not still,
                                                     checks[0].quality))
        scene = planned.scene
        result.scene = Scene(thinned, carry.apply(scene.obstacles) if len(
            scene.obstacles) else scene.obstacles, scene.plane, scene.objects,
            scene.target_index, scene.warnings)
        result.times = {'tracking': time.perf_counter() - started}
        result.times['total'] = result.times['tracking']
        return result

    def _object_points(self, points: np.ndarray, tracked: TrackedPlan) -> np.ndarray:
        """The frame's points (n, 3) in the object's box grown by ``track_shift`` and, with a
        support plane, above it by the scene's ``object_clearance``."""
        grow = self.config.track_shift
        low, high = tracked.low - grow, tracked.high + grow
        near = points[in_box(points, low, high)]
        if tracked.plane is not None:
            near = near[tracked.plane.height(near) > self.planner.config.object_clearance]
        return near
